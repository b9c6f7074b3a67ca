//! Small hand-made instruments for scenario tests.
//!
//! Layout with all angles 0: monochromator at the origin, sample 2 m along +x, analyser 1 m
//! further (3, 0). Every axis turns ±180°, 1 deg/s, no acceleration.
#![allow(dead_code)]

pub mod random;
pub mod truth;

use std::sync::Arc;

use tasguard::collision::StateChecker;
use tasguard::engine::{Guard, GuardSettings};
use tasguard::instrument_file::{
    instrument_from_toml, parse_instrument_toml, DEFAULT_INSTRUMENT_TOML,
};
use tasguard::model::params::InstrumentParams;
use tasguard::model::Instrument;

pub const BASE: &str = r#"
allowed_contacts = [["@mono", "@mono"], ["@sample", "@sample"], ["@analyser", "@analyser"]]
[instrument]
name = "test"
[axes.a1]
motor = "a1"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[axes.a2]
motor = "a2"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[axes.a3]
motor = "a3"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[axes.a4]
motor = "a4"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[axes.a5]
motor = "a5"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[axes.a6]
motor = "a6"
lower_deg = -180.0
upper_deg = 180.0
speed_deg_per_s = 1.0
[tables.monochromator]
pos_m = [0.0, 0.0]
[tables.sample]
pos_m = [2.0, 0.0]
[tables.analyser]
pos_m = [1.0, 0.0]
[pose]
a1 = 0.0
a2 = 0.0
a3 = 0.0
a4 = 0.0
a5 = 0.0
a6 = 0.0
"#;

/// The base instrument plus extra TOML (bodies, obstacles, settings); `allowed` replaces the
/// default allowed-contact list when given.
pub fn instrument(extra: &str, allowed: Option<&str>) -> Instrument {
    let mut text = BASE.to_string();
    if let Some(a) = allowed {
        text = text.replacen(
            r#"allowed_contacts = [["@mono", "@mono"], ["@sample", "@sample"], ["@analyser", "@analyser"]]"#,
            &format!("allowed_contacts = {a}"),
            1,
        );
    }
    text.push_str(extra);
    instrument_from_toml(&text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
}

pub fn checker(extra: &str) -> StateChecker {
    StateChecker::new(Arc::new(instrument(extra, None)))
}

/// A TCP port on 127.0.0.1 that was free a moment ago (for daemons started as processes).
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The embedded default instrument at 2° cells, so that daemon tests build their map quickly
/// in debug builds.
pub fn coarse_default() -> InstrumentParams {
    let mut params = parse_instrument_toml(DEFAULT_INSTRUMENT_TOML, "default").unwrap();
    params.cspace.resolution_deg = 2.0;
    params
}

/// A guard on the default instrument with a 4° map and one rebuild thread, its data in `dir`
/// (daemon tests that need a map fast and do not look at it).
pub fn small_default_guard(dir: &std::path::Path) -> Arc<Guard> {
    let mut params = parse_instrument_toml(DEFAULT_INSTRUMENT_TOML, "default").unwrap();
    params.cspace.resolution_deg = 4.0;
    let mut settings = GuardSettings::new(dir).with_resolution_of(&params);
    settings.rebuild_threads = 1;
    Arc::new(Guard::open(params, settings).unwrap())
}

/// A guard on `params` with its data (store, audit log) in `dir`, its map at their resolution.
pub fn open_guard(dir: &std::path::Path, params: InstrumentParams) -> Arc<Guard> {
    let settings = GuardSettings::new(dir).with_resolution_of(&params);
    Arc::new(Guard::open(params, settings).unwrap())
}
