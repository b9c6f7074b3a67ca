//! The live motion monitor: watches a move while it runs and says when to stop the motors.
//!
//! A client streams [`Sample`]s (client time, measured angles, optional velocities, which axes
//! move); [`Monitor::observe`] answers each with an [`Answer`]. The model:
//!
//! - **Velocity.** A moving axis keeps its velocity: the one sent, else the one estimated from
//!   the last two samples, else (first sample) the commanded speed toward the target. An axis
//!   whose position changes by more than `position_noise_deg` between samples counts as moving
//!   even when the client says it is not (a hand box, a second script).
//! - **Prediction.** Each moving axis keeps that velocity up to its end: its target when the
//!   validated command drives it there, otherwise its limit (or the horizon). The exact,
//!   conservative sweep check ([`crate::collision::check_path`]) on that motion gives the time
//!   to first contact and the bodies.
//! - **Braking.** "Stop after `c` seconds" is a motion too: every moving axis cruises `c`
//!   seconds (the reaction time plus the wait for the next answer), then decelerates at its own
//!   deceleration (`accel_deg_per_s2`, else `default_decel_deg_per_s2`) to rest. Axes brake
//!   independently, so that path is not a prefix of the prediction: it is swept itself.
//!   CONTINUE means the braking motions for `c` = reaction time, reaction time + the last
//!   sample interval and reaction time + `decision_window_s` are all free. The stopping margin
//!   is how much longer than the reaction time the client may wait before braking.
//! - **Trajectory.** With the validated command, each sample is compared with the command's
//!   trajectory at the matching time (sample time − start time). Leaving it by more than
//!   `deviation_tolerance_deg` is a warning while the prediction is free, and a STOP as soon
//!   as the prediction shows a contact within the horizon.
//! - **Fail-safe.** A sample that collides, violates a limit, or whose braking would run an
//!   axis past its limit is a STOP. A STOP is final for the stream (one stream per move). A
//!   stream with moving axes that falls silent for `silence_timeout_s` gets a STOP
//!   ([`Monitor::silence`]).

mod assess;
mod decide;
mod predict;
mod sample;
mod watch;

pub use assess::BrakeCheck;
pub use predict::{AxisRun, Prediction};
pub use sample::{Sample, SampleError};
pub use watch::Monitor;

use crate::model::{Axis, Pose};

/// What the client should do.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum Advice {
    Continue,
    Stop,
}

/// Why the monitor said STOP.
#[derive(Copy, Clone, Debug, PartialEq, Eq)]
pub enum StopCause {
    /// The measured pose already touches.
    Collision,
    /// The measured pose is outside a limit, or braking would run an axis past one.
    Limit,
    /// Braking later than now + the decision window would not stop clear of a contact.
    ContactAhead,
    /// The motion left the validated trajectory and its prediction shows a contact.
    OffTrajectory,
    /// No sample for `silence_timeout_s` while axes move.
    Silence,
    /// The command sent first is not safe against the current obstacles.
    CommandUnsafe,
    /// An axis moves in a direction the monitor cannot know yet and is too close to stop.
    UnknownMotion,
}

/// The monitor's answer to one sample (or to a silence).
#[derive(Clone, Debug, PartialEq)]
pub struct Answer {
    /// The sample's client time, seconds (for a silence: the last sample's time + silence).
    pub t_s: f64,
    pub advice: Advice,
    /// For a STOP: why.
    pub cause: Option<StopCause>,
    /// For a STOP: the axes to stop (every moving axis).
    pub stop_axes: Vec<Axis>,
    /// One sentence a person can act on.
    pub reason: String,
    /// Things worth knowing that are not (yet) a STOP: deviation, unknown directions.
    pub warnings: Vec<String>,
    /// The pose the answer is about (gaps filled), motor degrees.
    pub pose: Pose,
    /// Axes taken as moving.
    pub moving: [bool; 6],
    /// Velocities used for the prediction, deg/s.
    pub velocity_deg_per_s: [f64; 6],
    /// Padded distance of the closest checked pair now, metres (0 when touching).
    pub clearance_m: f64,
    /// The pair that sets `clearance_m`.
    pub closest: Option<[String; 2]>,
    /// Time to first contact if every moving axis keeps its velocity, seconds; `None` when
    /// no contact within the horizon (or nothing moves).
    pub time_to_contact_s: Option<f64>,
    /// The bodies of that contact.
    pub contact_bodies: Vec<String>,
    /// How long after the reaction time braking may still start and stop collision-free,
    /// seconds (0: braking now is already too late or only just in time; capped at the
    /// horizon).
    pub stopping_margin_s: f64,
    /// The longest braking time of the moving axes (from full velocity to rest), seconds.
    pub braking_time_s: f64,
    /// Sample minus validated trajectory at the matching time, per axis, degrees; `None`
    /// without a command.
    pub deviation_deg: Option<[f64; 6]>,
}

impl Answer {
    pub fn stop(&self) -> bool {
        self.advice == Advice::Stop
    }
}
