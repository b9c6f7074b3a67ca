//! The log at the default level, on the real binary: 10,000 mixed calls write a handful of
//! lines, while an obstacle update is logged with its versions and a shed call shows up in the
//! interval's summary line.

use crate::common::free_port;

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::StreamExt;
use tonic::transport::Channel;

fn angles(a2: f64, a4: f64) -> pb::Angles {
    pb::Angles {
        a2_deg: Some(a2),
        a4_deg: Some(a4),
        ..Default::default()
    }
}

fn validate(a4: f64) -> pb::ValidateMoveRequest {
    pb::ValidateMoveRequest {
        command: Some(pb::DriveCommand {
            start: Some(angles(90.0, -90.0)),
            target: Some(angles(90.0, a4)),
            ..Default::default()
        }),
    }
}

fn position(a2: f64, a4: f64) -> pb::Position {
    pb::Position {
        kind: Some(pb::position::Kind::Angles(angles(a2, a4))),
    }
}

/// One of each heavy-ish read call; `i` varies the poses.
async fn plan_and_evaluate(c: &mut GuardServiceClient<Channel>, i: usize) {
    let a4 = -90.0 + (i % 40) as f64;
    c.plan_path(pb::PlanPathRequest {
        start: Some(position(90.0, -90.0)),
        goal: Some(position(60.0, a4)),
        ..Default::default()
    })
    .await
    .expect("plan");
    c.evaluate_targets(pb::EvaluateTargetsRequest {
        current: Some(angles(90.0, -90.0)),
        targets: (0..4).map(|k| position(90.0, a4 + k as f64)).collect(),
        ..Default::default()
    })
    .await
    .expect("evaluate");
}

/// 100 samples of a4 creeping along a validated move, on one monitor stream.
async fn monitor_samples(c: &mut GuardServiceClient<Channel>) -> usize {
    let (tx, rx) = mpsc::channel(128);
    let mut answers = c
        .monitor_motion(ReceiverStream::new(rx))
        .await
        .expect("monitor")
        .into_inner();
    let mut n = 0;
    for k in 0..100 {
        let t = k as f64 * 0.05;
        let mut a = angles(90.0, -90.0 + t);
        a.a1_deg = Some(45.0);
        a.a3_deg = Some((-90.0 + t) / 2.0);
        tx.send(pb::MonitorMotionRequest {
            kind: Some(pb::monitor_motion_request::Kind::Sample(pb::MotionSample {
                t_s: t,
                angles: Some(a),
                velocities_deg_per_s: None,
                moving_axes: vec!["a4".into()],
            })),
        })
        .await
        .expect("send a sample");
        answers.next().await.expect("an answer").expect("answer ok");
        n += 1;
    }
    n
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ten_thousand_calls_write_a_handful_of_lines() {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tasguard.toml");
    std::fs::write(&config, "resolution_deg = 2.0\nlog_summary_s = 1\n").unwrap();
    let log_path = dir.path().join("stderr.log");
    let log = std::fs::File::create(&log_path).unwrap();
    let port = free_port();
    let mut child = Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args(["serve", "--config", config.to_str().unwrap()])
        .args(["--listen", &format!("127.0.0.1:{port}")])
        .args(["--data-dir", dir.path().join("data").to_str().unwrap()])
        .env_remove("RUST_LOG") // the default level is what is tested
        .env_remove("TASGUARD_TOKEN")
        .env_remove("NOTIFY_SOCKET")
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("start tasguard serve");
    let mut c = crate::ops_e2e::serving(port).await;

    let mut calls = 0usize;
    // 7,000 validations from four clients at once.
    let mut tasks = Vec::new();
    for w in 0..4 {
        let mut cw = c.clone();
        tasks.push(tokio::spawn(async move {
            for i in 0..1750 {
                let a4 = -90.0 + ((i * 4 + w) % 120) as f64 * 0.5;
                cw.validate_move(validate(a4)).await.expect("validate");
            }
            1750
        }));
    }
    for t in tasks {
        calls += t.await.unwrap();
    }
    for i in 0..400 {
        plan_and_evaluate(&mut c, i).await;
        calls += 2;
    }
    for _ in 0..10 {
        calls += monitor_samples(&mut c).await;
    }
    let mut health = tonic_health::pb::health_client::HealthClient::new(
        Channel::from_shared(format!("http://127.0.0.1:{port}"))
            .unwrap()
            .connect()
            .await
            .unwrap(),
    );
    for _ in 0..1200 {
        health
            .check(tonic_health::pb::HealthCheckRequest {
                service: String::new(),
            })
            .await
            .expect("health");
        calls += 1;
    }
    // Failures that a client repeats at will: counted, not logged one by one.
    for _ in 0..100 {
        let err = c.validate_move(validate(f64::NAN)).await;
        assert!(err.is_err(), "a NaN target is refused");
        calls += 1;
    }
    // A shed call: over ValidateMove's 64 KiB byte limit, refused before it is decoded.
    let mut big = validate(-80.0);
    big.command.as_mut().unwrap().order = vec!["a4".into(); 30_000];
    let shed = c.validate_move(big).await.expect_err("over the byte limit");
    assert_eq!(shed.code(), tonic::Code::ResourceExhausted, "{shed:?}");
    calls += 1;
    // One obstacle update, which must be in the log with its versions.
    let up = c
        .update_obstacles(pb::UpdateObstaclesRequest {
            ops: vec![pb::ObstacleOp {
                op: Some(pb::obstacle_op::Op::Add(pb::Obstacle {
                    name: "log probe".into(),
                    padding_m: 0.0,
                    shape: Some(pb::obstacle::Shape::Sphere(pb::Sphere {
                        center: Some(pb::Vec3 {
                            x_m: 30.0,
                            y_m: 30.0,
                            z_m: 0.5,
                        }),
                        radius_m: 0.1,
                    })),
                })),
            }],
            ..Default::default()
        })
        .await
        .expect("update")
        .into_inner();
    calls += 1;
    assert!(calls >= 10_000, "{calls} calls");

    // The summary interval is 1 s: wait for its line, then stop the daemon (the last interval
    // is written at shutdown too).
    tokio::time::sleep(Duration::from_millis(1500)).await;
    let _ = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status();
    let until = Instant::now() + Duration::from_secs(20);
    while child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < until, "the daemon did not exit on SIGTERM");
        std::thread::sleep(Duration::from_millis(50)); // waiting for another process
    }
    let text = std::fs::read_to_string(&log_path).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines.len() < 50,
        "{} lines for {calls} calls:\n{}",
        lines.len(),
        lines[..lines.len().min(60)].join("\n")
    );
    assert!(
        !text.contains("finished processing request"),
        "no per-request lines at the default level:\n{text}"
    );
    let update = lines
        .iter()
        .find(|l| l.contains("obstacles updated"))
        .unwrap_or_else(|| panic!("the update is logged:\n{text}"));
    assert!(
        update.contains(&format!("version={}", up.obstacles_version))
            && update.contains("version_before=0")
            && update.contains(&format!("etag={}", up.etag_after))
            && update.contains("add 'log probe'"),
        "{update}"
    );
    let summaries: Vec<&&str> = lines
        .iter()
        .filter(|l| l.contains("in the last interval"))
        .collect();
    let shed_seen: u64 = summaries
        .iter()
        .filter_map(|l| {
            l.split("shed=")
                .nth(1)?
                .split_whitespace()
                .next()?
                .parse::<u64>()
                .ok()
        })
        .sum();
    assert_eq!(shed_seen, 1, "the shed call is in a summary:\n{text}");
    assert!(
        summaries.iter().any(|l| l.contains("RESOURCE_EXHAUSTED=1")),
        "{text}"
    );
    let invalid: u64 = summaries
        .iter()
        .filter_map(|l| {
            l.split("INVALID_ARGUMENT=")
                .nth(1)?
                .split(|c: char| !c.is_ascii_digit())
                .next()?
                .parse::<u64>()
                .ok()
        })
        .sum();
    assert_eq!(invalid, 100, "every refused call is counted once:\n{text}");
}
