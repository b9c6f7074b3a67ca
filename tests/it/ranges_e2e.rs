//! GetAxisRanges through the real server on 127.0.0.1:0: the free range of every axis at the
//! current pose and at a given one, an obstacle that narrows it, a pose that touches, and the
//! errors that name their field.

use std::time::Duration;

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tasguard::engine::{ObstacleOp, UpdateRequest};
use tasguard::model::params::{BodyParams, SphereParams};
use tasguard::model::Shape;
use tonic::Code;

fn field(s: &tonic::Status) -> String {
    s.metadata()
        .get(tasguard::api::status::FIELD_KEY)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default()
}

fn bound(e: &pb::RangeEnd) -> pb::RangeBound {
    pb::RangeBound::try_from(e.bound).unwrap()
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn ranges_of_every_axis_bounded_by_contacts_and_limits() {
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
    let mut c = GuardServiceClient::connect(format!("http://{addr}"))
        .await
        .unwrap();
    let get = |pose: Option<pb::Angles>| pb::GetAxisRangesRequest { pose };

    // The current pose (a2 = 90, a4 = -90, a6 = 90): a4 runs up to the contact of the
    // monochromator shielding at 112.75 deg (`tasguard check ... --to a4=180`).
    let r = c.get_axis_ranges(get(None)).await.unwrap().into_inner();
    assert!(!r.collides, "{}", r.reason);
    assert_eq!(r.ranges.len(), 6);
    assert_eq!(r.pose.unwrap().a4_deg, Some(-90.0));
    let a4 = &r.ranges[3];
    assert_eq!((a4.axis.as_str(), a4.motor.as_str()), ("a4", "stt"));
    let up = a4.upper.as_ref().unwrap();
    assert_eq!(bound(up), pb::RangeBound::Contact, "{up:?}");
    assert!(up.bodies.contains(&"monochromator shielding".to_string()));
    assert!(up.deg < 112.75 && up.deg > 112.75 - 0.1, "{}", up.deg);
    assert_eq!(
        r.resolution_deg,
        tasguard::collision::ranges::RESOLUTION_DEG
    );
    let a3 = &r.ranges[2];
    assert_eq!(bound(a3.upper.as_ref().unwrap()), pb::RangeBound::Endless);
    let v1 = r.versions.unwrap();
    assert_eq!(v1.obstacles_etag, guard.snapshot().etag());

    // An obstacle in a4's way narrows the range, with its name and the new version.
    let ball = BodyParams::with_shape(
        "dewar",
        Shape::Sphere(SphereParams {
            // Where the analyser shielding is at a4 = -50.
            center_m: [-3.085, -2.893, 1.0],
            radius_m: 0.3,
        }),
    );
    let g = guard.clone();
    tokio::task::spawn_blocking(move || {
        g.update_obstacles(UpdateRequest {
            ops: vec![ObstacleOp::Add(ball)],
            actor: "test".into(),
            ..UpdateRequest::default()
        })
        .unwrap()
    })
    .await
    .unwrap();
    let r = c.get_axis_ranges(get(None)).await.unwrap().into_inner();
    let v2 = r.versions.unwrap();
    assert_eq!(v2.obstacles_version, v1.obstacles_version + 1);
    let up2 = r.ranges[3].upper.clone().unwrap();
    let low2 = r.ranges[3].lower.clone().unwrap();
    assert_eq!(bound(&up2), pb::RangeBound::Contact);
    assert!(up2.bodies.contains(&"dewar".to_string()), "{up2:?}");
    assert!(up2.deg < -50.0 && up2.deg > -90.0, "{up2:?} {low2:?}");

    // A given pose: unset axes from the current one. Out of limits and NaN name the field.
    let e = c
        .get_axis_ranges(get(Some(pb::Angles {
            a6_deg: Some(200.0),
            ..Default::default()
        })))
        .await
        .unwrap_err();
    assert_eq!(
        (e.code(), field(&e).as_str()),
        (Code::OutOfRange, "pose.a6_deg")
    );
    let e = c
        .get_axis_ranges(get(Some(pb::Angles {
            a4_deg: Some(f64::NAN),
            ..Default::default()
        })))
        .await
        .unwrap_err();
    assert_eq!(
        (e.code(), field(&e).as_str()),
        (Code::InvalidArgument, "pose.a4_deg")
    );

    // A pose that touches: no axis may move, and the answer says what touches.
    let r = c
        .get_axis_ranges(get(Some(pb::Angles {
            a4_deg: Some(125.0),
            ..Default::default()
        })))
        .await
        .unwrap()
        .into_inner();
    assert!(r.collides, "{}", r.reason);
    for x in &r.ranges {
        for e in [x.lower.as_ref().unwrap(), x.upper.as_ref().unwrap()] {
            assert_eq!(bound(e), pb::RangeBound::Collision);
            assert_eq!(e.deg, x.value_deg);
            assert!(!e.bodies.is_empty());
        }
    }
    let _ = tx.send(());
    tokio::time::sleep(Duration::from_millis(10)).await;
}

/// `tasguard ranges`: the same answer from the instrument file, exit 0 clear, 1 touching, 2 bad.
#[test]
fn the_ranges_command_prints_text_and_json() {
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_tasguard"))
            .args(args)
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).to_string();
        let json = serde_json::from_str(stdout.trim()).unwrap_or(serde_json::Value::Null);
        (out.status.code().unwrap_or(-1), json, stdout)
    };
    let (code, j, _) = run(&["ranges", "--json"]);
    assert_eq!(code, 0);
    let a4 = &j["ranges"][3];
    assert_eq!(
        (a4["axis"].as_str(), a4["motor"].as_str()),
        (Some("a4"), Some("stt"))
    );
    assert_eq!(a4["upper"]["bound"], "contact");
    let up = a4["upper"]["deg"].as_f64().unwrap();
    assert!(up < 112.75 && up > 112.65, "{up}");
    assert!(a4["upper"]["bodies"]
        .as_array()
        .unwrap()
        .iter()
        .any(|b| b == "monochromator shielding"));
    assert_eq!(j["ranges"][2]["upper"]["bound"], "endless");
    assert_eq!(j["versions"]["obstacles_etag"].as_str().unwrap().len(), 16);
    let (code, _, text) = run(&["ranges", "--at", "stt=-60"]);
    assert_eq!(code, 0);
    assert!(text.contains("a4 (stt) = -60.000: from "), "{text}");
    let (code, j, _) = run(&["ranges", "--at", "a4=125", "--json"]);
    assert_eq!((code, &j["collides"]), (1, &serde_json::Value::Bool(true)));
    assert_eq!(j["ranges"][0]["lower"]["bound"], "collision");
    let (code, j, _) = run(&["ranges", "--at", "a6=200", "--json"]);
    assert_eq!((code, j["field"].as_str()), (2, Some("at.a6")));
}
