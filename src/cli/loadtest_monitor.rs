//! `tasguard loadtest --monitors N`: N MonitorMotion streams at a fixed sample rate beside the
//! chosen RPC load. Each stream watches a validated a4 move on the default instrument's free
//! side (a4 −60 → −20 at 1 deg/s, a2 at 90); every answer's `server_time_s` is the
//! daemon's own time for that sample, so the server-side quantiles are exact, not bucketed.

use std::time::{Duration, Instant};

use serde_json::{json, Value};
use tokio_stream::StreamExt;
use tonic::transport::Channel;

use crate::api::pb::{self, guard_service_client::GuardServiceClient};

/// What one stream saw in the measured window.
#[derive(Default, Debug)]
pub struct MonitorTally {
    pub server_s: Vec<f64>,
    pub client: Vec<Duration>,
    pub stops: u64,
    pub errors: Vec<String>,
}

impl MonitorTally {
    pub fn merge(&mut self, o: MonitorTally) {
        self.server_s.extend(o.server_s);
        self.client.extend(o.client);
        self.stops += o.stops;
        self.errors.extend(o.errors);
    }
}

fn angles(a4: f64) -> pb::Angles {
    pb::Angles {
        a1_deg: Some(45.0),
        a2_deg: Some(90.0),
        a3_deg: Some(-30.0),
        a4_deg: Some(a4),
        a5_deg: Some(45.0),
        a6_deg: Some(90.0),
    }
}

/// One stream: the command first, then a sample every `1/rate_hz` s from `start_at`.
pub async fn monitor_worker(
    ch: Channel,
    rate_hz: f64,
    start_at: Instant,
    measure_from: Instant,
    until: Instant,
) -> MonitorTally {
    let mut t = MonitorTally::default();
    let (tx, rx) = tokio::sync::mpsc::channel(4);
    let command = pb::DriveCommand {
        start: Some(angles(-60.0)),
        target: Some(pb::Angles {
            a4_deg: Some(-20.0),
            ..Default::default()
        }),
        ignore_acceleration: true,
        ..Default::default()
    };
    let start = pb::MonitorMotionRequest {
        kind: Some(pb::monitor_motion_request::Kind::Start(pb::MonitorStart {
            command: Some(command),
            versions: None,
            start_t_s: Some(0.0),
        })),
    };
    if tx.send(start).await.is_err() {
        return t;
    }
    let mut client = GuardServiceClient::new(ch);
    let mut inbound = match client
        .monitor_motion(tokio_stream::wrappers::ReceiverStream::new(rx))
        .await
    {
        Ok(r) => r.into_inner(),
        Err(e) => {
            t.errors.push(format!("{:?}", e.code()));
            return t;
        }
    };
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let mut iv = tokio::time::interval_at(start_at.into(), period);
    iv.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    loop {
        iv.tick().await;
        let sent = Instant::now();
        if sent >= until {
            return t;
        }
        // The move as commanded: a4 at 1 deg/s (the default instrument's speed).
        let ts = (sent - start_at).as_secs_f64();
        let a4 = (-60.0 + ts).min(-20.0);
        let sample = pb::MonitorMotionRequest {
            kind: Some(pb::monitor_motion_request::Kind::Sample(pb::MotionSample {
                t_s: ts,
                angles: Some(angles(a4)),
                velocities_deg_per_s: None,
                moving_axes: vec!["a4".into()],
            })),
        };
        if tx.send(sample).await.is_err() {
            t.errors.push("stream closed".into());
            return t;
        }
        match inbound.next().await {
            Some(Ok(r)) if sent >= measure_from => {
                t.client.push(sent.elapsed());
                t.server_s.push(r.server_time_s);
                t.stops += (r.advice == pb::Advice::Stop as i32) as u64;
            }
            Some(Ok(_)) => {}
            Some(Err(e)) => {
                t.errors.push(format!("{:?}", e.code()));
                return t;
            }
            None => {
                t.errors.push("stream ended".into());
                return t;
            }
        }
    }
}

fn q(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return 0.0;
    }
    sorted[((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1]
}

/// The report's `monitor` object.
pub fn report(mut t: MonitorTally, streams: usize, rate_hz: f64) -> Value {
    t.server_s.sort_unstable_by(f64::total_cmp);
    let mut client: Vec<f64> = t.client.iter().map(|d| d.as_secs_f64()).collect();
    client.sort_unstable_by(f64::total_cmp);
    let ms = |v: &[f64], p: f64| q(v, p) * 1e3;
    json!({
        "streams": streams,
        "rate_hz": rate_hz,
        "samples": t.server_s.len(),
        "stops": t.stops,
        "errors": t.errors,
        "server_ms": {"p50": ms(&t.server_s, 0.5), "p99": ms(&t.server_s, 0.99),
                      "max": ms(&t.server_s, 1.0)},
        "client_ms": {"p50": ms(&client, 0.5), "p99": ms(&client, 0.99), "max": ms(&client, 1.0)},
    })
}
