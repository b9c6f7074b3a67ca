//! `tasguard pose`: one pose against collisions, limits and clearance.

use std::path::PathBuf;

use clap::Args;
use serde_json::json;

use super::args::{full_pose, parse_angles};
use super::output::{emit, load, pose_json, Failure};
use crate::collision::StateChecker;

#[derive(Args, Debug)]
pub struct PoseArgs {
    /// Instrument file (tasguard TOML or TAS-Paths XML); default: the embedded instrument.
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Motor angles in degrees, e.g. `a2=80,a4=-60` (axis or motor names).
    #[arg(long, allow_hyphen_values = true)]
    pub at: String,
    #[arg(long)]
    pub json: bool,
}

pub fn run_pose(a: PoseArgs) -> Result<i32, Failure> {
    let inst = load(&a.instrument)?;
    let q = full_pose(&inst, &parse_angles(&inst, "at", &a.at)?);
    let checker = StateChecker::new(inst);
    let r = checker.check_pose(&q);
    let mut bodies: Vec<String> = r.contacts.iter().flatten().cloned().collect();
    bodies.dedup();
    let limits: Vec<_> = r
        .limit_violations
        .iter()
        .map(|v| json!({"axis": v.axis.name(), "value_deg": v.value_deg, "lower_deg": v.lower_deg, "upper_deg": v.upper_deg}))
        .collect();
    let value = json!({
        "collides": r.collides, "limits_ok": r.limits_ok, "bodies": bodies,
        "contacts": r.contacts, "limit_violations": limits,
        "clearance_m": r.clearance_m, "closest": r.closest, "pose": pose_json(&q),
    });
    let text = if r.collides {
        format!("COLLISION at {q}: {}", r.contacts_text())
    } else {
        let closest = r
            .closest
            .as_ref()
            .map(|[a, b]| format!(" ('{a}' – '{b}')"))
            .unwrap_or_default();
        format!("free at {q}: clearance {:.4} m{closest}", r.clearance_m)
    };
    let limit_text: Vec<String> = r
        .limit_violations
        .iter()
        .map(|v| {
            format!(
                "\n{} = {} deg outside [{}, {}]",
                v.axis, v.value_deg, v.lower_deg, v.upper_deg
            )
        })
        .collect();
    emit(a.json, value, text + &limit_text.concat());
    Ok(if r.collides || !r.limits_ok { 1 } else { 0 })
}
