//! `tasguard loadtest`: drives a running daemon over gRPC with a realistic mix of requests and
//! reports throughput, latency percentiles and errors (JSON with `--json`).
//!
//! The mix is deterministic (seeded): validate = drive commands between poses spread over the
//! a4 × a2 plane on both scattering sides, mostly short moves (≤ 30°) with some full swings, so
//! the verdicts mix safe and contact; plan = PlanPath between such poses. Control software
//! asks from the pose the instrument is at, which is free, so before the run every validate and
//! plan request is sent once and those whose start pose collides are dropped;
//! evaluate = EvaluateTargets with 16 candidate targets each; update = add or remove a small
//! far-away probe obstacle, then wait until the rebuilt road map serves (the latency is the
//! time from the update call to the new map serving).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use serde_json::json;
use tonic::transport::{Channel, Endpoint};

use super::output::Failure;
use crate::api::pb::{self, guard_service_client::GuardServiceClient};
use crate::api::vocab::word_of;

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Rpc {
    Validate,
    Plan,
    Evaluate,
    Update,
}

#[derive(Args, Debug)]
pub struct LoadtestArgs {
    /// Daemon address, HOST:PORT.
    #[arg(long, default_value = "127.0.0.1:50051")]
    pub target: String,
    /// Which RPC to drive.
    #[arg(long, value_enum, default_value = "validate")]
    pub rpc: Rpc,
    /// Requests in flight at once (workers); `update` always runs one.
    #[arg(long, default_value_t = 8)]
    pub concurrency: usize,
    /// HTTP/2 connections shared by the workers (default: one per worker).
    #[arg(long)]
    pub connections: Option<usize>,
    /// Measured time, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Unmeasured warm-up before it, seconds.
    #[arg(long, default_value_t = 1.0)]
    pub warmup: f64,
    /// Offered load, calls/s over all workers (open loop: each worker sends on a fixed
    /// schedule, as ghz --rps or wrk2 do). Default: closed loop, as fast as answers come.
    #[arg(long)]
    pub rate: Option<f64>,
    /// Seed of the request mix.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Bearer token file (needed for `update` when the daemon has a token; else TASGUARD_TOKEN).
    #[arg(long)]
    pub token_file: Option<PathBuf>,
    /// Client runtime threads. The default, 1, leaves the other cores to the daemon when
    /// both run on one machine.
    #[arg(long, default_value_t = 1)]
    pub threads: usize,
    /// MonitorMotion streams to run beside the load (see `loadtest_monitor`); their
    /// per-sample figures are reported under `monitor`.
    #[arg(long, default_value_t = 0)]
    pub monitors: usize,
    /// Samples per second on each monitor stream.
    #[arg(long, default_value_t = 20.0)]
    pub monitor_rate: f64,
    /// Print one JSON object.
    #[arg(long)]
    pub json: bool,
    /// Also run this many hostile clients (worst-case requests, one connection each) for
    /// the whole run, unmeasured but tallied (see `src/cli/hostile.rs`).
    #[arg(long, default_value_t = 0)]
    pub hostile: usize,
    /// Also measure health checks (`""`) on their own connection.
    #[arg(long)]
    pub health: bool,
    /// Sample this process' resident memory (the daemon, on the same machine).
    #[arg(long)]
    pub daemon_pid: Option<u32>,
}

/// SplitMix64: a seeded, reproducible stream for the request mix.
struct Mix(u64);
impl Mix {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn pose(a2: f64, a4: f64) -> pb::Angles {
    pb::Angles {
        a2_deg: Some(a2),
        a4_deg: Some(a4),
        ..Default::default()
    }
}

/// A pose on a random side: a2 in 40..120°, |a4| in 20..150°.
fn random_pose(m: &mut Mix) -> (f64, f64) {
    let side = if m.next() < 0.5 { -1.0 } else { 1.0 };
    (m.range(40.0, 120.0), side * m.range(20.0, 150.0))
}

/// A request of the mix.
enum Req {
    Validate(pb::ValidateMoveRequest),
    Plan(pb::PlanPathRequest),
    Evaluate(pb::EvaluateTargetsRequest),
}

fn mix(rpc: Rpc, seed: u64, n: usize) -> Vec<Req> {
    let mut m = Mix(seed);
    (0..n)
        .map(|_| {
            let (a2, a4) = random_pose(&mut m);
            match rpc {
                Rpc::Validate => {
                    let target = if m.next() < 0.8 {
                        // Typical scan step or short reposition.
                        pose(
                            (a2 + m.range(-10.0, 10.0)).clamp(0.0, 180.0),
                            (a4 + m.range(-30.0, 30.0)).clamp(-180.0, 180.0),
                        )
                    } else {
                        let (b2, b4) = random_pose(&mut m);
                        pose(b2, b4)
                    };
                    Req::Validate(pb::ValidateMoveRequest {
                        command: Some(pb::DriveCommand {
                            start: Some(pose(a2, a4)),
                            target: Some(target),
                            ..Default::default()
                        }),
                    })
                }
                Rpc::Plan | Rpc::Update => {
                    let (b2, b4) = random_pose(&mut m);
                    let at = |p| {
                        Some(pb::Position {
                            kind: Some(pb::position::Kind::Angles(p)),
                        })
                    };
                    Req::Plan(pb::PlanPathRequest {
                        start: at(pose(a2, a4)),
                        goal: at(pose(b2, b4)),
                        ..Default::default()
                    })
                }
                Rpc::Evaluate => Req::Evaluate(pb::EvaluateTargetsRequest {
                    current: Some(pose(a2, a4)),
                    targets: (0..16)
                        .map(|_| {
                            let (b2, b4) = random_pose(&mut m);
                            pb::Position {
                                kind: Some(pb::position::Kind::Angles(pose(b2, b4))),
                            }
                        })
                        .collect(),
                    plan_paths: true,
                    ..Default::default()
                }),
            }
        })
        .collect()
}

/// What one worker saw.
#[derive(Default)]
struct Tally {
    latencies: Vec<Duration>,
    errors: BTreeMap<String, u64>,
    outcomes: BTreeMap<String, u64>,
}

impl Tally {
    fn merge(&mut self, o: Tally) {
        self.latencies.extend(o.latencies);
        for (k, v) in o.errors {
            *self.errors.entry(k).or_default() += v;
        }
        for (k, v) in o.outcomes {
            *self.outcomes.entry(k).or_default() += v;
        }
    }
}

pub(super) fn code(s: &tonic::Status) -> String {
    crate::server::metrics::code_name(s.code()).to_string()
}

/// One call; the outcome label on success.
async fn call(c: &mut GuardServiceClient<Channel>, r: &Req) -> Result<String, tonic::Status> {
    Ok(match r {
        Req::Validate(q) => {
            let v = c.validate_move(q.clone()).await?.into_inner();
            word_of::<pb::Outcome>(v.verdict.map_or(0, |v| v.outcome)).to_string()
        }
        Req::Plan(q) => {
            word_of::<pb::PlanOutcome>(c.plan_path(q.clone()).await?.into_inner().outcome)
                .to_string()
        }
        Req::Evaluate(q) => {
            let e = c.evaluate_targets(q.clone()).await?.into_inner();
            let n = e.evaluations.iter().filter(|e| e.reachable).count();
            format!("{n}_of_16_reachable")
        }
    })
}

/// One worker: calls back to back, or every `period` (open loop; a late call is sent at once,
/// and its latency is measured from when it was sent).
async fn worker(
    mut c: GuardServiceClient<Channel>,
    reqs: std::sync::Arc<Vec<Req>>,
    first: usize,
    period: Option<(Instant, Duration)>,
    measure_from: Instant,
    until: Instant,
) -> Tally {
    let mut t = Tally::default();
    let mut i = first;
    let mut tick = period.map(|(at, p)| {
        let mut iv = tokio::time::interval_at(at.into(), p);
        iv.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Burst);
        iv
    });
    loop {
        if let Some(iv) = tick.as_mut() {
            iv.tick().await;
        }
        let start = Instant::now();
        if start >= until {
            return t;
        }
        let r = call(&mut c, &reqs[i % reqs.len()]).await;
        i += 1;
        if start < measure_from {
            continue;
        }
        t.latencies.push(start.elapsed());
        match r {
            Ok(o) => *t.outcomes.entry(o).or_default() += 1,
            Err(s) => *t.errors.entry(code(&s)).or_default() += 1,
        }
    }
}

const PROBE: &str = "loadtest-probe";

/// Toggles the probe obstacle and waits for the map built from it to serve.
async fn update_worker(
    mut c: GuardServiceClient<Channel>,
    token: Option<String>,
    measure_from: Instant,
    until: Instant,
) -> Tally {
    let mut t = Tally::default();
    let with_token = |msg: pb::UpdateObstaclesRequest| {
        let mut r = tonic::Request::new(msg);
        if let Some(tok) = &token {
            if let Ok(v) = format!("Bearer {tok}").parse() {
                r.metadata_mut().insert("authorization", v);
            }
        }
        r
    };
    let present = |o: &pb::GetObstaclesResponse| o.obstacles.iter().any(|o| o.name == PROBE);
    let mut have = match c.get_obstacles(pb::GetObstaclesRequest {}).await {
        Ok(o) => present(o.get_ref()),
        Err(s) => {
            *t.errors.entry(code(&s)).or_default() += 1;
            return t;
        }
    };
    loop {
        let start = Instant::now();
        if start >= until {
            break;
        }
        let op = if have {
            pb::obstacle_op::Op::Remove(PROBE.into())
        } else {
            pb::obstacle_op::Op::Add(pb::Obstacle {
                name: PROBE.into(),
                padding_m: 0.0,
                shape: Some(pb::obstacle::Shape::Sphere(pb::Sphere {
                    center: Some(pb::Vec3 {
                        x_m: 40.0,
                        y_m: 40.0,
                        z_m: 0.5,
                    }),
                    radius_m: 0.05,
                })),
            })
        };
        let req = pb::UpdateObstaclesRequest {
            ops: vec![pb::ObstacleOp { op: Some(op) }],
            ..Default::default()
        };
        let version = match c.update_obstacles(with_token(req)).await {
            Ok(r) => r.into_inner().obstacles_version,
            Err(s) => {
                *t.errors.entry(code(&s)).or_default() += 1;
                tokio::time::sleep(Duration::from_millis(100)).await;
                continue;
            }
        };
        have = !have;
        // Poll until the map built from this version serves (10 s at most).
        let served = loop {
            match c.get_status(pb::GetStatusRequest {}).await {
                Ok(s) => {
                    let v = s.into_inner().versions.unwrap_or_default();
                    if v.roadmap_obstacles_version >= version {
                        break true;
                    }
                }
                Err(s) => *t.errors.entry(code(&s)).or_default() += 1,
            }
            if start.elapsed() > Duration::from_secs(10) {
                break false;
            }
            tokio::time::sleep(Duration::from_micros(500)).await;
        };
        if start < measure_from {
            continue;
        }
        if served {
            t.latencies.push(start.elapsed());
            *t.outcomes.entry("map_serving".into()).or_default() += 1;
        } else {
            *t.errors
                .entry("MAP_NOT_SERVING_AFTER_10_S".into())
                .or_default() += 1;
        }
    }
    if have {
        let req = pb::UpdateObstaclesRequest {
            ops: vec![pb::ObstacleOp {
                op: Some(pb::obstacle_op::Op::Remove(PROBE.into())),
            }],
            ..Default::default()
        };
        if let Err(s) = c.update_obstacles(with_token(req)).await {
            *t.errors.entry(code(&s)).or_default() += 1;
        }
    }
    t
}

/// The q-quantile (nearest rank) of sorted latencies, milliseconds.
fn quantile_ms(sorted: &[Duration], q: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    let rank = ((q * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len());
    sorted[rank - 1].as_secs_f64() * 1e3
}

pub fn run_loadtest(a: LoadtestArgs) -> Result<i32, Failure> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(Failure::input("duration", "must be > 0 seconds"));
    }
    if !(a.warmup.is_finite() && a.warmup >= 0.0) {
        return Err(Failure::input("warmup", "must be >= 0 seconds"));
    }
    if a.concurrency == 0 || a.concurrency > 4096 {
        return Err(Failure::input("concurrency", "must be 1..4096"));
    }
    let concurrency = if a.rpc == Rpc::Update {
        1
    } else {
        a.concurrency
    };
    let connections = a.connections.unwrap_or(concurrency).clamp(1, concurrency);
    let token = match &a.token_file {
        Some(f) => Some(
            std::fs::read_to_string(f)
                .map_err(|e| Failure::input("token_file", format!("{}: {e}", f.display())))?
                .trim()
                .to_string(),
        ),
        None => std::env::var("TASGUARD_TOKEN").ok(),
    };
    let uri = format!("http://{}", a.target);
    let endpoint = Endpoint::from_shared(uri)
        .map_err(|e| Failure::input("target", format!("'{}': {e}", a.target)))?
        .connect_timeout(Duration::from_secs(3))
        .timeout(Duration::from_secs(30));
    if let Some(r) = a.rate {
        if !(r.is_finite() && r > 0.0) {
            return Err(Failure::input("rate", "must be > 0 calls/s"));
        }
    }
    if a.monitors > 1024 || !(a.monitor_rate.is_finite() && a.monitor_rate > 0.0) {
        return Err(Failure::input(
            "monitors",
            "at most 1024 streams, --monitor-rate > 0 samples/s",
        ));
    }
    if a.threads == 0 || a.threads > 256 {
        return Err(Failure::input("threads", "must be 1..256"));
    }
    let rt = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(a.threads)
        .enable_all()
        .build()
        .map_err(|e| Failure::input("loadtest", e.to_string()))?;
    let (n_hostile, want_health, daemon_pid) = (a.hostile, a.health, a.daemon_pid);
    let (rpc, seed, warmup, duration, target, rate) = (
        a.rpc,
        a.seed,
        a.warmup,
        a.duration,
        a.target.clone(),
        a.rate,
    );
    let (monitors, monitor_rate) = (a.monitors, a.monitor_rate);
    let report = rt.block_on(async move {
        let mut channels = Vec::new();
        for _ in 0..connections {
            let ch = endpoint.connect().await.map_err(|e| {
                Failure::input(
                    "target",
                    format!("tasguard daemon unreachable at {target}: {e}"),
                )
            })?;
            channels.push(ch);
        }
        let mut reqs = mix(rpc, seed, 512);
        let generated = reqs.len();
        let mut c = GuardServiceClient::new(channels[0].clone());
        let mut keep = Vec::with_capacity(generated);
        for r in reqs.drain(..) {
            match call(&mut c, &r).await {
                Ok(o) if o == "start_in_collision" || o == "start_blocked" => {}
                _ => keep.push(r),
            }
        }
        if keep.is_empty() {
            return Err(Failure::input(
                "target",
                "every generated start pose collides on this instrument",
            ));
        }
        let dropped = generated - keep.len();
        let reqs = std::sync::Arc::new(keep);
        let t0 = Instant::now();
        let measure_from = t0 + Duration::from_secs_f64(warmup);
        let until = measure_from + Duration::from_secs_f64(duration);
        let mut tasks = Vec::new();
        for w in 0..concurrency {
            let c = GuardServiceClient::new(channels[w % connections].clone());
            tasks.push(if rpc == Rpc::Update {
                tokio::spawn(update_worker(c, token.clone(), measure_from, until))
            } else {
                // Workers share the offered rate, their schedules evenly interleaved.
                let period = rate.map(|r| {
                    let p = Duration::from_secs_f64(concurrency as f64 / r);
                    (t0 + p.mul_f64(w as f64 / concurrency as f64), p)
                });
                tokio::spawn(worker(c, reqs.clone(), w * 61, period, measure_from, until))
            });
        }
        let hostile_reqs = std::sync::Arc::new(super::hostile::requests());
        let mut hostile = Vec::new();
        for h in 0..n_hostile {
            let ch = endpoint
                .connect()
                .await
                .map_err(|e| Failure::input("target", e.to_string()))?;
            let c = GuardServiceClient::new(ch).max_encoding_message_size(8 << 20);
            hostile.push(tokio::spawn(super::hostile::worker(
                c,
                hostile_reqs.clone(),
                h,
                until,
            )));
        }
        let health = if want_health {
            let ch = endpoint
                .connect()
                .await
                .map_err(|e| Failure::input("target", e.to_string()))?;
            Some(tokio::spawn(super::hostile::health(
                ch,
                measure_from,
                until,
            )))
        } else {
            None
        };
        let rss = daemon_pid.map(|pid| tokio::spawn(super::hostile::rss_sampler(pid, until)));
        let watchers: Vec<_> = (0..monitors)
            .map(|k| {
                let start =
                    t0 + Duration::from_secs_f64(k as f64 / (monitors as f64 * monitor_rate));
                tokio::spawn(super::loadtest_monitor::monitor_worker(
                    channels[k % connections].clone(),
                    monitor_rate,
                    start,
                    measure_from,
                    until,
                ))
            })
            .collect();
        let mut watched = super::loadtest_monitor::MonitorTally::default();
        for w in watchers {
            watched.merge(
                w.await
                    .map_err(|e| Failure::input("loadtest", e.to_string()))?,
            );
        }
        let mut all = Tally::default();
        for t in tasks {
            all.merge(
                t.await
                    .map_err(|e| Failure::input("loadtest", e.to_string()))?,
            );
        }
        let measured = until.min(Instant::now()) - measure_from.min(until);
        let mut extra = serde_json::Map::new();
        if n_hostile > 0 {
            let mut by: BTreeMap<String, BTreeMap<String, u64>> = BTreeMap::new();
            for h in hostile {
                let t = h
                    .await
                    .map_err(|e| Failure::input("loadtest", e.to_string()))?;
                for (k, codes) in t.by_request {
                    for (c, n) in codes {
                        *by.entry(k.clone()).or_default().entry(c).or_default() += n;
                    }
                }
            }
            extra.insert(
                "hostile".into(),
                json!({"clients": n_hostile, "answers": by}),
            );
        }
        if let Some(h) = health {
            let (mut lat, errors) = h
                .await
                .map_err(|e| Failure::input("loadtest", e.to_string()))?;
            lat.sort_unstable();
            extra.insert(
                "health".into(),
                json!({
                    "calls": lat.len(),
                    "errors_by_code": errors,
                    "latency_ms": {"p50": quantile_ms(&lat, 0.5), "p99": quantile_ms(&lat, 0.99),
                                   "max": lat.last().map_or(0.0, |d| d.as_secs_f64() * 1e3)},
                }),
            );
        }
        if let (Some(r), Some(pid)) = (rss, daemon_pid) {
            let sampled = r
                .await
                .map_err(|e| Failure::input("loadtest", e.to_string()))?;
            let peak = super::hostile::rss_mib(pid).map(|(_, hwm)| hwm);
            extra.insert(
                "daemon_rss_mib".into(),
                json!({"max_sampled": sampled, "peak_vmhwm": peak}),
            );
        }
        Ok::<_, Failure>((
            all,
            measured.as_secs_f64(),
            generated,
            dropped,
            watched,
            extra,
        ))
    })?;
    let (mut tally, measured_s, generated, dropped, watched, extra) = report;
    let monitor_errors = watched.errors.len();
    tally.latencies.sort_unstable();
    let n = tally.latencies.len();
    let errors: u64 = tally.errors.values().sum();
    let mean_ms = if n == 0 {
        0.0
    } else {
        tally.latencies.iter().map(|d| d.as_secs_f64()).sum::<f64>() / n as f64 * 1e3
    };
    let l = &tally.latencies;
    let mut out = json!({
        "rpc": format!("{:?}", a.rpc).to_lowercase(),
        "target": a.target,
        "concurrency": concurrency,
        "connections": connections,
        "client_threads": a.threads,
        "offered_rate_per_s": a.rate,
        "mix": {"generated": generated, "dropped_start_in_collision": dropped, "seed": a.seed},
        "duration_s": measured_s,
        "warmup_s": a.warmup,
        "calls": n,
        "errors": errors,
        "errors_by_code": tally.errors,
        "outcomes": tally.outcomes,
        "throughput_per_s": if measured_s > 0.0 { n as f64 / measured_s } else { 0.0 },
        "latency_ms": {
            "p50": quantile_ms(l, 0.50),
            "p90": quantile_ms(l, 0.90),
            "p99": quantile_ms(l, 0.99),
            "max": l.last().map_or(0.0, |d| d.as_secs_f64() * 1e3),
            "mean": mean_ms,
        },
    });
    if monitors > 0 {
        out["monitor"] = super::loadtest_monitor::report(watched, monitors, monitor_rate);
    }
    if let Some(o) = out.as_object_mut() {
        o.extend(extra);
    }
    if a.json {
        println!("{out}");
    } else {
        println!(
            "{} x{}: {} calls in {:.1} s = {:.0}/s, errors {}, latency ms p50 {:.3} p90 {:.3} p99 {:.3} max {:.3}",
            out["rpc"].as_str().unwrap_or(""),
            concurrency,
            n,
            measured_s,
            out["throughput_per_s"].as_f64().unwrap_or(0.0),
            errors,
            out["latency_ms"]["p50"].as_f64().unwrap_or(0.0),
            out["latency_ms"]["p90"].as_f64().unwrap_or(0.0),
            out["latency_ms"]["p99"].as_f64().unwrap_or(0.0),
            out["latency_ms"]["max"].as_f64().unwrap_or(0.0),
        );
    }
    if monitors > 0 && !a.json {
        let m = &out["monitor"];
        println!(
            "monitor x{monitors} at {monitor_rate} Hz: {} samples, {} STOP, errors {}, server ms p50 {:.3} p99 {:.3} max {:.3}",
            m["samples"],
            m["stops"],
            monitor_errors,
            m["server_ms"]["p50"].as_f64().unwrap_or(0.0),
            m["server_ms"]["p99"].as_f64().unwrap_or(0.0),
            m["server_ms"]["max"].as_f64().unwrap_or(0.0),
        );
    }
    Ok(if errors == 0 && n > 0 && monitor_errors == 0 {
        0
    } else {
        1
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_are_nearest_rank() {
        let l: Vec<Duration> = (1..=100).map(Duration::from_millis).collect();
        assert_eq!(quantile_ms(&l, 0.5), 50.0);
        assert_eq!(quantile_ms(&l, 0.99), 99.0);
        assert_eq!(quantile_ms(&l, 1.0), 100.0);
        assert_eq!(quantile_ms(&[], 0.5), 0.0);
    }

    #[test]
    fn mix_is_reproducible_and_in_limits() {
        let a = mix(Rpc::Validate, 7, 200);
        let b = mix(Rpc::Validate, 7, 200);
        for (x, y) in a.iter().zip(&b) {
            let (Req::Validate(x), Req::Validate(y)) = (x, y) else {
                panic!("validate mix")
            };
            assert_eq!(x, y);
            let t = x.command.as_ref().unwrap().target.as_ref().unwrap();
            assert!((0.0..=180.0).contains(&t.a2_deg.unwrap()));
            assert!((-180.0..=180.0).contains(&t.a4_deg.unwrap()));
        }
    }
}
