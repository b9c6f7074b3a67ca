//! What the sweep check needs to know about a motion: [`Motion`]. A drive command's
//! [`Trajectory`] is one; the live monitor's predictions (`crate::monitor`) are others.

use super::trajectory::Trajectory;
use crate::model::Pose;

/// A motion of the six axes over `[0, duration_s]`, every axis **monotone** in time (it may
/// wait, never turn back): the sweep check bounds a pair's distance change between two
/// instants by the lever arms times `|q(t2) − q(t1)|`, which is exact only for monotone axes.
pub trait Motion {
    /// Time until the last axis stops, seconds.
    fn duration_s(&self) -> f64;
    /// Pose at `t` seconds (clamped to the motion's ends), motor degrees.
    fn pose_at(&self, t: f64) -> Pose;
    /// An upper bound of each axis' speed over the whole motion, rad/s.
    fn max_speed_rad(&self) -> [f64; 6];
    /// When each axis has stopped for good, seconds (an upper bound: it does not move
    /// afterwards). The default is the end of the whole motion.
    fn moving_until_s(&self) -> [f64; 6] {
        [self.duration_s(); 6]
    }
    /// |q_k(t2) − q_k(t1)| per axis, radians.
    fn travel_rad(&self, t1: f64, t2: f64) -> [f64; 6] {
        let (a, b) = (self.pose_at(t1), self.pose_at(t2));
        std::array::from_fn(|i| (b.0[i] - a.0[i]).abs().to_radians())
    }
    fn start(&self) -> Pose {
        self.pose_at(0.0)
    }
    fn end(&self) -> Pose {
        self.pose_at(self.duration_s())
    }
}

impl Motion for Trajectory {
    fn duration_s(&self) -> f64 {
        Trajectory::duration_s(self)
    }
    fn pose_at(&self, t: f64) -> Pose {
        Trajectory::pose_at(self, t)
    }
    fn max_speed_rad(&self) -> [f64; 6] {
        Trajectory::max_speed_rad(self)
    }
    fn moving_until_s(&self) -> [f64; 6] {
        self.end_times_s()
    }
    fn travel_rad(&self, t1: f64, t2: f64) -> [f64; 6] {
        Trajectory::travel_rad(self, t1, t2)
    }
    fn start(&self) -> Pose {
        Trajectory::start(self)
    }
    fn end(&self) -> Pose {
        Trajectory::end(self)
    }
}
