//! Continuous check of a drive command by conservative advancement.
//!
//! For every checked pair the model knows lever arms L_k (metres per radian) such that the
//! pair's distance changes by at most Σ_k L_k·|Δq_k| when the axes move by Δq. Knowing the
//! exact distance d at time t, the pair cannot touch before the time t' where
//! Σ_k L_k·|q_k(t') − q_k(t)| reaches d − tol/2; the real trajectory gives t' directly. Each
//! pair advances on its own clock (a priority queue picks the pair due next), far pairs drop out
//! after one cheap AABB bound, and a pair is reported as touching once its distance falls to
//! the contact tolerance. Every step is a proof, not a sample: the check never calls a
//! colliding motion safe.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use rayon::prelude::*;

use super::motion::Motion;
use super::state_check::{Scratch, StateChecker};
use super::trajectory::{DriveCommand, Trajectory};
use crate::model::{Axis, Pose};

/// What the motion does.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// No pair comes within the contact tolerance at any instant.
    Safe,
    /// A pair comes within the contact tolerance during the move.
    Contact,
    /// The start pose is already in contact.
    StartInCollision,
}

impl Outcome {
    /// `safe`, `contact` or `start_in_collision`: the proto's words (`OUTCOME_SAFE`, ...), for
    /// the CLI's JSON, metric labels and the load test (`api::convert` tests that they match).
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Safe => "safe",
            Outcome::Contact => "contact",
            Outcome::StartInCollision => "start_in_collision",
        }
    }
}

/// The first contact of a motion.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Seconds after the start.
    pub time_s: f64,
    /// `time_s / duration_s` (0 when the motion has no duration).
    pub fraction: f64,
    pub pose: Pose,
    /// The two bodies (or, at the start, every touching pair flattened).
    pub bodies: Vec<String>,
    /// Padded distance of the pair at that instant, metres (<= tolerance).
    pub distance_m: f64,
}

/// The answer to "may I drive from A to B". A refusal is a value, not an error.
#[derive(Clone, Debug, PartialEq)]
pub struct Verdict {
    pub outcome: Outcome,
    /// One sentence a person can act on.
    pub reason: String,
    pub contact: Option<Contact>,
    /// Last instant up to which every pair is proven clear, seconds.
    pub last_safe_time_s: f64,
    pub last_safe_fraction: f64,
    pub last_safe_pose: Pose,
    /// Smallest padded distance measured along the motion (start, end and every step), m.
    pub min_clearance_m: f64,
    /// Time until the last axis arrives, seconds.
    pub duration_s: f64,
    /// Contact tolerance used, metres.
    pub tolerance_m: f64,
    /// Exact distance queries spent (for benchmarks and curiosity).
    pub distance_queries: u32,
}

impl Verdict {
    pub fn safe(&self) -> bool {
        self.outcome == Outcome::Safe
    }
}

/// Input that cannot be checked (the CLI exits 2, gRPC answers INVALID_ARGUMENT/OUT_OF_RANGE).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum MotionError {
    #[error("{field}: must be a finite angle (deg), got {value}")]
    NotFinite { field: String, value: f64 },
    #[error("{field}: {value} deg is outside the limits [{lower}, {upper}] deg")]
    OutOfLimits {
        field: String,
        value: f64,
        lower: f64,
        upper: f64,
    },
    #[error("{field}: {message}")]
    BadCommand { field: String, message: String },
}

impl MotionError {
    /// The request field at fault (`start.a2`, `target.a4`, `speeds.a6`, `order[1]`).
    pub fn field(&self) -> &str {
        match self {
            MotionError::NotFinite { field, .. }
            | MotionError::OutOfLimits { field, .. }
            | MotionError::BadCommand { field, .. } => field,
        }
    }
}

fn validate(checker: &StateChecker, cmd: &DriveCommand) -> Result<(), MotionError> {
    let inst = checker.instrument();
    for a in Axis::ALL {
        let s = cmd.start.get(a);
        if !s.is_finite() {
            return Err(MotionError::NotFinite {
                field: format!("start.{a}"),
                value: s,
            });
        }
        if let Some(t) = cmd.target.get(a) {
            if !t.is_finite() {
                return Err(MotionError::NotFinite {
                    field: format!("target.{a}"),
                    value: t,
                });
            }
        }
    }
    let end = cmd.target.apply_to(&cmd.start);
    for (which, q) in [("start", &cmd.start), ("target", &end)] {
        if let Some((a, v)) = inst.limit_violation(q) {
            let spec = inst.axis(a);
            return Err(MotionError::OutOfLimits {
                field: format!("{which}.{a}"),
                value: v,
                lower: spec.lower_deg,
                upper: spec.upper_deg,
            });
        }
    }
    Ok(())
}

/// Step on the AABB bound instead of an exact query when it is at least this fraction of the
/// pair's last exact distance.
const BOUND_TRUST: f64 = 0.5;

/// Heap entry: the time a pair is due, smallest first.
#[derive(Copy, Clone, PartialEq)]
struct Due(f64, u32);
impl Eq for Due {}
impl PartialOrd for Due {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Due {
    fn cmp(&self, other: &Self) -> Ordering {
        other.0.total_cmp(&self.0).then(other.1.cmp(&self.1))
    }
}

/// Checks one drive command. `Err` only for input that cannot be checked.
pub fn check_motion(checker: &StateChecker, cmd: &DriveCommand) -> Result<Verdict, MotionError> {
    validate(checker, cmd)?;
    let traj = Trajectory::new(checker.instrument(), cmd).map_err(|b| MotionError::BadCommand {
        field: b.field,
        message: b.message,
    })?;
    Ok(check_path(checker, &traj))
}

/// The sweep check of any [`Motion`] (a drive command's [`Trajectory`], the live monitor's
/// predictions). The caller has checked that its poses are finite.
pub fn check_path(checker: &StateChecker, traj: &impl Motion) -> Verdict {
    let inst = checker.instrument();
    let total = traj.duration_s();
    let tol = inst.params.motion.contact_tolerance_m;
    let omega = traj.max_speed_rad();
    let rates: Vec<f64> = inst
        .pairs
        .iter()
        .map(|p| (0..6).map(|k| p.lever_m[k] * omega[k]).sum())
        .collect();
    let frac = |t: f64| {
        if total > 0.0 {
            (t / total).clamp(0.0, 1.0)
        } else {
            0.0
        }
    };

    let mut s = Scratch::default();
    let mut queries = 0u32;
    let mut min_clear = f64::INFINITY;

    // t = 0: every pair once; those in contact make the start pose a collision.
    let start = traj.start();
    checker.set_frames_lazy(&inst.frame_poses(&start), &mut s);
    let mut heap = BinaryHeap::new();
    let mut start_contacts = Vec::new();
    let mut last_time = vec![0.0f64; inst.pairs.len()];
    let mut last_exact = vec![f64::INFINITY; inst.pairs.len()];
    let lever_sum = |p: usize, t1: f64, t2: f64| -> f64 {
        let travel = traj.travel_rad(t1, t2);
        inst.pairs[p]
            .lever_m
            .iter()
            .zip(travel)
            .map(|(l, t)| l * t)
            .sum()
    };
    // Largest t' with Σ L_k |q_k(t') - q_k(t)| <= d - tol/2: the rate bound gives a safe first
    // guess, the real trajectory (axes that wait or have arrived) extends it.
    let advance = |p: usize, t: f64, d: f64| -> Option<f64> {
        let rate = rates[p];
        if rate <= 0.0 {
            return None;
        }
        let budget = d - 0.5 * tol;
        let mut next = t + budget / rate;
        for _ in 0..3 {
            if next >= total {
                break;
            }
            let g = lever_sum(p, t, next);
            if g >= budget * 0.999 {
                break;
            }
            next += (budget - g) / rate;
        }
        (next < total).then_some(next)
    };
    for (p, &rate) in rates.iter().enumerate() {
        checker.ensure_pair(p, &mut s);
        let bound = checker.pair_bound(p, &s);
        if bound - 0.5 * tol >= rate * total {
            continue; // clear for the whole motion
        }
        queries += 1;
        let d = checker.pair_exact(p, &s);
        min_clear = min_clear.min(d);
        if d <= tol {
            start_contacts.push((p, d));
        } else if let Some(next) = advance(p, 0.0, d) {
            last_exact[p] = d;
            heap.push(Due(next, p as u32));
        }
    }
    if !start_contacts.is_empty() {
        let mut bodies = Vec::new();
        for (p, _) in &start_contacts {
            bodies.extend(checker.pair_names(*p));
        }
        let names: Vec<String> = start_contacts
            .iter()
            .map(|(p, _)| {
                let [a, b] = checker.pair_names(*p);
                format!("'{a}' touches '{b}'")
            })
            .collect();
        return Verdict {
            outcome: Outcome::StartInCollision,
            reason: format!(
                "the start pose is already in collision: {}; drive out by hand or lift the obstacle",
                names.join(", ")
            ),
            contact: Some(Contact {
                time_s: 0.0,
                fraction: 0.0,
                pose: start,
                bodies,
                distance_m: start_contacts[0].1.max(0.0),
            }),
            last_safe_time_s: 0.0,
            last_safe_fraction: 0.0,
            last_safe_pose: start,
            min_clearance_m: min_clear.max(0.0),
            duration_s: total,
            tolerance_m: tol,
            distance_queries: queries,
        };
    }

    let mut placed_t = 0.0;
    while let Some(Due(t, p)) = heap.pop() {
        let p = p as usize;
        if t > placed_t {
            checker.set_frames_lazy(&inst.frame_poses(&traj.pose_at(t)), &mut s);
            placed_t = t;
        }
        checker.ensure_pair(p, &mut s);
        let bound = checker.pair_bound(p, &s);
        if bound - 0.5 * tol >= rates[p] * (total - t) {
            continue;
        }
        // A tight AABB bound is a valid distance lower bound: step on it and save the query.
        if bound > tol && bound >= BOUND_TRUST * last_exact[p] {
            last_time[p] = t;
            if let Some(next) = advance(p, t, bound) {
                heap.push(Due(next, p as u32));
            }
            continue;
        }
        queries += 1;
        let d = checker.pair_exact(p, &s);
        last_exact[p] = d;
        min_clear = min_clear.min(d);
        if d <= tol {
            let pose = traj.pose_at(t);
            let [a, b] = checker.pair_names(p);
            let last_safe = last_time[p];
            return Verdict {
                outcome: Outcome::Contact,
                reason: format!(
                    "'{a}' would touch '{b}' {:.2} s into the move ({:.1}% of it) at {}",
                    t,
                    100.0 * frac(t),
                    pose
                ),
                contact: Some(Contact {
                    time_s: t,
                    fraction: frac(t),
                    pose,
                    bodies: vec![a, b],
                    distance_m: d.max(0.0),
                }),
                last_safe_time_s: last_safe,
                last_safe_fraction: frac(last_safe),
                last_safe_pose: traj.pose_at(last_safe),
                min_clearance_m: min_clear.max(0.0),
                duration_s: total,
                tolerance_m: tol,
                distance_queries: queries,
            };
        }
        last_time[p] = t;
        if let Some(next) = advance(p, t, d) {
            heap.push(Due(next, p as u32));
        }
    }

    // The end pose is measured exactly for the reported clearance.
    let end = traj.end();
    let c = checker.clearance(&end, &mut s);
    min_clear = min_clear.min(c.distance_m);
    Verdict {
        outcome: Outcome::Safe,
        reason: format!(
            "safe: {:.2} s move, minimum clearance {:.3} m",
            total,
            min_clear.max(0.0)
        ),
        contact: None,
        last_safe_time_s: total,
        last_safe_fraction: 1.0,
        last_safe_pose: end,
        min_clearance_m: min_clear.max(0.0),
        duration_s: total,
        tolerance_m: tol,
        distance_queries: queries,
    }
}

/// Checks many commands in parallel (rayon), in order.
pub fn check_batch(
    checker: &StateChecker,
    cmds: &[DriveCommand],
) -> Vec<Result<Verdict, MotionError>> {
    cmds.par_iter().map(|c| check_motion(checker, c)).collect()
}
