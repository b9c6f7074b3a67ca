//! Issue 23, item 3: obstacle positions and sizes have a range (the floor, `model::extent`),
//! checked in the core: an obstacle at 1e300 m or 1e6 m, or 1e6 m wide, is refused over gRPC
//! with the field named and changes nothing; one at the edge of the range is taken.

use tasguard::api::pb::{self, guard_service_client::GuardServiceClient};
use tonic::Code;

fn field(s: &tonic::Status) -> String {
    s.metadata()
        .get(tasguard::api::status::FIELD_KEY)
        .map(|v| v.to_str().unwrap().to_string())
        .unwrap_or_default()
}

fn add_box(center: [f64; 3], size: [f64; 3]) -> pb::UpdateObstaclesRequest {
    let v = |a: [f64; 3]| pb::Vec3 {
        x_m: a[0],
        y_m: a[1],
        z_m: a[2],
    };
    pb::UpdateObstaclesRequest {
        ops: vec![pb::ObstacleOp {
            op: Some(pb::obstacle_op::Op::Add(pb::Obstacle {
                name: "far crate".into(),
                padding_m: 0.0,
                shape: Some(pb::obstacle::Shape::Box(pb::Box {
                    center: Some(v(center)),
                    size: Some(v(size)),
                    yaw_deg: 0.0,
                })),
            })),
        }],
        ..Default::default()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn obstacles_far_off_the_floor_are_refused_with_the_field_named() {
    let d = crate::door::start(&[]).await;
    let mut c = GuardServiceClient::connect(format!("http://{}", d.addr))
        .await
        .unwrap();
    let before = c
        .get_obstacles(pb::GetObstaclesRequest {})
        .await
        .unwrap()
        .into_inner();
    for (center, size, at) in [
        ([1e300, 0.0, 0.5], [1.0, 1.0, 1.0], "ops[0].add.box.center"),
        ([1e6, 0.0, 0.5], [1.0, 1.0, 1.0], "ops[0].add.box.center"),
        ([0.0, -1e6, 0.5], [1.0, 1.0, 1.0], "ops[0].add.box.center"),
        ([9.0, 9.0, 0.5], [1e6, 1.0, 1.0], "ops[0].add.box.size"),
    ] {
        let e = c.update_obstacles(add_box(center, size)).await.unwrap_err();
        assert!(
            matches!(e.code(), Code::InvalidArgument | Code::OutOfRange),
            "{e:?}"
        );
        assert!(
            field(&e).starts_with(at),
            "{center:?} {size:?}: {} ({e:?})",
            field(&e)
        );
        assert!(
            e.message().contains("100 m") || e.message().contains("200 m"),
            "{}",
            e.message()
        );
    }
    let after = c
        .get_obstacles(pb::GetObstaclesRequest {})
        .await
        .unwrap()
        .into_inner();
    assert_eq!(after.obstacles.len(), before.obstacles.len());
    // At the edge of the floor: taken.
    let r = c
        .update_obstacles(add_box([100.0, -100.0, 0.5], [1.0, 1.0, 1.0]))
        .await
        .unwrap()
        .into_inner();
    assert!(r.applied);
}
