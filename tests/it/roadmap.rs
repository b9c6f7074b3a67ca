//! Road-map scenarios on hand-made grids, the segment checker, random blob grids (property
//! test) and the default instrument.
//!
//! Grid pictures: the first string is the TOP row (highest y). '.' free, '#' collision,
//! 'L' out of limits. Unless said otherwise cells are 1° × 1° with cell (i, j) at (i°, j°),
//! so grid indices and degrees coincide.

use std::collections::VecDeque;
use std::sync::Arc;

use petgraph::graph::NodeIndex;
use proptest::prelude::*;
use tasguard::collision::StateChecker;
use tasguard::cspace::{Cell, Grid, PlaneSpec};
use tasguard::model::params::HeldA3;
use tasguard::model::{Axis, Pose};
use tasguard::roadmap::{self, check_segments, Cost, Roadmap, SegmentDefect};

fn spec(nx: usize, ny: usize, dx: f64, dy: f64) -> PlaneSpec {
    PlaneSpec {
        x_axis: Axis::A4,
        y_axis: Axis::A2,
        x0_deg: 0.0,
        dx_deg: dx,
        nx,
        y0_deg: 0.0,
        dy_deg: dy,
        ny,
        base: Pose::default(),
        held_a3: HeldA3::HalfA4,
    }
}

fn grid_fn(nx: usize, ny: usize, dx: f64, dy: f64, f: impl Fn(usize, usize) -> Cell) -> Grid {
    let mut cells = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            cells.push(f(i, j));
        }
    }
    Grid {
        spec: spec(nx, ny, dx, dy),
        cells,
    }
}

fn picture(rows: &[&str]) -> Grid {
    let ny = rows.len();
    let nx = rows[0].len();
    grid_fn(nx, ny, 1.0, 1.0, |i, j| {
        match rows[ny - 1 - j].as_bytes()[i] {
            b'.' => Cell::Free,
            b'L' => Cell::OutOfLimits,
            _ => Cell::Collision,
        }
    })
}

fn free(g: &Grid, i: i64, j: i64) -> bool {
    i >= 0
        && j >= 0
        && (i as usize) < g.spec.nx
        && (j as usize) < g.spec.ny
        && g.get(i as usize, j as usize) == Cell::Free
}

/// Every cell whose closed square contains motor angles (x, y) is free.
fn point_free(g: &Grid, x: f64, y: f64) -> bool {
    let u = (x - g.spec.x0_deg) / g.spec.dx_deg;
    let v = (y - g.spec.y0_deg) / g.spec.dy_deg;
    let (i0, i1) = ((u - 0.5).ceil() as i64, (u + 0.5).floor() as i64);
    let (j0, j1) = ((v - 0.5).ceil() as i64, (v + 0.5).floor() as i64);
    (i0..=i1).all(|i| (j0..=j1).all(|j| free(g, i, j)))
}

/// Brute force: distance (degrees) from (x, y) to the nearest forbidden cell square or to the
/// outside of the grid.
fn brute_clearance(g: &Grid, x: f64, y: f64) -> f64 {
    let s = &g.spec;
    let (hx, hy) = (0.5 * s.dx_deg, 0.5 * s.dy_deg);
    let (xl, xh) = (s.x0_deg - hx, s.x_of(s.nx - 1) + hx);
    let (yl, yh) = (s.y0_deg - hy, s.y_of(s.ny - 1) + hy);
    let mut d = (x - xl).min(xh - x).min(y - yl).min(yh - y).max(0.0);
    for j in 0..s.ny {
        for i in 0..s.nx {
            if g.get(i, j) != Cell::Free {
                let ex = ((s.x_of(i) - x).abs() - hx).max(0.0);
                let ey = ((s.y_of(j) - y).abs() - hy).max(0.0);
                d = d.min(ex.hypot(ey));
            }
        }
    }
    d
}

/// Brute-force 4-connected flood fill; returns labels (usize::MAX for forbidden cells).
fn brute_regions(g: &Grid) -> Vec<usize> {
    let (nx, ny) = (g.spec.nx, g.spec.ny);
    let mut lab = vec![usize::MAX; nx * ny];
    let mut next = 0;
    for s in 0..nx * ny {
        if lab[s] != usize::MAX || g.cells[s] != Cell::Free {
            continue;
        }
        let mut q = VecDeque::from([s]);
        lab[s] = next;
        while let Some(k) = q.pop_front() {
            let (i, j) = ((k % nx) as i64, (k / nx) as i64);
            for (a, b) in [(i + 1, j), (i - 1, j), (i, j + 1), (i, j - 1)] {
                if free(g, a, b) {
                    let n = b as usize * nx + a as usize;
                    if lab[n] == usize::MAX {
                        lab[n] = next;
                        q.push_back(n);
                    }
                }
            }
        }
        next += 1;
    }
    lab
}

/// The invariants every road map must satisfy on `g`: nodes and densely sampled edge points
/// are free, node clearances are the brute-force distances, edge clearances are lower bounds
/// within tolerance, both ends of an edge lie in one region, regions match a flood fill.
fn check_invariants(rm: &Roadmap, g: &Grid) {
    let gr = rm.graph();
    let cell = g.spec.dx_deg.min(g.spec.dy_deg);
    for n in gr.node_indices() {
        let w = gr[n];
        assert!(point_free(g, w.x_deg, w.y_deg), "node {w:?} not free");
        let c = brute_clearance(g, w.x_deg, w.y_deg);
        assert!((c - w.clearance_deg).abs() < 1e-9, "node {w:?}: brute {c}");
        assert!(rm.node_region(n).is_some());
    }
    for e in gr.edge_indices() {
        let (a, b) = gr.edge_endpoints(e).unwrap();
        let (pa, pb, w) = (gr[a], gr[b], gr[e]);
        assert_eq!(rm.node_region(a), rm.node_region(b));
        assert!(w.min_clearance_deg <= pa.clearance_deg.min(pb.clearance_deg) + 1e-12);
        let steps = ((w.length_deg / (0.05 * cell)).ceil() as usize).max(4);
        let mut lowest = f64::INFINITY;
        for k in 0..=steps {
            let t = k as f64 / steps as f64;
            let x = pa.x_deg + t * (pb.x_deg - pa.x_deg);
            let y = pa.y_deg + t * (pb.y_deg - pa.y_deg);
            assert!(point_free(g, x, y), "edge point ({x}, {y}) not free");
            lowest = lowest.min(brute_clearance(g, x, y));
        }
        // A lower bound within the tolerance (0.05 cell); the sampled minimum is at most half
        // a step (0.025 cell) above the true one.
        assert!(w.min_clearance_deg <= lowest + 1e-9);
        assert!(
            w.min_clearance_deg >= lowest - 0.075 * cell - 1e-9,
            "{w:?} vs {lowest}"
        );
    }
    let lab = brute_regions(g);
    let mut map = std::collections::HashMap::new();
    for j in 0..g.spec.ny {
        for i in 0..g.spec.nx {
            let ours = rm.region_of(i, j);
            let theirs = lab[j * g.spec.nx + i];
            assert_eq!(ours.is_none(), theirs == usize::MAX);
            if let Some(r) = ours {
                assert_eq!(
                    *map.entry(theirs).or_insert(r),
                    r,
                    "regions differ at ({i}, {j})"
                );
            }
        }
    }
    assert_eq!(rm.region_count(), map.len());
}

fn nodes_near(rm: &Roadmap, x: f64, y: f64, tol: f64) -> Vec<NodeIndex> {
    rm.graph()
        .node_indices()
        .filter(|n| {
            let w = rm.graph()[*n];
            (w.x_deg - x).abs() <= tol && (w.y_deg - y).abs() <= tol
        })
        .collect()
}

fn components(rm: &Roadmap) -> Vec<usize> {
    let gr = rm.graph();
    let mut uf = petgraph::unionfind::UnionFind::new(gr.node_count());
    for e in gr.edge_indices() {
        let (a, b) = gr.edge_endpoints(e).unwrap();
        uf.union(a.index(), b.index());
    }
    uf.into_labeling()
}

/// A 41 × 41 room with a square obstacle over cells 15..=25 (faces at 14.5 and 25.5).
fn square_room() -> Grid {
    grid_fn(41, 41, 1.0, 1.0, |i, j| {
        if (15..=25).contains(&i) && (15..=25).contains(&j) {
            Cell::Collision
        } else {
            Cell::Free
        }
    })
}

#[test]
fn road_map_surrounds_a_square_obstacle() {
    let g = square_room();
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    check_invariants(&rm, &g);
    let gr = rm.graph();
    // Nodes on all four sides of the obstacle, all in one component, with a cycle.
    let side = |f: &dyn Fn(f64, f64) -> bool| gr.node_weights().any(|w| f(w.x_deg, w.y_deg));
    let face = 14.5..=25.5;
    assert!(side(&|x, y| x < 14.5 && face.contains(&y)));
    assert!(side(&|x, y| x > 25.5 && face.contains(&y)));
    assert!(side(&|x, y| y < 14.5 && face.contains(&x)));
    assert!(side(&|x, y| y > 25.5 && face.contains(&x)));
    let comp = components(&rm);
    assert!(comp.iter().all(|c| *c == comp[0]));
    assert!(gr.edge_count() >= gr.node_count(), "a ring has a cycle");
    // Between the obstacle's right face (25.5) and the wall (40.5) the bisector is x = 33,
    // clearance 7.5; its ends, where the corner parabolas start, are at y = 14.5 and 25.5.
    for y in [14.5, 25.5] {
        let n = nodes_near(&rm, 33.0, y, 1e-6);
        assert_eq!(n.len(), 1, "node at (33, {y})");
        assert!((gr[n[0]].clearance_deg - 7.5).abs() < 1e-9);
    }
    assert!(rm.stats().parabolic_edges >= 4);
}

#[test]
fn vertex_between_two_obstacles_lies_midway() {
    // Obstacles over cells 10..=20 and 40..=50 (x), 10..=20 (y) in a 61 × 31 room: the gap
    // between the faces at x = 20.5 and 39.5 has its bisector at x = 30.
    let g = grid_fn(61, 31, 1.0, 1.0, |i, j| {
        let block = (10..=20).contains(&i) || (40..=50).contains(&i);
        if block && (10..=20).contains(&j) {
            Cell::Collision
        } else {
            Cell::Free
        }
    });
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    check_invariants(&rm, &g);
    let gr = rm.graph();
    // Where the secondary edges leave the facing corners: (30, 9.5) and (30, 20.5), 9.5 away.
    for y in [9.5, 20.5] {
        let n = nodes_near(&rm, 30.0, y, 1e-6);
        assert_eq!(n.len(), 1, "node at (30, {y})");
        assert!((gr[n[0]].clearance_deg - 9.5).abs() < 1e-9);
    }
    // Where the corners' bisector meets the wall's parabola: √(9.5² + (y − 20.5)²) = 30.5 − y
    // → y = 20.9875, clearance 9.5125 (and mirrored, y = 9.0125).
    for y in [20.9875, 9.0125] {
        let n = nodes_near(&rm, 30.0, y, 1e-6);
        assert_eq!(n.len(), 1, "node at (30, {y})");
        assert!((gr[n[0]].clearance_deg - 9.5125).abs() < 1e-9);
    }
}

#[test]
fn obstacle_touching_the_border_and_limits() {
    let g = picture(&[
        "LLLLLLLLLLLLLLLLLLLL",
        "L..................L",
        "L..................L",
        "L.......#####......L",
        "L.......#####......L",
        "L.......#####......L",
        "L.......#####......L",
        "L.......#####......L",
        "L.......#####......L",
        "........#####.......",
        "........#####.......",
    ]);
    let rm = roadmap::build(&g, (2.0, 0.5)).unwrap();
    check_invariants(&rm, &g);
    assert!(rm.graph().node_count() > 0);
    let comp = components(&rm);
    assert!(
        comp.iter().all(|c| *c == comp[0]),
        "one region, one component"
    );
}

#[test]
fn anisotropic_cells_measure_clearance_in_degrees() {
    // 0.5° × 1° cells: the square room of test 1 stretched; clearances in degrees.
    let g = grid_fn(81, 41, 0.5, 1.0, |i, j| {
        if (30..=50).contains(&i) && (15..=25).contains(&j) {
            Cell::Collision
        } else {
            Cell::Free
        }
    });
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    check_invariants(&rm, &g);
    // Obstacle faces at x = 25.25° and 14.75°, walls at -0.25° and 40.25°: right bisector
    // x = 32.75°, clearance 7.5°.
    let n = nodes_near(&rm, 32.75, 25.5, 1e-6);
    assert_eq!(n.len(), 1);
    assert!((rm.graph()[n[0]].clearance_deg - 7.5).abs() < 1e-9);
}

#[test]
fn segment_checker_rejects_bad_input() {
    let ok = [[0, 0, 10, 0], [10, 0, 10, 10], [10, 10, 0, 0]];
    assert_eq!(check_segments(&ok), Ok(()));
    // Many segments meeting at one end point are fine.
    assert_eq!(
        check_segments(&[[0, 0, 5, 0], [0, 0, 0, 5], [0, 0, -5, 0], [0, 0, 3, 3]]),
        Ok(())
    );
    let cross = [[0, 0, 10, 10], [0, 10, 10, 0]];
    assert!(matches!(
        check_segments(&cross),
        Err(SegmentDefect::Crossing { .. })
    ));
    for dup in [
        [[0, 0, 10, 0], [0, 0, 10, 0]],
        [[0, 0, 10, 0], [10, 0, 0, 0]],
    ] {
        assert!(matches!(
            check_segments(&dup),
            Err(SegmentDefect::Duplicate { .. })
        ));
    }
    assert_eq!(
        check_segments(&[[0, 0, 10, 0], [3, 3, 3, 3]]),
        Err(SegmentDefect::ZeroLength { index: 1 })
    );
    // T junction: an end point inside another segment.
    assert!(matches!(
        check_segments(&[[0, 0, 10, 0], [5, 0, 5, 5]]),
        Err(SegmentDefect::Touching { .. })
    ));
    // Collinear overlap sharing an end point.
    assert!(matches!(
        check_segments(&[[0, 0, 10, 0], [0, 0, 4, 0]]),
        Err(SegmentDefect::Touching { .. })
    ));
    assert!(matches!(
        check_segments(&[[0, 0, 1 << 30, 0], [0, 0, i32::MAX, 5]]),
        Err(SegmentDefect::OutOfRange { index: 1 })
    ));
    // Collinear but apart, and nearly crossing: fine.
    assert_eq!(check_segments(&[[0, 0, 4, 0], [5, 0, 9, 0]]), Ok(()));
    assert_eq!(check_segments(&[[0, 0, 10, 10], [6, 5, 20, 5]]), Ok(()));
    // Long segments far apart in bucket terms still found.
    let mut many: Vec<[i32; 4]> = (0..200).map(|k| [k * 10, 0, k * 10 + 5, 0]).collect();
    many.push([0, -3, 3003, 3]); // crosses [1500, 0]–[1505, 0] at x = 1501.5
    assert!(matches!(
        check_segments(&many),
        Err(SegmentDefect::Crossing { .. })
    ));
}

#[test]
fn regions_split_by_a_wall() {
    let g = grid_fn(30, 20, 1.0, 1.0, |i, _| {
        if i == 14 || i == 15 {
            Cell::Collision
        } else {
            Cell::Free
        }
    });
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    check_invariants(&rm, &g);
    assert_eq!(rm.region_count(), 2);
    let (l, r) = (rm.region_of(3, 3).unwrap(), rm.region_of(25, 3).unwrap());
    assert_ne!(l, r);
    assert_eq!(rm.region_of(14, 3), None);
    assert_eq!(rm.region_at(3.2, 17.9), Some(l));
    let a = rm.nearest_nodes(5.0, 10.0, 1)[0];
    let b = rm.nearest_nodes(25.0, 10.0, 1)[0];
    assert_eq!(rm.node_region(a), Some(l));
    assert_eq!(rm.node_region(b), Some(r));
    assert_eq!(rm.shortest_path(a, b, Cost::Time), None);
}

/// A 81 × 61 room cut by a wall (x cells 38..=42) with a narrow gap (y 29..=30, 2 cells)
/// on the straight line and a wide gap (y 2..=13) near the bottom.
///
/// ```text
///   +-------------#-------------+
///   |   S         #          G  |
///   |             =  <- narrow  |
///   |             #             |
///   |             W  <- wide    |
///   +-------------W-------------+
/// ```
fn two_gaps() -> Grid {
    grid_fn(81, 61, 1.0, 1.0, |i, j| {
        let wall = (38..=42).contains(&i);
        let gap = (29..=30).contains(&j) || (2..=13).contains(&j);
        if wall && !gap {
            Cell::Collision
        } else {
            Cell::Free
        }
    })
}

fn passes_through(rm: &Roadmap, path: &[NodeIndex], ylo: f64, yhi: f64) -> bool {
    path.iter().any(|n| {
        let w = rm.graph()[*n];
        (37.5..=42.5).contains(&w.x_deg) && (ylo..=yhi).contains(&w.y_deg)
    })
}

#[test]
fn clearance_cost_takes_the_wide_gap() {
    let g = two_gaps();
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    check_invariants(&rm, &g);
    let s = rm.nearest_nodes(10.0, 30.0, 1)[0];
    let t = rm.nearest_nodes(70.0, 30.0, 1)[0];
    let fast = rm.shortest_path(s, t, Cost::Time).expect("time path");
    assert!(
        passes_through(&rm, &fast, 28.0, 31.0),
        "time path takes the narrow gap"
    );
    assert!(!passes_through(&rm, &fast, 0.0, 15.0));
    let fast_sum = rm.path_summary(&fast).unwrap();
    for cost in [
        // Hard limit above the narrow gap's clearance (1°).
        Cost::Clearance {
            min_clearance_deg: 2.0,
            weight: 1.0,
        },
        // Narrow gap allowed but heavily penalised (c0 = 1.8°).
        Cost::Clearance {
            min_clearance_deg: 0.9,
            weight: 100.0,
        },
    ] {
        let safe = rm.shortest_path(s, t, cost).expect("clearance path");
        assert!(passes_through(&rm, &safe, 0.0, 15.0), "{cost:?}: wide gap");
        assert!(!passes_through(&rm, &safe, 28.0, 31.0));
        let safe_sum = rm.path_summary(&safe).unwrap();
        assert!(safe_sum.min_clearance_deg >= fast_sum.min_clearance_deg);
        assert!(safe_sum.time_s >= fast_sum.time_s);
    }
    // A hard limit no path can meet falls back to the penalised search.
    let strict = Cost::Clearance {
        min_clearance_deg: 100.0,
        weight: 1.0,
    };
    assert!(rm.shortest_path(s, t, strict).is_some());
    // Ends of a path are the asked nodes; consecutive nodes are joined.
    assert_eq!((fast[0], *fast.last().unwrap()), (s, t));
    assert_eq!(rm.shortest_path(s, s, Cost::Time), Some(vec![s]));
}

#[test]
fn roadmap_is_plain_shared_data() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<Roadmap>();
}

#[test]
fn bad_inputs_are_errors() {
    let mut g = square_room();
    assert!(matches!(
        roadmap::build(&g, (0.0, 1.0)),
        Err(roadmap::RoadmapError::BadSpeeds(..))
    ));
    g.cells.pop();
    assert!(matches!(
        roadmap::build(&g, (1.0, 1.0)),
        Err(roadmap::RoadmapError::GridShape { .. })
    ));
    // An empty grid and a single free cell: empty maps.
    for (nx, ny) in [(0, 0), (1, 1)] {
        let g = grid_fn(nx, ny, 1.0, 1.0, |_, _| Cell::Free);
        assert_eq!(
            roadmap::build(&g, (1.0, 1.0)).unwrap().graph().node_count(),
            0
        );
    }
    // Nothing free: an empty map, not an error.
    let g = grid_fn(5, 5, 1.0, 1.0, |_, _| Cell::Collision);
    let rm = roadmap::build(&g, (1.0, 1.0)).unwrap();
    assert_eq!(rm.graph().node_count(), 0);
    assert!(rm.nearest_nodes(1.0, 1.0, 3).is_empty());
}

/// A random grid of `dx` × `dy` cells: blobs (discs and boxes) of collision, some salt
/// noise, sometimes an out-of-limits frame.
fn blob_grid(
    nx: usize,
    ny: usize,
    (dx, dy): (f64, f64),
    seed: u64,
    noise: u32,
    frame: bool,
) -> Grid {
    let mut s = seed | 1;
    let mut rnd = move || {
        s ^= s << 13;
        s ^= s >> 7;
        s ^= s << 17;
        s
    };
    let blobs: Vec<(f64, f64, f64, bool)> = (0..(rnd() % 7))
        .map(|_| {
            let cx = (rnd() % nx as u64) as f64;
            let cy = (rnd() % ny as u64) as f64;
            let r = 1.0 + (rnd() % 6) as f64;
            (cx, cy, r, rnd() % 2 == 0)
        })
        .collect();
    let noise_map: Vec<bool> = (0..nx * ny).map(|_| (rnd() % 100) < noise as u64).collect();
    grid_fn(nx, ny, dx, dy, |i, j| {
        let (x, y) = (i as f64, j as f64);
        let hit = blobs.iter().any(|&(cx, cy, r, disc)| {
            if disc {
                (x - cx).hypot(y - cy) <= r
            } else {
                (x - cx).abs() <= r && (y - cy).abs() <= 0.6 * r
            }
        });
        if frame && (i == 0 || j == 0 || i == nx - 1 || j == ny - 1) {
            Cell::OutOfLimits
        } else if hit || noise_map[j * nx + i] {
            Cell::Collision
        } else {
            Cell::Free
        }
    })
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(96),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn random_blob_grids_build_valid_maps(
        nx in 4usize..36,
        ny in 4usize..36,
        seed in any::<u64>(),
        noise in prop_oneof![Just(0u32), 0u32..40],
        frame in any::<bool>(),
        cell in prop_oneof![Just((1.0, 1.0)), Just((1.0, 0.5)), Just((0.3, 0.7)), Just((0.1, 0.1))],
    ) {
        let g = blob_grid(nx, ny, cell, seed, noise, frame);
        let rm = roadmap::build(&g, (1.0, 0.7)).expect("build");
        check_invariants(&rm, &g);
    }
}

fn seg_point_dist(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (vx, vy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = vx * vx + vy * vy;
    let t = if l2 > 0.0 {
        (((p[0] - a[0]) * vx + (p[1] - a[1]) * vy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * vx).hypot(p[1] - a[1] - t * vy)
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: std::env::var("PROPTEST_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(48),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// The Voronoi sites of a built map never stray more than one cell from the boundary
    /// between free and forbidden cells. The boundary here is the oracle's own: every cell
    /// edge between a free cell and a forbidden one or the outside of the grid (the road map
    /// traces it with its contour stage; this test does not use it).
    #[test]
    fn simplified_sites_stay_within_one_cell(
        nx in 4usize..30,
        ny in 4usize..30,
        seed in any::<u64>(),
        noise in 0u32..30,
        cell in prop_oneof![Just((1.0, 1.0)), Just((1.0, 0.5)), Just((0.3, 0.7))],
    ) {
        let g = blob_grid(nx, ny, cell, seed, noise, false);
        let rm = roadmap::build(&g, (1.0, 1.0)).expect("build");
        let free = |i: i64, j: i64| {
            i >= 0 && j >= 0 && (i as usize) < nx && (j as usize) < ny
                && g.cells[j as usize * nx + i as usize] == Cell::Free
        };
        let mut boundary: Vec<([f64; 2], [f64; 2])> = Vec::new();
        for j in -1..=ny as i64 {
            for i in -1..=nx as i64 {
                let (x, y) = (i as f64, j as f64);
                if free(i, j) != free(i + 1, j) {
                    boundary.push(([x + 0.5, y - 0.5], [x + 0.5, y + 0.5]));
                }
                if free(i, j) != free(i, j + 1) {
                    boundary.push(([x - 0.5, y + 0.5], [x + 0.5, y + 0.5]));
                }
            }
        }
        let index = |x: f64, y: f64| [x / cell.0, y / cell.1];
        for sg in rm.segments_deg() {
            let (a, b) = (index(sg[0], sg[1]), index(sg[2], sg[3]));
            for k in 0..=20 {
                let t = k as f64 / 20.0;
                let p = [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])];
                let d = boundary
                    .iter()
                    .map(|(u, v)| seg_point_dist(p, *u, *v))
                    .fold(f64::INFINITY, f64::min);
                prop_assert!(d <= 1.0 + 1e-9, "site point {:?} is {} cells off", p, d);
            }
        }
    }
}

#[test]
fn default_instrument_map_is_connected_within_each_region() {
    let inst = Arc::new(tasguard::instrument_file::load_instrument(None).unwrap());
    let checker = StateChecker::new(inst.clone());
    let spec = PlaneSpec::for_instrument(&inst, 1.0, 0.5);
    let speeds = (
        inst.axis(spec.x_axis).speed_deg_per_s,
        inst.axis(spec.y_axis).speed_deg_per_s,
    );
    let g = Grid::compute(&checker, spec);
    let rm = roadmap::build(&g, speeds).unwrap();
    let st = *rm.stats();
    eprintln!("default instrument 1° x 0.5°: {st:?}");
    assert!(st.graph_nodes > 0);
    let comp = components(&rm);
    // region -> the set of graph components that have nodes in it
    let mut per_region: std::collections::BTreeMap<u32, std::collections::BTreeSet<usize>> =
        Default::default();
    for n in rm.graph().node_indices() {
        let r = rm.node_region(n).expect("node in a region");
        per_region.entry(r).or_default().insert(comp[n.index()]);
    }
    let split: Vec<_> = per_region.iter().filter(|(_, c)| c.len() > 1).collect();
    assert!(
        split.is_empty(),
        "regions with a disconnected map: {split:?}"
    );
    eprintln!(
        "{} free regions, {} with road-map nodes",
        rm.region_count(),
        per_region.len()
    );
}
