//! The monitor's predictions as motions the sweep check can take ([`Motion`]).
//!
//! From a sample, each moving axis keeps its velocity for a *cruise* time, then decelerates
//! at its deceleration to rest; it stops short at its *end* (the target it drives to, or its
//! limit), as the trajectory model of a drive command does. An infinite cruise is the pure "keeps its velocity"
//! prediction; a finite one is "the motors are told to stop after `cruise` seconds".

use crate::collision::Motion;
use crate::model::{Axis, Pose};

/// One axis: `start + dir · x(t)` with `x` cruising at `speed`, then braking at `decel`.
#[derive(Copy, Clone, Debug, PartialEq)]
pub struct AxisRun {
    pub start_deg: f64,
    /// +1 or −1.
    pub dir: f64,
    /// |velocity|, deg/s (0: the axis holds).
    pub speed: f64,
    /// Seconds at full speed before braking.
    pub cruise_s: f64,
    /// Deceleration, deg/s² (> 0).
    pub decel: f64,
    /// Distance to the rest position, degrees.
    pub stop_dist_deg: f64,
}

impl AxisRun {
    pub fn hold(start_deg: f64) -> AxisRun {
        AxisRun {
            start_deg,
            dir: 1.0,
            speed: 0.0,
            cruise_s: 0.0,
            decel: 1.0,
            stop_dist_deg: 0.0,
        }
    }

    /// An axis at `velocity` (deg/s) that cruises `cruise_s` (may be infinite) then brakes at
    /// `decel`, stopping short at `end_dist_deg` degrees from the start (may be infinite).
    pub fn new(
        start_deg: f64,
        velocity: f64,
        cruise_s: f64,
        decel: f64,
        end_dist_deg: f64,
    ) -> Self {
        let speed = velocity.abs();
        if speed == 0.0 || end_dist_deg <= 0.0 {
            return AxisRun::hold(start_deg);
        }
        let natural = speed * cruise_s + speed * speed / (2.0 * decel);
        AxisRun {
            start_deg,
            dir: velocity.signum(),
            speed,
            cruise_s,
            decel,
            stop_dist_deg: natural.min(end_dist_deg),
        }
    }

    /// Time until the axis rests, seconds.
    pub fn stop_time_s(&self) -> f64 {
        let (u, a, c, d) = (self.speed, self.decel, self.cruise_s, self.stop_dist_deg);
        if u == 0.0 {
            0.0
        } else if d <= u * c {
            d / u
        } else {
            // u·c + u·b − a·b²/2 = d, the smaller root (b <= u/a).
            let disc = (u * u - 2.0 * a * (d - u * c)).max(0.0);
            c + (u - disc.sqrt()) / a
        }
    }

    /// Distance covered after `t` seconds, degrees.
    pub fn covered(&self, t: f64) -> f64 {
        if self.speed == 0.0 || t <= 0.0 {
            return 0.0;
        }
        if t <= self.cruise_s {
            return (self.speed * t).min(self.stop_dist_deg);
        }
        let b = (t - self.cruise_s).min(self.speed / self.decel);
        (self.speed * self.cruise_s + self.speed * b - 0.5 * self.decel * b * b)
            .min(self.stop_dist_deg)
    }

    pub fn at(&self, t: f64) -> f64 {
        self.start_deg + self.dir * self.covered(t)
    }

    /// Where the axis rests.
    pub fn rest_deg(&self) -> f64 {
        self.start_deg + self.dir * self.stop_dist_deg
    }
}

/// Six axis runs, looked at up to `duration_s` (the rest time of the slowest, or a horizon).
#[derive(Clone, Debug, PartialEq)]
pub struct Prediction {
    pub axes: [AxisRun; 6],
    pub duration_s: f64,
}

impl Prediction {
    /// The runs up to the last axis' rest, but no further than `horizon_s`.
    pub fn new(axes: [AxisRun; 6], horizon_s: f64) -> Prediction {
        let rest = axes.iter().map(AxisRun::stop_time_s).fold(0.0, f64::max);
        Prediction {
            axes,
            duration_s: rest.min(horizon_s),
        }
    }

    pub fn run(&self, a: Axis) -> &AxisRun {
        &self.axes[a.index()]
    }
}

impl Motion for Prediction {
    fn duration_s(&self) -> f64 {
        self.duration_s
    }

    fn pose_at(&self, t: f64) -> Pose {
        let t = t.clamp(0.0, self.duration_s);
        Pose(std::array::from_fn(|i| self.axes[i].at(t)))
    }

    fn max_speed_rad(&self) -> [f64; 6] {
        std::array::from_fn(|i| self.axes[i].speed.to_radians())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cruise_then_brake_covers_the_stopping_distance() {
        // 2 deg/s, 0.5 s cruise (1°), brake at 4 deg/s² over 0.5 s (0.5°).
        let r = AxisRun::new(10.0, -2.0, 0.5, 4.0, f64::INFINITY);
        assert!((r.stop_time_s() - 1.0).abs() < 1e-12);
        assert!((r.at(0.5) - 9.0).abs() < 1e-12);
        assert!((r.rest_deg() - 8.5).abs() < 1e-12);
        assert!((r.at(5.0) - 8.5).abs() < 1e-12);
        let mut last = 0.0;
        for i in 0..=200 {
            let c = r.covered(i as f64 * 0.01);
            assert!(c >= last - 1e-12, "monotone");
            last = c;
        }
    }

    #[test]
    fn an_axis_stops_at_its_end() {
        // Would cover 2·10 + 1 = 21°, but the target is 5° away: there after 2.5 s.
        let r = AxisRun::new(0.0, 2.0, 10.0, 2.0, 5.0);
        assert!((r.rest_deg() - 5.0).abs() < 1e-12);
        assert!((r.stop_time_s() - 2.5).abs() < 1e-12);
        // Reached while braking: 2·0.5 = 1° cruising, then 0.5° of the 1° braking distance.
        let r = AxisRun::new(0.0, -2.0, 0.5, 2.0, 1.5);
        let t = r.stop_time_s();
        assert!((r.at(t) + 1.5).abs() < 1e-12);
        assert!((r.at(t - 1e-6) + 1.5).abs() > 1e-9, "rests exactly then");
    }

    #[test]
    fn prediction_stops_at_the_horizon() {
        let mut axes = [AxisRun::hold(0.0); 6];
        axes[3] = AxisRun::new(0.0, 1.0, f64::INFINITY, 1.0, 100.0);
        let p = Prediction::new(axes, 10.0);
        assert_eq!(p.duration_s(), 10.0);
        assert!((p.end().get(Axis::A4) - 10.0).abs() < 1e-12);
        assert_eq!(p.max_speed_rad()[3], 1f64.to_radians());
    }
}
