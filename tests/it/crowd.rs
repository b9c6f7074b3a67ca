//! A silent crowd cannot lock the door (issue 23): 1,100 connections that never make a
//! request (silent TCP, a bare HTTP/2 preface, HTTP/1.1 headers dripped one byte per 2 s),
//! from five peer addresses, are held (reopened as the daemon closes them) for 30 s against
//! the real server with its default limits, while a new client connects every second and
//! gets a ValidateMove answer within 2 s every time. And one peer holds at most its share.
//!
//! `TASGUARD_CROWD_SECS` shortens the hold (default 30, the figure).

use std::net::SocketAddr;
use std::time::{Duration, Instant};

use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tasguard::server::conns;
use tokio::net::{TcpSocket, TcpStream};

use crate::door::Daemon;

async fn start(limits: conns::Limits) -> Daemon {
    crate::door::start_with(tasguard::server::RunOptions {
        limits: Some(limits),
        ..Default::default()
    })
    .await
}

/// Lets this process hold a few thousand sockets (both ends of the crowd).
fn more_files() {
    let mut l = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit/setrlimit with a valid pointer to a local rlimit.
    unsafe {
        libc::getrlimit(libc::RLIMIT_NOFILE, &mut l);
        l.rlim_cur = l.rlim_max.min(8192);
        libc::setrlimit(libc::RLIMIT_NOFILE, &l);
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Silent,
    Preface,
    SlowHeader,
}

const PREFACE: &[u8] = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
const HEADER: &[u8] =
    b"POST /tasguard.v1.GuardService/ValidateMove HTTP/1.1\r\nHost: 127.0.0.1\r\nContent-Type: application/grpc-web+proto\r\n\r\n";

struct Attacker {
    kind: Kind,
    stream: Option<TcpStream>,
    sent: usize,
}

async fn open_from(from: &str, to: SocketAddr) -> Option<TcpStream> {
    let s = TcpSocket::new_v4().ok()?;
    s.bind(format!("{from}:0").parse().unwrap()).ok()?;
    tokio::time::timeout(Duration::from_secs(1), s.connect(to))
        .await
        .ok()?
        .ok()
}

/// True while the connection is open (a read would block).
fn is_open(s: &TcpStream) -> bool {
    let mut b = [0u8; 256];
    loop {
        match s.try_read(&mut b) {
            Ok(0) => return false,
            Ok(_) => continue, // the daemon's SETTINGS after a preface
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return true,
            Err(_) => return false,
        }
    }
}

/// Holds `n` crowd connections to `to` until `until`; returns how many were (re)opened.
async fn crowd(to: SocketAddr, n: usize, until: Instant) -> usize {
    let peers = [
        "127.0.0.2",
        "127.0.0.3",
        "127.0.0.4",
        "127.0.0.5",
        "127.0.0.6",
    ];
    let kinds = [Kind::Silent, Kind::Preface, Kind::SlowHeader];
    let mut all: Vec<Attacker> = (0..n)
        .map(|i| Attacker {
            kind: kinds[i % 3],
            stream: None,
            sent: 0,
        })
        .collect();
    let mut opened = 0;
    let mut drip = Instant::now();
    while Instant::now() < until {
        let dripping = drip.elapsed() >= Duration::from_secs(2);
        if dripping {
            drip = Instant::now();
        }
        for (i, a) in all.iter_mut().enumerate() {
            if a.stream.as_ref().is_some_and(|s| !is_open(s)) {
                a.stream = None;
            }
            if a.stream.is_none() {
                a.stream = open_from(peers[i % peers.len()], to).await;
                a.sent = 0;
                opened += 1;
                if let (Some(s), Kind::Preface) = (&a.stream, a.kind) {
                    let _ = s.try_write(PREFACE);
                }
            } else if dripping && a.kind == Kind::SlowHeader && a.sent < HEADER.len() - 1 {
                if let Some(s) = &a.stream {
                    if s.try_write(&HEADER[a.sent..a.sent + 1]).is_ok() {
                        a.sent += 1;
                    }
                }
            }
        }
        tokio::time::sleep(Duration::from_millis(200)).await;
    }
    opened
}

fn crowd_secs() -> u64 {
    std::env::var("TASGUARD_CROWD_SECS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(30)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_silent_crowd_does_not_lock_out_a_new_client() {
    more_files();
    let d = start(conns::Limits::default()).await;
    let secs = crowd_secs();
    let until = Instant::now() + Duration::from_secs(secs);
    let attack = tokio::spawn(crowd(d.addr, 1100, until));
    // Let the crowd fill the table first.
    tokio::time::sleep(Duration::from_secs(3)).await;
    let mut worst = Duration::ZERO;
    let mut tries = 0;
    while Instant::now() + Duration::from_secs(1) < until {
        let t0 = Instant::now();
        let answer = tokio::time::timeout(Duration::from_secs(2), async {
            let mut c = GuardServiceClient::connect(format!("http://{}", d.addr))
                .await
                .map_err(|e| e.to_string())?;
            c.validate_move(pb::ValidateMoveRequest {
                command: Some(pb::DriveCommand {
                    start: Some(pb::Angles {
                        a2_deg: Some(90.0),
                        a4_deg: Some(-90.0),
                        ..Default::default()
                    }),
                    target: Some(pb::Angles {
                        a2_deg: Some(60.0),
                        a4_deg: Some(-60.0),
                        ..Default::default()
                    }),
                    ..Default::default()
                }),
            })
            .await
            .map_err(|e| e.to_string())
        })
        .await;
        let took = t0.elapsed();
        let r = answer.unwrap_or_else(|_| panic!("try {tries}: no answer within 2 s"));
        let r = r.unwrap_or_else(|e| panic!("try {tries}: {e}"));
        assert!(r.into_inner().verdict.unwrap().safe);
        worst = worst.max(took);
        tries += 1;
        tokio::time::sleep(Duration::from_secs(1).saturating_sub(took)).await;
    }
    let opened = attack.await.unwrap();
    assert!(
        tries >= (secs as usize).saturating_sub(5).max(1),
        "{tries} tries"
    );
    assert!(opened >= 1100, "the crowd was held: {opened} opened");
    eprintln!("crowd: {opened} connections opened over {secs} s, {tries} tries, worst {worst:?}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn one_peer_holds_at_most_its_share() {
    more_files();
    let limits = conns::Limits::default();
    let d = start(limits).await;
    let mut held = Vec::new();
    for _ in 0..limits.per_peer + 40 {
        held.push(open_from("127.0.0.9", d.addr).await.expect("connect"));
    }
    // Another peer is not affected by the first one's share.
    let other = open_from("127.0.0.10", d.addr).await.unwrap();
    tokio::time::sleep(Duration::from_millis(500)).await;
    let open: Vec<bool> = held.iter().map(is_open).collect();
    assert_eq!(open.iter().filter(|o| **o).count(), limits.per_peer);
    assert!(
        open[..40].iter().all(|o| !o),
        "the peer's oldest went first"
    );
    assert!(is_open(&other));
}
