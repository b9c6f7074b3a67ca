//! EvaluateTargets reports the length a path really has in the configuration plane: a4 × a2
//! for a fixed-kf instrument, a4 × a6 for a fixed-ki one (e.g. MIRA's `mira.taspaths`). The
//! direct length used to be computed from a4 and a2 whatever the instrument, so a fixed-ki
//! move that turns a4 and a6 was reported as only its a4 part.
//!
//! Sketch (default instrument, from a4 = -90°, a2 = 90°, a6 = 90°):
//!
//! ```text
//!   fixed kf: a4 -90 -> -84, a2 90 -> 98   length hypot(6, 8) = 10°
//!   fixed ki: a4 -90 -> -84, a6 90 -> 98   length hypot(6, 8) = 10°   (was 6°)
//! ```

use tasguard::api::auth::Auth;
use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};

use tasguard::model::params::FixedK;

fn angles(a: &[(&str, f64)]) -> pb::Angles {
    let mut x = pb::Angles::default();
    for (k, v) in a {
        match *k {
            "a2" => x.a2_deg = Some(*v),
            "a4" => x.a4_deg = Some(*v),
            "a6" => x.a6_deg = Some(*v),
            _ => unreachable!("{k}"),
        }
    }
    x
}

fn position(a: pb::Angles) -> pb::Position {
    pb::Position {
        kind: Some(pb::position::Kind::Angles(a)),
    }
}

/// EvaluateTargets (with and without planning) and PlanPath for one move, on a daemon whose
/// instrument holds `fixed`.
async fn lengths(fixed: FixedK, target: pb::Angles) -> (f64, f64, f64) {
    let dir = tempfile::tempdir().unwrap();
    let mut params = crate::common::coarse_default();
    params.kinematics.fixed = fixed;
    let guard = crate::common::open_guard(dir.path(), params);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(tasguard::server::serve(
        listener,
        guard.clone(),
        Auth::new(None),
        None,
        async {
            let _ = stopped.await;
        },
    ));
    let mut c = GuardServiceClient::connect(format!("http://{addr}"))
        .await
        .unwrap();
    let current = angles(&[("a2", 90.0), ("a4", -90.0), ("a6", 90.0)]);
    let evaluate = |plan_paths| {
        let req = pb::EvaluateTargetsRequest {
            current: Some(current),
            targets: vec![position(target)],
            plan_paths,
            ..Default::default()
        };
        let mut c = c.clone();
        async move {
            let e = c.evaluate_targets(req).await.unwrap().into_inner();
            let e = e.evaluations[0].clone();
            assert!(e.safe_directly && e.reachable, "{}", e.reason);
            e.path_length_deg
        }
    };
    let direct = evaluate(false).await;
    let planned = evaluate(true).await;
    let p = c
        .plan_path(pb::PlanPathRequest {
            start: Some(position(current)),
            goal: Some(position(target)),
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner();
    assert_eq!(p.outcome, pb::PlanOutcome::Found as i32, "{}", p.reason);
    assert!(p.direct, "the move is safe directly");
    let _ = stop.send(());
    server.await.unwrap().unwrap();
    (direct, planned, p.length_deg)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fixed_ki_direct_length_is_measured_in_a4_a6() {
    let target = angles(&[("a4", -84.0), ("a6", 98.0)]);
    let (direct, planned, plan) = lengths(FixedK::Ki, target).await;
    assert!((direct - 10.0).abs() < 1e-9, "direct length {direct}");
    assert!((planned - 10.0).abs() < 1e-9, "with planning {planned}");
    assert!((plan - 10.0).abs() < 1e-9, "PlanPath {plan}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn fixed_kf_direct_length_is_measured_in_a4_a2() {
    let target = angles(&[("a2", 98.0), ("a4", -84.0)]);
    let (direct, planned, plan) = lengths(FixedK::Kf, target).await;
    assert!((direct - 10.0).abs() < 1e-9, "direct length {direct}");
    assert!((planned - 10.0).abs() < 1e-9, "with planning {planned}");
    assert!((plan - 10.0).abs() < 1e-9, "PlanPath {plan}");
}

/// Issue 26, the cost bug: on the default instrument (its 0.5° map), from the pose of
/// (h, E) = (0.6, 3.5) to (0.8, 2.1) (k = l = 0) the direct move passes the sweep check in
/// about 18 s, but it runs closer than the configured 5° plane clearance to the forbidden
/// region, so PlanPath returned a 5-waypoint, 183 s detour and EvaluateTargets charged that
/// as the cost. The cost is what will be driven: the direct move when the sweep check passes
/// it, and PlanPath drives exactly that.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_target_safe_directly_costs_the_direct_time() {
    let dir = tempfile::tempdir().unwrap();
    let params = tasguard::instrument_file::parse_instrument_toml(
        tasguard::instrument_file::DEFAULT_INSTRUMENT_TOML,
        "default",
    )
    .unwrap();
    assert_eq!(params.cspace.resolution_deg, 0.5);
    let guard = crate::common::open_guard(dir.path(), params);
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap();
    let (stop, stopped) = tokio::sync::oneshot::channel::<()>();
    let server = tokio::spawn(tasguard::server::serve(
        listener,
        guard.clone(),
        Auth::new(None),
        None,
        async {
            let _ = stopped.await;
        },
    ));
    let mut c = GuardServiceClient::connect(format!("http://{addr}"))
        .await
        .unwrap();
    let hkle = |h, e| pb::Hkle {
        h,
        energy_mev: e,
        ..Default::default()
    };
    let angles_of = |h, e| {
        let mut c = c.clone();
        async move {
            c.compute_angles(pb::ComputeAnglesRequest {
                input: Some(pb::compute_angles_request::Input::Hkle(hkle(h, e))),
                ..Default::default()
            })
            .await
            .unwrap()
            .into_inner()
            .angles
            .unwrap()
        }
    };
    let at = angles_of(0.6, 3.5).await;
    let to = angles_of(0.8, 2.1).await;
    let target = position(to);
    let v = c
        .validate_move(pb::ValidateMoveRequest {
            command: Some(pb::DriveCommand {
                start: Some(at),
                target: Some(to),
                ..Default::default()
            }),
        })
        .await
        .unwrap()
        .into_inner()
        .verdict
        .unwrap();
    assert_eq!(v.outcome, pb::Outcome::Safe as i32, "{}", v.reason);

    let e = c
        .evaluate_targets(pb::EvaluateTargetsRequest {
            current: Some(at),
            targets: vec![target],
            plan_paths: true,
            ..Default::default()
        })
        .await
        .unwrap()
        .into_inner()
        .evaluations[0]
        .clone();
    assert!(e.safe_directly && e.reachable, "{}", e.reason);
    assert!(
        (e.direct_travel_time_s - v.duration_s).abs() < 1e-9,
        "{} vs {}",
        e.direct_travel_time_s,
        v.duration_s
    );
    assert_eq!(
        e.path_travel_time_s, e.direct_travel_time_s,
        "the cost is the direct move's time"
    );
    assert!((e.min_clearance_m - v.min_clearance_m).abs() < 1e-12);

    for strategy in [pb::Strategy::Unspecified, pb::Strategy::Shortest] {
        let p = c
            .plan_path(pb::PlanPathRequest {
                start: Some(position(at)),
                goal: Some(target),
                strategy: strategy as i32,
                ..Default::default()
            })
            .await
            .unwrap()
            .into_inner();
        assert_eq!(p.outcome, pb::PlanOutcome::Found as i32, "{}", p.reason);
        assert!(p.direct, "{strategy:?}: {} waypoints", p.waypoints.len());
        assert_eq!(p.waypoints.len(), 2);
        assert_eq!(p.travel_time_s, e.path_travel_time_s, "{strategy:?}");
        assert_eq!(p.min_clearance_m, v.min_clearance_m);
    }
    let _ = stop.send(());
    server.await.unwrap().unwrap();
}
