//! MonitorMotion end to end: the real server on 127.0.0.1:0, a bidirectional stream, the
//! default instrument (a4 −90 → −175 swings the sample arm into the shielding).

use std::sync::Arc;
use std::time::Duration;

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tasguard::engine::Guard;
use tokio::sync::mpsc;
use tokio_stream::wrappers::ReceiverStream;
use tokio_stream::StreamExt;
use tonic::transport::Channel;
use tonic::Code;

struct Daemon {
    client: GuardServiceClient<Channel>,
    _guard: Arc<Guard>,
    _dir: tempfile::TempDir,
    _stop: tokio::sync::oneshot::Sender<()>,
}

async fn start() -> Daemon {
    let dir = tempfile::tempdir().unwrap();
    let guard = crate::common::open_guard(dir.path(), crate::common::coarse_default());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(tasguard::server::serve(
        listener,
        guard.clone(),
        Auth::new(None),
        None,
        async {
            let _ = rx.await;
        },
    ));
    let client = GuardServiceClient::connect(format!("http://{addr}"))
        .await
        .unwrap();
    Daemon {
        client,
        _guard: guard,
        _dir: dir,
        _stop: tx,
    }
}

/// An open stream: send requests, read answers.
struct Stream {
    tx: mpsc::Sender<pb::MonitorMotionRequest>,
    rx: tonic::Streaming<pb::MonitorMotionResponse>,
}

async fn open(d: &mut Daemon) -> Stream {
    let (tx, rx) = mpsc::channel(64);
    let rx = d
        .client
        .monitor_motion(ReceiverStream::new(rx))
        .await
        .unwrap()
        .into_inner();
    Stream { tx, rx }
}

fn sample(t: f64, a4: f64, moving: &[&str]) -> pb::MonitorMotionRequest {
    pb::MonitorMotionRequest {
        kind: Some(pb::monitor_motion_request::Kind::Sample(pb::MotionSample {
            t_s: t,
            angles: Some(pb::Angles {
                a1_deg: Some(45.0),
                a2_deg: Some(90.0),
                a3_deg: Some(a4 / 2.0),
                a4_deg: Some(a4),
                a5_deg: Some(45.0),
                a6_deg: Some(90.0),
            }),
            velocities_deg_per_s: None,
            moving_axes: moving.iter().map(|s| s.to_string()).collect(),
        })),
    }
}

impl Stream {
    async fn send(&self, r: pb::MonitorMotionRequest) {
        self.tx.send(r).await.unwrap();
    }

    async fn next(&mut self) -> Result<pb::MonitorMotionResponse, tonic::Status> {
        tokio::time::timeout(Duration::from_secs(30), self.rx.next())
            .await
            .expect("an answer within 30 s")
            .expect("stream open")
    }
}

#[tokio::test]
async fn arm_swinging_into_the_shielding_gets_stop_before_contact() {
    let mut d = start().await;
    let mut s = open(&mut d).await;
    // a4 (and a3 = a4/2) turn towards −175 at 1 deg/s; samples at 20 Hz, velocities estimated.
    let mut stop = None;
    for k in 0..1800 {
        let t = k as f64 * 0.05;
        let a4 = -120.0 - t;
        s.send(sample(t, a4, &["a3", "a4"])).await;
        let a = s.next().await.unwrap();
        assert_eq!(a.t_s, t);
        assert!(a
            .versions
            .as_ref()
            .is_some_and(|v| !v.obstacles_etag.is_empty()));
        if a.advice == pb::Advice::Stop as i32 {
            stop = Some((a4, a));
            break;
        }
        assert_eq!(a.advice, pb::Advice::Continue as i32, "{}", a.reason);
        assert!(a.clearance_m > 0.0);
    }
    let (a4, a) = stop.expect("STOP before a4 reaches the shielding");
    assert_eq!(a.cause, pb::StopCause::ContactAhead as i32, "{}", a.reason);
    assert_eq!(a.stop_axes, vec!["a3".to_string(), "a4".to_string()]);
    assert!(a.time_to_contact_s.is_some_and(|t| t > 0.0), "{a:?}");
    assert!(!a.contact_bodies.is_empty());
    assert!(a.reason.contains("stop a3, a4"), "{}", a.reason);
    assert!(a.server_time_s > 0.0 && a.server_time_s < 1.0);
    assert!(a4 > -175.0, "stopped at a4 = {a4}");
}

#[tokio::test]
async fn bad_samples_end_the_stream_naming_the_field() {
    let mut d = start().await;
    let cases: Vec<(pb::MonitorMotionRequest, &str)> = vec![
        (
            {
                let mut r = sample(0.0, -100.0, &[]);
                if let Some(pb::monitor_motion_request::Kind::Sample(x)) = r.kind.as_mut() {
                    x.angles.as_mut().unwrap().a4_deg = Some(f64::NAN);
                }
                r
            },
            "sample.angles.a4_deg",
        ),
        (sample(0.0, -100.0, &["a4", "a9"]), "sample.moving_axes[1]"),
        (
            {
                let mut r = sample(0.0, -100.0, &["a4"]);
                if let Some(pb::monitor_motion_request::Kind::Sample(x)) = r.kind.as_mut() {
                    x.velocities_deg_per_s = Some(pb::Angles {
                        a4_deg: Some(f64::INFINITY),
                        ..Default::default()
                    });
                }
                r
            },
            "sample.velocities_deg_per_s.a4_deg",
        ),
    ];
    for (req, field) in cases {
        let mut s = open(&mut d).await;
        s.send(req).await;
        let e = s.next().await.unwrap_err();
        assert_eq!(e.code(), Code::InvalidArgument, "{e:?}");
        assert!(e.message().starts_with(field), "{field}: {}", e.message());
    }
    // Time running backwards, after a good sample.
    let mut s = open(&mut d).await;
    s.send(sample(1.0, -100.0, &[])).await;
    assert!(s.next().await.is_ok());
    s.send(sample(0.5, -100.0, &[])).await;
    let e = s.next().await.unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().starts_with("sample.t_s"), "{}", e.message());
    assert!(e.message().contains("backwards"), "{}", e.message());
}

#[tokio::test]
async fn silent_stream_gets_stop_while_axes_move() {
    let mut d = start().await;
    let mut s = open(&mut d).await;
    s.send(sample(0.0, -100.0, &["a4"])).await;
    s.next().await.unwrap();
    s.send(sample(0.05, -100.05, &["a4"])).await;
    let a = s.next().await.unwrap();
    assert_eq!(a.advice, pb::Advice::Continue as i32, "{}", a.reason);
    // No more samples: the daemon answers STOP on its own after the silence timeout.
    let a = s.next().await.unwrap();
    assert_eq!(a.advice, pb::Advice::Stop as i32);
    assert_eq!(a.cause, pb::StopCause::Silence as i32);
    // a3 (= a4/2 in these samples) moved too, though not reported moving.
    assert_eq!(a.stop_axes, vec!["a3".to_string(), "a4".to_string()]);
    assert!(a.t_s >= 0.05 + 0.25, "{}", a.t_s);
}

#[tokio::test]
async fn command_first_then_samples_report_the_deviation() {
    let mut d = start().await;
    let mut s = open(&mut d).await;
    let cmd = pb::DriveCommand {
        start: Some(pb::Angles {
            a2_deg: Some(90.0),
            a4_deg: Some(-100.0),
            ..Default::default()
        }),
        target: Some(pb::Angles {
            a4_deg: Some(-110.0),
            ..Default::default()
        }),
        ..Default::default()
    };
    s.send(pb::MonitorMotionRequest {
        kind: Some(pb::monitor_motion_request::Kind::Start(pb::MonitorStart {
            command: Some(cmd),
            versions: Some(pb::Versions {
                obstacles_etag: "an-old-etag".into(),
                ..Default::default()
            }),
            start_t_s: Some(10.0),
        })),
    })
    .await;
    // At 10.0 s the move starts; the sample reports a4 2° behind its start.
    let mut r = sample(10.0, -98.0, &["a4"]);
    if let Some(pb::monitor_motion_request::Kind::Sample(x)) = r.kind.as_mut() {
        x.angles.as_mut().unwrap().a3_deg = Some(-50.0);
    }
    s.send(r).await;
    let a = s.next().await.unwrap();
    let dev = a.deviation_deg.expect("deviation with a command");
    assert!((dev.a4_deg.unwrap() - 2.0).abs() < 1e-9, "{dev:?}");
    assert!(
        a.warnings.iter().any(|w| w.contains("obstacles changed")),
        "{:?}",
        a.warnings
    );
    assert!(
        a.warnings
            .iter()
            .any(|w| w.contains("off the validated trajectory")),
        "{:?}",
        a.warnings
    );
    // A second MonitorStart is refused.
    s.send(pb::MonitorMotionRequest {
        kind: Some(pb::monitor_motion_request::Kind::Start(
            pb::MonitorStart::default(),
        )),
    })
    .await;
    let e = s.next().await.unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().starts_with("start:"), "{}", e.message());
}
