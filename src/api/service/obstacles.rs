//! Obstacles: read, update (all or nothing, durable before the reply), the audit trail.

use tonic::{Request, Response, Status};

use super::{blocking, Service};
use crate::api::convert::{partial, versions};
use crate::api::pb;
use crate::api::shape;
use crate::api::status::invalid;
use crate::engine::{ObstacleOp, UpdateRequest, Versions};
use crate::model::FieldPath;

pub(super) async fn get_obstacles(
    svc: &Service,
    _req: Request<pb::GetObstaclesRequest>,
) -> Result<Response<pb::GetObstaclesResponse>, Status> {
    let s = svc.guard.snapshot();
    Ok(Response::new(pb::GetObstaclesResponse {
        obstacles: s
            .instrument
            .bodies
            .iter()
            .filter(|b| b.is_obstacle)
            .map(shape::pb_obstacle)
            .collect(),
        versions: Some(versions(&Versions::of(&s))),
    }))
}

/// Refused mutations are logged, a few a minute at most (a client can repeat one at will).
static REFUSALS: crate::telemetry::RateLimit = crate::telemetry::RateLimit::new(10, 60);

pub(super) async fn update_obstacles(
    svc: &Service,
    req: Request<pb::UpdateObstaclesRequest>,
) -> Result<Response<pb::UpdateObstaclesResponse>, Status> {
    let peer = req.remote_addr();
    let answer = apply_update(svc, req).await;
    if let Err(status) = &answer {
        if let Some(suppressed) = REFUSALS.allow() {
            tracing::warn!(peer = ?peer, code = ?status.code(), message = status.message(),
                suppressed, "obstacle update refused");
        }
    }
    answer
}

async fn apply_update(
    svc: &Service,
    req: Request<pb::UpdateObstaclesRequest>,
) -> Result<Response<pb::UpdateObstaclesResponse>, Status> {
    let actor = svc.auth.check(&req)?;
    let r = req.into_inner();
    let s = svc.guard.snapshot();
    let probe_poses = r
        .probe_poses
        .iter()
        .enumerate()
        .map(|(i, p)| {
            Ok(s.instrument
                .complete_pose(&partial(Some(p), &FieldPath::of("probe_poses").index(i))?))
        })
        .collect::<Result<Vec<_>, Status>>()?;
    let update = UpdateRequest {
        ops: ops(&r)?,
        expected_etag: Some(r.expected_etag).filter(|e| !e.is_empty()),
        validate_only: r.validate_only,
        request_id: Some(r.request_id).filter(|e| !e.is_empty()),
        actor,
        probe_poses,
    };
    let guard = svc.guard.clone();
    let out = svc
        .work(None, move |_| {
            guard.update_obstacles(update).map_err(Status::from)
        })
        .await?;
    Ok(Response::new(pb::UpdateObstaclesResponse {
        applied: out.applied,
        etag_before: out.etag_before,
        etag_after: out.etag_after,
        obstacles_version: out.obstacles_version,
        newly_blocked: out.newly_blocked.iter().map(|i| *i as u32).collect(),
        replayed: out.replayed,
    }))
}

pub(super) async fn get_audit_log(
    svc: &Service,
    req: Request<pb::GetAuditLogRequest>,
) -> Result<Response<pb::GetAuditLogResponse>, Status> {
    let limit = match req.get_ref().limit {
        0 => 100,
        n @ 1..=1000 => n as usize,
        n => {
            return Err(crate::api::status::out_of_range(
                "limit",
                format!("must be 0..1000 entries, got {n}"),
            ))
        }
    };
    let guard = svc.guard.clone();
    let (entries, total) = blocking(move || guard.audit(limit).map_err(Status::from)).await?;
    Ok(Response::new(pb::GetAuditLogResponse {
        entries: entries.into_iter().map(crate::api::scene::audit).collect(),
        total: total as u32,
    }))
}

fn ops(r: &pb::UpdateObstaclesRequest) -> Result<Vec<ObstacleOp>, Status> {
    use pb::obstacle_op::Op;
    r.ops
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let at = FieldPath::of("ops").index(i);
            Ok(match &o.op {
                Some(Op::Add(x)) => ObstacleOp::Add(shape::obstacle(x, &at.key("add"))?),
                Some(Op::Remove(name)) => ObstacleOp::Remove { name: name.clone() },
                Some(Op::Replace(x)) => {
                    let at = at.key("replace").key("obstacle");
                    let o = x.obstacle.as_ref().ok_or_else(|| invalid(&at, "missing"))?;
                    ObstacleOp::Replace {
                        name: x.name.clone(),
                        body: shape::obstacle(o, &at)?,
                    }
                }
                Some(Op::Move(x)) => {
                    let d = x.delta.as_ref().map_or([0.0; 3], |d| [d.x_m, d.y_m, d.z_m]);
                    ObstacleOp::Move {
                        name: x.name.clone(),
                        delta_m: d,
                    }
                }
                None => return Err(invalid(&at, "empty operation")),
            })
        })
        .collect()
}
