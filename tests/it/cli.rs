//! The `tasguard` binary end to end: exit codes 0/1/2, JSON shapes, errors naming the field.

use std::process::Command;

fn run(args: &[&str]) -> (i32, serde_json::Value, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args(args)
        .output()
        .expect("run tasguard");
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let json = serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null);
    (
        out.status.code().unwrap_or(-1),
        json,
        String::from_utf8_lossy(&out.stderr).to_string(),
    )
}

#[test]
fn pose_free_collision_and_bad_input() {
    let (code, j, _) = run(&["pose", "--at", "a2=90,a4=-90", "--json"]);
    assert_eq!(code, 0);
    assert_eq!(j["collides"], false);
    assert!(j["clearance_m"].as_f64().unwrap() > 0.0);
    assert_eq!(j["pose"]["a1"], 45.0, "a1 follows a2/2");
    let (code, j, _) = run(&["pose", "--at", "a2=90,a4=-170", "--json"]);
    assert_eq!(code, 1);
    assert_eq!(j["collides"], true);
    assert!(j["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .any(|b| b == "monochromator shielding"));
    for (at, field) in [
        ("a2=nan", "at.a2"),
        ("a9=3", "at.a9"),
        ("stt=inf", "at.a4"),
        ("a2=x", "at.a2"),
    ] {
        let (code, j, err) = run(&["pose", "--at", at, "--json"]);
        assert_eq!(code, 2, "{at}");
        assert_eq!(j["field"], field, "{at}: {err}");
    }
    let (code, j, _) = run(&["pose", "--at", "a2=190", "--json"]);
    assert_eq!(code, 1);
    assert_eq!(j["limits_ok"], false);
}

#[test]
fn check_verdicts_and_errors() {
    let (code, j, _) = run(&[
        "check",
        "--from",
        "a2=90,a4=-90",
        "--to",
        "a2=60,a4=-60",
        "--json",
    ]);
    assert_eq!(code, 0, "{j}");
    assert_eq!(j["safe"], true);
    assert!(j["contact"].is_null());
    assert!(j["duration_s"].as_f64().unwrap() > 0.0);
    let (code, j, _) = run(&[
        "check",
        "--from",
        "a2=90,a4=-90",
        "--to",
        "a4=-175",
        "--json",
    ]);
    assert_eq!(code, 1);
    assert_eq!(j["safe"], false);
    assert!(j["contact"]["time_s"].as_f64().unwrap() > 0.0);
    assert_eq!(j["contact"]["bodies"].as_array().unwrap().len(), 2);
    let (code, j, _) = run(&["check", "--from", "a2=90", "--to", "a4=200", "--json"]);
    assert_eq!((code, j["field"].as_str()), (2, Some("to.a4")));
    let (code, j, _) = run(&[
        "check", "--from", "a2=90", "--to", "a4=20", "--speeds", "a4=0", "--json",
    ]);
    assert_eq!((code, j["field"].as_str()), (2, Some("speeds.a4")));
    let (code, _, _) = run(&[
        "check",
        "--from",
        "a2=90",
        "--to",
        "a4=-60",
        "--mode",
        "sequential",
        "--order",
        "a4,a2",
    ]);
    assert_eq!(code, 0);
}

#[test]
fn angles_golden_and_unreachable() {
    let args = [
        "angles",
        "--hkl",
        "1.5,1.5,0",
        "--energy",
        "10",
        "--kf",
        "1.4",
        "--lattice",
        "8.9,8.9,8.9,90,90,90",
        "--plane",
        "1,1,0,0,0,1",
        "--a3-offset",
        "90",
        "--json",
    ];
    let (code, j, _) = run(&args);
    assert_eq!(code, 0);
    assert!((j["a2"].as_f64().unwrap() - 42.134).abs() < 1e-3);
    assert!((j["a3"].as_f64().unwrap() - 115.046).abs() < 1e-3);
    assert!((j["a4"].as_f64().unwrap() + 26.927).abs() < 1e-3);
    assert!((j["a6"].as_f64().unwrap() - 83.957).abs() < 1e-3);
    let mut far = args;
    far[2] = "15,15,0";
    let (code, j, _) = run(&far);
    assert_eq!(code, 2);
    assert!(j["error"].as_str().unwrap().contains("triangle"));
}

#[test]
fn bad_instrument_file_names_file_line_and_key() {
    let dir = std::env::temp_dir().join(format!("tasguard-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.toml");
    let text = tasguard::instrument_file::DEFAULT_INSTRUMENT_TOML.replacen(
        "speed_deg_per_s = 0.5",
        "speed_deg_per_s = nan",
        1,
    );
    std::fs::write(&f, text).unwrap();
    let (code, _, err) = run(&["pose", "--instrument", f.to_str().unwrap(), "--at", "a2=90"]);
    assert_eq!(code, 2);
    let line = err.lines().next().unwrap();
    assert!(
        line.contains("bad.toml:") && line.contains("axes.a2.speed_deg_per_s"),
        "{line}"
    );
    assert_eq!(err.lines().count(), 1, "one line: {err}");
}

#[test]
fn plan_cspace_render_and_export() {
    let (code, j, _) = run(&[
        "plan",
        "--from",
        "a2=90,a4=-90",
        "--to",
        "a2=60,a4=60",
        "--resolution",
        "1",
        "--export",
        "nicos",
        "--json",
    ]);
    assert_eq!(code, 0, "{j}");
    assert_eq!(j["found"], true);
    assert!(j["waypoints"].as_array().unwrap().len() >= 3);
    assert!(j["export"].as_str().unwrap().starts_with("maw("));
    let (code, j, _) = run(&[
        "plan",
        "--from",
        "a2=90,a4=-90",
        "--to",
        "a2=90,a4=-170",
        "--json",
    ]);
    assert_eq!((code, j["outcome"].as_str()), (1, Some("goal_blocked")));
    let dir = std::env::temp_dir().join(format!("tasguard-cli-pics-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (png, pgm) = (dir.join("map.png"), dir.join("map.pgm"));
    let (code, j, _) = run(&[
        "cspace",
        "--resolution",
        "2",
        "--png",
        png.to_str().unwrap(),
        "--pgm",
        pgm.to_str().unwrap(),
        "--json",
    ]);
    assert_eq!(code, 0);
    assert!(j["cells"]["free"].as_u64().unwrap() > 0 && j["graph_nodes"].as_u64().unwrap() > 0);
    assert_eq!(&std::fs::read(&png).unwrap()[1..4], b"PNG");
    let pgm = std::fs::read(&pgm).unwrap();
    assert!(pgm.starts_with(b"P5"));
    assert!(String::from_utf8_lossy(&pgm[..80]).contains("# a4 a2"));
    let top = dir.join("top.png");
    let (code, _, _) = run(&[
        "render",
        "--at",
        "a2=90,a4=-170",
        "--png",
        top.to_str().unwrap(),
    ]);
    assert_eq!(code, 1, "collision pose");
    assert!(std::fs::metadata(&top).unwrap().len() > 1000);
}

#[test]
fn import_fixture_round_trips() {
    let f = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/taspaths/minimal.taspaths");
    let out = Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args(["import", f.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let toml = String::from_utf8(out.stdout).unwrap();
    assert!(toml.starts_with("# tasguard instrument file"));
    tasguard::instrument_file::instrument_from_toml(&toml, "imported.toml")
        .expect("imported TOML loads");
    let bad = f.with_file_name("bad_expr.taspaths");
    let (code, _, err) = run(&[
        "pose",
        "--instrument",
        bad.to_str().unwrap(),
        "--at",
        "a2=90",
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("bad_expr.taspaths"), "{err}");
}
