//! The integration tests, in one binary: each module is one former `tests/<name>.rs`.
//!
//! One binary links tonic, axum and plotters once instead of once per file (eleven times
//! before), which is most of the test build's link time. Add a new suite as `tests/it/<name>.rs`
//! and declare it here. Run one suite with `cargo test --test it <name>::`.

mod common;

mod architecture;
mod bounds;
mod bounds_daemon;
mod bounds_e2e;
mod cli;
mod collision_scenarios;
mod console_e2e;
mod console_wire;
mod crash;
mod crowd;
mod cspace_grid;
mod door;
mod engine;
mod evaluate;
mod extent;
mod fuzz;
mod logs_e2e;
mod mesh;
mod mesh_files;
mod monitor_e2e;
mod monitor_property;
mod monitor_scenarios;
mod motion_oracle;
mod motion_scenarios;
mod ops_e2e;
mod planner;
mod planner_arm;
mod planner_arm_trace;
mod planner_trace;
mod ranges_e2e;
mod ranges_property;
mod roadmap;
mod server_e2e;
mod trace_sampler;
