//! Bounded work and the contract at the gRPC edge (issue 12): the attack's requests, sent to
//! the real server on 127.0.0.1:0, answer at once with the right code and the field the user
//! sent; the guard stays responsive. Hangs are caught by a 60 s timeout (a hang detector:
//! each call takes milliseconds).

use std::net::SocketAddr;
use std::sync::Arc;
use std::time::Duration;

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tasguard::engine::Guard;
use tonic::transport::Channel;
use tonic::Code;

struct Daemon {
    addr: SocketAddr,
    _guard: Arc<Guard>,
    _dir: tempfile::TempDir,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
    }
}

async fn start() -> Daemon {
    let dir = tempfile::tempdir().unwrap();
    let guard = crate::common::small_default_guard(dir.path());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(tasguard::server::serve(
        listener,
        guard.clone(),
        Auth::new(Some("t0ken".into())),
        None,
        async {
            let _ = rx.await;
        },
    ));
    let g = guard.clone();
    tokio::task::spawn_blocking(move || g.wait_for_map(0, Duration::from_secs(120)).expect("map"))
        .await
        .unwrap();
    Daemon {
        addr,
        _guard: guard,
        _dir: dir,
        stop: Some(tx),
    }
}

async fn client(d: &Daemon) -> GuardServiceClient<Channel> {
    GuardServiceClient::connect(format!("http://{}", d.addr))
        .await
        .unwrap()
        .max_encoding_message_size(64 << 20)
}

/// Fails when `f` has not answered within 60 s.
async fn soon<T>(what: &str, f: impl std::future::Future<Output = T>) -> T {
    tokio::time::timeout(Duration::from_secs(60), f)
        .await
        .unwrap_or_else(|_| panic!("{what}: no answer within 60 s"))
}

fn field(s: &tonic::Status) -> String {
    s.metadata()
        .get(tasguard::api::status::FIELD_KEY)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default()
}

fn angles(a: &[(usize, f64)]) -> pb::Angles {
    let mut v = [None; 6];
    for (i, x) in a {
        v[*i - 1] = Some(*x);
    }
    pb::Angles {
        a1_deg: v[0],
        a2_deg: v[1],
        a3_deg: v[2],
        a4_deg: v[3],
        a5_deg: v[4],
        a6_deg: v[5],
    }
}

/// The attack's move: start (a2, a4, a6) = (90, -90, 90), target (a2, a4) = (60, -60).
fn attack(speeds: &[(usize, f64)]) -> pb::DriveCommand {
    pb::DriveCommand {
        start: Some(angles(&[(2, 90.0), (4, -90.0), (6, 90.0)])),
        target: Some(angles(&[(2, 60.0), (4, -60.0)])),
        speeds_deg_per_s: (!speeds.is_empty()).then(|| angles(speeds)),
        ..Default::default()
    }
}

fn validate(c: pb::DriveCommand) -> pb::ValidateMoveRequest {
    pb::ValidateMoveRequest { command: Some(c) }
}

/// Defect 1: a2 = 1e-300 deg/s never returned and stalled the guard; two calls with
/// a6 = 1e16 too; a4 = 5e-324 gave SAFE with duration inf. Now OUT_OF_RANGE naming the
/// speed, and the guard answers everybody else meanwhile.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn extreme_speeds_answer_out_of_range_and_the_guard_stays_up() {
    let d = start().await;
    let mut c = client(&d).await;
    for (axis, v) in [(2, 1e-300), (4, 5e-324), (6, 1e16), (2, 5e-7)] {
        let e = soon(
            "ValidateMove",
            c.validate_move(validate(attack(&[(axis, v)]))),
        )
        .await
        .unwrap_err();
        assert_eq!(e.code(), Code::OutOfRange, "{axis}={v}: {e:?}");
        assert_eq!(
            field(&e),
            format!("command.speeds_deg_per_s.a{axis}_deg"),
            "{}",
            e.message()
        );
    }
    let (mut c1, mut c2) = (client(&d).await, client(&d).await);
    let (a, b) = tokio::join!(
        c1.validate_move(validate(attack(&[(6, 1e16)]))),
        c2.validate_move(validate(attack(&[(6, 1e16)])))
    );
    assert!(a.is_err() && b.is_err());
    let st = soon("GetStatus", c.get_status(pb::GetStatusRequest {}))
        .await
        .unwrap();
    assert!(st.get_ref().serving);
    let v = soon("ValidateMove", c.validate_move(validate(attack(&[]))))
        .await
        .unwrap();
    assert!(v.get_ref().verdict.is_some());
}

/// Defect 3: PlanPath took speeds of 0, -1 and -0 and answered NO_PATH for a safe move.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn plan_path_refuses_bad_speeds_like_validate_move() {
    let d = start().await;
    let mut c = client(&d).await;
    let plan = |speed: Option<f64>| pb::PlanPathRequest {
        start: Some(pb::Position {
            kind: Some(pb::position::Kind::Angles(angles(&[
                (2, 90.0),
                (4, -90.0),
                (6, 90.0),
            ]))),
        }),
        goal: Some(pb::Position {
            kind: Some(pb::position::Kind::Angles(angles(&[(2, 60.0), (4, -60.0)]))),
        }),
        speeds_deg_per_s: speed.map(|v| angles(&[(2, v)])),
        ..Default::default()
    };
    let ok = c.plan_path(plan(None)).await.unwrap();
    assert_eq!(ok.get_ref().outcome, pb::PlanOutcome::Found as i32);
    for v in [0.0, -1.0, -0.0, f64::NAN] {
        let e = soon("PlanPath", c.plan_path(plan(Some(v))))
            .await
            .unwrap_err();
        assert_eq!(e.code(), Code::InvalidArgument, "{v}: {e:?}");
        assert_eq!(field(&e), "speeds_deg_per_s.a2_deg", "{}", e.message());
    }
    let e = soon("PlanPath", c.plan_path(plan(Some(1e-300))))
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::OutOfRange, "{e:?}");
}

/// Defect 6: field paths with a leading dot, a derived field named instead of the one sent,
/// a repeated prefix; an endless axis taking 1e300.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn field_paths_name_what_the_user_sent() {
    let d = start().await;
    let mut c = client(&d).await;
    let e = c
        .plan_path(pb::PlanPathRequest {
            mode: 99,
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(field(&e), "mode", "{}", e.message());
    assert!(e.message().starts_with("mode: "), "{}", e.message());
    let e = c
        .evaluate_targets(pb::EvaluateTargetsRequest {
            mode: 99,
            ..Default::default()
        })
        .await
        .unwrap_err();
    assert_eq!(field(&e), "mode", "{}", e.message());

    let mut cmd = attack(&[]);
    cmd.start.as_mut().unwrap().a2_deg = Some(1e308);
    let e = c.validate_move(validate(cmd)).await.unwrap_err();
    assert_eq!(e.code(), Code::OutOfRange);
    assert_eq!(field(&e), "command.start.a2_deg", "{}", e.message());

    let mut cmd = attack(&[]);
    cmd.mode = pb::MotionMode::Sequential as i32;
    cmd.order = vec!["a4".into(), "a4".into()];
    let e = c.validate_move(validate(cmd)).await.unwrap_err();
    assert_eq!(field(&e), "command.order[1]");
    assert_eq!(
        e.message().matches("order[1]").count(),
        1,
        "{}",
        e.message()
    );

    let mut cmd = attack(&[]);
    cmd.target.as_mut().unwrap().a3_deg = Some(1e300);
    let e = c.validate_move(validate(cmd)).await.unwrap_err();
    assert_eq!(e.code(), Code::OutOfRange, "{e:?}");
    assert_eq!(field(&e), "command.target.a3_deg");
}

/// A raw-bytes codec, to send what no generated client would.
#[derive(Default)]
pub(crate) struct Raw;
pub(crate) struct RawEnc;
pub(crate) struct RawDec;
impl tonic::codec::Codec for Raw {
    type Encode = Vec<u8>;
    type Decode = Vec<u8>;
    type Encoder = RawEnc;
    type Decoder = RawDec;
    fn encoder(&mut self) -> RawEnc {
        RawEnc
    }
    fn decoder(&mut self) -> RawDec {
        RawDec
    }
}
impl tonic::codec::Encoder for RawEnc {
    type Item = Vec<u8>;
    type Error = tonic::Status;
    fn encode(
        &mut self,
        item: Vec<u8>,
        dst: &mut tonic::codec::EncodeBuf<'_>,
    ) -> Result<(), tonic::Status> {
        use bytes::BufMut;
        dst.put_slice(&item);
        Ok(())
    }
}
impl tonic::codec::Decoder for RawDec {
    type Item = Vec<u8>;
    type Error = tonic::Status;
    fn decode(
        &mut self,
        src: &mut tonic::codec::DecodeBuf<'_>,
    ) -> Result<Option<Vec<u8>>, tonic::Status> {
        use bytes::Buf;
        let mut v = vec![0; src.remaining()];
        src.copy_to_slice(&mut v);
        Ok(Some(v))
    }
}

async fn raw_call(d: &Daemon, method: &str, body: Vec<u8>) -> Result<Vec<u8>, tonic::Status> {
    let ch = Channel::from_shared(format!("http://{}", d.addr))
        .unwrap()
        .connect()
        .await
        .unwrap();
    raw_call_on(&ch, method, body, None).await
}

/// Sends `body` as the message of `method` (5 s deadline), with a bearer token if given.
pub(crate) async fn raw_call_on(
    ch: &Channel,
    method: &str,
    body: Vec<u8>,
    token: Option<&str>,
) -> Result<Vec<u8>, tonic::Status> {
    let mut g = tonic::client::Grpc::new(ch.clone())
        .max_encoding_message_size(64 << 20)
        .max_decoding_message_size(64 << 20);
    g.ready()
        .await
        .map_err(|e| tonic::Status::unavailable(e.to_string()))?;
    let path =
        http::uri::PathAndQuery::try_from(format!("/tasguard.v1.GuardService/{method}")).unwrap();
    let mut r = tonic::Request::new(body);
    r.set_timeout(Duration::from_secs(5));
    if let Some(t) = token {
        r.metadata_mut()
            .insert("authorization", format!("Bearer {t}").parse().unwrap());
    }
    g.unary(r, path, Raw).await.map(|r| r.into_inner())
}

/// Defect 6: malformed protobuf answered INTERNAL, a request over 4 MiB OUT_OF_RANGE. Now
/// INVALID_ARGUMENT and RESOURCE_EXHAUSTED, and a ValidateMove is limited to 64 KiB.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn malformed_and_oversize_messages_get_the_right_codes() {
    let d = start().await;
    for garbage in [vec![0xff; 16], vec![0x0a, 0x7f], vec![0x0b]] {
        let e = raw_call(&d, "ValidateMove", garbage).await.unwrap_err();
        assert_eq!(e.code(), Code::InvalidArgument, "{e:?}");
    }
    // A well-formed, empty GetStatus still works through the same path.
    raw_call(&d, "GetStatus", vec![]).await.unwrap();
    let big = {
        use prost::Message;
        let cmd = attack(&[]);
        let r = pb::ValidateMovesRequest {
            commands: vec![cmd; 150_000],
        };
        r.encode_to_vec()
    };
    assert!(big.len() > 4 << 20);
    let e = raw_call(&d, "ValidateMoves", big).await.unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted, "{e:?}");
    let e = raw_call(&d, "ValidateMove", vec![0x0a; 70_000])
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::ResourceExhausted, "{e:?}");
}

/// Defect 5: a lowercase `bearer` scheme was refused (RFC 7235: case-insensitive).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn bearer_scheme_is_case_insensitive() {
    let d = start().await;
    let mut c = client(&d).await;
    let mut r = tonic::Request::new(pb::UpdateObstaclesRequest {
        ops: vec![pb::ObstacleOp {
            op: Some(pb::obstacle_op::Op::Remove("no such obstacle".into())),
        }],
        validate_only: true,
        ..Default::default()
    });
    r.metadata_mut()
        .insert("authorization", "bearer t0ken".parse().unwrap());
    let e = c.update_obstacles(r).await.unwrap_err();
    // Past the token check: the op itself is refused.
    assert_eq!(e.code(), Code::InvalidArgument, "{e:?}");
}

/// Defect 4: an empty token file left mutations open; now the daemon refuses to start.
#[test]
fn an_empty_token_file_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    let f = dir.path().join("token");
    for text in ["", "  \n\t\n"] {
        std::fs::write(&f, text).unwrap();
        let s = tasguard::server::settings::ServeSettings {
            token_file: Some(f.clone()),
            ..Default::default()
        };
        let e = tasguard::server::settings::token(&s, &|_| None).unwrap_err();
        assert!(e.contains("empty"), "{e}");
    }
    std::fs::write(&f, "s3cret\n").unwrap();
    let s = tasguard::server::settings::ServeSettings {
        token_file: Some(f),
        ..Default::default()
    };
    assert_eq!(
        tasguard::server::settings::token(&s, &|_| None)
            .unwrap()
            .as_deref(),
        Some("s3cret")
    );
}

/// At most `max_connections` connections are open at once (each idle HTTP/2 connection holds
/// about 16 KiB). At the cap a newcomer takes the slot of an idle connection; when every
/// connection holds an open request (here a `WatchEvents` stream) the newcomer is closed at
/// once (end of stream or reset, not a hang), and the busy ones keep working.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn connections_beyond_the_cap_are_closed_at_once() {
    use tokio::io::{AsyncReadExt, AsyncWriteExt};
    let dir = tempfile::tempdir().unwrap();
    let guard = crate::common::open_guard(dir.path(), crate::common::coarse_default());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let url = format!("http://{}", listener.local_addr().unwrap());
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let opts = tasguard::server::RunOptions {
        limits: Some(tasguard::server::conns::Limits {
            max_connections: 2,
            ..Default::default()
        }),
        ..Default::default()
    };
    let server = tokio::spawn(tasguard::server::serve_with(
        listener,
        guard,
        Auth::new(None),
        opts,
        async {
            let _ = stopped.await;
        },
    ));
    let status = |mut c: GuardServiceClient<Channel>| async move {
        c.get_status(pb::GetStatusRequest {}).await.map(|_| c)
    };
    let watch = |mut c: GuardServiceClient<Channel>| async move {
        let mut s = c
            .watch_events(pb::WatchEventsRequest {})
            .await
            .unwrap()
            .into_inner();
        s.message().await.unwrap().expect("first event");
        (c, s)
    };
    let a = GuardServiceClient::connect(url.clone()).await.unwrap();
    let b = GuardServiceClient::connect(url.clone()).await.unwrap();
    let (a, _wa) = watch(status(a).await.expect("first connection served")).await;
    let (b, wb) = watch(status(b).await.expect("second connection served")).await;

    let preface = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n";
    let mut c = tokio::net::TcpStream::connect(addr).await.unwrap();
    let _ = c.write_all(preface).await;
    let mut buf = [0u8; 64];
    let read = tokio::time::timeout(Duration::from_secs(10), c.read(&mut buf))
        .await
        .expect("the third connection is closed, not left hanging");
    assert!(matches!(read, Ok(0) | Err(_)), "{read:?}");

    // b's stream ends: b is idle, and the next newcomer takes its slot.
    drop(wb);
    drop(b);
    let mut again = None;
    for _ in 0..100 {
        if let Ok(c) = GuardServiceClient::connect(url.clone()).await {
            if let Ok(c) = status(c).await {
                again = Some(c);
                break;
            }
        }
        tokio::time::sleep(Duration::from_millis(50)).await;
    }
    assert!(again.is_some(), "a freed slot is reused");
    status(a)
        .await
        .expect("the busy first connection still works");
    let _ = stop.send(());
    let _ = server.await;
}
