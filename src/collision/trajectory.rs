//! How the instrument really moves when it is told to drive: per-axis motion profiles.
//!
//! * `Simultaneous` (what NICOS, NOMAD and SICS do): every named axis starts at t = 0 and runs
//!   at its own speed (trapezoidal when an acceleration is configured); each stops on arrival.
//! * `Sequential`: one axis after another, in the given order (axes not listed follow in
//!   a1..a6 order).
//! * `Linear`: all axes scaled to arrive together: the straight line in angle space.
//!
//! Non-wrapping axes drive from the start value to the target value as the motor reads them.
//! Wrapping (endless) axes take the shorter way round; exactly half a turn goes positive.

use crate::math::shortest_delta_deg;
use crate::model::{Axis, FieldPath, Instrument, PartialPose, Pose};

/// How the axes of one drive command are sequenced.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub enum MotionMode {
    #[default]
    Simultaneous,
    Sequential(Vec<Axis>),
    Linear,
}

/// "Drive from `start` to `target`": the question the guard answers.
#[derive(Clone, Debug, PartialEq)]
pub struct DriveCommand {
    /// Full start pose, motor degrees.
    pub start: Pose,
    /// Target values of the axes that move (motor degrees); the others hold.
    pub target: PartialPose,
    pub mode: MotionMode,
    /// Per-axis speed overrides, deg/s.
    pub speeds: [Option<f64>; 6],
    /// Use the configured accelerations (trapezoidal profiles).
    pub use_acceleration: bool,
}

impl DriveCommand {
    pub fn new(start: Pose, target: PartialPose) -> Self {
        DriveCommand {
            start,
            target,
            mode: MotionMode::Simultaneous,
            speeds: [None; 6],
            use_acceleration: true,
        }
    }

    /// Drive every axis to a full pose.
    pub fn to_pose(start: Pose, target: &Pose) -> Self {
        DriveCommand::new(start, PartialPose(target.0.map(Some)))
    }
}

/// Distance-time profile of a move of length `dist` (deg) at peak speed `v` (deg/s) and
/// acceleration `a` (deg/s², `None` = infinite).
#[derive(Copy, Clone, Debug, PartialEq)]
pub(super) struct Profile {
    pub(super) dist: f64,
    v: f64,
    pub(super) a: Option<f64>,
    /// Time to accelerate to the peak speed reached.
    pub(super) t_ramp: f64,
    pub(super) v_peak: f64,
    pub(super) duration: f64,
}

impl Profile {
    fn new(dist: f64, v: f64, a: Option<f64>) -> Profile {
        let dist = dist.abs();
        match a {
            _ if dist == 0.0 => Profile {
                dist,
                v,
                a,
                t_ramp: 0.0,
                v_peak: 0.0,
                duration: 0.0,
            },
            None => Profile {
                dist,
                v,
                a,
                t_ramp: 0.0,
                v_peak: v,
                duration: dist / v,
            },
            Some(acc) if dist >= v * v / acc => Profile {
                dist,
                v,
                a,
                t_ramp: v / acc,
                v_peak: v,
                duration: dist / v + v / acc,
            },
            Some(acc) => {
                let t = (dist / acc).sqrt();
                Profile {
                    dist,
                    v,
                    a,
                    t_ramp: t,
                    v_peak: acc * t,
                    duration: 2.0 * t,
                }
            }
        }
    }

    /// Distance covered after `tau` seconds (clamped to [0, duration]).
    fn covered(&self, tau: f64) -> f64 {
        if tau <= 0.0 {
            return 0.0;
        }
        if tau >= self.duration {
            return self.dist;
        }
        match self.a {
            None => self.v * tau,
            Some(acc) => {
                let ramp = self.t_ramp;
                if tau < ramp {
                    0.5 * acc * tau * tau
                } else if tau <= self.duration - ramp {
                    0.5 * acc * ramp * ramp + self.v_peak * (tau - ramp)
                } else {
                    let r = self.duration - tau;
                    self.dist - 0.5 * acc * r * r
                }
            }
        }
    }
}

/// One axis' path: `start + delta · covered(t - t0) / reference.dist`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub(super) struct AxisPath {
    pub(super) start: f64,
    pub(super) delta: f64,
    pub(super) t0: f64,
    pub(super) reference: Profile,
}

impl AxisPath {
    pub(super) fn at(&self, t: f64) -> f64 {
        if self.delta == 0.0 || self.reference.dist == 0.0 {
            return self.start;
        }
        if t - self.t0 >= self.reference.duration {
            return self.start + self.delta;
        }
        self.start + self.delta * (self.reference.covered(t - self.t0) / self.reference.dist)
    }

    fn max_speed(&self) -> f64 {
        if self.reference.dist == 0.0 {
            0.0
        } else {
            self.delta.abs() / self.reference.dist * self.reference.v_peak
        }
    }

    fn end_time(&self) -> f64 {
        if self.delta == 0.0 {
            0.0
        } else {
            self.t0 + self.reference.duration
        }
    }
}

/// The motion of all six axes over time.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    pub(super) paths: [AxisPath; 6],
    duration_s: f64,
}

/// Why a command could not be turned into a trajectory.
#[derive(Clone, Debug, PartialEq)]
pub struct BadCommand {
    pub field: FieldPath,
    pub message: String,
}

impl Trajectory {
    /// Builds the motion; `field`-named errors for bad speeds or orders.
    pub fn new(inst: &Instrument, cmd: &DriveCommand) -> Result<Trajectory, BadCommand> {
        let mut profiles = [Profile::new(0.0, 1.0, None); 6];
        let mut deltas = [0.0; 6];
        for a in Axis::ALL {
            let spec = inst.axis(a);
            let start = cmd.start.get(a);
            let delta = match cmd.target.get(a) {
                None => 0.0,
                Some(t) if spec.wrap => shortest_delta_deg(start, t),
                Some(t) => t - start,
            };
            let v = match cmd.speeds[a.index()] {
                Some(v) => crate::model::limits::check_speed(v).map_err(|message| BadCommand {
                    field: FieldPath::of("speeds").axis(a),
                    message,
                })?,
                None => spec.speed_deg_per_s,
            };
            let acc = if cmd.use_acceleration {
                spec.accel_deg_per_s2
            } else {
                None
            };
            deltas[a.index()] = delta;
            profiles[a.index()] = Profile::new(delta, v, acc);
        }
        let mut paths = [AxisPath {
            start: 0.0,
            delta: 0.0,
            t0: 0.0,
            reference: profiles[0],
        }; 6];
        for a in Axis::ALL {
            let i = a.index();
            paths[i] = AxisPath {
                start: cmd.start.get(a),
                delta: deltas[i],
                t0: 0.0,
                reference: profiles[i],
            };
        }
        match &cmd.mode {
            MotionMode::Simultaneous => {}
            MotionMode::Linear => {
                let slowest = (0..6)
                    .max_by(|x, y| profiles[*x].duration.total_cmp(&profiles[*y].duration))
                    .expect("six axes");
                for p in paths.iter_mut() {
                    p.reference = profiles[slowest];
                }
            }
            MotionMode::Sequential(order) => {
                let mut seen = [false; 6];
                for (n, a) in order.iter().enumerate() {
                    if std::mem::replace(&mut seen[a.index()], true) {
                        return Err(BadCommand {
                            field: FieldPath::of("order").index(n),
                            message: format!("axis {a} is listed twice"),
                        });
                    }
                }
                let rest = Axis::ALL.into_iter().filter(|a| !seen[a.index()]);
                let mut t = 0.0;
                for a in order.iter().copied().chain(rest) {
                    let p = &mut paths[a.index()];
                    p.t0 = t;
                    t += p.reference.duration * (p.delta != 0.0) as u8 as f64;
                }
            }
        }
        let duration_s = paths.iter().map(AxisPath::end_time).fold(0.0, f64::max);
        Ok(Trajectory { paths, duration_s })
    }

    /// Total time until the last axis arrives, seconds.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// Pose at time `t` (seconds from the start).
    pub fn pose_at(&self, t: f64) -> Pose {
        Pose(std::array::from_fn(|i| self.paths[i].at(t)))
    }

    /// Start pose.
    pub fn start(&self) -> Pose {
        self.pose_at(0.0)
    }

    /// Final pose.
    pub fn end(&self) -> Pose {
        Pose(std::array::from_fn(|i| {
            self.paths[i].start + self.paths[i].delta
        }))
    }

    /// Peak speed of each axis in this motion, rad/s.
    pub fn max_speed_rad(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.paths[i].max_speed().to_radians())
    }

    /// |q_k(t2) - q_k(t1)| per axis, radians.
    pub fn travel_rad(&self, t1: f64, t2: f64) -> [f64; 6] {
        std::array::from_fn(|i| {
            (self.paths[i].at(t2) - self.paths[i].at(t1))
                .abs()
                .to_radians()
        })
    }

    /// When each axis arrives (0 for an axis that does not move), seconds.
    pub fn end_times_s(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.paths[i].end_time())
    }

    /// Total angle travelled per axis, degrees (signed).
    pub fn delta_deg(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.paths[i].delta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trapezoid_reaches_distance_in_expected_time() {
        let p = Profile::new(10.0, 2.0, Some(1.0));
        // ramp 2 s covering 2°, cruise 6° in 3 s, ramp 2 s: 7 s.
        assert!((p.duration - 7.0).abs() < 1e-12);
        assert!((p.covered(2.0) - 2.0).abs() < 1e-12);
        assert!((p.covered(5.0) - 8.0).abs() < 1e-12);
        assert!((p.covered(7.0) - 10.0).abs() < 1e-12);
    }

    #[test]
    fn triangle_profile_for_short_moves() {
        let p = Profile::new(1.0, 2.0, Some(1.0));
        assert!((p.duration - 2.0).abs() < 1e-12);
        assert!((p.v_peak - 1.0).abs() < 1e-12);
        assert!((p.covered(1.0) - 0.5).abs() < 1e-12);
    }

    #[test]
    fn covered_is_monotone() {
        for p in [
            Profile::new(10.0, 2.0, Some(1.0)),
            Profile::new(0.3, 2.0, Some(5.0)),
            Profile::new(3.0, 0.5, None),
        ] {
            let mut last = 0.0;
            for i in 0..=1000 {
                let c = p.covered(p.duration * i as f64 / 1000.0);
                assert!(c >= last - 1e-12);
                last = c;
            }
            assert!((last - p.dist).abs() < 1e-12);
        }
    }
}
