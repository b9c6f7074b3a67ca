//! The grid and road map that `plan` and `cspace` build, with their resolution options.

use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;

use super::args::InputError;
use super::output::{load, Failure};
use crate::collision::StateChecker;
use crate::model::Instrument;
use crate::planner::PlannerMap;

/// Map resolution options shared by `plan` and `cspace`.
#[derive(Args, Debug, Clone)]
pub struct MapArgs {
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Grid step, degrees (both axes); default: the instrument file's `[cspace]`.
    #[arg(long)]
    pub resolution: Option<f64>,
    /// Grid step along y (a2 or a6), degrees; default: `--resolution`.
    #[arg(long)]
    pub resolution_y: Option<f64>,
}

fn checked_step(field: &str, v: f64) -> Result<f64, InputError> {
    if v.is_finite() && (0.01..=10.0).contains(&v) {
        Ok(v)
    } else {
        Err(InputError::new(
            field,
            format!("must be between 0.01 and 10 degrees, got {v}"),
        ))
    }
}

/// Builds the instrument, checker and map for `plan` / `cspace`.
pub fn build_map(m: &MapArgs) -> Result<(Arc<Instrument>, StateChecker, PlannerMap), Failure> {
    let inst = load(&m.instrument)?;
    let (rx, ry) = inst.params.cspace.resolution_xy_deg();
    let dx = checked_step("resolution", m.resolution.unwrap_or(rx))?;
    let dy = checked_step(
        "resolution_y",
        m.resolution_y.or(m.resolution).unwrap_or(ry),
    )?;
    let checker = StateChecker::new(inst.clone());
    let map = PlannerMap::build(&checker, dx, dy)
        .map_err(|e| InputError::new("instrument", format!("road map failed: {e}")))?;
    Ok((inst, checker, map))
}
