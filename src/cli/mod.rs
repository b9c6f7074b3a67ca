//! The command line: every subcommand prints one JSON object with `--json`, a readable form
//! otherwise, and exits 0 (yes / safe / found), 1 (answered: not allowed) or 2 (bad input).
//!
//! This file holds the parser and the dispatch; [`output`] the failure type and printing;
//! [`args`] the parsing of what the user types; one file per subcommand. Dependencies point
//! one way: this file -> subcommands -> `output`, `args`.

mod angles;
mod args;
mod check;
mod cspace;
mod hostile;
mod import;
mod loadtest;
mod loadtest_monitor;
mod map;
mod output;
mod plan;
mod pose;
mod ranges;
mod render;
mod serve;

use clap::{Parser, Subcommand};
use serde_json::json;

use output::Failure;

#[derive(Parser, Debug)]
#[command(
    name = "tasguard",
    version,
    about = "Collision guard for triple-axis spectrometers"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

impl Cli {
    /// The daemon sets up its own logging (format from its layered settings).
    pub fn is_serve(&self) -> bool {
        matches!(self.command, Command::Serve(_))
    }
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Check one pose: collisions (3-D, all pairs but allowed contacts), limits, clearance.
    Pose(pose::PoseArgs),
    /// Check a drive command over its whole continuous motion.
    Check(check::CheckArgs),
    /// Crystal coordinates (h, k, l, E) to motor angles a1..a6 through the UB matrix.
    Angles(angles::AnglesArgs),
    /// Each axis' free interval at a pose: how far it may travel alone, the others held,
    /// without a contact or a limit (dynamic soft limits; exact sweep check).
    Ranges(ranges::RangesArgs),
    /// Plan a safe path (road map of maximal clearance, every segment sweep-verified).
    Plan(plan::PlanArgs),
    /// Sample the configuration plane and build the road map; counts, timings, PGM.
    Cspace(cspace::CspaceArgs),
    /// Run the gRPC collision-guard daemon (embedded instrument on 127.0.0.1:50051 by default).
    Serve(serve::ServeArgs),
    /// Drive a running daemon over gRPC; throughput, p50/p90/p99/max latency, errors.
    Loadtest(loadtest::LoadtestArgs),
    /// Draw a top view of the instrument at a pose (bodies in contact in red).
    Render(render::RenderArgs),
    /// Convert a TAS-Paths `.taspaths` file to a tasguard TOML instrument file (stdout).
    Import(import::ImportArgs),
}

/// Runs the CLI; returns the process exit code.
pub fn run(cli: Cli) -> i32 {
    let json = match &cli.command {
        Command::Pose(a) => a.json,
        Command::Check(a) => a.json,
        Command::Angles(a) => a.json,
        Command::Plan(a) => a.json,
        Command::Ranges(a) => a.json,
        Command::Cspace(a) => a.json,
        Command::Loadtest(a) => a.json,
        Command::Render(_) | Command::Import(_) | Command::Serve(_) => false,
    };
    match dispatch(cli) {
        Ok(code) => code,
        Err(f) => {
            let (field, msg) = match f {
                Failure::Input(e) => (Some(e.field.clone()), e.to_string()),
                Failure::Config(e) => (e.key.clone(), e.to_string()),
            };
            eprintln!("error: {msg}");
            if json {
                println!("{}", json!({"error": msg, "field": field}));
            }
            2
        }
    }
}

fn dispatch(cli: Cli) -> Result<i32, Failure> {
    match cli.command {
        Command::Pose(a) => pose::run_pose(a),
        Command::Check(a) => check::run_check(a),
        Command::Angles(a) => angles::run_angles(a),
        Command::Plan(a) => plan::run_plan(a),
        Command::Ranges(a) => ranges::run_ranges(a),
        Command::Cspace(a) => cspace::run_cspace(a),
        Command::Render(a) => render::run_render(a),
        Command::Serve(a) => serve::run_serve(a),
        Command::Loadtest(a) => loadtest::run_loadtest(a),
        Command::Import(a) => import::run_import(a),
    }
}
