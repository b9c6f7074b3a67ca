//! The free range of every axis at a pose ([`crate::collision::ranges`]) against the newest
//! obstacles: what a control system writes into its motors' limits.

use super::{Guard, Versions};
use crate::collision::{axis_ranges, AxisRanges, Budget};
use crate::model::Pose;

impl Guard {
    /// The free range of each axis at `q` (full, finite, within limits: the caller checks)
    /// against the newest accepted obstacles, within `budget`.
    pub fn axis_ranges(&self, q: &Pose, budget: &Budget) -> (AxisRanges, Versions) {
        let s = self.snapshot();
        (axis_ranges(&s.checker, q, budget), Versions::of(&s))
    }
}
