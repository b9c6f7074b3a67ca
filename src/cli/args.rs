//! Parsing of what the user types: angle lists such as `a2=90,a4=-60` (axis names or motor
//! names, degrees), speeds, axis orders, number lists and the motion mode.

use clap::ValueEnum;

use crate::collision::MotionMode;
use crate::model::{Axis, Instrument, PartialPose, Pose};

/// A command-line input error: the field at fault and why (exit code 2).
#[derive(Debug, Clone, PartialEq)]
pub struct InputError {
    pub field: String,
    pub message: String,
}

impl InputError {
    pub fn new(field: impl Into<String>, message: impl Into<String>) -> Self {
        InputError {
            field: field.into(),
            message: message.into(),
        }
    }
}

impl std::fmt::Display for InputError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.field, self.message)
    }
}

/// Parses `name=value,...` into a partial pose. `flag` names the option in errors.
pub fn parse_angles(inst: &Instrument, flag: &str, text: &str) -> Result<PartialPose, InputError> {
    let mut p = PartialPose::default();
    for item in text.split(',').map(str::trim).filter(|s| !s.is_empty()) {
        let (k, v) = item.split_once('=').ok_or_else(|| {
            InputError::new(flag, format!("'{item}' is not of the form axis=degrees"))
        })?;
        let axis = inst.lookup_axis(k).ok_or_else(|| {
            InputError::new(
                format!("{flag}.{}", k.trim()),
                "unknown axis (expected a1..a6 or a motor name)",
            )
        })?;
        let field = format!("{flag}.{axis}");
        let deg: f64 = v.trim().parse().map_err(|_| {
            InputError::new(&field, format!("'{}' is not a number (deg)", v.trim()))
        })?;
        if !deg.is_finite() {
            return Err(InputError::new(
                &field,
                format!("must be a finite angle (deg), got {deg}"),
            ));
        }
        if p.get(axis).is_some() {
            return Err(InputError::new(&field, "given twice"));
        }
        p.set(axis, deg);
    }
    Ok(p)
}

/// A full pose: the instrument's current pose with the given axes replaced; a1 follows a2/2
/// and a5 follows a6/2 unless given.
pub fn full_pose(inst: &Instrument, given: &PartialPose) -> Pose {
    inst.complete_pose(given)
}

/// Checks a full pose against the axis limits; the field is `flag.axis`.
pub fn within_limits(inst: &Instrument, flag: &str, q: &Pose) -> Result<(), InputError> {
    match inst.limit_violation(q) {
        None => Ok(()),
        Some((a, v)) => {
            let s = inst.axis(a);
            Err(InputError::new(
                format!("{flag}.{a}"),
                format!(
                    "{v} deg is outside the limits [{}, {}] deg",
                    s.lower_deg, s.upper_deg
                ),
            ))
        }
    }
}

/// Per-axis speeds `a2=0.1,a4=1` (deg/s).
pub fn parse_speeds(inst: &Instrument, text: &str) -> Result<[Option<f64>; 6], InputError> {
    let p = parse_angles(inst, "speeds", text)?;
    for a in p.axes() {
        let v = p.get(a).unwrap_or(0.0);
        if v <= 0.0 {
            return Err(InputError::new(
                format!("speeds.{a}"),
                format!("must be > 0 (deg/s), got {v}"),
            ));
        }
    }
    Ok(p.0)
}

/// Axis order `a4,a2`.
pub fn parse_order(inst: &Instrument, text: &str) -> Result<Vec<Axis>, InputError> {
    text.split(',')
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .enumerate()
        .map(|(i, s)| {
            inst.lookup_axis(s).ok_or_else(|| {
                InputError::new(format!("order[{i}]"), format!("unknown axis '{s}'"))
            })
        })
        .collect()
}

/// `n` comma-separated finite numbers.
pub fn numbers(field: &str, text: &str, n: usize) -> Result<Vec<f64>, InputError> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| {
            InputError::new(
                field,
                format!("'{text}' is not {n} comma-separated numbers"),
            )
        })?;
    if v.len() != n || v.iter().any(|x| !x.is_finite()) {
        return Err(InputError::new(
            field,
            format!("expected {n} finite comma-separated numbers, got '{text}'"),
        ));
    }
    Ok(v)
}

#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum ModeArg {
    Simultaneous,
    Sequential,
    Linear,
}

impl ModeArg {
    /// The motion mode; `order` (e.g. `a4,a2`) only matters for `sequential`.
    pub fn motion_mode(
        self,
        inst: &Instrument,
        order: Option<&str>,
    ) -> Result<MotionMode, InputError> {
        Ok(match self {
            ModeArg::Simultaneous => MotionMode::Simultaneous,
            ModeArg::Linear => MotionMode::Linear,
            ModeArg::Sequential => MotionMode::Sequential(match order {
                Some(o) => parse_order(inst, o)?,
                None => Vec::new(),
            }),
        })
    }
}
