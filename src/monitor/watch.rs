//! [`Monitor`]: the state of one monitored move, one answer per sample.

use super::assess::{assess, Kinematic};
use super::decide::{decide, Facts};
use super::sample::{Sample, SampleError};
use super::{Advice, Answer, StopCause};
use crate::collision::{check_motion, DriveCommand, MotionError, StateChecker, Trajectory};
use crate::math::shortest_delta_deg;
use crate::model::params::MonitorParams;
use crate::model::{Axis, Instrument, Pose};

/// The validated command and its trajectory.
#[derive(Clone, Debug)]
struct Commanded {
    cmd: DriveCommand,
    traj: Trajectory,
    /// Client time the move started; the first sample's time when not given.
    start_t_s: Option<f64>,
}

#[derive(Clone, Debug)]
struct Last {
    t_s: f64,
    pose: Pose,
    velocity: [f64; 6],
    moving: [bool; 6],
}

/// One monitored move. Pure and synchronous: the caller passes the newest checker with every
/// sample, so the monitor always checks against the newest obstacles.
#[derive(Clone, Debug)]
pub struct Monitor {
    params: MonitorParams,
    command: Option<Commanded>,
    last: Option<Last>,
    /// The STOP that ends the stream, once given.
    latched: Option<(StopCause, String)>,
    silence_reported: bool,
}

fn delta(inst: &Instrument, a: Axis, from: f64, to: f64) -> f64 {
    if inst.axis(a).wrap {
        shortest_delta_deg(from, to)
    } else {
        to - from
    }
}

fn axes_text(axes: &[Axis]) -> String {
    let names: Vec<&str> = axes.iter().map(|a| a.name()).collect();
    names.join(", ")
}

impl Monitor {
    /// A monitor for a move, optionally the validated command being executed (checked again
    /// against the current obstacles: if it is no longer safe, every answer is a STOP).
    /// `start_t_s`: the client time the move started (default: the first sample's).
    pub fn new(
        checker: &StateChecker,
        command: Option<DriveCommand>,
        start_t_s: Option<f64>,
    ) -> Result<Monitor, MotionError> {
        let inst = checker.instrument();
        let mut latched = None;
        let command = match command {
            None => None,
            Some(cmd) => {
                let v = check_motion(checker, &cmd)?;
                if !v.safe() {
                    latched = Some((
                        StopCause::CommandUnsafe,
                        format!("the command being driven is not safe: {}", v.reason),
                    ));
                }
                let traj = Trajectory::new(inst, &cmd).map_err(|b| MotionError::BadCommand {
                    field: b.field,
                    message: b.message,
                })?;
                Some(Commanded {
                    cmd,
                    traj,
                    start_t_s,
                })
            }
        };
        Ok(Monitor {
            params: inst.params.monitor.clone(),
            command,
            last: None,
            latched,
            silence_reported: false,
        })
    }

    pub fn params(&self) -> &MonitorParams {
        &self.params
    }

    /// True while the last sample had a moving axis (the silence timer runs).
    pub fn axes_moving(&self) -> bool {
        self.last.as_ref().is_some_and(|l| l.moving.contains(&true))
    }

    /// Answers one sample. `Err` names the field of a sample that cannot be used; the
    /// monitor's state is then unchanged.
    pub fn observe(&mut self, checker: &StateChecker, s: &Sample) -> Result<Answer, SampleError> {
        s.check(self.last.as_ref().map(|l| l.t_s))?;
        let inst = checker.instrument();
        let p = self.params.clone();
        let pose = match (&self.last, &self.command) {
            (Some(l), _) => s.pose.apply_to(&l.pose),
            (None, Some(c)) => s.pose.apply_to(&c.cmd.start),
            (None, None) => inst.complete_pose(&s.pose),
        };
        if let Some(c) = self.command.as_mut() {
            c.start_t_s.get_or_insert(s.t_s);
        }

        // Velocities: sent, else estimated, else the commanded speed toward the target.
        let mut velocity = [0.0; 6];
        let mut moving = [false; 6];
        let mut unknown = Vec::new();
        for a in Axis::ALL {
            let i = a.index();
            let step = self.last.as_ref().map(|l| {
                (
                    delta(inst, a, l.pose.0[i], pose.0[i]),
                    s.t_s - l.t_s,
                    l.velocity[i],
                )
            });
            let given = s.velocity_deg_per_s[i];
            moving[i] = s.moving[i]
                || given.is_some_and(|v| v != 0.0)
                || step.is_some_and(|(d, _, _)| d.abs() > p.position_noise_deg);
            if !moving[i] {
                continue;
            }
            velocity[i] = match (given, step) {
                (Some(v), _) => v,
                (None, Some((d, dt, _))) if dt > 0.0 => d / dt,
                (None, Some((_, _, v))) => v,
                (None, None) => match self.commanded_velocity(inst, a, &pose) {
                    Some(v) => v,
                    None => {
                        unknown.push(a);
                        0.0
                    }
                },
            };
        }

        let report = checker.check_pose(&pose);
        let deviation_deg = self.command.as_ref().map(|c| {
            let nominal = c.traj.pose_at(s.t_s - c.start_t_s.unwrap_or(s.t_s));
            std::array::from_fn(|i| delta(inst, Axis::ALL[i], nominal.0[i], pose.0[i]))
        });
        let k = self.kinematic(inst, &pose, velocity);
        let interval = self.last.as_ref().map(|l| s.t_s - l.t_s);
        let found = assess(checker, &k, &p, interval);

        let mut answer = Answer {
            t_s: s.t_s,
            advice: Advice::Continue,
            cause: None,
            stop_axes: Vec::new(),
            reason: String::new(),
            warnings: Vec::new(),
            pose,
            moving,
            velocity_deg_per_s: velocity,
            clearance_m: report.clearance_m,
            closest: report.closest.clone(),
            time_to_contact_s: found
                .ahead
                .as_ref()
                .and_then(|v| v.contact.as_ref())
                .map(|c| c.time_s),
            contact_bodies: found
                .ahead
                .as_ref()
                .and_then(|v| v.contact.as_ref())
                .map(|c| c.bodies.clone())
                .unwrap_or_default(),
            stopping_margin_s: found.margin_s,
            braking_time_s: k.braking_time_s(),
            deviation_deg,
        };
        let moving_axes: Vec<Axis> = Axis::ALL
            .into_iter()
            .filter(|a| moving[a.index()])
            .collect();
        let verdict = decide(
            &Facts {
                inst,
                params: &p,
                report: &report,
                k: &k,
                found: &found,
                unknown: &unknown,
                moving_axes: &moving_axes,
            },
            &mut answer,
        );
        if let Some((cause, reason)) = self.latched.clone().or(verdict) {
            self.latched.get_or_insert((cause, reason.clone()));
            answer.advice = Advice::Stop;
            answer.cause = Some(cause);
            answer.reason = reason;
            answer.stop_axes = moving_axes;
        }
        self.last = Some(Last {
            t_s: s.t_s,
            pose,
            velocity,
            moving,
        });
        self.silence_reported = false;
        Ok(answer)
    }

    /// After `silent_for_s` seconds without a sample: a STOP when axes were moving and the
    /// silence reached `silence_timeout_s` (once per silence).
    pub fn silence(&mut self, silent_for_s: f64) -> Option<Answer> {
        let last = self.last.as_ref()?;
        if self.silence_reported
            || !last.moving.contains(&true)
            || silent_for_s < self.params.silence_timeout_s
        {
            return None;
        }
        self.silence_reported = true;
        let axes: Vec<Axis> = Axis::ALL
            .into_iter()
            .filter(|a| last.moving[a.index()])
            .collect();
        let reason = format!(
            "no sample for {:.2} s while {} moved: stop them (the monitor cannot see the motion)",
            silent_for_s,
            axes_text(&axes)
        );
        self.latched
            .get_or_insert((StopCause::Silence, reason.clone()));
        Some(Answer {
            t_s: last.t_s + silent_for_s,
            advice: Advice::Stop,
            cause: Some(StopCause::Silence),
            stop_axes: axes,
            reason,
            warnings: Vec::new(),
            pose: last.pose,
            moving: last.moving,
            velocity_deg_per_s: last.velocity,
            clearance_m: 0.0,
            closest: None,
            time_to_contact_s: None,
            contact_bodies: Vec::new(),
            stopping_margin_s: 0.0,
            braking_time_s: 0.0,
            deviation_deg: None,
        })
    }

    /// First sample without a velocity: the commanded speed toward the commanded target.
    fn commanded_velocity(&self, inst: &Instrument, a: Axis, pose: &Pose) -> Option<f64> {
        let c = self.command.as_ref()?;
        let d = delta(inst, a, pose.get(a), c.cmd.target.get(a)?);
        let speed = c.cmd.speeds[a.index()].unwrap_or(inst.axis(a).speed_deg_per_s);
        (d != 0.0).then(|| speed * d.signum())
    }

    fn kinematic(&self, inst: &Instrument, pose: &Pose, velocity: [f64; 6]) -> Kinematic {
        let mut end_dist = [f64::INFINITY; 6];
        let mut end_is_limit = [false; 6];
        for a in Axis::ALL {
            let (i, v, spec) = (a.index(), velocity[a.index()], inst.axis(a));
            if v == 0.0 {
                continue;
            }
            let target = self
                .command
                .as_ref()
                .and_then(|c| c.cmd.target.get(a))
                .map(|t| delta(inst, a, pose.0[i], t))
                .filter(|d| d * v > 0.0);
            if let Some(d) = target {
                end_dist[i] = d.abs();
            } else if !spec.wrap {
                end_is_limit[i] = true;
                end_dist[i] = if v > 0.0 {
                    spec.upper_deg - pose.0[i]
                } else {
                    pose.0[i] - spec.lower_deg
                };
            }
        }
        Kinematic {
            pose: *pose,
            velocity,
            end_dist,
            end_is_limit,
            decel: std::array::from_fn(|i| {
                inst.axis(Axis::ALL[i])
                    .accel_deg_per_s2
                    .unwrap_or(self.params.default_decel_deg_per_s2)
            }),
        }
    }
}
