//! The valid range of every number and size the guard accepts, in one place. Requests and
//! instrument files outside them are refused with the field named (gRPC OUT_OF_RANGE or
//! INVALID_ARGUMENT, CLI exit 2, config errors with file, line and key), never half-checked.
//!
//! Why bounds at all: the sweep check's work grows with the travel, the planner's with the map,
//! and memory with names and lists. A bound on every input keeps every answer finite, and the
//! work budget ([`crate::collision::Budget`]) catches what the bounds cannot foresee.

use super::axis::Axis;

/// Speeds (instrument file `speed_deg_per_s` and per-request overrides), deg/s, inclusive.
pub const SPEED_DEG_PER_S: (f64, f64) = (1e-3, 1e3);
/// Accelerations (instrument file `accel_deg_per_s2`), deg/s², inclusive.
pub const ACCEL_DEG_PER_S2: (f64, f64) = (1e-3, 1e5);
/// Angles of endless (`wrap`) axes, motor degrees: |angle| <= this (about 277 turns). Beyond,
/// an f64 cannot resolve a thousandth of a degree reliably after reduction modulo 360°.
pub const ENDLESS_ABS_DEG: f64 = 1e5;
/// A move (all axes, including a sequential order) that takes longer is refused, seconds.
/// The slowest speed over the widest endless half turn (180° at 1e-3 deg/s) takes 1.8e5 s.
pub const MOVE_DURATION_S: f64 = 1e6;
/// Commands per `ValidateMoves` call, targets per `EvaluateTargets` call.
pub const BATCH: usize = 10_000;
/// Probe poses per `UpdateObstacles` call, operations per call.
pub const PROBE_POSES: usize = 1_000;
pub const OPS_PER_UPDATE: usize = 1_000;
/// Body and obstacle names: characters (not bytes).
pub const NAME_CHARS: usize = 128;
/// Obstacles in the store (the daemon's `max_obstacles` setting; this is its default).
pub const DEFAULT_MAX_OBSTACLES: usize = 500;
/// Largest `obstacles.json` read at start, bytes (500 obstacles take about 200 kB).
pub const STORE_BYTES: u64 = 16 * 1024 * 1024;
/// Request ids and actor names, characters.
pub const ID_CHARS: usize = 128;

/// Checks a speed; `Err` says why (the caller names the field).
pub fn check_speed(v: f64) -> Result<f64, String> {
    let (lo, hi) = SPEED_DEG_PER_S;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!("speed must be within [{lo}, {hi}] deg/s, got {v}"))
    }
}

/// Checks an acceleration.
pub fn check_accel(v: f64) -> Result<f64, String> {
    let (lo, hi) = ACCEL_DEG_PER_S2;
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(format!(
            "acceleration must be within [{lo}, {hi}] deg/s², got {v}"
        ))
    }
}

/// True for characters that do not print: controls (NUL, ESC, DEL, ...) and the invisible
/// format characters (bidirectional overrides, zero-width spaces and joiners, the BOM, tags).
fn invisible(c: char) -> bool {
    c.is_control()
        || matches!(c,
            '\u{00AD}' | '\u{034F}' | '\u{061C}' | '\u{115F}' | '\u{1160}' | '\u{17B4}' | '\u{17B5}'
            | '\u{180B}'..='\u{180F}' | '\u{200B}'..='\u{200F}' | '\u{2028}'..='\u{202E}'
            | '\u{2060}'..='\u{206F}' | '\u{3164}' | '\u{FE00}'..='\u{FE0F}' | '\u{FEFF}'
            | '\u{FFA0}' | '\u{FFF0}'..='\u{FFFB}' | '\u{1D173}'..='\u{1D17A}'
            | '\u{E0000}'..='\u{E0FFF}')
}

/// Checks a body or obstacle name: 1..=[`NAME_CHARS`] printable characters, no leading or
/// trailing white space, no white space but the plain space.
pub fn check_name(name: &str) -> Result<(), String> {
    check_text(name, NAME_CHARS)
}

/// As [`check_name`], with another length (request ids, actors).
pub fn check_text(s: &str, max_chars: usize) -> Result<(), String> {
    let n = s.chars().count();
    if n == 0 {
        return Err("must not be empty".into());
    }
    if n > max_chars {
        return Err(format!("must be at most {max_chars} characters, got {n}"));
    }
    if let Some((i, c)) = s
        .chars()
        .enumerate()
        .find(|(_, c)| invisible(*c) || (c.is_whitespace() && *c != ' '))
    {
        return Err(format!(
            "character {} is U+{:04X}, which does not print; use letters, digits, punctuation and spaces",
            i + 1,
            c as u32
        ));
    }
    if s.starts_with(' ') || s.ends_with(' ') {
        return Err("must not start or end with a space".into());
    }
    Ok(())
}

/// The valid range of an axis' angle as the guard checks it: the software limits, or
/// ±[`ENDLESS_ABS_DEG`] for an endless axis.
pub fn angle_range(wrap: bool, lower_deg: f64, upper_deg: f64) -> (f64, f64) {
    if wrap {
        (-ENDLESS_ABS_DEG, ENDLESS_ABS_DEG)
    } else {
        (lower_deg, upper_deg)
    }
}

/// `speeds.a2` style key of an axis' speed override (core field name).
pub fn speed_field(a: Axis) -> String {
    format!("speeds.{a}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_must_print() {
        assert!(check_name("cryostat-2 (Süd)").is_ok());
        for bad in [
            "",
            " lead",
            "trail ",
            "nul\0x",
            "tab\tx",
            "rtl\u{202E}x",
            "bom\u{FEFF}x",
            "zw\u{200B}j",
        ] {
            assert!(check_name(bad).is_err(), "{bad:?}");
        }
        assert!(check_name(&"x".repeat(128)).is_ok());
        assert!(check_name(&"x".repeat(129)).is_err());
        // Characters, not bytes: 128 two-byte letters are fine.
        assert!(check_name(&"ü".repeat(128)).is_ok());
    }

    #[test]
    fn speeds_and_accelerations_have_ranges() {
        assert!(check_speed(1e-3).is_ok() && check_speed(1e3).is_ok());
        for bad in [
            0.0,
            -0.0,
            -1.0,
            5e-324,
            1e-300,
            1e16,
            f64::NAN,
            f64::INFINITY,
        ] {
            assert!(check_speed(bad).is_err(), "{bad}");
        }
        assert!(check_accel(0.5).is_ok());
        assert!(check_accel(0.0).is_err() && check_accel(1e9).is_err());
    }
}
