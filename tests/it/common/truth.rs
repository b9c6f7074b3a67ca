//! How the motors really move in the monitor tests: a drive command's trajectory with faults
//! (a stall, a wrong speed, an extra axis moving), braked on request at each axis'
//! deceleration, and a dense-sampling oracle for the result. Independent of the monitor's own
//! prediction code: it shares only the trajectory model of the drive command.
#![allow(dead_code)]

use tasguard::collision::{DriveCommand, StateChecker, Trajectory};
use tasguard::model::{Axis, Instrument, PartialPose, Pose};
use tasguard::monitor::Sample;

/// A fault injected into a move.
#[derive(Clone, Debug, PartialEq)]
pub enum Fault {
    None,
    /// The axis holds from this time on (seconds after the start).
    Stall(Axis, f64),
    /// The controller runs the axis at this speed (deg/s) instead of the commanded one.
    WrongSpeed(Axis, f64),
    /// An axis the command does not drive moves from `t_s` at `velocity` (deg/s) up to its
    /// limit (a hand box, a second script).
    Extra {
        axis: Axis,
        t_s: f64,
        velocity: f64,
    },
}

impl Fault {
    /// When the motion stops following the command (`None`: never).
    pub fn onset_s(&self) -> Option<f64> {
        match self {
            Fault::Stall(_, t) => Some(*t),
            Fault::Extra { t_s, .. } => Some(*t_s),
            Fault::WrongSpeed(..) => Some(0.0),
            Fault::None => None,
        }
    }
}

pub struct Truth {
    traj: Trajectory,
    fault: Fault,
    limits: [(f64, f64); 6],
    pub decel: [f64; 6],
}

impl Truth {
    pub fn new(inst: &Instrument, cmd: &DriveCommand, fault: Fault) -> Truth {
        let mut driven = cmd.clone();
        if let Fault::WrongSpeed(a, v) = fault {
            driven.speeds[a.index()] = Some(v);
        }
        let decel = std::array::from_fn(|i| {
            inst.axis(Axis::ALL[i])
                .accel_deg_per_s2
                .unwrap_or(inst.params.monitor.default_decel_deg_per_s2)
        });
        Truth {
            traj: Trajectory::new(inst, &driven).expect("valid command"),
            fault,
            limits: std::array::from_fn(|i| {
                let s = inst.axis(Axis::ALL[i]);
                (s.lower_deg, s.upper_deg)
            }),
            decel,
        }
    }

    /// The move's duration as commanded (faults may end it earlier or later).
    pub fn duration_s(&self) -> f64 {
        self.traj.duration_s()
    }

    /// The pose at `t` without braking.
    pub fn pose(&self, t: f64) -> Pose {
        let mut q = self.traj.pose_at(t);
        match self.fault {
            Fault::Stall(a, ts) => q.set(a, self.traj.pose_at(t.min(ts)).get(a)),
            Fault::Extra {
                axis,
                t_s,
                velocity,
            } => {
                let (lo, hi) = self.limits[axis.index()];
                let x = q.get(axis) + velocity * (t - t_s).max(0.0);
                q.set(axis, x.clamp(lo, hi));
            }
            _ => {}
        }
        q
    }

    /// Velocities at `t` (one-sided: over the last microsecond, at t = 0 the first), deg/s.
    pub fn velocity(&self, t: f64) -> [f64; 6] {
        let h = 1e-6;
        let (t0, t1) = if t >= h { (t - h, t) } else { (t, t + h) };
        let (a, b) = (self.pose(t0), self.pose(t1));
        std::array::from_fn(|i| (b.0[i] - a.0[i]) / h)
    }

    /// Where each axis ends if nobody stops it.
    fn end(&self) -> Pose {
        self.pose(self.duration_s() + 1e6)
    }

    /// The pose at `t` when braking starts at `t_brake`: each axis decelerates from its
    /// velocity then to rest, never past the end it was driving to.
    pub fn braked(&self, t_brake: f64, t: f64) -> Pose {
        if t <= t_brake {
            return self.pose(t);
        }
        let (q0, v, end) = (self.pose(t_brake), self.velocity(t_brake), self.end());
        Pose(std::array::from_fn(|i| {
            let (u, a) = (v[i].abs(), self.decel[i]);
            if u < 1e-9 {
                return q0.0[i];
            }
            let tau = (t - t_brake).min(u / a);
            let x = q0.0[i] + v[i].signum() * (u * tau - 0.5 * a * tau * tau);
            if v[i] > 0.0 {
                x.min(end.0[i].max(q0.0[i]))
            } else {
                x.max(end.0[i].min(q0.0[i]))
            }
        }))
    }

    /// When every axis rests after braking at `t_brake`.
    pub fn rest_time(&self, t_brake: f64) -> f64 {
        let v = self.velocity(t_brake);
        t_brake
            + (0..6)
                .map(|i| v[i].abs() / self.decel[i])
                .fold(0.0, f64::max)
    }

    /// What a control system reports at `t`: all six angles, the moving axes, velocities if
    /// asked for.
    pub fn sample(&self, t: f64, with_velocity: bool) -> Sample {
        let v = self.velocity(t);
        let q = self.pose(t);
        Sample {
            t_s: t,
            pose: PartialPose(q.0.map(Some)),
            velocity_deg_per_s: if with_velocity {
                v.map(Some)
            } else {
                [None; 6]
            },
            moving: v.map(|x| x.abs() > 1e-9),
        }
    }
}

/// Dense-sampling oracle: the first time in `[t0, t1]` where `pose(t)` collides, sampling at
/// `step_deg` of the fastest axis (judged from the poses themselves).
pub fn first_collision(
    checker: &StateChecker,
    pose: impl Fn(f64) -> Pose,
    t0: f64,
    t1: f64,
    step_deg: f64,
) -> Option<(f64, Pose)> {
    let mut t = t0;
    let mut q = pose(t);
    loop {
        if checker.check_pose(&q).collides {
            return Some((t, q));
        }
        if t >= t1 {
            return None;
        }
        // Step so that no axis moves more than step_deg (halving until it holds).
        let mut dt = (t1 - t).min(0.05);
        loop {
            let n = pose((t + dt).min(t1));
            let moved = (0..6).map(|i| (n.0[i] - q.0[i]).abs()).fold(0.0, f64::max);
            if moved <= step_deg || dt < 1e-7 {
                t = (t + dt).min(t1);
                q = n;
                break;
            }
            dt *= 0.5;
        }
    }
}

/// Axes limits hold for every pose on `[t0, t1]` sampled every `dt`.
pub fn within_limits(inst: &Instrument, pose: impl Fn(f64) -> Pose, t0: f64, t1: f64) -> bool {
    let n = ((t1 - t0) / 0.001).ceil() as usize;
    (0..=n).all(|k| {
        inst.limit_violation(&pose(t0 + (t1 - t0) * k as f64 / n.max(1) as f64))
            .is_none()
    })
}
