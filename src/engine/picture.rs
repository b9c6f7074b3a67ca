//! The configuration-space map as plain data for pictures drawn elsewhere (the web console):
//! the plane, its cells run-length coded, and the road-map edges.

use std::time::Duration;

use super::{EngineError, Guard, Versions};
use crate::cspace::{Cell, PlaneSpec};
use crate::model::params::HeldA3;

/// The newest map: cell (i, j) of `plane` has its centre at (`x0_deg + i dx_deg`,
/// `y0_deg + j dy_deg`); the axes not sampled are `plane.base`, with a1 = a2/2, a5 = a6/2, and
/// a3 = a4/2 when [`Self::a3_follows_a4`].
#[derive(Clone, Debug, PartialEq)]
pub struct MapPicture {
    pub plane: PlaneSpec,
    /// The cells row by row (j = 0 first), as (state, count) runs: 0 free, 1 collision, 2
    /// outside the limits.
    pub cell_runs: Vec<(u8, u32)>,
    /// Road-map edges (x1, y1, x2, y2), degrees.
    pub road_segments_deg: Vec<[f64; 4]>,
    /// Distance a planned path keeps from forbidden cells, degrees.
    pub min_clearance_deg: f64,
}

impl MapPicture {
    /// Whether a3 is held at a4/2 across the plane (else at `plane.base`'s a3).
    pub fn a3_follows_a4(&self) -> bool {
        self.plane.held_a3 == HeldA3::HalfA4
    }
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
        let g = &map.grid;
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
            plane: g.spec.clone(),
            cell_runs: runs(&g.cells),
            road_segments_deg,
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
