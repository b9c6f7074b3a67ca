//! The planner's promises when the off-plane arm moves (a6 for fixed kf; start and goal differ
//! in it, as after a change of kf), on random instruments: the layout of `planner_trace` with
//! a detector on the analyser's outgoing arm and posts where the detector stands at random
//! (a2, a4, a6), so that the plane maps differ with a6 and the arm's sweep is blocked at some
//! plane points. Random pairs (some near each other, so that the direct move can do), a6 at
//! random values at both ends and at its own speed, speed ratios 1:1 to 1:20 in the plane,
//! ramps on and off, all three modes, both strategies.
//!
//! Every returned segment must pass the exact sweep check, and the independent sampler
//! (`trace_sampler`, its own motion model) walks every segment. The arm must move in exactly
//! one segment: either the direct move (taken whenever the sweep check passes it; its driven
//! trace measured in the maps at both values of the arm), or alone at one plane point P, the path before it planned on the map at the
//! start's value and the path after it on the map at the goal's. Each leg of a planned path must keep
//! min(required, clearance of its ends, widest passage) − one cell away from its ends, and
//! the reported `min_clearance_deg` must match the sampled minimum (legs and P in both maps)
//! within one cell.

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};

use crate::planner_arm::DETECTOR;
use crate::planner_trace::{random_instrument, random_request};
use crate::trace_sampler::{leg_keeps, sweeps_pass, walk};
use tasguard::collision::{Budget, StateChecker};
use tasguard::model::{Axis, Pose};
use tasguard::planner::{map_at, plan_with, ArmMaps, PlanRequest, PlannedPath, PlannerMap};

/// Posts (thin cylinders) where the detector's centre is at each (a2, a4, a6).
fn posts(bare: &tasguard::model::Instrument, at: &[(f64, f64, f64)]) -> String {
    let det = bare.body_index("detector").expect("detector");
    let mut out = String::new();
    for (k, &(a2, a4, a6)) in at.iter().enumerate() {
        let mut q = Pose::default();
        for (ax, v) in [
            (Axis::A1, 0.5 * a2),
            (Axis::A2, a2),
            (Axis::A3, 0.5 * a4),
            (Axis::A4, a4),
            (Axis::A5, 0.5 * a6),
            (Axis::A6, a6),
        ] {
            q.set(ax, v);
        }
        let iso = bare.body_pose(det, &bare.frame_poses(&q));
        let (x, y) = (iso.translation.x, iso.translation.y);
        out.push_str(&format!(
            "[[obstacles]]\nname = \"post {k}\"\ncylinder = {{ base_m = [{x}, {y}, 0.0], radius_m = 0.05, height_m = 1.0 }}\n"
        ));
    }
    out
}

/// What kind of arm move a checked path made.
#[derive(Debug, PartialEq)]
enum ArmMove {
    Direct,
    Alone,
}

/// The checks of the module doc; `ms`, `mg` are the maps at the start's and the goal's a6.
fn check_arm_path(
    checker: &StateChecker,
    ms: &PlannerMap,
    mg: &PlannerMap,
    req: &PlanRequest,
    p: &PlannedPath,
) -> Result<ArmMove, String> {
    let inst = checker.instrument();
    sweeps_pass(checker, req, &p.waypoints)?;
    let w = &p.waypoints;
    let moves: Vec<usize> = (0..w.len() - 1)
        .filter(|&k| (w[k + 1].get(Axis::A6) - w[k].get(Axis::A6)).abs() > 1e-9)
        .collect();
    let [k] = moves[..] else {
        return Err(format!("a6 moves in segments {moves:?}, not in one"));
    };
    let cell = ms.spec().dx_deg.max(ms.spec().dy_deg);
    let (sampled_min, kind) = if p.direct {
        // One command, taken because the sweep check passes it (checked above): its plane
        // clearance is measured in the maps at both values of the arm.
        let (a, b) = (walk(inst, ms, req, w), walk(inst, mg, req, w));
        let m = a
            .iter()
            .zip(&b)
            .map(|((_, ca), (_, cb))| ca.min(*cb))
            .fold(f64::INFINITY, f64::min);
        (m, ArmMove::Direct)
    } else {
        // The arm alone at P, between the leg on the start's map and the leg on the goal's.
        let (pa, pb) = (ms.plane_of(&w[k]), mg.plane_of(&w[k + 1]));
        if (pa[0] - pb[0]).abs() > 1e-9 || (pa[1] - pb[1]).abs() > 1e-9 {
            return Err(format!(
                "the arm moves with the plane axes: {pa:?} -> {pb:?}"
            ));
        }
        let a = leg_keeps(inst, ms, req, &w[..=k]).map_err(|e| format!("first leg: {e}"))?;
        let b = leg_keeps(inst, mg, req, &w[k + 1..]).map_err(|e| format!("second leg: {e}"))?;
        let at_p = ms
            .roadmap
            .clearance_at(pa[0], pa[1])
            .min(mg.roadmap.clearance_at(pa[0], pa[1]));
        (a.min(b).min(at_p), ArmMove::Alone)
    };
    if (p.min_clearance_deg - sampled_min).abs() > cell {
        return Err(format!(
            "reported min_clearance_deg {:.3} but the sampled minimum is {sampled_min:.3}",
            p.min_clearance_deg
        ));
    }
    Ok(kind)
}

#[test]
fn arm_moves_keep_the_promised_clearance() {
    let cases = std::env::var("TASGUARD_ARM_TRACE_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(0xa6a6),
        ..Config::default()
    });
    let obstacle = (any::<bool>(), 2.6f64..4.5, -180.0f64..180.0, 0.2f64..0.6);
    let post = (-150.0f64..150.0, -150.0f64..150.0, -150.0f64..150.0);
    let pair = (
        prop::array::uniform4(0.0f64..1.0),
        (-150.0f64..150.0, -150.0f64..150.0, 0.2f64..2.0),
        (1.0f64..20.0, any::<bool>()),
        (0u8..4, any::<bool>(), any::<bool>()),
        any::<bool>(),
    );
    let strategy = (
        prop::collection::vec(obstacle, 0..2),
        prop::collection::vec(post, 1..3),
        0.2f64..2.0,
        prop::collection::vec(pair, 3),
    );
    let counts = std::cell::RefCell::new((0usize, 0usize));
    runner
        .run(&strategy, |(obstacles, post_at, acc, pairs)| {
            let bare = random_instrument(&obstacles, acc, DETECTOR);
            let more = format!("{DETECTOR}{}", posts(&bare, &post_at));
            let inst = random_instrument(&obstacles, acc, &more);
            let checker = StateChecker::new(Arc::new(inst));
            let main = PlannerMap::build(&checker, 2.0, 2.0).unwrap();
            let cache = ArmMaps::new(6);
            for (u, (a6s, a6g, v6), (ratio, a2_fast), (m, accel, wide), near) in pairs {
                if (a6s - a6g).abs() < 1.0 {
                    continue;
                }
                let ms = map_at(&checker, &main, &cache, 0, a6s).unwrap();
                let mg = map_at(&checker, &main, &cache, 0, a6g).unwrap();
                let at = |m: &PlannerMap, a: f64, b: f64| {
                    m.spec().pose_at(-170.0 + 340.0 * a, -170.0 + 340.0 * b)
                };
                // Near pairs (the goal within 15° of the start in the plane) give the direct
                // move a chance; the others mostly need the arm to move alone.
                let (gu, gv) = if near {
                    (u[0] + (u[2] - 0.5) * 0.09, u[1] + (u[3] - 0.5) * 0.09)
                } else {
                    (u[2], u[3])
                };
                let (start, goal) = (
                    at(&ms, u[0], u[1]),
                    at(&mg, gu.clamp(0.0, 1.0), gv.clamp(0.0, 1.0)),
                );
                let free = |m: &PlannerMap, q: &Pose| {
                    let p = m.plane_of(q);
                    m.roadmap.clearance_at(p[0], p[1]) > 2.0 * m.spec().dx_deg
                };
                if !(free(&ms, &start) && free(&mg, &goal)) {
                    continue;
                }
                let mut req = random_request(start, goal, m, accel, wide, a2_fast, ratio);
                req.speeds[Axis::A6.index()] = Some(v6);
                let out = plan_with(&checker, &main, &cache, 0, &req, &Budget::default()).unwrap();
                let Some(p) = out.found() else {
                    continue;
                };
                let kind = check_arm_path(&checker, &ms, &mg, &req, p)
                    .map_err(|e| TestCaseError::fail(format!("{:?} {req:?}: {e}", req.mode)))?;
                let mut c = counts.borrow_mut();
                match kind {
                    ArmMove::Direct => c.0 += 1,
                    ArmMove::Alone => c.1 += 1,
                }
            }
            Ok(())
        })
        .unwrap();
    let (direct, alone) = *counts.borrow();
    eprintln!("arm moves checked: {direct} direct, {alone} alone at a point");
    assert!(
        direct + alone >= cases as usize && alone >= 1 && direct >= 1,
        "only {direct} direct and {alone} arm-alone paths found"
    );
}
