//! The door against the real server on 127.0.0.1:0 without a token (the default `tasguard
//! serve`): DNS rebinding (a foreign `Host` with the matching `Origin`) is refused before any
//! service and changes nothing; the page is served only to the daemon's own names; an https
//! `Origin` on a plain listener and two `Origin` headers are refused; native gRPC over
//! HTTP/2 may use any authority; unknown paths answer 404.

use std::net::SocketAddr;
use std::time::Duration;

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tonic::transport::{Channel, Endpoint};

pub struct Daemon {
    pub addr: SocketAddr,
    _dir: tempfile::TempDir,
    _stop: tokio::sync::oneshot::Sender<()>,
}

/// A token-less daemon on the default instrument (coarse map), with `allowed_hosts`.
pub async fn start(allowed_hosts: &[&str]) -> Daemon {
    start_with(tasguard::server::RunOptions {
        allowed_hosts: allowed_hosts.iter().map(|s| s.to_string()).collect(),
        ..Default::default()
    })
    .await
}

/// A token-less daemon on the default instrument (coarse map) with `opts`, serving once its
/// first map is built.
pub async fn start_with(opts: tasguard::server::RunOptions) -> Daemon {
    let dir = tempfile::tempdir().unwrap();
    let guard = crate::common::small_default_guard(dir.path());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    tokio::spawn(tasguard::server::serve_with(
        listener,
        guard.clone(),
        Auth::new(None),
        opts,
        async {
            let _ = rx.await;
        },
    ));
    tokio::task::spawn_blocking(move || guard.wait_for_map(0, Duration::from_secs(60)))
        .await
        .unwrap()
        .expect("first map");
    Daemon {
        addr,
        _dir: dir,
        _stop: tx,
    }
}

/// One HTTP/1.1 exchange with exactly the given header lines: (status, head, body).
pub async fn exchange(addr: SocketAddr, head: &str, body: &[u8]) -> (u16, String, Vec<u8>) {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let req = format!(
        "{head}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(req.as_bytes()).await.unwrap();
    s.write_all(body).await.unwrap();
    let mut out = Vec::new();
    tokio::time::timeout(Duration::from_secs(10), s.read_to_end(&mut out))
        .await
        .expect("an answer")
        .unwrap();
    let split = out.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let text = String::from_utf8_lossy(&out[..split]).to_ascii_lowercase();
    let status = text.split(' ').nth(1).unwrap().parse().unwrap();
    (status, text, out[split + 4..].to_vec())
}

async fn client(d: &Daemon) -> GuardServiceClient<Channel> {
    GuardServiceClient::connect(format!("http://{}", d.addr))
        .await
        .unwrap()
}

async fn obstacle_names(d: &Daemon) -> Vec<String> {
    let mut c = client(d).await;
    let r = c.get_obstacles(pb::GetObstaclesRequest {}).await.unwrap();
    r.into_inner()
        .obstacles
        .into_iter()
        .map(|o| o.name)
        .collect()
}

/// A gRPC-web frame of the request that removes both shielding blocks.
fn removal() -> Vec<u8> {
    let req = pb::UpdateObstaclesRequest {
        ops: ["shielding block 1", "shielding block 2"]
            .iter()
            .map(|n| pb::ObstacleOp {
                op: Some(pb::obstacle_op::Op::Remove(n.to_string())),
            })
            .collect(),
        ..Default::default()
    };
    let msg = prost::Message::encode_to_vec(&req);
    let mut frame = vec![0u8];
    frame.extend_from_slice(&(msg.len() as u32).to_be_bytes());
    frame.extend_from_slice(&msg);
    frame
}

const UPDATE: &str = "POST /tasguard.v1.GuardService/UpdateObstacles HTTP/1.1\r\nContent-Type: application/grpc-web+proto\r\nX-Grpc-Web: 1";

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn dns_rebinding_is_refused_and_changes_nothing() {
    let d = start(&[]).await;
    let port = d.addr.port();
    let before = obstacle_names(&d).await;
    assert!(
        before.iter().any(|n| n == "shielding block 1"),
        "{before:?}"
    );
    // The page's own name resolves to 127.0.0.1: Host and Origin agree, both foreign.
    let head =
        format!("{UPDATE}\r\nHost: evil.example:{port}\r\nOrigin: http://evil.example:{port}");
    let (st, h, _) = exchange(d.addr, &head, &removal()).await;
    assert_eq!(st, 403, "{h}");
    assert!(h.contains("grpc-message: host 'evil.example"), "{h}");
    // The same without Origin (an older browser): refused too.
    let head = format!("{UPDATE}\r\nHost: evil.example:{port}");
    assert_eq!(exchange(d.addr, &head, &removal()).await.0, 403);
    assert_eq!(
        obstacle_names(&d).await,
        before,
        "the obstacles are unchanged"
    );
    // The console at the daemon's own address removes them (the request itself is valid).
    let head = format!("{UPDATE}\r\nHost: 127.0.0.1:{port}\r\nOrigin: http://127.0.0.1:{port}");
    let (st, h, body) = exchange(d.addr, &head, &removal()).await;
    assert_eq!(st, 200, "{h}");
    assert!(
        String::from_utf8_lossy(&body).contains("grpc-status:0"),
        "{h}"
    );
    assert_eq!(obstacle_names(&d).await.len(), before.len() - 2);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_is_served_only_to_the_daemons_names() {
    let d = start(&["guard.example"]).await;
    let port = d.addr.port();
    for host in [
        format!("127.0.0.1:{port}"),
        format!("localhost:{port}"),
        format!("[::1]:{port}"),
        format!("guard.example:{port}"),
        "guard.example".to_string(),
    ] {
        let (st, h, body) = exchange(d.addr, &format!("GET / HTTP/1.1\r\nHost: {host}"), b"").await;
        assert_eq!(st, 200, "{host}: {h}");
        assert!(String::from_utf8_lossy(&body).contains("<html"), "{host}");
    }
    for host in [
        format!("evil.example:{port}"),
        format!("localhost:{}", port.wrapping_add(1)),
        format!("127.0.0.1.nip.io:{port}"),
    ] {
        let (st, _, body) = exchange(d.addr, &format!("GET / HTTP/1.1\r\nHost: {host}"), b"").await;
        assert_eq!(st, 403, "{host}");
        assert!(!String::from_utf8_lossy(&body).contains("<html"), "{host}");
    }
    let (st, _, _) = exchange(d.addr, "GET /app.js HTTP/1.1\r\nHost: evil.example", b"").await;
    assert_eq!(st, 403);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn origin_must_be_one_value_with_this_listeners_scheme() {
    let d = start(&[]).await;
    let port = d.addr.port();
    let status = "POST /tasguard.v1.GuardService/GetStatus HTTP/1.1\r\nContent-Type: application/grpc-web+proto\r\nX-Grpc-Web: 1";
    let frame = [0u8, 0, 0, 0, 0];
    let host = format!("Host: 127.0.0.1:{port}");
    let ok = format!("Origin: http://127.0.0.1:{port}");
    let (st, _, _) = exchange(d.addr, &format!("{status}\r\n{host}\r\n{ok}"), &frame).await;
    assert_eq!(st, 200);
    let https = format!("Origin: https://127.0.0.1:{port}");
    let (st, h, _) = exchange(d.addr, &format!("{status}\r\n{host}\r\n{https}"), &frame).await;
    assert_eq!(st, 403, "https Origin on a plain listener");
    assert!(h.contains("speaks http"), "{h}");
    let (st, h, _) = exchange(
        d.addr,
        &format!("{status}\r\n{host}\r\n{ok}\r\n{ok}"),
        &frame,
    )
    .await;
    assert_eq!(st, 403, "two Origin headers");
    assert!(h.contains("more than one origin"), "{h}");
    let (st, _, _) = exchange(
        d.addr,
        &format!("{status}\r\n{host}\r\nOrigin: null"),
        &frame,
    )
    .await;
    assert_eq!(st, 403);
    // Native gRPC over HTTP/2 dials by any name (NICOS with a DNS name, buf curl, grpcio).
    let ch = Endpoint::from_shared(format!("http://{}", d.addr))
        .unwrap()
        .origin(
            format!("http://tasguard.instrument.example:{port}")
                .parse()
                .unwrap(),
        )
        .connect()
        .await
        .unwrap();
    let r = GuardServiceClient::new(ch)
        .get_status(pb::GetStatusRequest {})
        .await
        .unwrap();
    assert!(r.into_inner().serving);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn unknown_paths_answer_404_and_unknown_methods_unimplemented() {
    let d = start(&[]).await;
    let host = format!("Host: {}", d.addr);
    for path in [
        "/favicon.ico",
        "/.git/config",
        "/index.html",
        "/tasguard.v2/X",
    ] {
        let (st, h, _) = exchange(d.addr, &format!("GET {path} HTTP/1.1\r\n{host}"), b"").await;
        assert_eq!(st, 404, "{path}: {h}");
        assert!(!h.contains("grpc-status"), "{path}: {h}");
    }
    let mut c = client(&d).await;
    assert!(c.get_status(pb::GetStatusRequest {}).await.is_ok());
    // gRPC to a method nobody serves: UNIMPLEMENTED, as the protocol asks.
    let mut raw = tonic::client::Grpc::new(
        Channel::from_shared(format!("http://{}", d.addr))
            .unwrap()
            .connect()
            .await
            .unwrap(),
    );
    raw.ready().await.unwrap();
    let codec = tonic_prost::ProstCodec::<pb::GetStatusRequest, pb::GetStatusResponse>::default();
    let e = raw
        .unary(
            tonic::Request::new(pb::GetStatusRequest {}),
            "/tasguard.v1.GuardService/NoSuchMethod".parse().unwrap(),
            codec,
        )
        .await
        .unwrap_err();
    assert_eq!(e.code(), tonic::Code::Unimplemented);
}

/// A `TASGUARD_TOKEN` set but blank stops the daemon like a blank token file (it would leave
/// mutations open); unset, the daemon starts without a token.
#[test]
fn a_blank_token_variable_refuses_to_start() {
    let dir = tempfile::tempdir().unwrap();
    for blank in ["", " ", " \t "] {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tasguard"))
            .args(["serve", "--listen", "127.0.0.1:0", "--data-dir"])
            .arg(dir.path())
            .env("TASGUARD_TOKEN", blank)
            .env_remove("TASGUARD_TOKEN_FILE")
            .stdin(std::process::Stdio::null())
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{blank:?} started: {err}");
        assert!(
            err.contains("TASGUARD_TOKEN is set but blank"),
            "{blank:?}: {err}"
        );
    }
}
