//! Bounded memory and a bounded exit, on the real `tasguard serve` binary (its own process, so
//! that its resident memory is its own): the attacks of issue 12 that needed a whole daemon.
//!
//! - defect 2: 64 parallel `ValidateMoves` of 10,000 short moves over 2 connections peaked at
//!   599 MiB (the shipped units allow 256 MiB);
//! - amplification: requests of empty list elements (2 bytes each on the wire, ~100× that
//!   decoded) under the byte limits;
//! - a TCP connection that never speaks HTTP/2 held the exit after SIGTERM for over 40 s.
//!
//! Memory is read from `/proc/PID/status` (VmHWM, the peak), so these tests run on Linux.
//! Time bounds here are hang detectors with a wide margin, not performance figures.

use std::time::{Duration, Instant};

use prost::Message;
use tasguard::api::pb;
use tonic::transport::Channel;
use tonic::Code;

use super::bounds_e2e::raw_call_on;
use super::ops_e2e::{serving, spawn};

/// Peak resident memory the daemon may reach in these attacks, MiB: the 200 MB, well
/// below the 256 MiB its systemd unit and StatefulSet allow.
const PEAK_MIB: f64 = 190.0;

async fn channel(port: u16) -> Channel {
    Channel::from_shared(format!("http://127.0.0.1:{port}"))
        .unwrap()
        .connect()
        .await
        .unwrap()
}

/// The process' peak resident memory (VmHWM), MiB.
fn peak_mib(pid: u32) -> f64 {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).expect("/proc/PID/status");
    let kb: f64 = s
        .lines()
        .find_map(|l| l.strip_prefix("VmHWM:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
        .expect("VmHWM");
    kb / 1024.0
}

/// A short move near the default instrument's home pose (a2 = 90, a4 = -60 + i/1000 deg).
fn short_move(i: usize) -> pb::DriveCommand {
    let at = |a4: f64| pb::Angles {
        a2_deg: Some(90.0),
        a4_deg: Some(a4),
        a6_deg: Some(90.0),
        ..Default::default()
    };
    let a4 = -60.0 + (i % 1000) as f64 * 1e-3;
    pb::DriveCommand {
        start: Some(at(a4)),
        target: Some(at(a4 + 0.05)),
        ..Default::default()
    }
}

/// Defect 2: 64 parallel ValidateMoves of 10,000 short moves each, over 2 connections. Every
/// call is answered (10,000 verdicts, or RESOURCE_EXHAUSTED when the bounded queue is full,
/// or DEADLINE_EXCEEDED), the daemon's peak stays under [`PEAK_MIB`], and it answers a plain
/// check afterwards.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn sixty_four_batches_of_ten_thousand_moves_stay_within_memory() {
    let d = spawn(&[], &[]);
    let pid = d.child.id();
    let mut c = serving(d.port).await;
    let before = peak_mib(pid);
    let chans = [channel(d.port).await, channel(d.port).await];
    let req = pb::ValidateMovesRequest {
        commands: (0..10_000).map(short_move).collect(),
    };
    let mut calls = Vec::new();
    for k in 0..64 {
        let mut cl = pb::guard_service_client::GuardServiceClient::new(chans[k % 2].clone())
            .max_encoding_message_size(64 << 20)
            .max_decoding_message_size(64 << 20);
        let req = req.clone();
        calls.push(tokio::spawn(async move {
            let mut r = tonic::Request::new(req);
            r.set_timeout(Duration::from_secs(20));
            cl.validate_moves(r)
                .await
                .map(|r| r.into_inner().verdicts.len())
        }));
    }
    let (mut answered, mut shed) = (0, 0);
    for call in calls {
        match call.await.unwrap() {
            Ok(n) => {
                assert_eq!(n, 10_000);
                answered += 1;
            }
            Err(e) if matches!(e.code(), Code::ResourceExhausted | Code::DeadlineExceeded) => {
                shed += 1
            }
            Err(e) => panic!("unexpected {e:?}"),
        }
    }
    assert!(answered >= 1, "answered {answered}, shed {shed}");
    let peak = peak_mib(pid);
    eprintln!("64 x 10,000 moves: {answered} answered, {shed} shed; peak RSS {peak:.0} MiB (before {before:.0})");
    assert!(
        peak < PEAK_MIB,
        "peak RSS {peak:.0} MiB (before the attack {before:.0} MiB)"
    );
    let v = c
        .validate_move(pb::ValidateMoveRequest {
            command: Some(short_move(0)),
        })
        .await
        .unwrap()
        .into_inner();
    assert!(v.verdict.unwrap().safe);
}

/// `n` copies of an empty element of field 1 (tag 0x0a, length 0): 2 bytes each.
fn empty_elements(n: usize) -> Vec<u8> {
    [0x0a, 0x00].repeat(n)
}

/// Amplification: each method's largest request made of empty list elements (a 4 MiB
/// ValidateMoves is 2 million empty commands, several hundred MiB decoded). Four of each at
/// once: every one is INVALID_ARGUMENT naming the list, before it is decoded, and the
/// daemon's peak stays under [`PEAK_MIB`].
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn lists_of_empty_elements_are_refused_before_decoding() {
    use tasguard::api::admission::{HEAVY_BYTES, LIGHT_BYTES, UPDATE_BYTES};
    let d = spawn(&[], &[("TASGUARD_TOKEN", "t0ken")]);
    let pid = d.child.id();
    serving(d.port).await;
    let ch = channel(d.port).await;
    // (method, body, the field the refusal names).
    let order_only = |bytes: usize| {
        // A DriveCommand of nothing but empty `order` strings (field 4), inside `command`.
        let inner = [0x22, 0x00].repeat(bytes / 2 - 8);
        let mut cmd = vec![0x0a];
        prost::encoding::encode_varint(inner.len() as u64, &mut cmd);
        cmd.extend_from_slice(&inner);
        cmd
    };
    let cases: Vec<(&str, Vec<u8>, &str)> = vec![
        (
            "ValidateMoves",
            empty_elements((HEAVY_BYTES - 16) / 2),
            "commands",
        ),
        (
            "EvaluateTargets",
            // field 2 (targets): tag 0x12.
            [0x12, 0x00].repeat((HEAVY_BYTES - 16) / 2),
            "targets",
        ),
        (
            "UpdateObstacles",
            empty_elements((UPDATE_BYTES - 16) / 2),
            "ops",
        ),
        (
            "ValidateMove",
            order_only(LIGHT_BYTES - 16),
            "command.order",
        ),
    ];
    let mut calls = Vec::new();
    for (method, body, field) in &cases {
        for _ in 0..4 {
            let (ch, body) = (ch.clone(), body.clone());
            let (method, field) = (method.to_string(), field.to_string());
            calls.push(tokio::spawn(async move {
                let token = (method == "UpdateObstacles").then_some("t0ken");
                let r = raw_call_on(&ch, &method, body, token).await.map(|_| ());
                (method, field, r)
            }));
        }
    }
    let mut answers = Vec::new();
    for call in calls {
        answers.push(call.await.unwrap());
    }
    // Memory first: what decoding would have cost shows even when a code is wrong.
    let peak = peak_mib(pid);
    eprintln!("lists of empty elements: peak RSS {peak:.0} MiB");
    assert!(peak < PEAK_MIB, "peak RSS {peak:.0} MiB");
    for (method, field, r) in answers {
        let e = r.expect_err(&method);
        assert_eq!(e.code(), Code::InvalidArgument, "{method}: {e:?}");
        let named = e
            .metadata()
            .get(tasguard::api::status::FIELD_KEY)
            .map(|v| v.to_str().unwrap().to_string());
        assert_eq!(named.as_deref(), Some(field.as_str()), "{method}: {e:?}");
    }
    // Lists at their limits still decode and answer.
    let full = pb::EvaluateTargetsRequest {
        targets: vec![pb::Position::default(); tasguard::model::limits::BATCH],
        ..Default::default()
    };
    let r = raw_call_on(&ch, "EvaluateTargets", full.encode_to_vec(), None).await;
    assert!(
        !matches!(&r, Err(e) if e.metadata().get(tasguard::api::status::FIELD_KEY)
            .is_some_and(|f| f == "targets")),
        "{r:?}"
    );
}

fn sigterm(pid: u32) {
    // SAFETY: kill(2) on the child this test started.
    let rc = unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    assert_eq!(rc, 0);
}

/// Waits for the child to exit; `None` after `limit`.
fn exited_within(child: &mut std::process::Child, limit: Duration) -> Option<Duration> {
    let t0 = Instant::now();
    while t0.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return Some(t0.elapsed());
        }
        std::thread::sleep(Duration::from_millis(20)); // polling another process
    }
    None
}

/// A raw TCP connection that never speaks HTTP/2 held the exit after SIGTERM for over 40 s;
/// so would one that stops after half the preface, or an open `WatchEvents` stream (it never
/// ends by itself). Now open connections get `SHUTDOWN_GRACE` (3 s), then are dropped: the
/// stream ends and the daemon exits with 0. (Running heavy work is cancelled at SIGTERM by the
/// work pool's stop flag: `engine::work` tests; under load, the figures in the README.)
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn silent_connections_do_not_hold_the_exit() {
    use std::io::Write;
    let mut d = spawn(&[], &[]);
    serving(d.port).await;
    let _silent = std::net::TcpStream::connect(("127.0.0.1", d.port)).unwrap();
    let mut half = std::net::TcpStream::connect(("127.0.0.1", d.port)).unwrap();
    half.write_all(b"PRI * HTTP/2.0\r\n").unwrap();
    let mut watch = pb::guard_service_client::GuardServiceClient::new(channel(d.port).await)
        .watch_events(pb::WatchEventsRequest {})
        .await
        .unwrap()
        .into_inner();
    // The stream is open on the server: its first message (the status) has arrived.
    assert!(watch.message().await.unwrap().is_some());
    sigterm(d.child.id());
    let took = exited_within(&mut d.child, Duration::from_secs(20));
    assert!(took.is_some(), "still running 20 s after SIGTERM");
    eprintln!("exit {:.2} s after SIGTERM", took.unwrap().as_secs_f64());
    let status = d.child.wait().unwrap();
    assert!(status.success(), "{status:?}");
    // The stream ended with the daemon (cleanly or with the dropped connection).
    let end = tokio::time::timeout(Duration::from_secs(5), watch.message()).await;
    assert!(
        matches!(end, Ok(Ok(None)) | Ok(Err(_))),
        "the event stream is still open: {end:?}"
    );
}
