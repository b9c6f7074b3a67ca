//! The road map: the paths of maximal clearance through the free part of a configuration-plane
//! grid (TAS-Paths, Sect. 2.1, done with exact integer input).
//!
//! Pipeline ([`build`]):
//! 1. [`contour`]: the boundaries between free and forbidden cells (collision, out of limits,
//!    and everything outside the grid), traced on the lattice of cell corners; free space is
//!    4-connected. The free regions are labelled at the same time ([`Roadmap::region_of`]).
//! 2. [`segments`]: each contour's midpoint polygon simplified (Douglas–Peucker; sites within
//!    one cell of the true boundary) to integer segments, split further until the set passes
//!    [`check_segments`]: no crossing, duplicate or zero-length segment, no end point inside
//!    another segment.
//! 3. [`voronoi`]: the segment Voronoi diagram (boostvoronoi, inside `catch_unwind`); finite
//!    primary edges that do not touch the contours' own corners, parabolas discretised.
//! 4. [`graph`]: of those, the edges that touch no forbidden cell (tested exactly against the
//!    grid) form a `petgraph` graph; clearances are exact distances in degrees to the
//!    forbidden cells; edge times use the axis speeds. Spurs that the polygonised boundary
//!    grows into the axis are pruned ([`prune`]) without changing connectivity.
//!
//! Coordinates: the API speaks MOTOR degrees, x = a4 and y = a2 or a6 (see
//! [`crate::cspace::PlaneSpec`]). Distances and clearances are Euclidean in the plane with
//! both axes in degrees.
//!
//! A [`Roadmap`] is plain immutable data (`Send + Sync`); queries are in [`query`].

// The pipeline's stages are internal: the crate's surface is `build`, `Roadmap` and its
// queries, and the types re-exported below.
pub(crate) mod boundary;
pub(crate) mod contour;
pub(crate) mod free;
pub(crate) mod graph;
pub(crate) mod prune;
pub(crate) mod query;
pub(crate) mod segments;
pub(crate) mod voronoi;

use std::time::Instant;

use petgraph::graph::{NodeIndex, UnGraph};
use rstar::primitives::GeomWithData;
use rstar::RTree;

use crate::cspace::Grid;
use boundary::Boundary;
use free::{FreeMask, Regions};
use graph::Plane;

pub use query::{Cost, Pace, PathSummary};
pub use segments::{check_segments, Scale, SegmentDefect};

/// A road-map vertex, in motor degrees.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RoadNode {
    pub x_deg: f64,
    pub y_deg: f64,
    /// Distance to the nearest forbidden point (forbidden cell squares and the outside of the
    /// grid), degrees.
    pub clearance_deg: f64,
}

/// A straight road-map move between two nodes.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RoadEdge {
    /// Euclidean length in the plane, degrees.
    pub length_deg: f64,
    /// Travel time with both axes starting together at full speed:
    /// max(|Δx| / speed_x, |Δy| / speed_y), seconds.
    pub time_s: f64,
    /// Lower bound (within `clearance_tol_cells`) of the clearance along the move, degrees.
    pub min_clearance_deg: f64,
}

/// Counts and timings of one build.
#[derive(Copy, Clone, Debug, Default, PartialEq)]
pub struct RoadmapStats {
    pub contours: usize,
    /// Corners of the traced contours (collinear runs merged).
    pub contour_vertices: usize,
    /// Simplified segments handed to the Voronoi builder.
    pub segments: usize,
    pub voronoi_vertices: usize,
    pub voronoi_edges: usize,
    pub graph_nodes: usize,
    pub graph_edges: usize,
    /// Parabolic Voronoi edges kept (each discretised into several graph edges).
    pub parabolic_edges: usize,
    /// Graph edges removed as spurs ([`prune`]).
    pub pruned_edges: usize,
    /// Free mask, region labels and contour tracing.
    pub time_contour_s: f64,
    /// Simplification and validity checks.
    pub time_segments_s: f64,
    pub time_voronoi_s: f64,
    /// Free-space filter, clearances, spur pruning, graph and spatial index.
    pub time_graph_s: f64,
}

/// Tuning of [`build_with`].
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct RoadmapOptions {
    /// Douglas–Peucker tolerance, cells (grid-index units); in (0, 0.64], so that with the
    /// midpoint polygon's own 0.354 cell the sites stay within one cell of the boundary.
    pub simplify_tol_cells: f64,
    /// Largest distance of a discretised parabola from the arc, cells; > 0.
    pub parabola_tol_cells: f64,
    /// Accuracy of [`RoadEdge::min_clearance_deg`], cells; > 0.
    pub clearance_tol_cells: f64,
    /// Spur pruning ([`prune`]): a dead-end chain of length L is removed if
    /// L ≤ `spur_ratio` · (clearance rise along it) + one cell; 0 keeps every spur.
    pub spur_ratio: f64,
}

impl Default for RoadmapOptions {
    fn default() -> Self {
        RoadmapOptions {
            simplify_tol_cells: 0.6,
            parabola_tol_cells: 0.25,
            clearance_tol_cells: 0.05,
            spur_ratio: 1.25,
        }
    }
}

/// Why no road map was built.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RoadmapError {
    #[error("grid has {cells} cells, its spec says {nx} x {ny}")]
    GridShape { cells: usize, nx: usize, ny: usize },
    #[error("grid steps must be finite and positive, got dx = {dx_deg} deg, dy = {dy_deg} deg")]
    BadStep { dx_deg: f64, dy_deg: f64 },
    #[error("axis speeds must be finite and positive, got ({0}, {1}) deg/s")]
    BadSpeeds(f64, f64),
    #[error("road-map option {0} is out of range")]
    BadOption(&'static str),
    #[error("grid of {nx} x {ny} cells is too large for integer Voronoi coordinates")]
    TooLarge { nx: usize, ny: usize },
    #[error("invalid Voronoi input: {0}")]
    Segments(#[from] SegmentDefect),
    #[error("Voronoi builder failed: {0}")]
    Voronoi(String),
    #[error("Voronoi builder panicked: {0}")]
    VoronoiPanic(String),
}

/// A built road map: the graph, its spatial index, the free-region labels of the grid and the
/// simplified contours (for pictures). Immutable plain data.
pub struct Roadmap {
    graph: UnGraph<RoadNode, RoadEdge>,
    nodes: RTree<GeomWithData<[f64; 2], u32>>,
    regions: Regions,
    plane: Plane,
    /// The exact forbidden boundary, for clearance queries of the planner.
    boundary: Boundary,
    /// Grid steps (dx, dy), degrees.
    steps: (f64, f64),
    speeds: (f64, f64),
    segments_deg: Vec<[f64; 4]>,
    stats: RoadmapStats,
}

/// Builds the road map of `grid` with default [`RoadmapOptions`]; `speeds` are the x and y
/// axis speeds, deg/s.
pub fn build(grid: &Grid, speeds: (f64, f64)) -> Result<Roadmap, RoadmapError> {
    build_with(grid, speeds, &RoadmapOptions::default())
}

/// Builds the road map of `grid`. Never panics on any grid: a failure inside boostvoronoi
/// comes back as an error.
pub fn build_with(
    grid: &Grid,
    speeds: (f64, f64),
    opts: &RoadmapOptions,
) -> Result<Roadmap, RoadmapError> {
    let s = &grid.spec;
    let (nx, ny) = (s.nx, s.ny);
    if grid.cells.len() != nx.saturating_mul(ny) {
        return Err(RoadmapError::GridShape {
            cells: grid.cells.len(),
            nx,
            ny,
        });
    }
    let step_ok = |d: f64| d.is_finite() && d > 0.0;
    if !(step_ok(s.dx_deg) && step_ok(s.dy_deg) && s.x0_deg.is_finite() && s.y0_deg.is_finite()) {
        return Err(RoadmapError::BadStep {
            dx_deg: s.dx_deg,
            dy_deg: s.dy_deg,
        });
    }
    if !(step_ok(speeds.0) && step_ok(speeds.1)) {
        return Err(RoadmapError::BadSpeeds(speeds.0, speeds.1));
    }
    let in_range = |v: f64, hi: f64| v.is_finite() && v > 0.0 && v <= hi;
    if !in_range(opts.simplify_tol_cells, 0.64) {
        return Err(RoadmapError::BadOption("simplify_tol_cells"));
    }
    if !in_range(opts.parabola_tol_cells, 1e3) {
        return Err(RoadmapError::BadOption("parabola_tol_cells"));
    }
    if !in_range(opts.clearance_tol_cells, 1e3) {
        return Err(RoadmapError::BadOption("clearance_tol_cells"));
    }
    if !(opts.spur_ratio.is_finite() && (0.0..=1e3).contains(&opts.spur_ratio)) {
        return Err(RoadmapError::BadOption("spur_ratio"));
    }
    let scale = Scale::for_cells(s.dx_deg, s.dy_deg);
    let extent = ((nx as f64 + 1.0) * scale.sx as f64).max((ny as f64 + 1.0) * scale.sy as f64);
    if extent >= segments::COORD_LIMIT as f64 {
        return Err(RoadmapError::TooLarge { nx, ny });
    }
    let plane = Plane {
        x0_deg: s.x0_deg,
        dx_deg: s.dx_deg,
        y0_deg: s.y0_deg,
        dy_deg: s.dy_deg,
    };
    let mut stats = RoadmapStats::default();

    let t = Instant::now();
    let mask = FreeMask::from_grid(grid);
    let (regions, contours) = rayon::join(|| Regions::label(&mask), || contour::trace(&mask));
    stats.contours = contours.len();
    stats.contour_vertices = contours.iter().map(|c| c.pts.len()).sum();
    stats.time_contour_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let segs = segments::simplify(&contours, scale, opts.simplify_tol_cells)?;
    debug_assert_eq!(check_segments(&segs), Ok(()));
    stats.segments = segs.len();
    stats.time_segments_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let (vor, boundary) = rayon::join(
        || voronoi::candidates(&segs, opts.parabola_tol_cells * scale.min_cell()),
        || Boundary::new(&contours, &plane),
    );
    let vor = vor?;
    stats.voronoi_vertices = vor.vertices;
    stats.voronoi_edges = vor.edges;
    stats.time_voronoi_s = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let weighing = graph::Weighing {
        speeds,
        clearance_tol_deg: opts.clearance_tol_cells * s.dx_deg.min(s.dy_deg),
        spur_ratio: opts.spur_ratio,
        spur_slack_deg: s.dx_deg.max(s.dy_deg),
    };
    let assembled = graph::assemble(&vor.candidates, scale, &mask, &boundary, &plane, &weighing);
    let graph = assembled.graph;
    let nodes = RTree::bulk_load(
        graph
            .node_indices()
            .map(|n| GeomWithData::new([graph[n].x_deg, graph[n].y_deg], n.index() as u32))
            .collect(),
    );
    stats.parabolic_edges = assembled.parabolic_edges;
    stats.pruned_edges = assembled.pruned_edges;
    stats.graph_nodes = graph.node_count();
    stats.graph_edges = graph.edge_count();
    stats.time_graph_s = t.elapsed().as_secs_f64();

    let segments_deg = segs
        .iter()
        .map(|g| {
            let a = plane.to_deg(scale.to_index([g[0] as f64, g[1] as f64]));
            let b = plane.to_deg(scale.to_index([g[2] as f64, g[3] as f64]));
            [a[0], a[1], b[0], b[1]]
        })
        .collect();
    Ok(Roadmap {
        graph,
        nodes,
        regions,
        plane,
        boundary,
        steps: (s.dx_deg, s.dy_deg),
        speeds,
        segments_deg,
        stats,
    })
}

impl Roadmap {
    /// The graph: nodes in motor degrees, edges are straight moves.
    pub fn graph(&self) -> &UnGraph<RoadNode, RoadEdge> {
        &self.graph
    }

    pub fn node(&self, n: NodeIndex) -> Option<&RoadNode> {
        self.graph.node_weight(n)
    }

    pub fn stats(&self) -> &RoadmapStats {
        &self.stats
    }

    /// The axis speeds (x, y) the edge times were computed with, deg/s.
    pub fn speeds(&self) -> (f64, f64) {
        self.speeds
    }

    /// The simplified forbidden-region boundary `[x1, y1, x2, y2]`, motor degrees.
    pub fn segments_deg(&self) -> &[[f64; 4]] {
        &self.segments_deg
    }

    /// Number of 4-connected free regions of the grid.
    pub fn region_count(&self) -> usize {
        self.regions.count()
    }

    /// The free region of grid cell (i, j); `None` if the cell is not free or not in the grid.
    pub fn region_of(&self, i: usize, j: usize) -> Option<u32> {
        self.regions.of(i as i64, j as i64)
    }

    /// The free region of the cell nearest to motor angles (x, y).
    pub fn region_at(&self, x_deg: f64, y_deg: f64) -> Option<u32> {
        let p = self.plane.to_index(x_deg, y_deg);
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        self.regions.of(p[0].round() as i64, p[1].round() as i64)
    }

    /// The free region a node lies in.
    /// The free region at motor angles (x, y), or of the nearest free cell within two cells
    /// (a free pose can sit in a cell whose sampled corner is forbidden).
    pub fn region_near(&self, x_deg: f64, y_deg: f64) -> Option<u32> {
        let p = self.plane.to_index(x_deg, y_deg);
        if !(p[0].is_finite() && p[1].is_finite()) {
            return None;
        }
        let (i0, j0) = (p[0].round() as i64, p[1].round() as i64);
        let mut best: Option<(i64, u32)> = None;
        for dj in -2..=2i64 {
            for di in -2..=2i64 {
                if let Some(r) = self.regions.of(i0 + di, j0 + dj) {
                    let d = di * di + dj * dj;
                    if best.is_none_or(|(bd, _)| d < bd) {
                        best = Some((d, r));
                    }
                }
            }
        }
        best.map(|(_, r)| r)
    }

    /// Distance (degrees, in the plane) from motor angles (x, y) to the forbidden region.
    pub fn clearance_at(&self, x_deg: f64, y_deg: f64) -> f64 {
        self.boundary.distance([x_deg, y_deg])
    }

    /// Whether motor angles (x, y) lie at least `need` degrees from the forbidden region, i.e.
    /// `clearance_at(x, y) >= need`, decided without finding the nearest boundary piece (the
    /// descent stops at the first piece closer than `need`, and skips all farther boxes).
    pub fn clear_at(&self, x_deg: f64, y_deg: f64, need: f64) -> bool {
        !self.boundary.within([x_deg, y_deg], [x_deg, y_deg], need)
    }

    /// The plane clearance along the straight move a → b: the exact distance of the segment
    /// from the forbidden boundary, degrees.
    pub fn min_clearance_along(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.boundary.segment_distance(a, b)
    }

    /// Whether the straight move a → b keeps at least `need` degrees from the forbidden region
    /// to within 0.05 cell: whether its exact distance from the boundary is at least
    /// `need − 0.05 cell`. A decision, so it stops at the first boundary piece closer than
    /// that.
    pub fn clears_along(&self, a: [f64; 2], b: [f64; 2], need: f64) -> bool {
        let tol = 0.05 * self.steps.0.min(self.steps.1);
        !self.boundary.within(a, b, need - tol)
    }

    pub fn node_region(&self, n: NodeIndex) -> Option<u32> {
        let w = self.graph.node_weight(n)?;
        self.region_at(w.x_deg, w.y_deg)
    }
}
