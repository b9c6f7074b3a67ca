//! Collision queries: the exact check at one pose ([`state_check`]) and the continuous check of
//! a whole drive command ([`motion_check`]), after OMPL's split of state and motion validity.

pub mod budget;
pub mod command_check;
pub mod motion;
pub mod motion_check;
pub mod ranges;
pub mod state_check;
pub mod trace;
pub mod trajectory;
pub mod witness;

pub use budget::{Budget, CancelOnDrop, Stop};
pub use command_check::{check_speeds, complete_within_limits, within_limits, MotionError};
pub use motion::Motion;
pub use motion_check::{
    check_batch, check_batch_within, check_motion, check_motion_within, check_path,
    check_path_within, Contact, Outcome, Verdict,
};
pub use ranges::{axis_ranges, AxisRange, AxisRanges, EndBound, RangeEnd};
pub use state_check::{Clearance, LimitViolation, PoseReport, Scratch, StateChecker};
pub use trace::PlaneTrace;
pub use trajectory::{DriveCommand, MotionMode, Trajectory};
