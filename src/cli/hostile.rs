//! `tasguard loadtest --hostile N`: N more clients send worst-case requests for the whole run
//! while the measured workers run their mix, plus a health probe (`--health`), and the
//! daemon's resident memory is sampled (`--daemon-pid`). The figures of issue 12.
//!
//! Worst cases, round robin per client: a ValidateMove at the slowest speed allowed with the
//! fastest axes (ratio 1e6) over full swings; a maximal ValidateMoves (10,000 full swings);
//! a PlanPath across the plane with wide berths; an EvaluateTargets of 2,000 far targets with
//! paths planned; and the attack's extreme speeds (refused at once). Each call carries a 10 s
//! deadline, as control software would.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use tonic::transport::Channel;

use crate::api::pb::{self, guard_service_client::GuardServiceClient};

fn angles(a2: f64, a4: f64) -> pb::Angles {
    pb::Angles {
        a2_deg: Some(a2),
        a4_deg: Some(a4),
        ..Default::default()
    }
}

fn swing(i: usize) -> pb::DriveCommand {
    let s = if i.is_multiple_of(2) { 1.0 } else { -1.0 };
    pb::DriveCommand {
        start: Some(angles(100.0, s * 140.0)),
        target: Some(angles(30.0 + (i % 7) as f64, -s * 140.0)),
        ..Default::default()
    }
}

/// The worst-case requests, by name.
pub enum Hostile {
    Validate(pb::ValidateMoveRequest),
    Batch(pb::ValidateMovesRequest),
    Plan(pb::PlanPathRequest),
    Evaluate(pb::EvaluateTargetsRequest),
}

pub fn requests() -> Vec<(&'static str, Hostile)> {
    let mut slow = swing(0);
    slow.speeds_deg_per_s = Some(pb::Angles {
        a2_deg: Some(1e-3),
        a4_deg: Some(1e3),
        a6_deg: Some(1e3),
        ..Default::default()
    });
    let mut extreme = swing(1);
    extreme.speeds_deg_per_s = Some(pb::Angles {
        a2_deg: Some(1e-300),
        ..Default::default()
    });
    let at = |a: pb::Angles| {
        Some(pb::Position {
            kind: Some(pb::position::Kind::Angles(a)),
        })
    };
    vec![
        (
            "slowest_speed_full_swing",
            Hostile::Validate(pb::ValidateMoveRequest {
                command: Some(slow),
            }),
        ),
        (
            "batch_10000_swings",
            Hostile::Batch(pb::ValidateMovesRequest {
                commands: (0..10_000).map(swing).collect(),
            }),
        ),
        (
            "plan_across_clearance",
            Hostile::Plan(pb::PlanPathRequest {
                start: at(angles(100.0, -140.0)),
                goal: at(angles(40.0, 140.0)),
                strategy: pb::Strategy::Clearance as i32,
                mode: pb::MotionMode::Sequential as i32,
                order: vec!["a2".into(), "a4".into()],
                ..Default::default()
            }),
        ),
        (
            "evaluate_2000_far_targets",
            Hostile::Evaluate(pb::EvaluateTargetsRequest {
                current: Some(angles(100.0, -140.0)),
                targets: (0..2000)
                    .map(|i| pb::Position {
                        kind: Some(pb::position::Kind::Angles(angles(
                            40.0 + (i % 60) as f64,
                            140.0 - (i % 40) as f64,
                        ))),
                    })
                    .collect(),
                plan_paths: true,
                ..Default::default()
            }),
        ),
        (
            "extreme_speed_1e-300",
            Hostile::Validate(pb::ValidateMoveRequest {
                command: Some(extreme),
            }),
        ),
    ]
}

fn deadline<T>(msg: T) -> tonic::Request<T> {
    let mut r = tonic::Request::new(msg);
    r.set_timeout(Duration::from_secs(10));
    r
}

/// What the hostile clients got: answers by request and code.
#[derive(Default)]
pub struct HostileTally {
    pub by_request: BTreeMap<String, BTreeMap<String, u64>>,
}

/// One hostile client: worst cases back to back until `until`.
pub async fn worker(
    mut c: GuardServiceClient<Channel>,
    reqs: std::sync::Arc<Vec<(&'static str, Hostile)>>,
    first: usize,
    until: Instant,
) -> HostileTally {
    let mut t = HostileTally::default();
    let mut i = first;
    while Instant::now() < until {
        let (name, r) = &reqs[i % reqs.len()];
        i += 1;
        let code = match r {
            Hostile::Validate(q) => c.validate_move(deadline(q.clone())).await.map(|_| ()),
            Hostile::Batch(q) => c.validate_moves(deadline(q.clone())).await.map(|_| ()),
            Hostile::Plan(q) => c.plan_path(deadline(q.clone())).await.map(|_| ()),
            Hostile::Evaluate(q) => c.evaluate_targets(deadline(q.clone())).await.map(|_| ()),
        }
        .map_or_else(|s| super::loadtest::code(&s), |_| "OK".into());
        *t.by_request
            .entry(name.to_string())
            .or_default()
            .entry(code)
            .or_default() += 1;
    }
    t
}

/// Health checks (`""`) back to back until `until`: latencies and failures.
pub async fn health(
    ch: Channel,
    measure_from: Instant,
    until: Instant,
) -> (Vec<Duration>, BTreeMap<String, u64>) {
    let mut h = tonic_health::pb::health_client::HealthClient::new(ch);
    let (mut lat, mut errors) = (Vec::new(), BTreeMap::new());
    loop {
        let start = Instant::now();
        if start >= until {
            return (lat, errors);
        }
        let mut r = tonic::Request::new(tonic_health::pb::HealthCheckRequest {
            service: String::new(),
        });
        r.set_timeout(Duration::from_secs(1));
        let res = h.check(r).await;
        if start >= measure_from {
            lat.push(start.elapsed());
            if let Err(s) = res {
                *errors.entry(super::loadtest::code(&s)).or_default() += 1;
            }
        }
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
}

/// Resident and peak resident memory of a process, MiB (`/proc/PID/status`).
pub fn rss_mib(pid: u32) -> Option<(f64, f64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kb = |key: &str| -> Option<f64> {
        let line = s.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace().nth(1)?.parse::<f64>().ok()
    };
    Some((kb("VmRSS:")? / 1024.0, kb("VmHWM:")? / 1024.0))
}

/// Samples the RSS every 100 ms until `until`; the largest sample, MiB.
pub async fn rss_sampler(pid: u32, until: Instant) -> f64 {
    let mut max: f64 = 0.0;
    while Instant::now() < until {
        if let Some((rss, _)) = rss_mib(pid) {
            max = max.max(rss);
        }
        tokio::time::sleep(Duration::from_millis(100)).await;
    }
    max
}
