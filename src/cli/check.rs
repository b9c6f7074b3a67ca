//! `tasguard check`: one drive command over its whole continuous motion.

use std::path::PathBuf;

use clap::Args;

use super::args::{full_pose, parse_angles, parse_speeds, within_limits, InputError, ModeArg};
use super::output::{emit, load, verdict_json, Failure};
use crate::collision::{check_motion, DriveCommand, StateChecker};

#[derive(Args, Debug)]
pub struct CheckArgs {
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Start pose (motor degrees); unnamed axes: the instrument's current pose.
    #[arg(long, allow_hyphen_values = true)]
    pub from: String,
    /// Target angles (motor degrees); unnamed axes hold.
    #[arg(long, allow_hyphen_values = true)]
    pub to: String,
    /// Speed overrides, deg/s, e.g. `a2=0.1,a4=1`.
    #[arg(long)]
    pub speeds: Option<String>,
    #[arg(long, value_enum, default_value = "simultaneous")]
    pub mode: ModeArg,
    /// Axis order for `--mode sequential`, e.g. `a4,a2`.
    #[arg(long)]
    pub order: Option<String>,
    /// Ignore configured accelerations (constant-speed profiles).
    #[arg(long)]
    pub no_accel: bool,
    #[arg(long)]
    pub json: bool,
}

pub fn run_check(a: CheckArgs) -> Result<i32, Failure> {
    let inst = load(&a.instrument)?;
    let start = full_pose(&inst, &parse_angles(&inst, "from", &a.from)?);
    within_limits(&inst, "from", &start)?;
    let target = parse_angles(&inst, "to", &a.to)?;
    within_limits(&inst, "to", &target.apply_to(&start))?;
    let mut cmd = DriveCommand::new(start, target);
    if let Some(s) = a.speeds {
        cmd.speeds = parse_speeds(&inst, &s)?;
    }
    cmd.use_acceleration = !a.no_accel;
    cmd.mode = a.mode.motion_mode(&inst, a.order.as_deref())?;
    let checker = StateChecker::new(inst);
    let v = check_motion(&checker, &cmd)
        .map_err(|e| InputError::new(e.field().to_string(), e.to_string()))?;
    emit(a.json, verdict_json(&v), v.reason.clone());
    Ok(if v.safe() { 0 } else { 1 })
}
