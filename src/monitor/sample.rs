//! One measurement of the moving instrument, and what makes it unusable.

use crate::model::{Axis, FieldPath, PartialPose};

/// What the client measured at one instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Sample {
    /// Client time, seconds, monotonic (any origin; never decreasing within a stream).
    pub t_s: f64,
    /// Measured motor angles, degrees; an unset axis keeps its last value (first sample:
    /// the command's start, else the instrument's configured pose).
    pub pose: PartialPose,
    /// Measured velocities, deg/s; unset: estimated from the samples.
    pub velocity_deg_per_s: [Option<f64>; 6],
    /// Axes the control system reports moving.
    pub moving: [bool; 6],
}

/// A sample that cannot be used; `field` is `t_s`, `a4`, `velocity.a4`, ...
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SampleError {
    pub field: FieldPath,
    pub message: String,
}

impl Sample {
    /// Finite numbers, time not running backwards after `last_t_s`.
    pub fn check(&self, last_t_s: Option<f64>) -> Result<(), SampleError> {
        let bad = |field: FieldPath, message: String| Err(SampleError { field, message });
        if !self.t_s.is_finite() {
            return bad(
                "t_s".into(),
                format!("must be a finite time (s), got {}", self.t_s),
            );
        }
        if let Some(last) = last_t_s {
            if self.t_s < last {
                return bad(
                    "t_s".into(),
                    format!(
                        "time runs backwards: {} s after a sample at {} s (client time must be monotonic)",
                        self.t_s, last
                    ),
                );
            }
        }
        for a in Axis::ALL {
            if let Some(v) = self.pose.get(a) {
                if !v.is_finite() {
                    return bad(
                        FieldPath::root().axis(a),
                        format!("must be a finite angle (deg), got {v}"),
                    );
                }
            }
            if let Some(v) = self.velocity_deg_per_s[a.index()] {
                if !v.is_finite() {
                    return bad(
                        FieldPath::of("velocity").axis(a),
                        format!("must be a finite velocity (deg/s), got {v}"),
                    );
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_samples_name_their_field() {
        let mut s = Sample {
            t_s: 1.0,
            ..Sample::default()
        };
        assert!(s.check(Some(0.5)).is_ok());
        assert_eq!(s.check(Some(2.0)).unwrap_err().field, "t_s");
        s.pose.set(Axis::A4, f64::NAN);
        assert_eq!(s.check(None).unwrap_err().field, "a4");
        s.pose = PartialPose::default();
        s.velocity_deg_per_s[1] = Some(f64::INFINITY);
        assert_eq!(s.check(None).unwrap_err().field, "velocity.a2");
    }
}
