//! Durability: the daemon binary is killed (SIGKILL) at random moments during a stream of
//! acknowledged obstacle updates; after each restart every acknowledged update is there.

use crate::common::free_port;

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};

fn spawn(dir: &std::path::Path, port: u16) -> Child {
    Command::new(env!("CARGO_BIN_EXE_tasguard"))
        .args([
            "serve",
            "--listen",
            &format!("127.0.0.1:{port}"),
            "--data-dir",
            dir.to_str().unwrap(),
        ])
        .env_remove("TASGUARD_TOKEN")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .expect("start tasguard serve")
}

async fn connect(port: u16) -> GuardServiceClient<tonic::transport::Channel> {
    let until = Instant::now() + Duration::from_secs(60);
    loop {
        if let Ok(c) = GuardServiceClient::connect(format!("http://127.0.0.1:{port}")).await {
            return c;
        }
        assert!(Instant::now() < until, "daemon did not come up");
        tokio::time::sleep(Duration::from_millis(50)).await; // waiting for a process to bind
    }
}

fn ball(name: &str, i: usize) -> pb::ObstacleOp {
    // Small balls along the north wall, away from the instrument.
    let x = -8.0 + (i % 30) as f64 * 0.5;
    pb::ObstacleOp {
        op: Some(pb::obstacle_op::Op::Add(pb::Obstacle {
            name: name.into(),
            padding_m: 0.0,
            shape: Some(pb::obstacle::Shape::Sphere(pb::Sphere {
                center: Some(pb::Vec3 {
                    x_m: x,
                    y_m: 9.0,
                    z_m: 0.5,
                }),
                radius_m: 0.1,
            })),
        })),
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn acknowledged_updates_survive_kill_9() {
    let dir = tempfile::tempdir().unwrap();
    let mut acked: Vec<String> = Vec::new();
    let mut seed = 0x2545F4914F6CDD1Du64;
    let mut n = 0;
    for round in 0..4 {
        let port = free_port();
        let mut child = spawn(dir.path(), port);
        let mut c = connect(port).await;
        // Everything acknowledged so far is there.
        let names: Vec<String> = c
            .get_obstacles(pb::GetObstaclesRequest {})
            .await
            .unwrap()
            .into_inner()
            .obstacles
            .into_iter()
            .map(|o| o.name)
            .collect();
        for a in &acked {
            assert!(
                names.contains(a),
                "round {round}: acknowledged '{a}' lost after kill -9"
            );
        }
        // Kill at a pseudo-random moment while updates stream in.
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        let kill_after = Duration::from_millis(20 + seed % 200);
        let pid = child.id();
        let killer = tokio::spawn(async move {
            tokio::time::sleep(kill_after).await;
            let _ = Command::new("kill").args(["-9", &pid.to_string()]).status();
        });
        loop {
            let name = format!("ball {n}");
            n += 1;
            let req = pb::UpdateObstaclesRequest {
                ops: vec![ball(&name, n)],
                request_id: name.clone(),
                ..Default::default()
            };
            match tokio::time::timeout(Duration::from_secs(5), c.update_obstacles(req)).await {
                Ok(Ok(r)) if r.get_ref().applied => acked.push(name),
                _ => break, // the daemon died mid-stream
            }
        }
        killer.await.unwrap();
        let _ = child.wait();
    }
    eprintln!("{} acknowledged updates over 4 kills", acked.len());
    assert!(
        acked.len() >= 4,
        "too few acknowledged updates to mean anything: {}",
        acked.len()
    );
    // Final restart: all there, and the audit log has a line per acknowledged update.
    let port = free_port();
    let mut child = spawn(dir.path(), port);
    let mut c = connect(port).await;
    let names: Vec<String> = c
        .get_obstacles(pb::GetObstaclesRequest {})
        .await
        .unwrap()
        .into_inner()
        .obstacles
        .into_iter()
        .map(|o| o.name)
        .collect();
    for a in &acked {
        assert!(names.contains(a), "acknowledged '{a}' lost");
    }
    let audit = std::fs::read_to_string(dir.path().join("audit.jsonl")).unwrap();
    assert!(audit.lines().count() >= acked.len());
    let _ = child.kill();
    let _ = child.wait();
}

/// SIGTERM is graceful from the moment the port accepts connections: the daemon exits 0, not
/// killed by the signal. (The handler used to be installed when the shutdown future was first
/// polled, after the guard was built, and SIGTERM in between killed the process.)
#[test]
fn sigterm_as_soon_as_the_port_accepts_is_a_clean_exit() {
    for _ in 0..3 {
        let dir = tempfile::tempdir().unwrap();
        let port = free_port();
        let mut child = spawn(dir.path(), port);
        let until = Instant::now() + Duration::from_secs(60);
        while std::net::TcpStream::connect(("127.0.0.1", port)).is_err() {
            assert!(Instant::now() < until, "daemon did not come up");
            std::thread::sleep(Duration::from_millis(2)); // waiting for a process to bind
        }
        let pid = child.id().to_string();
        assert!(Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(0), "{status}");
    }
}
