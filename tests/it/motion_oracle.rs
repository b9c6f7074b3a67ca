//! Dense-sampling oracle for the sweep check: random instruments (boxes, cylinders, spheres on
//! random frames and the floor), random speeds (0.05–5 deg/s), accelerations, modes and moves.
//! Each motion is sampled at 0.001° steps of its fastest axis. The validator must never call
//! a motion safe where a sample collides; where it reports a contact, the contact pose must be
//! within the tolerance and no sample before it may collide.
//!
//! Cases: `TASGUARD_ORACLE_CASES` (default 1000); the bench-sized run uses more.

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use tasguard::collision::{check_motion, Outcome, Scratch, StateChecker, Trajectory};
use tasguard::model::{Instrument, Pose};

use crate::common::random::{case, command, with_probe, Case};

#[derive(Default, Debug)]
struct Tally {
    safe: usize,
    contact: usize,
    start: usize,
    samples: usize,
}

fn run_case(c: &Case, tally: &mut Tally) -> Result<(), TestCaseError> {
    let Ok(mut inst) = Instrument::from_params(c.inst.clone()) else {
        return Ok(()); // an invalid random instrument is not a case
    };
    let start = Pose(c.start);
    if let Some((b, f, off, r)) = c.probe {
        // A detector arm, and a ball where its tip passes mid-move.
        let frame = ["analyser.out", "sample.out", "mono.out"][b];
        let placed = with_probe(&c.inst, frame, (f, off, r), |arm_inst, f| {
            let traj = Trajectory::new(arm_inst, &command(c)).unwrap();
            traj.pose_at(f * traj.duration_s())
        });
        match placed.and_then(|p| Instrument::from_params(p).ok()) {
            Some(i) => inst = i,
            None => return Ok(()),
        }
    }
    let checker = StateChecker::new(Arc::new(inst));
    let cmd = command(c);
    let v = check_motion(&checker, &cmd).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let traj = Trajectory::new(checker.instrument(), &cmd).unwrap();
    let mut s = Scratch::default();
    let collides =
        |t: f64, s: &mut Scratch| checker.clearance(&traj.pose_at(t), s).distance_m <= 0.0;
    match v.outcome {
        Outcome::StartInCollision => {
            tally.start += 1;
            prop_assert!(checker.clearance(&start, &mut s).distance_m <= v.tolerance_m);
            return Ok(());
        }
        Outcome::Contact => {
            tally.contact += 1;
            let c = v.contact.as_ref().unwrap();
            let d = checker.clearance(&c.pose, &mut s).distance_m;
            prop_assert!(
                d <= v.tolerance_m + 1e-9,
                "reported contact is {} m apart",
                d
            );
        }
        Outcome::Safe => tally.safe += 1,
        // The default budget must decide every ordinary move.
        Outcome::Undecided => prop_assert!(false, "undecided: {}", v.reason),
    }
    let fastest = traj
        .max_speed_rad()
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .to_degrees();
    if fastest == 0.0 {
        return Ok(());
    }
    let dt = 0.001 / fastest;
    let horizon = v.contact.as_ref().map_or(v.duration_s, |c| c.time_s);
    let n = (horizon / dt).ceil() as usize;
    for i in 0..=n {
        let t = (i as f64 * dt).min(horizon);
        tally.samples += 1;
        if collides(t, &mut s) {
            return Err(TestCaseError::fail(format!(
                "validator said {:?} (contact at {:?}) but the motion collides at t = {t} s: {}",
                v.outcome,
                v.contact.as_ref().map(|c| c.time_s),
                traj.pose_at(t)
            )));
        }
    }
    Ok(())
}

#[test]
fn validator_never_calls_a_colliding_motion_safe() {
    let cases = std::env::var("TASGUARD_ORACLE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let tally = std::cell::RefCell::new(Tally::default());
    runner
        .run(&case(), |c| run_case(&c, &mut tally.borrow_mut()))
        .unwrap_or_else(|e| panic!("{e}"));
    let t = tally.into_inner();
    eprintln!("oracle: {t:?}");
    // The random instruments must exercise both answers, or the test proves nothing.
    assert!(t.safe * 20 >= cases as usize, "too few safe motions: {t:?}");
    assert!(t.contact * 20 >= cases as usize, "too few contacts: {t:?}");
}
