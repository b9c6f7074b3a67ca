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
