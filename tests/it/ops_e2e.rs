//! Operations, end to end on the real binary: the Prometheus endpoint (names, and counters
//! that move by exactly what was done), systemd readiness / watchdog / stopping over a
//! NOTIFY_SOCKET the test reads, and a short `tasguard loadtest` smoke run.

use crate::common::free_port;

use std::os::unix::net::UnixDatagram;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tokio::io::{AsyncReadExt, AsyncWriteExt};

pub(crate) struct Daemon {
    pub(crate) child: Child,
    pub(crate) port: u16,
    _dir: tempfile::TempDir,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// `tasguard serve` on a free port with a coarse map, a temporary data dir and `extra` flags.
pub(crate) fn spawn(extra: &[&str], env: &[(&str, &str)]) -> Daemon {
    let dir = tempfile::tempdir().unwrap();
    let config = dir.path().join("tasguard.toml");
    std::fs::write(&config, "resolution_deg = 2.0\n").unwrap();
    let port = free_port();
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_tasguard"));
    cmd.args([
        "serve",
        "--config",
        config.to_str().unwrap(),
        "--listen",
        &format!("127.0.0.1:{port}"),
        "--data-dir",
        dir.path().join("data").to_str().unwrap(),
    ])
    .args(extra)
    .env_remove("TASGUARD_TOKEN")
    .env_remove("NOTIFY_SOCKET")
    .env_remove("WATCHDOG_USEC")
    .stdout(Stdio::null())
    .stderr(Stdio::null());
    for (k, v) in env {
        cmd.env(k, v);
    }
    Daemon {
        child: cmd.spawn().expect("start tasguard serve"),
        port,
        _dir: dir,
    }
}

/// Connects and waits until the daemon reports a serving road map.
pub(crate) async fn serving(port: u16) -> GuardServiceClient<tonic::transport::Channel> {
    let until = Instant::now() + Duration::from_secs(90);
    loop {
        if let Ok(mut c) = GuardServiceClient::connect(format!("http://127.0.0.1:{port}")).await {
            if let Ok(s) = c.get_status(pb::GetStatusRequest {}).await {
                if s.into_inner().serving {
                    return c;
                }
            }
        }
        assert!(Instant::now() < until, "daemon did not start serving");
        tokio::time::sleep(Duration::from_millis(50)).await; // waiting for another process
    }
}

async fn scrape(port: u16) -> String {
    let mut s = tokio::net::TcpStream::connect(("127.0.0.1", port))
        .await
        .expect("metrics endpoint");
    s.write_all(b"GET /metrics HTTP/1.1\r\nHost: localhost\r\nConnection: close\r\n\r\n")
        .await
        .unwrap();
    let mut out = String::new();
    s.read_to_string(&mut out).await.unwrap();
    assert!(out.starts_with("HTTP/1.1 200"), "{out}");
    out
}

/// The value of the sample `series` (name with labels, exactly as exported); 0 if absent.
fn value(text: &str, series: &str) -> f64 {
    text.lines()
        .find_map(|l| l.strip_prefix(series)?.strip_prefix(' '))
        .map_or(0.0, |v| v.trim().parse().expect("a number"))
}

fn validate(a4_from: f64, a4_to: f64) -> pb::ValidateMoveRequest {
    let at = |a4| pb::Angles {
        a2_deg: Some(90.0),
        a4_deg: Some(a4),
        ..Default::default()
    };
    pb::ValidateMoveRequest {
        command: Some(pb::DriveCommand {
            start: Some(at(a4_from)),
            target: Some(at(a4_to)),
            ..Default::default()
        }),
    }
}

fn probe_ball() -> pb::UpdateObstaclesRequest {
    pb::UpdateObstaclesRequest {
        ops: vec![pb::ObstacleOp {
            op: Some(pb::obstacle_op::Op::Add(pb::Obstacle {
                name: "probe".into(),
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
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn metrics_endpoint_counts_what_happened() {
    let mport = free_port();
    let d = spawn(&["--metrics-listen", &format!("127.0.0.1:{mport}")], &[]);
    let mut c = serving(d.port).await;
    let before = scrape(mport).await;
    for name in [
        "# TYPE tasguard_requests counter",
        "# TYPE tasguard_request_duration_seconds histogram",
        "# TYPE tasguard_rebuild_duration_seconds histogram",
        "tasguard_rebuilds_total ",
        "tasguard_rebuild_failures_total 0",
        "tasguard_roadmap_version 1",
        "tasguard_roadmap_age_seconds ",
        "tasguard_roadmap_stale 0",
        "tasguard_obstacles ",
        &format!(
            "tasguard_build_info{{version=\"{}\"}} 1",
            env!("CARGO_PKG_VERSION")
        ),
    ] {
        assert!(before.contains(name), "missing {name}:\n{before}");
    }
    let ok = r#"tasguard_requests_total{method="ValidateMove",code="OK"}"#;
    let bad = r#"tasguard_requests_total{method="ValidateMove",code="INVALID_ARGUMENT"}"#;
    let safe = r#"tasguard_verdicts_total{outcome="safe"}"#;
    let contact = r#"tasguard_verdicts_total{outcome="contact"}"#;
    let lat = r#"tasguard_request_duration_seconds_count{method="ValidateMove"}"#;
    let obstacles = value(&before, "tasguard_obstacles");
    let rebuilds = value(&before, "tasguard_rebuilds_total");

    let v = c.validate_move(validate(-90.0, -60.0)).await.unwrap();
    assert!(v.into_inner().verdict.unwrap().safe);
    let v = c.validate_move(validate(-90.0, -175.0)).await.unwrap();
    assert!(!v.into_inner().verdict.unwrap().safe);
    let e = c
        .validate_move(validate(-90.0, f64::NAN))
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::InvalidArgument);
    let up = c.update_obstacles(probe_ball()).await.unwrap().into_inner();
    // Wait until the map built from the update serves.
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        let s = c.get_status(pb::GetStatusRequest {}).await.unwrap();
        if s.into_inner().versions.unwrap().roadmap_obstacles_version >= up.obstacles_version {
            break;
        }
        assert!(Instant::now() < until, "no rebuild");
        tokio::time::sleep(Duration::from_millis(20)).await; // waiting for the rebuild worker
    }
    let after = scrape(mport).await;
    assert!(
        after.contains("# TYPE tasguard_verdicts counter"),
        "{after}"
    );
    assert_eq!(value(&after, ok) - value(&before, ok), 2.0, "{after}");
    assert_eq!(value(&after, bad) - value(&before, bad), 1.0);
    assert_eq!(value(&after, lat) - value(&before, lat), 3.0);
    assert_eq!(value(&after, safe) - value(&before, safe), 1.0);
    assert_eq!(value(&after, contact) - value(&before, contact), 1.0);
    assert_eq!(value(&after, "tasguard_obstacles"), obstacles + 1.0);
    assert!(value(&after, "tasguard_rebuilds_total") > rebuilds);
    assert!(value(&after, "tasguard_roadmap_version") >= 2.0);
    assert!(value(&after, "tasguard_rebuild_duration_seconds_count") >= 2.0);
}

/// Reads notifications until one contains `what`; all messages seen are returned.
fn wait_for(sock: &UnixDatagram, what: &str, timeout: Duration) -> Vec<String> {
    let until = Instant::now() + timeout;
    let mut seen = Vec::new();
    let mut buf = [0u8; 4096];
    while Instant::now() < until {
        if let Ok(n) = sock.recv(&mut buf) {
            let msg = String::from_utf8_lossy(&buf[..n]).to_string();
            let hit = msg.lines().any(|l| l == what);
            seen.push(msg);
            if hit {
                return seen;
            }
        }
    }
    panic!("no {what} within {timeout:?}; saw {seen:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn systemd_ready_after_first_map_watchdog_and_stopping() {
    let sdir = tempfile::tempdir().unwrap();
    let path = sdir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let mut d = spawn(
        &[],
        &[
            ("NOTIFY_SOCKET", path.to_str().unwrap()),
            ("WATCHDOG_USEC", "200000"),
        ],
    );
    let seen = wait_for(&sock, "READY=1", Duration::from_secs(90));
    // READY=1 only once the first verified snapshot serves.
    let port = d.port;
    let mut c = GuardServiceClient::connect(format!("http://127.0.0.1:{port}"))
        .await
        .unwrap();
    let st = c.get_status(pb::GetStatusRequest {}).await.unwrap();
    assert!(st.into_inner().serving, "READY=1 before serving: {seen:?}");
    assert!(
        seen.iter().any(|m| m.contains("STATUS=building")),
        "{seen:?}"
    );
    // Watchdog pings at half of 200 ms: several within a second.
    let t = Instant::now();
    wait_for(&sock, "WATCHDOG=1", Duration::from_secs(2));
    wait_for(&sock, "WATCHDOG=1", Duration::from_secs(2));
    wait_for(&sock, "WATCHDOG=1", Duration::from_secs(2));
    assert!(t.elapsed() < Duration::from_secs(3));
    let kill = Command::new("kill")
        .args(["-TERM", &d.child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    wait_for(&sock, "STOPPING=1", Duration::from_secs(10));
    let status = d.child.wait().unwrap();
    assert!(status.success(), "exit after SIGTERM: {status:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn no_watchdog_pings_unless_asked() {
    let sdir = tempfile::tempdir().unwrap();
    let path = sdir.path().join("notify.sock");
    let sock = UnixDatagram::bind(&path).unwrap();
    sock.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let _d = spawn(&[], &[("NOTIFY_SOCKET", path.to_str().unwrap())]);
    wait_for(&sock, "READY=1", Duration::from_secs(90));
    let until = Instant::now() + Duration::from_millis(700);
    let mut buf = [0u8; 4096];
    while Instant::now() < until {
        if let Ok(n) = sock.recv(&mut buf) {
            let msg = String::from_utf8_lossy(&buf[..n]).to_string();
            assert!(!msg.contains("WATCHDOG=1"), "unasked watchdog ping");
        }
    }
}

fn loadtest(port: u16, rpc: &str, duration: &str) -> serde_json::Value {
    let out = Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args([
            "loadtest",
            "--target",
            &format!("127.0.0.1:{port}"),
            "--rpc",
            rpc,
            "--concurrency",
            "2",
            "--duration",
            duration,
            "--warmup",
            "0.2",
            "--json",
        ])
        .env_remove("TASGUARD_TOKEN")
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{rpc}: {text} {:?}", out.stderr);
    serde_json::from_str(text.trim()).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn loadtest_smoke_reports_json() {
    let d = spawn(&[], &[]);
    let mut c = serving(d.port).await;
    for (rpc, secs) in [
        ("validate", "1"),
        ("plan", "0.5"),
        ("evaluate", "0.5"),
        ("update", "1"),
    ] {
        let r = loadtest(d.port, rpc, secs);
        let calls = r["calls"].as_u64().unwrap();
        assert!(calls > 0, "{rpc}: {r}");
        assert_eq!(r["errors"], 0, "{rpc}: {r}");
        let l = &r["latency_ms"];
        let (p50, p99, max) = (
            l["p50"].as_f64().unwrap(),
            l["p99"].as_f64().unwrap(),
            l["max"].as_f64().unwrap(),
        );
        assert!(0.0 < p50 && p50 <= p99 && p99 <= max, "{rpc}: {r}");
        let outcomes: u64 = r["outcomes"]
            .as_object()
            .unwrap()
            .values()
            .map(|v| v.as_u64().unwrap())
            .sum();
        assert_eq!(outcomes, calls, "{rpc}: {r}");
        if rpc == "validate" {
            // The mix is realistic: both safe moves and refused ones.
            assert!(r["outcomes"]["safe"].as_u64().unwrap_or(0) > 0, "{r}");
            // Start poses that collide were dropped from the mix before the run.
            assert!(r["outcomes"].get("start_in_collision").is_none(), "{r}");
            assert_eq!(r["mix"]["generated"], 512);
            assert!(r["mix"]["dropped_start_in_collision"].as_u64().unwrap() > 0);
            assert_eq!(r["concurrency"], 2);
        }
        if rpc == "update" {
            assert_eq!(r["concurrency"], 1);
        }
    }
    // The update run cleans up its probe obstacle.
    let obs = c.get_obstacles(pb::GetObstaclesRequest {}).await.unwrap();
    assert!(obs
        .into_inner()
        .obstacles
        .iter()
        .all(|o| o.name != "loadtest-probe"));
}

#[test]
fn loadtest_against_no_daemon_is_a_clear_error() {
    let out = Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args([
            "loadtest",
            "--target",
            &format!("127.0.0.1:{}", free_port()),
            "--duration",
            "1",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("unreachable"), "{err}");
}
