//! The console's read RPCs (GetScene, GetMap, GetAuditLog) and the page on the gRPC port
//! (HTTP/1.1 beside HTTP/2, gRPC-web, same origin only), against the real server on
//! 127.0.0.1:0.

use std::net::SocketAddr;
use std::time::Duration;

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};

use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tonic::{Code, Request};

const TOKEN: &str = "console-token";

pub struct Daemon {
    pub addr: SocketAddr,
    _dir: tempfile::TempDir,
    _stop: tokio::sync::oneshot::Sender<()>,
}

/// The default instrument at 2° cells (quick in debug builds), with a token.
pub async fn start() -> Daemon {
    let dir = tempfile::tempdir().unwrap();
    let guard = crate::common::open_guard(dir.path(), crate::common::coarse_default());
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (tx, rx) = tokio::sync::oneshot::channel::<()>();
    let auth = Auth::new(Some(TOKEN.into()));
    tokio::spawn(tasguard::server::serve(
        listener,
        guard.clone(),
        auth,
        None,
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

pub async fn client(d: &Daemon) -> GuardServiceClient<tonic::transport::Channel> {
    GuardServiceClient::connect(format!("http://{}", d.addr))
        .await
        .unwrap()
}

fn pose(a2: f64, a4: f64) -> pb::Angles {
    pb::Angles {
        a2_deg: Some(a2),
        a4_deg: Some(a4),
        ..Default::default()
    }
}

async fn scene(
    c: &mut GuardServiceClient<tonic::transport::Channel>,
    a: pb::Angles,
) -> pb::GetSceneResponse {
    c.get_scene(pb::GetSceneRequest { pose: Some(a) })
        .await
        .unwrap()
        .into_inner()
}

fn origin(s: &pb::GetSceneResponse, frame: &str) -> (f64, f64) {
    let o = s
        .frames
        .iter()
        .find(|f| f.name == frame)
        .and_then(|f| f.placement.as_ref()?.origin)
        .unwrap_or_else(|| panic!("frame {frame}"));
    (o.x_m, o.y_m)
}

/// Sketch (top view): the monochromator at (-5, -8); the sample table 3.5 m along the
/// a2 direction; the analyser 2.5 m further along a2 + a4.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn scene_places_every_body_in_the_world() {
    let d = start().await;
    let mut c = client(&d).await;
    let (a2, a4) = (60.0f64, -40.0f64);
    let s = scene(&mut c, pose(a2, a4)).await;
    let (x, y) = origin(&s, "sample.in");
    let (ex, ey) = (
        -5.0 + 3.5 * a2.to_radians().cos(),
        -8.0 + 3.5 * a2.to_radians().sin(),
    );
    assert!((x - ex).abs() < 1e-9 && (y - ey).abs() < 1e-9, "({x}, {y})");
    let (x, y) = origin(&s, "analyser.in");
    let t = (a2 + a4).to_radians();
    assert!((x - ex - 2.5 * t.cos()).abs() < 1e-9 && (y - ey - 2.5 * t.sin()).abs() < 1e-9);
    let p = s.pose.as_ref().unwrap();
    assert_eq!(
        (p.a2_deg, p.a4_deg, p.a1_deg),
        (Some(a2), Some(a4), Some(a2 / 2.0))
    );
    // Every body and obstacle, obstacles flagged, on their frames.
    let obstacles: Vec<_> = s.bodies.iter().filter(|b| b.obstacle).collect();
    assert_eq!(obstacles.len(), 6);
    assert!(obstacles.iter().all(|b| b.frame == "floor"));
    let table = s.bodies.iter().find(|b| b.name == "sample table").unwrap();
    assert_eq!(table.frame, "sample.in");
    assert!(
        table.unchecked_with.iter().any(|n| n == "cryostat"),
        "allowed: @sample ~ @sample"
    );
    // A wall stays where the file puts it (box centre and size).
    let wall = s.bodies.iter().find(|b| b.name == "wall east").unwrap();
    let Some(pb::scene_body::Shape::Box(b)) = &wall.shape else {
        panic!("wall east is a box")
    };
    let (ctr, size) = (b.center.unwrap(), b.size.unwrap());
    assert_eq!((ctr.x_m, ctr.y_m, size.y_m), (10.0, 0.0, 20.5));
    assert_eq!(s.axes.len(), 6);
    assert_eq!(
        (s.axes[1].axis.as_str(), s.axes[1].motor.as_str()),
        ("a2", "mtt")
    );
    assert!(s.contacts.is_empty() && s.clearance_m > 0.0 && s.limit_violations.is_empty());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn scene_names_touching_bodies_with_a_point_and_limit_violations() {
    let d = start().await;
    let mut c = client(&d).await;
    // The analyser swung round into the monochromator shielding (the README example).
    let s = scene(&mut c, pose(90.0, -175.0)).await;
    assert!(!s.contacts.is_empty(), "clearance {}", s.clearance_m);
    let touching: Vec<&str> = s
        .bodies
        .iter()
        .filter(|b| b.in_contact)
        .map(|b| b.name.as_str())
        .collect();
    for p in &s.contacts {
        assert!(touching.contains(&p.a.as_str()) && touching.contains(&p.b.as_str()));
        let pt = p.point.as_ref().expect("a contact point");
        assert!(
            pt.x_m.abs() < 10.0 && pt.y_m.abs() < 10.0,
            "inside the hall"
        );
    }
    assert!(s
        .contacts
        .iter()
        .any(|p| p.a == "monochromator shielding" || p.b == "monochromator shielding"));
    assert_eq!(s.clearance_m, 0.0);
    let s = scene(&mut c, pose(200.0, 0.0)).await;
    assert_eq!(s.limit_violations.len(), 1, "{:?}", s.limit_violations);
    assert!(s.limit_violations[0].starts_with("a2 = 200"));
    let e = c
        .get_scene(pb::GetSceneRequest {
            pose: Some(pose(f64::NAN, 0.0)),
        })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::InvalidArgument);
    assert!(e.message().starts_with("pose.a2_deg"), "{}", e.message());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn map_cells_are_the_pose_check() {
    let d = start().await;
    let mut c = client(&d).await;
    let m = c.get_map(pb::GetMapRequest {}).await.unwrap().into_inner();
    let mut cells = Vec::new();
    for r in m.cell_runs.chunks(2) {
        cells.extend(std::iter::repeat_n(r[0], r[1] as usize));
    }
    assert_eq!(cells.len(), (m.nx * m.ny) as usize);
    assert!(cells.contains(&0) && cells.contains(&1) && cells.contains(&2));
    assert!(!m.road_segments_deg.is_empty() && m.road_segments_deg.len() % 4 == 0);
    assert_eq!((m.x_axis.as_str(), m.y_axis.as_str()), ("a4", "a2"));
    assert!(m.a3_follows_a4);
    // Every 97th cell inside the limits: collision exactly when a pose check collides.
    let base = m.base_pose.unwrap();
    let mut checked = 0;
    for (k, &st) in cells.iter().enumerate().step_by(97) {
        if st == 2 {
            continue;
        }
        let (i, j) = (k % m.nx as usize, k / m.nx as usize);
        let (x, y) = (
            m.x0_deg + i as f64 * m.dx_deg,
            m.y0_deg + j as f64 * m.dy_deg,
        );
        let q = pb::Angles {
            a1_deg: Some(y / 2.0),
            a2_deg: Some(y),
            a3_deg: Some(x / 2.0),
            a4_deg: Some(x),
            a5_deg: Some(base.a6_deg.unwrap() / 2.0),
            a6_deg: base.a6_deg,
        };
        let s = scene(&mut c, q).await;
        assert_eq!(s.contacts.is_empty(), st == 0, "cell ({i}, {j}) = {st}");
        checked += 1;
    }
    assert!(checked > 20, "{checked}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn audit_log_lists_accepted_updates() {
    let d = start().await;
    let mut c = client(&d).await;
    let log = c
        .get_audit_log(pb::GetAuditLogRequest { limit: 0 })
        .await
        .unwrap()
        .into_inner();
    assert_eq!((log.entries.len(), log.total), (0, 0));
    for name in ["crate a", "crate b"] {
        let mut r = Request::new(pb::UpdateObstaclesRequest {
            ops: vec![pb::ObstacleOp {
                op: Some(pb::obstacle_op::Op::Add(pb::Obstacle {
                    name: name.into(),
                    padding_m: 0.0,
                    shape: Some(pb::obstacle::Shape::Sphere(pb::Sphere {
                        center: Some(pb::Vec3 {
                            x_m: 7.0,
                            y_m: 7.0,
                            z_m: 0.5,
                        }),
                        radius_m: 0.2,
                    })),
                })),
            }],
            ..Default::default()
        });
        r.metadata_mut()
            .insert("authorization", format!("Bearer {TOKEN}").parse().unwrap());
        c.update_obstacles(r).await.unwrap();
    }
    let log = c
        .get_audit_log(pb::GetAuditLogRequest { limit: 1 })
        .await
        .unwrap()
        .into_inner();
    assert_eq!((log.entries.len(), log.total), (1, 2));
    let e = &log.entries[0];
    assert_eq!(e.ops, vec!["add 'crate b'".to_string()]);
    assert_eq!(e.obstacles_version, 2);
    assert!(e.actor.starts_with("token holder"), "{}", e.actor);
    assert!(e.time.ends_with('Z') && e.time_unix_s > 1.7e9);
    let e = c
        .get_audit_log(pb::GetAuditLogRequest { limit: 1001 })
        .await
        .unwrap_err();
    assert_eq!(e.code(), Code::OutOfRange);
    assert!(e.message().starts_with("limit"), "{}", e.message());
}

/// One HTTP/1.1 exchange on a fresh connection: (status, lower-case headers, body).
pub async fn http1(
    addr: SocketAddr,
    head: &str,
    body: &[u8],
) -> (u16, Vec<(String, String)>, Vec<u8>) {
    let mut s = tokio::net::TcpStream::connect(addr).await.unwrap();
    let req = format!(
        "{head}\r\nHost: {addr}\r\nConnection: close\r\nContent-Length: {}\r\n\r\n",
        body.len()
    );
    s.write_all(req.as_bytes()).await.unwrap();
    s.write_all(body).await.unwrap();
    let mut out = Vec::new();
    s.read_to_end(&mut out).await.unwrap();
    let split = out.windows(4).position(|w| w == b"\r\n\r\n").unwrap();
    let text = String::from_utf8_lossy(&out[..split]).to_string();
    let mut lines = text.lines();
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let mut body = out[split + 4..].to_vec();
    if header(&headers, "transfer-encoding") == Some("chunked") {
        body = dechunk(&body);
    }
    (status, headers, body)
}

/// The payload of a chunked HTTP/1.1 body.
fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let eol = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..eol]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[eol + 2..eol + 2 + n]);
        b = &b[eol + 4 + n..];
    }
}

pub fn header<'a>(h: &'a [(String, String)], k: &str) -> Option<&'a str> {
    h.iter().find(|(n, _)| n == k).map(|(_, v)| v.as_str())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn page_and_grpc_web_share_the_grpc_port_same_origin_only() {
    let d = start().await;
    let (st, h, body) = http1(d.addr, "GET / HTTP/1.1\r\nAccept-Encoding: gzip", b"").await;
    assert_eq!(st, 200);
    assert_eq!(header(&h, "content-encoding"), Some("gzip"));
    assert!(header(&h, "content-type").unwrap().starts_with("text/html"));
    assert!(header(&h, "content-security-policy")
        .unwrap()
        .contains("connect-src 'self'"));
    assert!(header(&h, "access-control-allow-origin").is_none());
    assert!(
        body.len() > 100 && body.starts_with(&[0x1f, 0x8b]),
        "gzip magic"
    );
    let etag = header(&h, "etag").unwrap().to_string();
    let (st, _, _) = http1(
        d.addr,
        &format!("GET / HTTP/1.1\r\nIf-None-Match: {etag}"),
        b"",
    )
    .await;
    assert_eq!(st, 304);
    let (st, h, body) = http1(d.addr, "GET /app.js HTTP/1.1", b"").await;
    assert_eq!((st, header(&h, "content-encoding")), (200, None));
    assert!(String::from_utf8_lossy(&body).contains("application/grpc-web"));

    // gRPC-web over HTTP/1.1: GetStatus (an empty message in one frame).
    let frame = [0u8, 0, 0, 0, 0];
    let call = "POST /tasguard.v1.GuardService/GetStatus HTTP/1.1\r\nContent-Type: application/grpc-web+proto\r\nX-Grpc-Web: 1";
    let (st, h, body) = http1(d.addr, call, &frame).await;
    assert_eq!(st, 200);
    assert_eq!(
        header(&h, "content-type"),
        Some("application/grpc-web+proto")
    );
    let n = u32::from_be_bytes(body[1..5].try_into().unwrap()) as usize;
    let status: pb::GetStatusResponse = prost::Message::decode(&body[5..5 + n]).unwrap();
    assert!(status.serving && status.instrument == "generic-tas");
    let trailer = String::from_utf8_lossy(&body[5 + n + 5..]).to_ascii_lowercase();
    assert!(trailer.contains("grpc-status:0"), "{trailer}");

    // The same call from another origin is refused before the service, and a preflight
    // gets no CORS grant.
    let (st, h, _) = http1(
        d.addr,
        &format!("{call}\r\nOrigin: http://evil.example"),
        &frame,
    )
    .await;
    assert_eq!(st, 403);
    assert!(header(&h, "access-control-allow-origin").is_none());
    let (_, h, _) = http1(
        d.addr,
        "OPTIONS /tasguard.v1.GuardService/UpdateObstacles HTTP/1.1\r\nOrigin: http://evil.example\r\nAccess-Control-Request-Method: POST",
        b"",
    )
    .await;
    assert!(header(&h, "access-control-allow-origin").is_none());
    // Same origin passes.
    let (st, _, _) = http1(
        d.addr,
        &format!("{call}\r\nOrigin: http://{}", d.addr),
        &frame,
    )
    .await;
    assert_eq!(st, 200);
    // Native gRPC (HTTP/2) is unchanged on the same port.
    let mut c = client(&d).await;
    assert!(
        c.get_status(pb::GetStatusRequest {})
            .await
            .unwrap()
            .into_inner()
            .serving
    );
}
