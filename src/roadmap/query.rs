//! Queries on a built road map: nearest nodes and shortest paths.

use petgraph::algo::astar;
use petgraph::graph::NodeIndex;
use petgraph::visit::EdgeRef;

use super::{RoadEdge, Roadmap};

/// What a path minimises.
#[derive(Copy, Clone, Debug, PartialEq)]
pub enum Cost {
    /// Total travel time (sum of [`RoadEdge::time_s`]).
    Time,
    /// Travel time, penalised near obstacles ("avoid walls"). With h = `min_clearance_deg`,
    /// w = `weight` (negative or NaN counts as 0) and c the edge's
    /// [`RoadEdge::min_clearance_deg`]:
    ///
    /// cost = time_s · (1 + w · max(0, (c0 − c) / c0)),  c0 = 2·h (4 cells if h ≤ 0),
    ///
    /// i.e. edges closer than c0 to an obstacle cost up to (1 + w) times their time. Edges with
    /// c < h are forbidden; if that leaves no path between the two nodes, the search is
    /// repeated with them allowed (penalised only), so a path is found whenever one exists.
    Clearance { min_clearance_deg: f64, weight: f64 },
    /// Wide berths above a hard floor: edges with c < `floor_deg` are forbidden (no fallback),
    /// the others cost time_s · (1 + w · max(0, (c0 − c)/c0)) with c0 = 4 cells.
    Berth { floor_deg: f64, weight: f64 },
}

/// How long a straight move takes at the motors' cruising speeds (ramps are priced by the
/// planner, where the stops are known): both axes together (`max(|Δx|/vx, |Δy|/vy)`), or
/// one after the other (`|Δx|/vx + |Δy|/vy`, sequential mode).
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct Pace {
    /// Speeds of the x and y axes, deg/s.
    pub speeds: (f64, f64),
    pub sequential: bool,
}

impl Pace {
    /// Seconds for a move of (dx, dy) degrees.
    pub fn time_s(&self, dx: f64, dy: f64) -> f64 {
        let (tx, ty) = (dx.abs() / self.speeds.0, dy.abs() / self.speeds.1);
        if self.sequential {
            tx + ty
        } else {
            tx.max(ty)
        }
    }
}

/// Totals along a path.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct PathSummary {
    pub time_s: f64,
    pub length_deg: f64,
    /// Smallest edge clearance along the path (node clearance for a one-node path), degrees.
    pub min_clearance_deg: f64,
}

impl Roadmap {
    /// Up to `k` nodes nearest to motor angles (x, y), nearest first (Euclidean, degrees).
    pub fn nearest_nodes(&self, x_deg: f64, y_deg: f64, k: usize) -> Vec<NodeIndex> {
        if !(x_deg.is_finite() && y_deg.is_finite()) {
            return Vec::new();
        }
        self.nodes
            .nearest_neighbor_iter([x_deg, y_deg])
            .take(k)
            .map(|g| NodeIndex::new(g.data as usize))
            .collect()
    }

    /// The cost of one edge under `cost`; `None` if the edge is forbidden (hard limit).
    pub fn edge_cost(&self, e: &RoadEdge, cost: Cost) -> Option<f64> {
        match cost {
            Cost::Time => Some(e.time_s),
            Cost::Clearance {
                min_clearance_deg,
                weight,
            } => {
                if e.min_clearance_deg < min_clearance_deg {
                    return None;
                }
                Some(self.soft_cost(e, min_clearance_deg, weight))
            }
            Cost::Berth { floor_deg, weight } => {
                (e.min_clearance_deg >= floor_deg).then(|| self.soft_cost(e, 0.0, weight))
            }
        }
    }

    fn soft_cost(&self, e: &RoadEdge, h: f64, w: f64) -> f64 {
        e.time_s * self.soft_factor(e.min_clearance_deg, h, w)
    }

    /// 1 + w · max(0, (c0 − c)/c0), see [`Cost::Clearance`].
    fn soft_factor(&self, c: f64, h: f64, w: f64) -> f64 {
        let w = if w.is_nan() { 0.0 } else { w.max(0.0) };
        let c0 = if h > 0.0 {
            2.0 * h
        } else {
            4.0 * self.plane.dx_deg.max(self.plane.dy_deg)
        };
        1.0 + w * ((c0 - c) / c0).max(0.0)
    }

    /// The cheapest path from `from` to `to` under `cost` at the speeds the map was built
    /// with, both axes together; see [`Roadmap::shortest_path_paced`].
    pub fn shortest_path(
        &self,
        from: NodeIndex,
        to: NodeIndex,
        cost: Cost,
    ) -> Option<Vec<NodeIndex>> {
        let pace = Pace {
            speeds: self.speeds,
            sequential: false,
        };
        self.shortest_path_paced(from, to, cost, pace)
    }

    /// The cheapest path from `from` to `to` under `cost`, with edge times at `pace` (A* with
    /// the straight-line time at `pace` as heuristic, admissible for both costs), or `None` if
    /// they are not connected.
    pub fn shortest_path_paced(
        &self,
        from: NodeIndex,
        to: NodeIndex,
        cost: Cost,
        pace: Pace,
    ) -> Option<Vec<NodeIndex>> {
        type Edge<'a> = petgraph::graph::EdgeReference<'a, RoadEdge>;
        let g = &self.graph;
        let goal = *g.node_weight(to)?;
        g.node_weight(from)?;
        let h = |n: NodeIndex| {
            let p = &g[n];
            pace.time_s(p.x_deg - goal.x_deg, p.y_deg - goal.y_deg)
        };
        let time = |e: &Edge<'_>| {
            let (a, b) = (&g[e.source()], &g[e.target()]);
            pace.time_s(b.x_deg - a.x_deg, b.y_deg - a.y_deg)
        };
        match cost {
            Cost::Time => astar(g, from, |n| n == to, |e| time(&e), h).map(|(_, p)| p),
            Cost::Clearance {
                min_clearance_deg,
                weight,
            } => {
                let factor = |e: &Edge<'_>| {
                    self.soft_factor(e.weight().min_clearance_deg, min_clearance_deg, weight)
                };
                let hard = |e: Edge<'_>| {
                    if e.weight().min_clearance_deg < min_clearance_deg {
                        f64::INFINITY
                    } else {
                        time(&e) * factor(&e)
                    }
                };
                if let Some((c, p)) = astar(g, from, |n| n == to, hard, h) {
                    if c.is_finite() {
                        return Some(p);
                    }
                }
                let soft = |e: Edge<'_>| time(&e) * factor(&e);
                astar(g, from, |n| n == to, soft, h).map(|(_, p)| p)
            }
            Cost::Berth { floor_deg, weight } => {
                let cost = |e: Edge<'_>| {
                    let c = e.weight().min_clearance_deg;
                    if c < floor_deg {
                        f64::INFINITY
                    } else {
                        time(&e) * self.soft_factor(c, 0.0, weight)
                    }
                };
                astar(g, from, |n| n == to, cost, h)
                    .filter(|(c, _)| c.is_finite())
                    .map(|(_, p)| p)
            }
        }
    }

    /// The widest road-map route's bottleneck: the largest c such that `from` and `to` are
    /// joined by edges whose [`RoadEdge::min_clearance_deg`] are all at least c (infinite for
    /// `from == to`), or `None` if they are not connected. Max-min Dijkstra, O(E log V).
    pub fn widest_bottleneck(&self, from: NodeIndex, to: NodeIndex) -> Option<f64> {
        let g = &self.graph;
        g.node_weight(from)?;
        g.node_weight(to)?;
        let mut best = vec![f64::NEG_INFINITY; g.node_count()];
        best[from.index()] = f64::INFINITY;
        let mut heap = std::collections::BinaryHeap::new();
        heap.push(Widest(f64::INFINITY, from));
        while let Some(Widest(w, n)) = heap.pop() {
            if n == to {
                return Some(w);
            }
            if w < best[n.index()] {
                continue;
            }
            for e in g.edges(n) {
                let m = n_min(w, e.weight().min_clearance_deg);
                let t = e.target();
                if m > best[t.index()] {
                    best[t.index()] = m;
                    heap.push(Widest(m, t));
                }
            }
        }
        None
    }

    /// Time, length and smallest clearance along a node path (consecutive nodes must be
    /// joined by an edge; `None` otherwise or for an empty path).
    pub fn path_summary(&self, path: &[NodeIndex]) -> Option<PathSummary> {
        let first = self.graph.node_weight(*path.first()?)?;
        let mut s = PathSummary {
            time_s: 0.0,
            length_deg: 0.0,
            min_clearance_deg: first.clearance_deg,
        };
        if path.len() > 1 {
            s.min_clearance_deg = f64::INFINITY;
        }
        for w in path.windows(2) {
            let e = self
                .graph
                .edges_connecting(w[0], w[1])
                .map(|e| *e.weight())
                .min_by(|a, b| a.time_s.total_cmp(&b.time_s))?;
            s.time_s += e.time_s;
            s.length_deg += e.length_deg;
            s.min_clearance_deg = s.min_clearance_deg.min(e.min_clearance_deg);
        }
        Some(s)
    }
}

fn n_min(a: f64, b: f64) -> f64 {
    if b.is_nan() {
        f64::NEG_INFINITY
    } else {
        a.min(b)
    }
}

/// Heap entry of [`Roadmap::widest_bottleneck`], ordered by width.
struct Widest(f64, NodeIndex);

impl PartialEq for Widest {
    fn eq(&self, o: &Self) -> bool {
        self.0.total_cmp(&o.0).is_eq()
    }
}
impl Eq for Widest {}
impl PartialOrd for Widest {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Widest {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&o.0)
    }
}
