//! The checks behind one answer: the prediction and the braking motions, each an exact sweep.

use super::predict::{AxisRun, Prediction};
use crate::collision::{check_path, StateChecker, Verdict};
use crate::model::params::MonitorParams;
use crate::model::{Axis, Pose};

/// The state the predictions start from.
#[derive(Clone, Debug, PartialEq)]
pub struct Kinematic {
    pub pose: Pose,
    /// Signed velocities, deg/s (0 for axes that hold).
    pub velocity: [f64; 6],
    /// Distance to each axis' end along its velocity, degrees (may be infinite).
    pub end_dist: [f64; 6],
    /// True where that end is the limit, not a commanded target.
    pub end_is_limit: [bool; 6],
    /// Deceleration per axis, deg/s².
    pub decel: [f64; 6],
}

impl Kinematic {
    fn runs(&self, cruise_s: f64) -> [AxisRun; 6] {
        std::array::from_fn(|i| {
            AxisRun::new(
                self.pose.0[i],
                self.velocity[i],
                cruise_s,
                self.decel[i],
                self.end_dist[i],
            )
        })
    }

    /// Every moving axis keeps its velocity up to its end; looked at up to `horizon_s`.
    pub fn keep_going(&self, horizon_s: f64) -> Prediction {
        Prediction::new(self.runs(f64::INFINITY), horizon_s)
    }

    /// Every moving axis cruises `cruise_s`, then brakes to rest.
    pub fn brake_after(&self, cruise_s: f64) -> Prediction {
        Prediction::new(self.runs(cruise_s), f64::INFINITY)
    }

    pub fn moving(&self) -> bool {
        self.velocity.iter().any(|v| *v != 0.0)
    }

    /// Longest time from full velocity to rest, seconds.
    pub fn braking_time_s(&self) -> f64 {
        (0..6)
            .map(|i| self.velocity[i].abs() / self.decel[i])
            .fold(0.0, f64::max)
    }

    /// The first axis whose end is its limit and that cannot stop before it when braking
    /// after `cruise_s`: (axis, degrees needed, degrees left).
    pub fn limit_overrun(&self, cruise_s: f64) -> Option<(Axis, f64, f64)> {
        Axis::ALL.into_iter().find_map(|a| {
            let i = a.index();
            let u = self.velocity[i].abs();
            let need = u * cruise_s + u * u / (2.0 * self.decel[i]);
            (self.end_is_limit[i] && u > 0.0 && need > self.end_dist[i]).then_some((
                a,
                need,
                self.end_dist[i],
            ))
        })
    }
}

/// One braking motion and its sweep verdict.
#[derive(Clone, Debug, PartialEq)]
pub struct BrakeCheck {
    /// Seconds at full velocity before braking (reaction time included).
    pub cruise_s: f64,
    pub verdict: Verdict,
}

/// Everything the answer needs from the sweeps.
#[derive(Clone, Debug, PartialEq)]
pub struct Assessment {
    /// The "keeps its velocity" prediction's verdict (`None` when nothing moves).
    pub ahead: Option<Verdict>,
    /// The braking motions the advice rests on, shortest cruise first.
    pub brakes: Vec<BrakeCheck>,
    /// See [`super::Answer::stopping_margin_s`].
    pub margin_s: f64,
}

/// Bisection stops when the bracket is this narrow, seconds, or after [`MAX_BISECT`] steps.
const MARGIN_RESOLUTION_S: f64 = 0.02;
const MAX_BISECT: usize = 6;

/// Sweeps the prediction and the braking motions for cruise = reaction time, reaction time +
/// `interval_s` (the last sample interval, at most the window) and reaction time + window.
pub fn assess(
    checker: &StateChecker,
    k: &Kinematic,
    p: &MonitorParams,
    interval_s: Option<f64>,
) -> Assessment {
    if !k.moving() {
        return Assessment {
            ahead: None,
            brakes: Vec::new(),
            margin_s: p.horizon_s,
        };
    }
    let ahead = check_path(checker, &k.keep_going(p.horizon_s));
    let r = p.reaction_time_s;
    let mut cruises = vec![r, r + p.decision_window_s];
    if let Some(dt) = interval_s.filter(|dt| *dt > 0.0 && *dt < p.decision_window_s) {
        cruises.insert(1, r + dt);
    }
    let free = |c: f64| check_path(checker, &k.brake_after(c)).safe();
    let brakes: Vec<BrakeCheck> = cruises
        .iter()
        .map(|&c| BrakeCheck {
            cruise_s: c,
            verdict: check_path(checker, &k.brake_after(c)),
        })
        .collect();
    // The largest cruise proven free, bracketed by the checks (or the contact ahead).
    let (mut lo, mut hi) = match brakes.iter().position(|b| !b.verdict.safe()) {
        Some(0) => (r, r),
        Some(n) => (brakes[n - 1].cruise_s, brakes[n].cruise_s),
        None => {
            let end = ahead
                .contact
                .as_ref()
                .map_or(p.horizon_s, |c| c.time_s)
                .max(r + p.decision_window_s);
            if free(end) {
                (end, end)
            } else {
                (r + p.decision_window_s, end)
            }
        }
    };
    for _ in 0..MAX_BISECT {
        if hi - lo < MARGIN_RESOLUTION_S {
            break;
        }
        let mid = 0.5 * (lo + hi);
        if free(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let margin_s = if brakes[0].verdict.safe() {
        (lo - r).clamp(0.0, p.horizon_s)
    } else {
        0.0
    };
    Assessment {
        ahead: Some(ahead),
        brakes,
        margin_s,
    }
}
