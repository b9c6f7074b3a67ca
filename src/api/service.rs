//! Thin handlers: validate → convert → engine/core → convert back.

use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use rayon::prelude::*;
use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status};

use super::auth::Auth;
use super::convert::{self, angles, partial, versions};
use super::pb::{self, guard_service_server::GuardService};
use super::status::{engine, invalid, motion};
use crate::collision::{check_batch, check_motion, DriveCommand};
use crate::engine::{Event, Guard, ObstacleOp, RebuildState, Snapshot, UpdateRequest};
use crate::export::ExportFormat;
use crate::planner::{plan, PlanOutcome, PlanRequest, Strategy};

/// Longest a planning request waits for a road map that matches the obstacles.
const MAP_WAIT: Duration = Duration::from_secs(2);

pub struct Service {
    pub guard: Arc<Guard>,
    pub auth: Auth,
    pub metrics: Arc<dyn super::Recorder>,
}

/// The plan outcome as the wire reports it (out of limits is answered as no path).
fn plan_label(out: &PlanOutcome) -> &'static str {
    match out {
        PlanOutcome::OutOfLimits { .. } => "no_path",
        o => o.name(),
    }
}

async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, Status> + Send + 'static,
) -> Result<T, Status> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| Status::internal(format!("worker failed: {e}")))?
}

/// A snapshot with a road map; waits briefly for the first one.
fn with_map(guard: &Guard) -> Result<Arc<Snapshot>, Status> {
    let s = guard.snapshot();
    if s.map.is_some() {
        return Ok(s);
    }
    guard
        .wait_for_map(0, MAP_WAIT)
        .ok_or_else(|| not_ready(guard, "the road map is being built; retry in 1 s"))
}

/// UNAVAILABLE, naming the failed build when that is why no map is there.
fn not_ready(guard: &Guard, otherwise: &str) -> Status {
    match guard.status().rebuild {
        RebuildState::Failed { message, .. } => Status::unavailable(format!(
            "the road map for the current obstacles failed to build ({message}); \
             GetStatus shows the error, and a new build starts with the next obstacle update"
        )),
        _ => Status::unavailable(otherwise.to_string()),
    }
}

pub fn status_of(guard: &Guard) -> pb::GetStatusResponse {
    let st = guard.status();
    let snap = guard.snapshot();
    pb::GetStatusResponse {
        instrument: snap.instrument.name().to_string(),
        versions: Some(versions(&snap, true)),
        roadmap_age_s: st.map_age_s.unwrap_or(0.0),
        rebuild_state: match st.rebuild {
            RebuildState::Idle => pb::RebuildState::Idle,
            RebuildState::Building { .. } => pb::RebuildState::Building,
            RebuildState::Failed { .. } => pb::RebuildState::Failed,
        } as i32,
        rebuild_error: st.last_error.unwrap_or_default(),
        last_build_time_s: st.last_build_time_s.unwrap_or(0.0),
        obstacle_count: st.obstacle_count as u32,
        build_version: env!("CARGO_PKG_VERSION").to_string(),
        serving: guard.is_ready(),
    }
}

fn plan_request(
    s: &Snapshot,
    r: &pb::PlanPathRequest,
) -> Result<(PlanRequest, Option<ExportFormat>), Status> {
    let inst = &s.instrument;
    let start = convert::position(inst, &inst.current, r.start.as_ref(), "start")?;
    let goal = convert::position(inst, &start, r.goal.as_ref(), "goal")?;
    let mut req = PlanRequest::new(start, goal);
    req.strategy = match pb::Strategy::try_from(r.strategy) {
        Ok(pb::Strategy::Clearance) => Strategy::Clearance,
        Ok(_) => Strategy::Shortest,
        Err(_) => {
            return Err(invalid(
                "strategy",
                format!("unknown strategy {}", r.strategy),
            ))
        }
    };
    req.mode = convert::mode(inst, r.mode, &r.order, "")?;
    let sp = partial(r.speeds_deg_per_s.as_ref(), "speeds_deg_per_s")?;
    req.speeds = sp.0;
    let fmt = match pb::ExportFormat::try_from(r.export_format) {
        Ok(pb::ExportFormat::Unspecified) => None,
        Ok(pb::ExportFormat::Nicos) => Some(ExportFormat::Nicos),
        Ok(pb::ExportFormat::Nomad) => Some(ExportFormat::Nomad),
        Ok(pb::ExportFormat::Sics) => Some(ExportFormat::Sics),
        Ok(pb::ExportFormat::Csv) => Some(ExportFormat::Csv),
        Err(_) => {
            return Err(invalid(
                "export_format",
                format!("unknown format {}", r.export_format),
            ))
        }
    };
    Ok((req, fmt))
}

/// Plans on the newest map against the newest obstacles; a stale map that cannot give a
/// verified path waits for the rebuild (within `MAP_WAIT`) or answers UNAVAILABLE.
fn plan_fresh(
    guard: &Guard,
    r: &pb::PlanPathRequest,
) -> Result<(Arc<Snapshot>, PlanOutcome, Option<ExportFormat>), Status> {
    let s = with_map(guard)?;
    let (req, fmt) = plan_request(&s, r)?;
    let map = s.map.as_ref().expect("with_map");
    let out = plan(&s.checker, &map.map, &req);
    let stale = map.obstacles_version < s.obstacles_version;
    if stale && matches!(out, PlanOutcome::NoPath(_)) {
        return match guard.wait_for_map(s.obstacles_version, MAP_WAIT) {
            Some(s2) => {
                let out = plan(&s2.checker, &s2.map.as_ref().expect("map").map, &req);
                Ok((s2, out, fmt))
            }
            None => Err(not_ready(
                guard,
                "the road map is older than the obstacles and is being rebuilt; retry in 1 s",
            )),
        };
    }
    Ok((s, out, fmt))
}

fn plan_response(
    s: &Snapshot,
    out: &PlanOutcome,
    fmt: Option<ExportFormat>,
) -> pb::PlanPathResponse {
    let p = out.found();
    pb::PlanPathResponse {
        outcome: match out {
            PlanOutcome::Found(_) => pb::PlanOutcome::Found,
            PlanOutcome::StartBlocked(_) => pb::PlanOutcome::StartBlocked,
            PlanOutcome::GoalBlocked(_) => pb::PlanOutcome::GoalBlocked,
            PlanOutcome::NoPath(_) | PlanOutcome::OutOfLimits { .. } => pb::PlanOutcome::NoPath,
        } as i32,
        reason: out.reason(),
        waypoints: p
            .map(|p| p.waypoints.iter().map(angles).collect())
            .unwrap_or_default(),
        direct: p.is_some_and(|p| p.direct),
        length_deg: p.map_or(0.0, |p| p.length_deg),
        travel_time_s: p.map_or(0.0, |p| p.travel_time_s),
        min_clearance_m: p.map_or(0.0, |p| p.min_clearance_m),
        min_clearance_deg: p.map_or(0.0, |p| p.min_clearance_deg),
        export_text: p
            .zip(fmt)
            .map(|(p, f)| crate::export::export(&s.instrument, &p.waypoints, f))
            .unwrap_or_default(),
        versions: Some(versions(s, true)),
    }
}

fn ops(r: &pb::UpdateObstaclesRequest) -> Result<Vec<ObstacleOp>, Status> {
    use pb::obstacle_op::Op;
    r.ops
        .iter()
        .enumerate()
        .map(|(i, o)| {
            let f = format!("ops[{i}]");
            Ok(match &o.op {
                Some(Op::Add(x)) => ObstacleOp::Add(convert::obstacle(x, &format!("{f}.add"))?),
                Some(Op::Remove(name)) => ObstacleOp::Remove { name: name.clone() },
                Some(Op::Replace(x)) => {
                    let o = x
                        .obstacle
                        .as_ref()
                        .ok_or_else(|| invalid(&format!("{f}.replace.obstacle"), "missing"))?;
                    ObstacleOp::Replace {
                        name: x.name.clone(),
                        body: convert::obstacle(o, &format!("{f}.replace.obstacle"))?,
                    }
                }
                Some(Op::Move(x)) => {
                    let d = x.delta.as_ref().map_or([0.0; 3], |d| [d.x_m, d.y_m, d.z_m]);
                    ObstacleOp::Move {
                        name: x.name.clone(),
                        delta_m: d,
                    }
                }
                None => return Err(invalid(&f, "empty operation")),
            })
        })
        .collect()
}

type EventStream = Pin<Box<dyn Stream<Item = Result<pb::WatchEventsResponse, Status>> + Send>>;

#[tonic::async_trait]
impl GuardService for Service {
    async fn validate_move(
        &self,
        req: Request<pb::ValidateMoveRequest>,
    ) -> Result<Response<pb::ValidateMoveResponse>, Status> {
        let s = self.guard.snapshot();
        let cmd = convert::drive(&s.instrument, req.get_ref().command.as_ref(), "command")?;
        let v = check_motion(&s.checker, &cmd).map_err(|e| motion("command.", &e))?;
        self.metrics.verdict(v.outcome.name());
        Ok(Response::new(pb::ValidateMoveResponse {
            verdict: Some(convert::verdict(&v)),
            versions: Some(versions(&s, false)),
        }))
    }

    async fn validate_moves(
        &self,
        req: Request<pb::ValidateMovesRequest>,
    ) -> Result<Response<pb::ValidateMovesResponse>, Status> {
        let s = self.guard.snapshot();
        let r = req.into_inner();
        if r.commands.len() > 10_000 {
            return Err(invalid("commands", "at most 10000 commands per call"));
        }
        let cmds: Vec<DriveCommand> = r
            .commands
            .iter()
            .enumerate()
            .map(|(i, c)| convert::drive(&s.instrument, Some(c), &format!("commands[{i}]")))
            .collect::<Result<_, _>>()?;
        let s2 = s.clone();
        let metrics = self.metrics.clone();
        let verdicts = blocking(move || {
            check_batch(&s2.checker, &cmds)
                .into_iter()
                .enumerate()
                .map(|(i, v)| {
                    v.map(|v| {
                        metrics.verdict(v.outcome.name());
                        convert::verdict(&v)
                    })
                    .map_err(|e| motion(&format!("commands[{i}]."), &e))
                })
                .collect::<Result<Vec<_>, _>>()
        })
        .await?;
        Ok(Response::new(pb::ValidateMovesResponse {
            verdicts,
            versions: Some(versions(&s, false)),
        }))
    }

    async fn plan_path(
        &self,
        req: Request<pb::PlanPathRequest>,
    ) -> Result<Response<pb::PlanPathResponse>, Status> {
        let guard = self.guard.clone();
        let r = req.into_inner();
        let metrics = self.metrics.clone();
        let resp = blocking(move || {
            let (s, out, fmt) = plan_fresh(&guard, &r)?;
            metrics.plan(plan_label(&out));
            Ok(plan_response(&s, &out, fmt))
        })
        .await?;
        Ok(Response::new(resp))
    }

    async fn evaluate_targets(
        &self,
        req: Request<pb::EvaluateTargetsRequest>,
    ) -> Result<Response<pb::EvaluateTargetsResponse>, Status> {
        let r = req.into_inner();
        if r.targets.len() > 10_000 {
            return Err(invalid("targets", "at most 10000 targets per call"));
        }
        let guard = self.guard.clone();
        let resp = blocking(move || {
            let s = if r.plan_paths {
                with_map(&guard)?
            } else {
                guard.snapshot()
            };
            let inst = &s.instrument;
            let current = convert::limited(
                inst,
                inst.complete_pose(&partial(r.current.as_ref(), "current")?),
                "current",
            )?;
            let mode = convert::mode(inst, r.mode, &[], "")?;
            let evaluations = r
                .targets
                .par_iter()
                .enumerate()
                .map(|(i, t)| {
                    let mut e = pb::TargetEvaluation::default();
                    let target = match convert::position(
                        inst,
                        &current,
                        Some(t),
                        &format!("targets[{i}]"),
                    ) {
                        Ok(q) => q,
                        Err(st) => {
                            e.reason = st.message().to_string();
                            return e;
                        }
                    };
                    e.target_angles = Some(angles(&target));
                    let mut cmd = DriveCommand::to_pose(current, &target);
                    cmd.mode = mode.clone();
                    match check_motion(&s.checker, &cmd) {
                        Ok(v) => {
                            e.safe_directly = v.safe();
                            e.direct_travel_time_s = v.duration_s;
                            e.reason = v.reason.clone();
                        }
                        Err(err) => e.reason = err.to_string(),
                    }
                    if e.safe_directly {
                        e.reachable = true;
                        e.path_travel_time_s = e.direct_travel_time_s;
                        let (a, b) = (current, target);
                        e.path_length_deg = (b.get(crate::model::Axis::A4)
                            - a.get(crate::model::Axis::A4))
                        .hypot(b.get(crate::model::Axis::A2) - a.get(crate::model::Axis::A2));
                    } else if r.plan_paths {
                        let map = &s.map.as_ref().expect("with_map").map;
                        let mut req = PlanRequest::new(current, target);
                        req.mode = mode.clone();
                        let out = plan(&s.checker, map, &req);
                        e.reason = out.reason();
                        if let Some(p) = out.found() {
                            e.reachable = true;
                            e.path_travel_time_s = p.travel_time_s;
                            e.path_length_deg = p.length_deg;
                        }
                    }
                    e
                })
                .collect();
            Ok(pb::EvaluateTargetsResponse {
                evaluations,
                versions: Some(versions(&s, r.plan_paths)),
            })
        })
        .await?;
        Ok(Response::new(resp))
    }

    async fn compute_angles(
        &self,
        req: Request<pb::ComputeAnglesRequest>,
    ) -> Result<Response<pb::ComputeAnglesResponse>, Status> {
        use crate::kinematics::Hkle;
        use crate::model::params::FixedK;
        let s = self.guard.snapshot();
        let r = req.into_inner();
        let kin = convert::kinematics(&s.instrument)?;
        match r.input {
            Some(pb::compute_angles_request::Input::Hkle(h)) => {
                let (fixed, k) = match (r.kf_per_angstrom, r.ki_per_angstrom) {
                    (Some(k), _) => (FixedK::Kf, k),
                    (None, Some(k)) => (FixedK::Ki, k),
                    _ => (kin.fixed(), kin.k_fixed_per_angstrom()),
                };
                let a = kin
                    .angles_with_k(Hkle::new(h.h, h.k, h.l, h.energy_mev), fixed, k)
                    .map_err(|e| super::status::out_of_range("hkle", e))?;
                Ok(Response::new(pb::ComputeAnglesResponse {
                    angles: Some(angles(&a.pose)),
                    hkle: Some(h),
                    ki_per_angstrom: a.ki_per_angstrom,
                    kf_per_angstrom: a.kf_per_angstrom,
                }))
            }
            Some(pb::compute_angles_request::Input::Angles(a)) => {
                let q = s.instrument.complete_pose(&partial(Some(&a), "angles")?);
                let h = kin
                    .hkle(&q)
                    .map_err(|e| super::status::out_of_range("angles", e))?;
                Ok(Response::new(pb::ComputeAnglesResponse {
                    angles: Some(angles(&q)),
                    hkle: Some(pb::Hkle {
                        h: h.h,
                        k: h.k,
                        l: h.l,
                        energy_mev: h.e_mev,
                    }),
                    ..Default::default()
                }))
            }
            None => Err(invalid("input", "give hkle or angles")),
        }
    }

    async fn get_obstacles(
        &self,
        _req: Request<pb::GetObstaclesRequest>,
    ) -> Result<Response<pb::GetObstaclesResponse>, Status> {
        let s = self.guard.snapshot();
        Ok(Response::new(pb::GetObstaclesResponse {
            obstacles: s
                .instrument
                .params
                .obstacles
                .iter()
                .map(convert::pb_obstacle)
                .collect(),
            versions: Some(versions(&s, false)),
        }))
    }

    async fn update_obstacles(
        &self,
        req: Request<pb::UpdateObstaclesRequest>,
    ) -> Result<Response<pb::UpdateObstaclesResponse>, Status> {
        let actor = self.auth.check(&req)?;
        let r = req.into_inner();
        let s = self.guard.snapshot();
        let probe_poses = r
            .probe_poses
            .iter()
            .enumerate()
            .map(|(i, p)| {
                Ok(s.instrument
                    .complete_pose(&partial(Some(p), &format!("probe_poses[{i}]"))?))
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
        let guard = self.guard.clone();
        let out = blocking(move || guard.update_obstacles(update).map_err(engine)).await?;
        Ok(Response::new(pb::UpdateObstaclesResponse {
            applied: out.applied,
            etag_before: out.etag_before,
            etag_after: out.etag_after,
            obstacles_version: out.obstacles_version,
            newly_blocked: out.newly_blocked.iter().map(|i| *i as u32).collect(),
            replayed: out.replayed,
        }))
    }

    async fn get_status(
        &self,
        _req: Request<pb::GetStatusRequest>,
    ) -> Result<Response<pb::GetStatusResponse>, Status> {
        Ok(Response::new(status_of(&self.guard)))
    }

    type WatchEventsStream = EventStream;

    async fn watch_events(
        &self,
        _req: Request<pb::WatchEventsRequest>,
    ) -> Result<Response<EventStream>, Status> {
        use pb::watch_events_response::Event as E;
        let rx = self.guard.subscribe();
        let first = pb::WatchEventsResponse {
            event: Some(E::Status(status_of(&self.guard))),
        };
        let rest = tokio_stream::wrappers::BroadcastStream::new(rx).filter_map(|e| {
            let e = e.ok()?;
            Some(Ok(pb::WatchEventsResponse {
                event: Some(match e {
                    Event::ObstaclesChanged {
                        version,
                        etag,
                        actor,
                    } => E::ObstaclesChanged(pb::ObstaclesChanged {
                        obstacles_version: version,
                        obstacles_etag: etag,
                        actor,
                    }),
                    Event::RebuildStarted { obstacles_version } => {
                        E::RebuildStarted(pb::RebuildStarted { obstacles_version })
                    }
                    Event::RebuildFinished {
                        map_version,
                        obstacles_version,
                        build_time_s,
                    } => E::RebuildFinished(pb::RebuildFinished {
                        roadmap_version: map_version,
                        obstacles_version,
                        build_time_s,
                    }),
                    Event::RebuildFailed {
                        obstacles_version,
                        message,
                    } => E::RebuildFailed(pb::RebuildFailed {
                        obstacles_version,
                        message,
                    }),
                }),
            }))
        });
        Ok(Response::new(Box::pin(
            tokio_stream::once(Ok(first)).chain(rest),
        )))
    }

    type MonitorMotionStream = super::monitor::MonitorStream;

    async fn monitor_motion(
        &self,
        req: Request<tonic::Streaming<pb::MonitorMotionRequest>>,
    ) -> Result<Response<Self::MonitorMotionStream>, Status> {
        Ok(Response::new(super::monitor::serve(
            self.guard.clone(),
            req.into_inner(),
        )))
    }

    async fn render_config_space(
        &self,
        req: Request<pb::RenderConfigSpaceRequest>,
    ) -> Result<Response<pb::RenderConfigSpaceResponse>, Status> {
        let r = req.into_inner();
        let size = |v: u32, d: u32, f: &str| match v {
            0 => Ok(d),
            200..=4000 => Ok(v),
            _ => Err(super::status::out_of_range(
                f,
                format!("must be 200..4000 px, got {v}"),
            )),
        };
        let (w, h) = (
            size(r.width_px, 1000, "width_px")?,
            size(r.height_px, 620, "height_px")?,
        );
        let guard = self.guard.clone();
        let resp = blocking(move || {
            let s = with_map(&guard)?;
            let map = &s.map.as_ref().expect("with_map").map;
            let mut path = None;
            if r.path_from.is_some() && r.path_to.is_some() {
                let inst = &s.instrument;
                let a = convert::limited(
                    inst,
                    inst.complete_pose(&partial(r.path_from.as_ref(), "path_from")?),
                    "path_from",
                )?;
                let b = convert::limited(
                    inst,
                    inst.complete_pose(&partial(r.path_to.as_ref(), "path_to")?),
                    "path_to",
                )?;
                path = plan(&s.checker, map, &PlanRequest::new(a, b))
                    .found()
                    .map(|p| p.waypoints.clone());
            }
            let svg = crate::render::cspace_svg(map, path.as_deref(), (w, h))
                .map_err(Status::internal)?;
            let png = crate::render::svg_to_png(&svg).map_err(Status::internal)?;
            Ok(pb::RenderConfigSpaceResponse {
                png,
                versions: Some(versions(&s, true)),
            })
        })
        .await?;
        Ok(Response::new(resp))
    }
}
