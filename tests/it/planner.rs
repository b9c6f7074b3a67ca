//! Planner scenarios: paths at every resolution, each segment re-verified independently with
//! the sweep check; "no path" exactly when a flood fill puts start and goal in different free
//! regions; path quality against TAS-Paths' own figures.

use std::collections::VecDeque;
use std::path::PathBuf;
use std::sync::Arc;

use tasguard::collision::{check_motion, DriveCommand, StateChecker};
use tasguard::cspace::{Cell, Grid};
use tasguard::instrument_file::load_instrument;
use tasguard::model::{Axis, Instrument, Pose};
use tasguard::planner::{plan, PlanOutcome, PlanRequest, PlannerMap, Strategy};

fn default_checker() -> StateChecker {
    StateChecker::new(Arc::new(load_instrument(None).unwrap()))
}

fn arm_pose(inst: &Instrument, a2: f64, a4: f64) -> Pose {
    let mut q = inst.current;
    q.set(Axis::A2, a2);
    q.set(Axis::A1, a2 / 2.0);
    q.set(Axis::A4, a4);
    q.set(Axis::A3, a4 / 2.0);
    q
}

/// Every consecutive pair of waypoints passes the sweep check on its own.
fn assert_verified(checker: &StateChecker, waypoints: &[Pose]) {
    for w in waypoints.windows(2) {
        let v = check_motion(checker, &DriveCommand::to_pose(w[0], &w[1])).unwrap();
        assert!(
            v.safe(),
            "segment {} -> {} not safe: {}",
            w[0],
            w[1],
            v.reason
        );
    }
}

#[test]
fn direct_move_when_the_sweep_allows_it() {
    let c = default_checker();
    let map = PlannerMap::build(&c, 1.0, 1.0).unwrap();
    let inst = c.instrument();
    let out = plan(
        &c,
        &map,
        &PlanRequest::new(arm_pose(inst, 90.0, -90.0), arm_pose(inst, 80.0, -70.0)),
    )
    .unwrap();
    let p = out.found().expect("found");
    assert!(p.direct);
    assert_eq!(p.waypoints.len(), 2);
}

/// Sample arm from one side of the plane (a4 = −90°) to the other (a4 = +60°): the direct
/// swing through the monochromator shielding collides, so the path must detour.
#[test]
fn detour_found_at_every_resolution() {
    let c = default_checker();
    let inst = c.instrument();
    let (start, goal) = (arm_pose(inst, 90.0, -90.0), arm_pose(inst, 60.0, 60.0));
    for res in [2.0, 1.0, 0.5, 0.25, 0.1] {
        let map = PlannerMap::build(&c, res, res).unwrap();
        let out = plan(&c, &map, &PlanRequest::new(start, goal)).unwrap();
        let p = out
            .found()
            .unwrap_or_else(|| panic!("{res} deg: {}", out.reason()));
        assert_eq!(p.waypoints.first(), Some(&start));
        assert_eq!(p.waypoints.last(), Some(&goal));
        assert_verified(&c, &p.waypoints);
        assert!(p.min_clearance_m > 0.0);
        assert!(p.length_deg > 0.0 && p.travel_time_s > 0.0);
    }
}

#[test]
fn blocked_ends_are_named() {
    let c = default_checker();
    let map = PlannerMap::build(&c, 1.0, 1.0).unwrap();
    let inst = c.instrument();
    let free = arm_pose(inst, 90.0, -90.0);
    let crash = arm_pose(inst, 90.0, -170.0);
    assert!(matches!(
        plan(&c, &map, &PlanRequest::new(crash, free)).unwrap(),
        PlanOutcome::StartBlocked(_)
    ));
    assert!(matches!(
        plan(&c, &map, &PlanRequest::new(free, crash)).unwrap(),
        PlanOutcome::GoalBlocked(_)
    ));
    let out = plan(
        &c,
        &map,
        &PlanRequest::new(free, free.with(Axis::A2, 200.0)),
    );
    // Not an outcome: an error naming the field.
    assert!(
        matches!(out, Err(ref e) if e.field() == "goal.a2"),
        "{out:?}"
    );
}

/// A blade along the 45° ray from the monochromator stops its arm from crossing a2 = 45° at
/// any a4: the plane falls into two free regions, a2 < 45° and a2 > 45°.
const SPLIT: &str = r#"
[[bodies]]
name = "mono arm"
frame = "mono.out"
box = { center_m = [1.0, 0.0, 0.5], size_m = [1.2, 0.2, 1.0] }
[[obstacles]]
name = "blade"
box = { center_m = [0.8485, 0.8485, 0.5], size_m = [1.4, 0.05, 1.0], yaw_deg = 45.0 }
"#;

/// 4-connected flood fill of the free cells, independent of the road map.
fn flood_regions(g: &Grid) -> Vec<i32> {
    let (nx, ny) = (g.spec.nx, g.spec.ny);
    let mut label = vec![-1; nx * ny];
    let mut next = 0;
    for start in 0..nx * ny {
        if label[start] >= 0 || g.cells[start] != Cell::Free {
            continue;
        }
        let mut q = VecDeque::from([start]);
        label[start] = next;
        while let Some(k) = q.pop_front() {
            let (i, j) = (k % nx, k / nx);
            let mut push = |i2: usize, j2: usize| {
                let k2 = j2 * nx + i2;
                if label[k2] < 0 && g.cells[k2] == Cell::Free {
                    label[k2] = next;
                    q.push_back(k2);
                }
            };
            if i > 0 {
                push(i - 1, j)
            }
            if i + 1 < nx {
                push(i + 1, j)
            }
            if j > 0 {
                push(i, j - 1)
            }
            if j + 1 < ny {
                push(i, j + 1)
            }
        }
        next += 1;
    }
    label
}

#[test]
fn no_path_exactly_when_regions_differ() {
    let inst = crate::common::instrument(SPLIT, None);
    let c = StateChecker::new(Arc::new(inst));
    let map = PlannerMap::build(&c, 2.0, 2.0).unwrap();
    let labels = flood_regions(&map.grid);
    let spec = map.grid.spec.clone();
    // Interior free cells away from the boundary (so the exact pose is free too).
    let far = |k: usize| {
        let (i, j) = ((k % spec.nx) as i64, (k / spec.nx) as i64);
        (-3..=3).all(|dj| {
            (-3..=3).all(|di| {
                let (a, b) = (i + di, j + dj);
                a >= 0
                    && b >= 0
                    && (a as usize) < spec.nx
                    && (b as usize) < spec.ny
                    && map.grid.get(a as usize, b as usize) == Cell::Free
            })
        })
    };
    let cells: Vec<usize> = (0..labels.len())
        .filter(|k| labels[*k] >= 0 && far(*k))
        .step_by(997)
        .collect();
    assert!(cells.len() >= 8, "too few sample cells: {}", cells.len());
    let (mut same, mut different) = (0, 0);
    for (n, &a) in cells.iter().enumerate() {
        for &b in cells.iter().skip(n + 1).step_by(3) {
            let pose = |k: usize| spec.pose_of(k % spec.nx, k / spec.nx);
            let out = plan(&c, &map, &PlanRequest::new(pose(a), pose(b))).unwrap();
            if labels[a] == labels[b] {
                same += 1;
                let p = out
                    .found()
                    .unwrap_or_else(|| panic!("same region but {}", out.reason()));
                assert_verified(&c, &p.waypoints);
            } else {
                different += 1;
                assert!(
                    matches!(out, PlanOutcome::NoPath(_)),
                    "different regions but {out:?}"
                );
            }
        }
    }
    assert!(
        same > 0 && different > 0,
        "{same} same, {different} different"
    );
}

pub(crate) fn reference(name: &str) -> Option<PathBuf> {
    let dir = std::env::var("TASGUARD_REFERENCE_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../shared/reference"));
    let p = dir.join(name);
    if p.exists() {
        Some(p)
    } else {
        eprintln!("skipping: {} not found", p.display());
        None
    }
}

/// TAS-Paths on `instrument.taspaths`, default grid (1° in a4, 0.5° in a2), a6 held at 90°,
/// sense-free (a4, a2): (90, 90) → (−90, 90) is 196.8° long with 18.5° minimum distance;
/// (23.674, 73.617) → (76.317, 63.501) is 143.6° with 5.3°. Motor a4 = −(sense-free a4).
#[test]
fn path_quality_against_taspaths() {
    let Some(file) = reference("instrument.taspaths") else {
        return;
    };
    let inst = Instrument::from_params(tasguard::import::import_file(&file).unwrap()).unwrap();
    let c = StateChecker::new(Arc::new(inst));
    let map = PlannerMap::build(&c, 1.0, 0.5).unwrap();
    let spec = map.spec().clone();
    let pose = |a4_free: f64, a2: f64| spec.pose_at(-a4_free, a2);
    let clearance_cfg = c.instrument().params.cspace.min_clearance_deg;

    let run = |s: Pose, g: Pose, strategy| {
        let mut r = PlanRequest::new(s, g);
        r.strategy = strategy;
        let out = plan(&c, &map, &r).unwrap();
        let p = out
            .found()
            .cloned()
            .unwrap_or_else(|| panic!("{}", out.reason()));
        assert_verified(&c, &p.waypoints);
        p
    };
    let ends = |s: &Pose, g: &Pose| {
        let (a, b) = (map.plane_of(s), map.plane_of(g));
        map.roadmap
            .clearance_at(a[0], a[1])
            .min(map.roadmap.clearance_at(b[0], b[1]))
    };

    let (s, g) = (pose(90.0, 90.0), pose(-90.0, 90.0));
    let short = run(s, g, Strategy::Shortest);
    eprintln!(
        "case 1 shortest: {:.1} deg, clearance {:.2} deg",
        short.length_deg, short.min_clearance_deg
    );
    assert!(short.length_deg <= 196.8, "{}", short.length_deg);
    // The sweep check passes the direct move (3.25° from the forbidden region in the plane),
    // so `shortest` drives it (issue 26); the plane promise is a planned path's.
    assert!(short.direct);
    let wide = run(s, g, Strategy::Clearance);
    eprintln!(
        "case 1 clearance: {:.1} deg, clearance {:.2} deg",
        wide.length_deg, wide.min_clearance_deg
    );
    // Ours is measured to the forbidden cell squares, TAS-Paths' to its contour through the
    // sample points: half a cell (0.25° in a2) further out.
    assert!(
        wide.min_clearance_deg + 0.25 >= 18.49,
        "{}",
        wide.min_clearance_deg
    );

    let (s, g) = (pose(23.674, 73.617), pose(76.317, 63.501));
    let short = run(s, g, Strategy::Shortest);
    eprintln!(
        "case 2 shortest: {:.1} deg, clearance {:.2} deg",
        short.length_deg, short.min_clearance_deg
    );
    assert!(short.length_deg <= 143.6, "{}", short.length_deg);
    // The promise holds on the driven trace to within one cell (0.5° in a2): half a cell of
    // corridor slack, and where the road map itself keeps less than the end points.
    assert!(short.min_clearance_deg >= clearance_cfg.min(ends(&s, &g)) - 0.5);
    let wide = run(s, g, Strategy::Clearance);
    eprintln!(
        "case 2 clearance: {:.1} deg, clearance {:.2} deg (ends {:.2})",
        wide.length_deg,
        wide.min_clearance_deg,
        ends(&s, &g)
    );
    // The start itself is closer than 5.3° to the forbidden region: no path can do better
    // than its end points.
    assert!(
        wide.min_clearance_deg + 0.25 >= 5.3f64.min(ends(&s, &g)),
        "{}",
        wide.min_clearance_deg
    );
}
