//! `tasguard ranges`: each axis' free interval at a pose (the instrument file's obstacles),
//! as GetAxisRanges computes it.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::args::{full_pose, parse_angles, within_limits};
use super::output::{emit, load, pose_json, Failure};
use crate::api::ranges::{bodies_and_reason, bound};
use crate::api::vocab::Word;
use crate::collision::ranges::RESOLUTION_DEG;
use crate::collision::{axis_ranges, Budget, RangeEnd, StateChecker};
use crate::engine::etag_of;

#[derive(Args, Debug)]
pub struct RangesArgs {
    /// Instrument file (tasguard TOML or TAS-Paths XML); default: the embedded instrument.
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Pose (motor degrees, axis or motor names), e.g. `a4=-60`; unnamed axes: the
    /// instrument's current pose.
    #[arg(long, allow_hyphen_values = true, default_value = "")]
    pub at: String,
    #[arg(long)]
    pub json: bool,
}

fn end_json(e: &RangeEnd) -> serde_json::Value {
    let (bodies, reason) = bodies_and_reason(&e.bound);
    json!({"deg": e.deg, "bound": bound(&e.bound).word(), "bodies": bodies, "reason": reason})
}

fn end_text(e: &RangeEnd) -> String {
    let (bodies, reason) = bodies_and_reason(&e.bound);
    let why = match bodies.as_slice() {
        [] if reason.is_empty() => bound(&e.bound).word().to_string(),
        [] => format!("undecided: {reason}"),
        b => format!("{} {}", bound(&e.bound).word(), b.join(" – ")),
    };
    format!("{:.3} ({why})", e.deg)
}

pub fn run_ranges(a: RangesArgs) -> Result<i32, Failure> {
    let inst = load(&a.instrument)?;
    let q = full_pose(&inst, &parse_angles(&inst, "at", &a.at)?);
    within_limits(&inst, "at", &q)?;
    let etag = etag_of(&inst.params.obstacles);
    let checker = StateChecker::new(inst.clone());
    let r = axis_ranges(&checker, &q, &Budget::default());
    let ranges: Vec<_> = r
        .ranges
        .iter()
        .map(|x| {
            json!({
                "axis": x.axis.name(), "motor": inst.axis(x.axis).motor, "value_deg": x.value_deg,
                "lower": end_json(&x.lower), "upper": end_json(&x.upper),
            })
        })
        .collect();
    let value = json!({
        "pose": pose_json(&q), "collides": r.collides, "reason": r.reason, "ranges": ranges,
        "resolution_deg": RESOLUTION_DEG, "tolerance_m": r.tolerance_m,
        "versions": {"obstacles_etag": etag, "obstacles_version": 0},
    });
    let mut text = format!("{}\n", r.reason);
    for x in &r.ranges {
        text += &format!(
            "{} ({}) = {:.3}: from {} to {}\n",
            x.axis,
            inst.axis(x.axis).motor,
            x.value_deg,
            end_text(&x.lower),
            end_text(&x.upper)
        );
    }
    text += &format!("obstacles etag {etag}; contact ends within {RESOLUTION_DEG} deg");
    emit(a.json, value, text);
    Ok(if r.collides || r.undecided() { 1 } else { 0 })
}
