//! From the checks to the advice: the STOP rules, in order, and the sentences they say.

use super::assess::{Assessment, Kinematic};
use super::{Answer, StopCause};
use crate::collision::PoseReport;
use crate::model::params::MonitorParams;
use crate::model::{Axis, Instrument};

/// What one answer is decided from.
pub struct Facts<'a> {
    pub inst: &'a Instrument,
    pub params: &'a MonitorParams,
    pub report: &'a PoseReport,
    pub k: &'a Kinematic,
    pub found: &'a Assessment,
    /// Moving axes whose direction is not known yet (first sample, no velocity, no command).
    pub unknown: &'a [Axis],
    pub moving_axes: &'a [Axis],
}

fn names(axes: &[Axis]) -> String {
    let n: Vec<&str> = axes.iter().map(|a| a.name()).collect();
    n.join(", ")
}

fn velocities(f: &Facts) -> String {
    let v: Vec<String> = f
        .moving_axes
        .iter()
        .map(|a| format!("{a} {:+.3} deg/s", f.k.velocity[a.index()]))
        .collect();
    v.join(", ")
}

/// The STOP (cause, reason), or `None` for CONTINUE; fills the answer's reason and warnings.
pub fn decide(f: &Facts, answer: &mut Answer) -> Option<(StopCause, String)> {
    let p = f.params;
    let stop_text = if f.moving_axes.is_empty() {
        "do not start a move".to_string()
    } else {
        format!("stop {}", names(f.moving_axes))
    };
    if f.report.collides {
        return Some((
            StopCause::Collision,
            format!(
                "the measured pose collides ({}): {stop_text}; drive out by hand",
                f.report.contacts_text()
            ),
        ));
    }
    if let Some(v) = f.report.limit_violations.first() {
        return Some((
            StopCause::Limit,
            format!(
                "{} = {:.3} deg is outside its limits [{}, {}] deg: {stop_text}",
                v.axis, v.value_deg, v.lower_deg, v.upper_deg
            ),
        ));
    }
    let window = p.reaction_time_s + p.decision_window_s;
    if let Some((a, need, left)) = f.k.limit_overrun(window) {
        return Some((
            StopCause::Limit,
            format!(
                "{a} at {:.3} deg moving {:+.3} deg/s needs {need:.3} deg to stop but its limit \
                 is {left:.3} deg away: {stop_text}",
                f.k.pose.get(a),
                f.k.velocity[a.index()]
            ),
        ));
    }
    if !f.unknown.is_empty() {
        if let Some(stop) = unknown_direction(f, window, &stop_text) {
            return Some(stop);
        }
        answer.warnings.push(format!(
            "the direction of {} is not known until the next sample (send velocities or the \
             command); the pose is clear of anything they can reach in {window:.2} s",
            names(f.unknown)
        ));
    }
    let ahead = f.found.ahead.as_ref();
    let contact = ahead.and_then(|v| v.contact.as_ref());
    let contact_text = contact.map(|c| {
        format!(
            "at the measured velocities ({}) '{}' would touch '{}' in {:.2} s",
            velocities(f),
            c.bodies.first().map_or("?", String::as_str),
            c.bodies.get(1).map_or("?", String::as_str),
            c.time_s
        )
    });
    if let Some(b) = f.found.brakes.iter().find(|b| !b.verdict.safe()) {
        let what = b
            .verdict
            .contact
            .as_ref()
            .map(|c| {
                format!(
                    "'{}' and '{}'",
                    c.bodies[0],
                    c.bodies.get(1).map_or("?", |s| s)
                )
            })
            .unwrap_or_default();
        return Some((
            StopCause::ContactAhead,
            format!(
                "braking {:.2} s from now would not stop clear of {what}; {}: {stop_text} now",
                b.cruise_s,
                contact_text
                    .clone()
                    .unwrap_or_else(|| "the stopping path touches".into())
            ),
        ));
    }
    if let Some(dev) = answer.deviation_deg {
        let worst = (0..6)
            .max_by(|x, y| dev[*x].abs().total_cmp(&dev[*y].abs()))
            .expect("six axes");
        if dev[worst].abs() > p.deviation_tolerance_deg {
            let off = format!(
                "{} is {:.3} deg off the validated trajectory (tolerance {} deg)",
                Axis::ALL[worst],
                dev[worst],
                p.deviation_tolerance_deg
            );
            if let Some(t) = &contact_text {
                return Some((
                    StopCause::OffTrajectory,
                    format!("{off} and {t}: {stop_text}"),
                ));
            }
            answer.warnings.push(format!(
                "{off}; the motion as measured stays clear for {} s",
                p.horizon_s
            ));
        }
    }
    answer.reason = match (contact, f.moving_axes.is_empty()) {
        (_, true) => format!("nothing moves; clearance {:.3} m", f.report.clearance_m),
        (None, false) => format!(
            "clear: {:.3} m now, no contact within {} s at the measured velocities",
            f.report.clearance_m, p.horizon_s
        ),
        (Some(c), false) => format!(
            "contact in {:.2} s if nothing changes; braking may start up to {:.2} s from now",
            c.time_s, answer.stopping_margin_s
        ),
    };
    None
}

/// A moving axis of unknown direction: clear only if nothing it (or any other moving axis)
/// can reach within the window and braking can close the clearance, by the lever arms.
fn unknown_direction(f: &Facts, window: f64, stop_text: &str) -> Option<(StopCause, String)> {
    let inst = f.inst;
    let reach: [f64; 6] = std::array::from_fn(|i| {
        let a = Axis::ALL[i];
        let known = f.k.velocity[i].abs();
        let u = if f.unknown.contains(&a) {
            inst.axis(a).speed_deg_per_s
        } else {
            known
        };
        (u * window + u * u / (2.0 * f.k.decel[i])).to_radians()
    });
    let bound = inst
        .pairs
        .iter()
        .map(|pair| (0..6).map(|k| pair.lever_m[k] * reach[k]).sum::<f64>())
        .fold(0.0, f64::max);
    let tol = inst.params.motion.contact_tolerance_m;
    (f.report.clearance_m <= bound + tol).then(|| {
        (
            StopCause::UnknownMotion,
            format!(
                "{} moves in a direction not known yet (no velocity, no command) and the \
                 clearance {:.3} m is less than it may close in {window:.2} s ({bound:.3} m): \
                 {stop_text}",
                names(f.unknown),
                f.report.clearance_m
            ),
        )
    })
}
