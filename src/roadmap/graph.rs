//! From candidate Voronoi edges to the road-map graph: free-space filter against the grid,
//! vertex merging, clearances (exact distances to the forbidden cells, in degrees) and edge
//! weights.

use std::collections::HashMap;

use petgraph::graph::{NodeIndex, UnGraph};
use rayon::prelude::*;

use super::boundary::Boundary;
use super::free::FreeMask;
use super::segments::Scale;
use super::voronoi::Candidate;
use super::{RoadEdge, RoadNode};

/// Where the grid lies in the plane: grid index (u, v) ↔ motor angles (x, y) in degrees.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Plane {
    pub x0_deg: f64,
    pub dx_deg: f64,
    pub y0_deg: f64,
    pub dy_deg: f64,
}

impl Plane {
    #[inline]
    pub fn to_deg(self, p: [f64; 2]) -> [f64; 2] {
        [
            self.x0_deg + p[0] * self.dx_deg,
            self.y0_deg + p[1] * self.dy_deg,
        ]
    }

    #[inline]
    pub fn to_index(self, x_deg: f64, y_deg: f64) -> [f64; 2] {
        [
            (x_deg - self.x0_deg) / self.dx_deg,
            (y_deg - self.y0_deg) / self.dy_deg,
        ]
    }
}

/// Merges points closer than `h` (grid-index units) into one node.
struct Merger {
    h: f64,
    buckets: HashMap<(i64, i64), Vec<u32>>,
    pts: Vec<[f64; 2]>,
}

impl Merger {
    fn id(&mut self, p: [f64; 2]) -> u32 {
        let key = (
            (p[0] / self.h).floor() as i64,
            (p[1] / self.h).floor() as i64,
        );
        for di in -1..=1 {
            for dj in -1..=1 {
                if let Some(ids) = self.buckets.get(&(key.0 + di, key.1 + dj)) {
                    for &id in ids {
                        let q = self.pts[id as usize];
                        if (p[0] - q[0]).abs() <= self.h && (p[1] - q[1]).abs() <= self.h {
                            return id;
                        }
                    }
                }
            }
        }
        let id = self.pts.len() as u32;
        self.pts.push(p);
        self.buckets.entry(key).or_default().push(id);
        id
    }
}

/// The assembled graph and how many parabolic Voronoi edges went into it.
pub struct Assembled {
    pub graph: UnGraph<RoadNode, RoadEdge>,
    pub parabolic_edges: usize,
    /// Edges removed as spurs.
    pub pruned_edges: usize,
}

/// How [`assemble`] weighs and prunes.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Weighing {
    pub speeds: (f64, f64),
    pub clearance_tol_deg: f64,
    /// See [`super::prune`]; ≤ 0: no pruning.
    pub spur_ratio: f64,
    pub spur_slack_deg: f64,
}

/// Keeps the candidates that touch no forbidden cell (every piece tested exactly against the
/// grid), merges coincident vertices, prunes spurs and weighs nodes and edges.
pub fn assemble(
    cands: &[Candidate],
    scale: Scale,
    mask: &FreeMask,
    boundary: &Boundary,
    plane: &Plane,
    w: &Weighing,
) -> Assembled {
    let kept: Vec<(Vec<[f64; 2]>, bool)> = cands
        .par_iter()
        .filter_map(|c| {
            let pts: Vec<[f64; 2]> = c.pts.iter().map(|p| scale.to_index(*p)).collect();
            let ok = pts.len() >= 2
                && mask.point_free(pts[0])
                && pts.windows(2).all(|w| mask.segment_free(w[0], w[1]));
            ok.then_some((pts, c.curved))
        })
        .collect();
    let parabolic_edges = kept.iter().filter(|k| k.1).count();
    let mut merger = Merger {
        h: 1e-6,
        buckets: HashMap::new(),
        pts: Vec::new(),
    };
    let mut edges: Vec<(u32, u32)> = Vec::new();
    for (pts, _) in &kept {
        let mut prev = merger.id(pts[0]);
        for p in &pts[1..] {
            let id = merger.id(*p);
            if id != prev {
                edges.push((prev.min(id), prev.max(id)));
                prev = id;
            }
        }
    }
    edges.sort_unstable();
    edges.dedup();
    let deg: Vec<[f64; 2]> = merger.pts.iter().map(|p| plane.to_deg(*p)).collect();
    let clear: Vec<f64> = deg.par_iter().map(|p| boundary.distance(*p)).collect();
    let dist = |a: u32, b: u32| {
        let (pa, pb) = (deg[a as usize], deg[b as usize]);
        (pb[0] - pa[0]).hypot(pb[1] - pa[1])
    };
    let len: Vec<f64> = edges.iter().map(|&(a, b)| dist(a, b)).collect();
    let alive = super::prune::spurs(
        deg.len(),
        &edges,
        &len,
        &clear,
        w.spur_ratio,
        w.spur_slack_deg,
    );
    let pruned_edges = alive.iter().filter(|a| !**a).count();
    // Compact: drop pruned edges and the nodes left without any.
    let mut new_id = vec![u32::MAX; deg.len()];
    let mut kept_nodes = Vec::new();
    let mut kept_edges = Vec::new();
    for (&(a, b), _) in edges.iter().zip(&alive).filter(|(_, al)| **al) {
        for n in [a, b] {
            if new_id[n as usize] == u32::MAX {
                new_id[n as usize] = kept_nodes.len() as u32;
                kept_nodes.push(n);
            }
        }
        kept_edges.push((a, b));
    }
    let edges = kept_edges;
    let (speeds, tol) = (w.speeds, w.clearance_tol_deg);
    let weights: Vec<RoadEdge> = edges
        .par_iter()
        .map(|&(a, b)| {
            let (pa, pb) = (deg[a as usize], deg[b as usize]);
            let (ddx, ddy) = ((pb[0] - pa[0]).abs(), (pb[1] - pa[1]).abs());
            RoadEdge {
                length_deg: ddx.hypot(ddy),
                time_s: (ddx / speeds.0).max(ddy / speeds.1),
                min_clearance_deg: boundary.min_along(
                    pa,
                    pb,
                    clear[a as usize],
                    clear[b as usize],
                    tol,
                ),
            }
        })
        .collect();
    let mut graph = UnGraph::with_capacity(kept_nodes.len(), edges.len());
    for &n in &kept_nodes {
        let p = deg[n as usize];
        graph.add_node(RoadNode {
            x_deg: p[0],
            y_deg: p[1],
            clearance_deg: clear[n as usize],
        });
    }
    for (&(a, b), w) in edges.iter().zip(weights) {
        let (a, b) = (new_id[a as usize] as usize, new_id[b as usize] as usize);
        graph.add_edge(NodeIndex::new(a), NodeIndex::new(b), w);
    }
    Assembled {
        graph,
        parabolic_edges,
        pruned_edges,
    }
}
