//! Property: the free ranges ([`tasguard::collision::axis_ranges`], behind GetAxisRanges) agree
//! with an independent bisection on random instruments. The bisection drives one axis alone
//! with the drive-command check ValidateMove uses (its own trajectory, not the ranges' sweep):
//! "x is free" means the move from the pose to x is safe and the padded distance at x is
//! above the contact tolerance. For every axis and both directions:
//!
//! - never beyond: the move from the pose to the reported end is safe (ValidateMove's check),
//!   and the end is not past the bisection's bracket of the first non-free angle;
//! - tight: a contact end lies within one resolution (`RESOLUTION_DEG`) of that bracket; a
//!   limit end is the limit, and the move to it is safe.
//!
//! Cases: `TASGUARD_RANGES_CASES` (default 40).

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use tasguard::collision::ranges::RESOLUTION_DEG;
use tasguard::collision::{
    axis_ranges, check_motion, Budget, DriveCommand, EndBound, Scratch, StateChecker,
};
use tasguard::model::{Axis, Instrument, PartialPose, Pose};

use crate::common::random::case;

/// The bisection's bracket width, degrees.
const TRUTH_DEG: f64 = 1e-4;

fn safe_move(checker: &StateChecker, q: &Pose, a: Axis, x: f64) -> bool {
    let mut target = PartialPose::default();
    target.set(a, x);
    check_motion(checker, &DriveCommand::new(*q, target))
        .map(|v| v.safe())
        .unwrap_or(false)
}

/// Free to `x`: the move is safe and the pose there is clear of the tolerance.
fn free(checker: &StateChecker, q: &Pose, a: Axis, x: f64) -> bool {
    let tol = checker.instrument().params.motion.contact_tolerance_m;
    let mut s = Scratch::default();
    safe_move(checker, q, a, x) && checker.clearance(&q.with(a, x), &mut s).distance_m > tol
}

/// The bracket (last free, first not free) along `a` from `q` towards `limit`, or `None`
/// when the axis is free to the limit.
fn bisect(checker: &StateChecker, q: &Pose, a: Axis, limit: f64) -> Option<(f64, f64)> {
    if safe_move(checker, q, a, limit) {
        return None;
    }
    let (mut lo, mut hi) = (q.get(a), limit);
    while (hi - lo).abs() > TRUTH_DEG {
        let mid = 0.5 * (lo + hi);
        if free(checker, q, a, mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some((lo, hi))
}

fn check_case(inst: Instrument, q: Pose, contacts: &mut usize) -> Result<bool, TestCaseError> {
    let checker = StateChecker::new(Arc::new(inst));
    let tol = checker.instrument().params.motion.contact_tolerance_m;
    if checker.clearance(&q, &mut Scratch::default()).distance_m <= tol {
        return Ok(false);
    }
    let ranges = axis_ranges(&checker, &q, &Budget::default()).ranges;
    for r in &ranges {
        let a = r.axis;
        let (lo_lim, hi_lim) = checker.instrument().axis(a).range();
        for (end, limit, dir) in [(&r.lower, lo_lim, -1.0), (&r.upper, hi_lim, 1.0)] {
            let v = q.get(a);
            prop_assert!(
                (end.deg - v) * dir >= 0.0,
                "{a}: end {} on the wrong side of {v}",
                end.deg
            );
            prop_assert!(
                end.deg == v || safe_move(&checker, &q, a, end.deg),
                "{a}: the move to the reported end {} is not safe",
                end.deg
            );
            match (&end.bound, bisect(&checker, &q, a, limit)) {
                (EndBound::Limit, None) => prop_assert!((end.deg - limit).abs() < 1e-9),
                (EndBound::Limit, Some(b)) => {
                    prop_assert!(false, "{a}: limit {limit} reported, bisection {b:?}")
                }
                (EndBound::Contact { bodies }, Some((free_to, blocked))) => {
                    *contacts += 1;
                    prop_assert_eq!(bodies.len(), 2);
                    // Never beyond the first angle that is not free ...
                    prop_assert!(
                        (end.deg - blocked) * dir <= 0.0,
                        "{a} {dir}: end {} beyond the contact at {blocked}",
                        end.deg
                    );
                    // ... and within one resolution of the last free one.
                    prop_assert!(
                        (free_to - end.deg) * dir <= RESOLUTION_DEG + TRUTH_DEG,
                        "{a} {dir}: end {} more than {RESOLUTION_DEG} deg short of {free_to}",
                        end.deg
                    );
                }
                (EndBound::Contact { .. }, None) => {
                    prop_assert!(
                        false,
                        "{a} {dir}: contact at {} reported, the move to the limit is safe",
                        end.deg
                    )
                }
                (b, _) => prop_assert!(false, "{a}: unexpected bound {b:?}"),
            }
        }
    }
    Ok(true)
}

#[test]
fn ranges_agree_with_an_independent_bisection() {
    let cases: u32 = std::env::var("TASGUARD_RANGES_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(40);
    let mut runner = TestRunner::new(Config {
        cases,
        rng_seed: RngSeed::Fixed(24),
        failure_persistence: None,
        ..Config::default()
    });
    let checked = std::cell::Cell::new(0usize);
    let contacts = std::cell::Cell::new(0usize);
    runner
        .run(&case(), |c| {
            let Ok(inst) = Instrument::from_params(c.inst.clone()) else {
                return Ok(());
            };
            let mut n = 0;
            let clear = check_case(inst, Pose(c.start), &mut n)?;
            contacts.set(contacts.get() + n);
            if clear {
                checked.set(checked.get() + 1);
            }
            Ok(())
        })
        .unwrap();
    eprintln!(
        "ranges property: {} clear poses of {cases} cases, {} contact ends",
        checked.get(),
        contacts.get()
    );
    assert!(
        contacts.get() >= checked.get(),
        "too few contact ends to test"
    );
    assert!(
        checked.get() * 2 >= cases as usize,
        "only {} of {cases} cases had a clear pose",
        checked.get()
    );
}
