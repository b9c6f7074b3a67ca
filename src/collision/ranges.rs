//! Dynamic ranges: for a pose, how far each axis can travel alone (the other five held)
//! before a contact or a limit, found by the exact sweep check.
//!
//! Each axis is swept from its value towards each end of its range (its limits; an endless
//! axis at most one turn). A clear sweep ends at the limit. A sweep that finds a contact is
//! refined by bisection between the last instant the check proved clear and the contact, down
//! to [`RESOLUTION_DEG`]; a candidate end is taken only where a sweep proves the way to it
//! clear and the exact distance there is above the contact tolerance. Finally the whole
//! single-axis move from the value to the end is checked once more from scratch: every
//! reported end is one [`crate::collision::check_path`] calls safe, so the interval is
//! conservative, and it lies within [`RESOLUTION_DEG`] of the first contact the sweep finds.
//!
//! Work is bounded by the caller's [`Budget`]; when it runs out the end is the last angle
//! proven clear, marked [`EndBound::Undecided`].

use super::budget::Budget;
use super::motion::Motion;
use super::motion_check::{check_path_within, Outcome, Verdict};
use super::state_check::{Scratch, StateChecker};
use crate::model::{Axis, Pose};

/// Each contact end lies at most this far before the first contact the sweep finds, degrees.
pub const RESOLUTION_DEG: f64 = 0.01;
/// An endless axis is swept at most this far each way, degrees (free that far = free).
pub const ENDLESS_SWEEP_DEG: f64 = 360.0;
/// Bisection steps per end at most (from 360° to below the resolution takes 16).
const MAX_REFINE: usize = 24;
/// Back-offs of the final check before the end falls back to the value itself.
const MAX_BACK_OFF: usize = 4;

/// What bounds one end of an axis' free interval.
#[derive(Clone, Debug, PartialEq)]
pub enum EndBound {
    /// The axis' software limit (for an endless axis, its angle range).
    Limit,
    /// A pair comes within the contact tolerance just beyond the end.
    Contact { bodies: Vec<String> },
    /// An endless axis that is free for a full turn this way.
    Endless,
    /// The pose itself touches (within the contact tolerance): no travel.
    Collision { bodies: Vec<String> },
    /// The work budget ran out: free at least this far, unknown beyond.
    Undecided { reason: String },
}

/// One end of a free interval.
#[derive(Clone, Debug, PartialEq)]
pub struct RangeEnd {
    /// The axis may travel from its value to here, motor degrees.
    pub deg: f64,
    pub bound: EndBound,
}

/// The free interval of one axis.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisRange {
    pub axis: Axis,
    /// Its value at the pose, motor degrees.
    pub value_deg: f64,
    pub lower: RangeEnd,
    pub upper: RangeEnd,
}

/// One axis driven alone at 1 deg/s (so time in seconds is travel in degrees), monotone.
#[derive(Copy, Clone, Debug)]
struct Sweep {
    from: Pose,
    axis: usize,
    /// +1 or -1.
    dir: f64,
    length_deg: f64,
}

impl Sweep {
    fn at(&self, t: f64) -> Pose {
        let mut q = self.from;
        q.0[self.axis] += self.dir * t.clamp(0.0, self.length_deg);
        q
    }
}

impl Motion for Sweep {
    fn duration_s(&self) -> f64 {
        self.length_deg
    }
    fn pose_at(&self, t: f64) -> Pose {
        self.at(t)
    }
    fn max_speed_rad(&self) -> [f64; 6] {
        let mut w = [0.0; 6];
        w[self.axis] = 1f64.to_radians();
        w
    }
    fn travel_rad(&self, t1: f64, t2: f64) -> [f64; 6] {
        let mut w = [0.0; 6];
        let (a, b) = (
            t1.clamp(0.0, self.length_deg),
            t2.clamp(0.0, self.length_deg),
        );
        w[self.axis] = (b - a).abs().to_radians();
        w
    }
}

/// How far the axis may go each way before its range ends: (degrees, bound there).
fn room(checker: &StateChecker, q: &Pose, a: Axis, dir: f64) -> (f64, EndBound) {
    let spec = checker.instrument().axis(a);
    let (lo, hi) = spec.range();
    let v = q.get(a);
    let to_limit = if dir > 0.0 { hi - v } else { v - lo }.max(0.0);
    if spec.wrap && to_limit > ENDLESS_SWEEP_DEG {
        (ENDLESS_SWEEP_DEG, EndBound::Endless)
    } else {
        (to_limit, EndBound::Limit)
    }
}

fn contact_bodies(v: &Verdict) -> Vec<String> {
    v.contact
        .as_ref()
        .map(|c| c.bodies.clone())
        .unwrap_or_default()
}

/// The far end of the free travel of `a` from `q` in direction `dir` (+1 or -1).
fn free_end(checker: &StateChecker, q: &Pose, a: Axis, dir: f64, budget: &Budget) -> RangeEnd {
    let (length, at_end) = room(checker, q, a, dir);
    let sweep = |from: Pose, len: f64| Sweep {
        from,
        axis: a.index(),
        dir,
        length_deg: len,
    };
    let whole = sweep(*q, length);
    let end = |t: f64, bound: EndBound| RangeEnd {
        deg: whole.at(t).get(a),
        bound,
    };
    if length <= 0.0 {
        return end(0.0, at_end);
    }
    let v = check_path_within(checker, &whole, budget);
    let (mut lo, mut hi, mut bodies) = match v.outcome {
        Outcome::Safe => return end(length, at_end),
        Outcome::StartInCollision => {
            return end(
                0.0,
                EndBound::Collision {
                    bodies: contact_bodies(&v),
                },
            )
        }
        Outcome::Undecided => return undecided(&whole, a, &v),
        Outcome::Contact => (
            0.0,
            v.contact.as_ref().map_or(length, |c| c.time_s),
            contact_bodies(&v),
        ),
    };
    // lo: travel proven clear (a sweep to it is safe and the distance there is above the
    // tolerance); hi: travel where a sweep found the contact.
    let tol = checker.instrument().params.motion.contact_tolerance_m;
    let mut s = Scratch::default();
    for _ in 0..MAX_REFINE {
        if hi - lo <= RESOLUTION_DEG {
            break;
        }
        let mid = 0.5 * (lo + hi);
        let part = sweep(whole.at(lo), mid - lo);
        let w = check_path_within(checker, &part, budget);
        match w.outcome {
            Outcome::Safe if checker.clearance(&part.end(), &mut s).distance_m > tol => lo = mid,
            Outcome::Safe => hi = mid,
            Outcome::Contact | Outcome::StartInCollision => {
                hi = lo + w.contact.as_ref().map_or(mid - lo, |c| c.time_s);
                bodies = contact_bodies(&w);
            }
            Outcome::Undecided => break,
        }
    }
    // Not refined to the resolution (the budget ran out): free to `lo`, unknown beyond.
    let bound = if hi - lo <= RESOLUTION_DEG {
        EndBound::Contact { bodies }
    } else {
        EndBound::Undecided {
            reason: format!(
                "the work budget ran out while narrowing the contact between {:.3} and {:.3} deg",
                whole.at(lo).get(a),
                whole.at(hi).get(a)
            ),
        }
    };
    verified(checker, &whole, a, lo, bound, budget)
}

/// The end at travel `lo`, as a single sweep from the value says: checked from scratch, and
/// backed off when that sweep finds a graze the composite proof passed within the tolerance.
fn verified(
    checker: &StateChecker,
    whole: &Sweep,
    a: Axis,
    mut lo: f64,
    mut bound: EndBound,
    budget: &Budget,
) -> RangeEnd {
    for _ in 0..MAX_BACK_OFF {
        let w = check_path_within(
            checker,
            &Sweep {
                length_deg: lo,
                ..*whole
            },
            budget,
        );
        match w.outcome {
            Outcome::Safe => {
                return RangeEnd {
                    deg: whole.at(lo).get(a),
                    bound,
                }
            }
            Outcome::Undecided => return undecided(whole, a, &w),
            Outcome::Contact | Outcome::StartInCollision => {
                bound = EndBound::Contact {
                    bodies: contact_bodies(&w),
                };
                lo = w.contact.as_ref().map_or(0.0, |c| c.time_s) - RESOLUTION_DEG;
                if lo <= 0.0 {
                    break;
                }
            }
        }
    }
    RangeEnd {
        deg: whole.at(0.0).get(a),
        bound,
    }
}

fn undecided(whole: &Sweep, a: Axis, v: &Verdict) -> RangeEnd {
    RangeEnd {
        deg: whole.at(v.last_safe_time_s).get(a),
        bound: EndBound::Undecided {
            reason: v.reason.clone(),
        },
    }
}

/// The free ranges at a pose.
#[derive(Clone, Debug, PartialEq)]
pub struct AxisRanges {
    pub pose: Pose,
    /// a1..a6.
    pub ranges: Vec<AxisRange>,
    /// The pose itself touches: every range is empty.
    pub collides: bool,
    /// One sentence: clear, or what touches.
    pub reason: String,
    /// Contact tolerance of the sweeps, metres.
    pub tolerance_m: f64,
}

impl AxisRanges {
    /// True when an end is [`EndBound::Undecided`] (the budget ran out somewhere).
    pub fn undecided(&self) -> bool {
        self.ranges.iter().any(|r| {
            [&r.lower, &r.upper]
                .iter()
                .any(|e| matches!(e.bound, EndBound::Undecided { .. }))
        })
    }
}

/// The free interval of every axis at `q` (full, finite, within limits: the caller checks),
/// within `budget`. A pose that touches has empty ranges bounded by the touching bodies.
pub fn axis_ranges(checker: &StateChecker, q: &Pose, budget: &Budget) -> AxisRanges {
    let tolerance_m = checker.instrument().params.motion.contact_tolerance_m;
    let report = checker.check_pose(q);
    if report.collides {
        let bodies: Vec<String> = report.contacts.iter().flatten().cloned().collect();
        let stuck = |v: f64| RangeEnd {
            deg: v,
            bound: EndBound::Collision {
                bodies: bodies.clone(),
            },
        };
        return AxisRanges {
            pose: *q,
            ranges: Axis::ALL
                .into_iter()
                .map(|a| AxisRange {
                    axis: a,
                    value_deg: q.get(a),
                    lower: stuck(q.get(a)),
                    upper: stuck(q.get(a)),
                })
                .collect(),
            collides: true,
            reason: format!(
                "the pose collides ({}): no axis may move; drive out by hand",
                report.contacts_text()
            ),
            tolerance_m,
        };
    }
    AxisRanges {
        pose: *q,
        ranges: Axis::ALL
            .into_iter()
            .map(|a| AxisRange {
                axis: a,
                value_deg: q.get(a),
                lower: free_end(checker, q, a, -1.0, budget),
                upper: free_end(checker, q, a, 1.0, budget),
            })
            .collect(),
        collides: false,
        reason: format!("clear: {:.3} m now", report.clearance_m),
        tolerance_m,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Axis;
    use std::sync::Arc;

    fn default_checker() -> StateChecker {
        StateChecker::new(Arc::new(
            crate::instrument_file::load_instrument(None).unwrap(),
        ))
    }

    #[test]
    fn the_default_pose_has_its_contact_and_its_endless_axis() {
        let c = default_checker();
        let q = c.instrument().current;
        let r = axis_ranges(&c, &q, &Budget::default()).ranges;
        let a4 = &r[Axis::A4.index()];
        // `tasguard check --from a2=90,a4=-90,a6=90 --to a4=180`: contact at a4 = 112.75.
        let EndBound::Contact { bodies } = &a4.upper.bound else {
            panic!("{:?}", a4.upper)
        };
        assert!(
            bodies.iter().any(|b| b == "monochromator shielding"),
            "{bodies:?}"
        );
        assert!(
            a4.upper.deg < 112.75 && a4.upper.deg > 112.75 - 0.1,
            "{}",
            a4.upper.deg
        );
        // The sample rotation is endless and free all round.
        let a3 = &r[Axis::A3.index()];
        assert_eq!(a3.upper.bound, EndBound::Endless);
        assert_eq!(a3.upper.deg, q.get(Axis::A3) + ENDLESS_SWEEP_DEG);
        // Every end is a move the check calls safe.
        for x in &r {
            for e in [&x.lower, &x.upper] {
                let v = crate::collision::check_path(
                    &c,
                    &Sweep {
                        from: q,
                        axis: x.axis.index(),
                        dir: (e.deg - x.value_deg).signum(),
                        length_deg: (e.deg - x.value_deg).abs(),
                    },
                );
                assert!(v.safe(), "{} to {}: {}", x.axis, e.deg, v.reason);
            }
        }
    }

    #[test]
    fn a_budget_that_runs_out_is_undecided_never_wider() {
        let c = default_checker();
        let q = c.instrument().current;
        let r = axis_ranges(&c, &q, &Budget::new(3, 3)).ranges;
        let free = axis_ranges(&c, &q, &Budget::default()).ranges;
        assert!(r
            .iter()
            .any(|x| matches!(x.upper.bound, EndBound::Undecided { .. })));
        for (x, f) in r.iter().zip(&free) {
            assert!(
                x.upper.deg <= f.upper.deg && x.lower.deg >= f.lower.deg,
                "{x:?}"
            );
        }
    }
}
