//! The configuration-space map as plain data for pictures drawn elsewhere (the web console):
//! the plane, its cells run-length coded, and the road-map edges.

use std::time::Duration;

use super::{EngineError, Guard, Versions};
use crate::cspace::Cell;
use crate::model::params::HeldA3;
use crate::model::{Axis, Pose};

/// The newest map: cell (i, j) has its centre at (`x0_deg + i dx_deg`, `y0_deg + j dy_deg`).
#[derive(Clone, Debug, PartialEq)]
pub struct MapPicture {
    pub x_axis: Axis,
    pub y_axis: Axis,
    pub x0_deg: f64,
    pub dx_deg: f64,
    pub nx: usize,
    pub y0_deg: f64,
    pub dy_deg: f64,
    pub ny: usize,
    /// The cells row by row (j = 0 first), as (state, count) runs: 0 free, 1 collision, 2
    /// outside the limits.
    pub cell_runs: Vec<(u8, u32)>,
    /// Road-map edges (x1, y1, x2, y2), degrees.
    pub road_segments_deg: Vec<[f64; 4]>,
    /// The axes that are not sampled; a1 = a2/2, a5 = a6/2, and a3 = a4/2 when
    /// `a3_follows_a4`.
    pub base: Pose,
    pub a3_follows_a4: bool,
    /// Distance a planned path keeps from forbidden cells, degrees.
    pub min_clearance_deg: f64,
}

/// Run-length code of cells in storage order.
fn runs(cells: &[Cell]) -> Vec<(u8, u32)> {
    let mut out: Vec<(u8, u32)> = Vec::new();
    for &c in cells {
        match out.last_mut() {
            Some((s, k)) if *s == c as u8 => *k += 1,
            _ => out.push((c as u8, 1)),
        }
    }
    out
}

impl Guard {
    /// The newest map (waiting up to `wait` for the first one) and its versions.
    pub fn map_picture(&self, wait: Duration) -> Result<(MapPicture, Versions), EngineError> {
        let m = self.mapped(wait)?;
        let map = &m.map().map;
        let (g, sp) = (&map.grid, &map.grid.spec);
        let graph = map.roadmap.graph();
        let road_segments_deg = graph
            .edge_indices()
            .filter_map(|e| graph.edge_endpoints(e))
            .map(|(a, b)| {
                let (a, b) = (&graph[a], &graph[b]);
                [a.x_deg, a.y_deg, b.x_deg, b.y_deg]
            })
            .collect();
        let picture = MapPicture {
            x_axis: sp.x_axis,
            y_axis: sp.y_axis,
            x0_deg: sp.x0_deg,
            dx_deg: sp.dx_deg,
            nx: sp.nx,
            y0_deg: sp.y0_deg,
            dy_deg: sp.dy_deg,
            ny: sp.ny,
            cell_runs: runs(&g.cells),
            road_segments_deg,
            base: sp.base,
            a3_follows_a4: sp.held_a3 == HeldA3::HalfA4,
            min_clearance_deg: m.snapshot().instrument.params.cspace.min_clearance_deg,
        };
        Ok((picture, m.versions()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_code_and_sum() {
        use Cell::*;
        let cells = [
            Free,
            Free,
            Collision,
            OutOfLimits,
            OutOfLimits,
            OutOfLimits,
            Free,
        ];
        assert_eq!(runs(&cells), vec![(0, 2), (1, 1), (2, 3), (0, 1)]);
        assert!(runs(&[]).is_empty());
    }
}
