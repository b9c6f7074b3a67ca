//! `tasguard render`: a top view of the instrument at a pose, bodies in contact in red.

use std::path::PathBuf;

use clap::Args;

use super::args::{full_pose, parse_angles, InputError};
use super::output::{load, write_picture, Failure};
use crate::collision::StateChecker;

#[derive(Args, Debug)]
pub struct RenderArgs {
    #[arg(long)]
    pub instrument: Option<PathBuf>,
    /// Pose (motor degrees); unnamed axes: the instrument's current pose.
    #[arg(long, allow_hyphen_values = true)]
    pub at: String,
    /// Output PNG (top view of the floor, metres).
    #[arg(long)]
    pub png: Option<PathBuf>,
    #[arg(long)]
    pub svg: Option<PathBuf>,
}

pub fn run_render(a: RenderArgs) -> Result<i32, Failure> {
    let inst = load(&a.instrument)?;
    let q = full_pose(&inst, &parse_angles(&inst, "at", &a.at)?);
    let checker = StateChecker::new(inst);
    let svg = crate::render::top_view_svg(&checker, &q, (900, 900))
        .map_err(|e| InputError::new("at", e))?;
    write_picture(&svg, a.svg.as_deref(), a.png.as_deref())?;
    Ok(if checker.check_pose(&q).collides {
        1
    } else {
        0
    })
}
