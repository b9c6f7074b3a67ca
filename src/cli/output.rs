//! What every subcommand shares on the way out: the failure type (exit code 2), printing one
//! JSON object or a readable line, loading the instrument, and the JSON shapes of poses and
//! verdicts.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use serde_json::json;

use super::args::InputError;
use crate::api::vocab::Word;
use crate::collision::Verdict;
use crate::instrument_file::{load_instrument, ConfigError};
use crate::model::{Axis, Instrument, Pose};
use crate::server::settings::ServeError;

/// Why a command could not answer: bad input or a bad instrument file (exit code 2).
pub enum Failure {
    Input(InputError),
    Config(ConfigError),
}

impl Failure {
    /// Bad input at `field`.
    pub fn input(field: &str, message: impl Into<String>) -> Failure {
        Failure::Input(InputError::new(field, message))
    }
}

impl From<InputError> for Failure {
    fn from(e: InputError) -> Self {
        Failure::Input(e)
    }
}
impl From<ConfigError> for Failure {
    fn from(e: ConfigError) -> Self {
        Failure::Config(e)
    }
}
impl From<ServeError> for Failure {
    fn from(e: ServeError) -> Self {
        match e {
            ServeError::Setting { field, message } => Failure::input(field, message),
            ServeError::Instrument(c) => Failure::Config(c),
        }
    }
}

/// Prints `value` as one JSON line with `--json`, else `text`.
pub fn emit(json: bool, value: serde_json::Value, text: String) {
    if json {
        println!("{value}");
    } else {
        println!("{text}");
    }
}

/// The instrument file, or the embedded instrument when none is given.
pub fn load(path: &Option<PathBuf>) -> Result<Arc<Instrument>, Failure> {
    Ok(Arc::new(load_instrument(path.as_deref())?))
}

/// Writes a file the user asked for; `field` names the option in errors.
pub fn write(field: &str, path: &Path, bytes: &[u8]) -> Result<(), InputError> {
    std::fs::write(path, bytes)
        .map_err(|e| InputError::new(field, format!("cannot write {}: {e}", path.display())))
}

/// Writes an SVG picture and/or its PNG rendering.
pub fn write_picture(
    svg: &str,
    svg_path: Option<&Path>,
    png_path: Option<&Path>,
) -> Result<(), InputError> {
    if let Some(p) = svg_path {
        write("svg", p, svg.as_bytes())?;
    }
    if let Some(p) = png_path {
        write(
            "png",
            p,
            &crate::render::svg_to_png(svg).map_err(|e| InputError::new("png", e))?,
        )?;
    }
    Ok(())
}

/// The JSON object of a pose: `{"a1": .., ..., "a6": ..}` (motor degrees).
pub fn pose_json(q: &Pose) -> serde_json::Value {
    let mut m = serde_json::Map::new();
    for a in Axis::ALL {
        m.insert(a.name().into(), json!(q.get(a)));
    }
    serde_json::Value::Object(m)
}

/// The verdict as the JSON object of `tasguard check --json`.
pub fn verdict_json(v: &Verdict) -> serde_json::Value {
    json!({
        "safe": v.safe(),
        "outcome": crate::api::convert::pb_outcome(v.outcome).word(),
        "reason": v.reason,
        "contact": v.contact.as_ref().map(|c| json!({
            "time_s": c.time_s, "fraction": c.fraction, "pose": pose_json(&c.pose),
            "bodies": c.bodies, "distance_m": c.distance_m,
        })),
        "last_safe_pose": pose_json(&v.last_safe_pose),
        "last_safe_time_s": v.last_safe_time_s,
        "last_safe_fraction": v.last_safe_fraction,
        "min_clearance_m": v.min_clearance_m,
        "duration_s": v.duration_s,
        "tolerance_m": v.tolerance_m,
    })
}
