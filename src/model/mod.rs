//! The instrument model: axes, the kinematic chain of frames, bodies and obstacles, and the
//! list of body pairs that are checked (everything except allowed contacts).

mod axis;
mod body;
pub mod extent;
pub mod field;
mod instrument;
pub mod limits;
pub mod mesh;
mod meshes;
pub mod params;
mod shape;
pub mod solid;
pub mod upright;

pub use axis::{Axis, PartialPose, Pose, Table};
pub use body::{shape_distance, Body, BodyShape, Frame, Part};
pub use field::{FieldPath, Segment};
pub use instrument::{AxisSpec, Instrument, Pair};
pub use params::InstrumentParams;
pub use shape::Shape;

use std::fmt;

/// A semantic error in instrument parameters, naming the offending key path
/// (e.g. `axes.a2.speed_deg_per_s`, `bodies[3].cylinder.radius_m`).
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub struct ModelError {
    pub path: FieldPath,
    pub message: String,
    /// The list entries the error is also about (e.g. both bodies of an overlap reported at
    /// `allowed_contacts`), so a caller can name what produced them without reading the text.
    pub entries: Vec<FieldPath>,
}

impl ModelError {
    pub fn new(path: FieldPath, message: impl Into<String>) -> Self {
        ModelError {
            path,
            message: message.into(),
            entries: Vec::new(),
        }
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "key '{}': {}", self.path, self.message)
    }
}
