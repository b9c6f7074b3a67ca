//! Thin handlers: validate → convert → engine/core → convert back.

use std::pin::Pin;
use std::sync::Arc;
use std::time::Duration;

use tokio_stream::{Stream, StreamExt};
use tonic::{Request, Response, Status};

use super::admission::{deadline_of, Gates};
use super::auth::Auth;
use super::convert::{self, angles, partial, versions};
use super::pb::{self, guard_service_server::GuardService};
use super::status::{invalid, motion};
use crate::collision::{Budget, CancelOnDrop, DriveCommand, Outcome};
use crate::engine::{Event, Guard, ObstacleOp, RebuildState, UpdateRequest, Versions, WorkPool};
use crate::export::ExportFormat;
use crate::model::{FieldPath, Instrument};
use crate::planner::{PlanOutcome, PlanRequest, Strategy};

/// Longest a planning request waits for a road map that matches the obstacles.
const MAP_WAIT: Duration = Duration::from_secs(2);

pub struct Service {
    pub(crate) guard: Arc<Guard>,
    pub(crate) auth: Auth,
    pub(crate) metrics: Arc<dyn super::Recorder>,
    /// Where heavy work runs, and the slots that bound it.
    pub(crate) pool: Arc<WorkPool>,
    pub(crate) gates: Arc<Gates>,
}

/// Steps a `ValidateMove` may take inline on an async worker (well under a millisecond);
/// a check that needs more moves to the work pool with the full budget.
pub const INLINE_STEPS: u64 = 2_000;
/// A `PlanPath` is first tried inline on an async worker (at most one per worker thread at
/// once), with this many sweep steps in all and [`INLINE_PLAN_TIME`], when its maps are built
/// and need no wait; one that needs more (or a map) goes to the work pool with the full
/// budget. Most plans take about a millisecond.
pub const INLINE_PLAN_STEPS: u64 = 20_000;
pub const INLINE_PLAN_TIME: Duration = Duration::from_millis(5);
/// Commands converted, checked and encoded together in a `ValidateMoves` call.
const CHUNK: usize = 256;

impl Service {
    pub fn new(
        guard: Arc<Guard>,
        auth: Auth,
        metrics: Arc<dyn super::Recorder>,
        pool: Arc<WorkPool>,
        gates: Arc<Gates>,
    ) -> Service {
        Service {
            guard,
            auth,
            metrics,
            pool,
            gates,
        }
    }

    /// Runs `f` on the work pool with a budget for this call: its gRPC deadline (at most
    /// [`crate::engine::work::MAX_WORK`]), cancelled when the call is dropped (client gone,
    /// deadline passed) or the daemon stops.
    async fn work<T: Send + 'static>(
        &self,
        deadline: Option<std::time::Instant>,
        f: impl FnOnce(&Budget) -> Result<T, Status> + Send + 'static,
    ) -> Result<T, Status> {
        let flag = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let _cancel = CancelOnDrop(flag.clone());
        let budget = self.pool.budget(deadline, flag);
        self.pool
            .run(move || f(&budget))
            .await
            .map_err(|e| super::status::internal(&e))?
    }
}

/// Short blocking reads of the console's calls (a file, a wait for the map) on tokio's
/// blocking pool; CPU-heavy work goes to the work pool ([`Service::work`]) instead.
async fn blocking<T: Send + 'static>(
    f: impl FnOnce() -> Result<T, Status> + Send + 'static,
) -> Result<T, Status> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| super::status::internal(&format!("worker failed: {e}")))?
}

pub fn status_of(guard: &Guard) -> pb::GetStatusResponse {
    let st = guard.status();
    let snap = guard.snapshot();
    pb::GetStatusResponse {
        instrument: snap.instrument.name().to_string(),
        versions: Some(versions(&Versions::with_newest_map(&snap))),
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
    inst: &Instrument,
    r: &pb::PlanPathRequest,
) -> Result<(PlanRequest, Option<ExportFormat>), Status> {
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
    // Ranges are the core's to check (the planner names `speeds.aN`).
    req.speeds = convert::raw(r.speeds_deg_per_s.as_ref());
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

fn plan_response(
    inst: &Instrument,
    out: &PlanOutcome,
    fmt: Option<ExportFormat>,
    v: &Versions,
) -> pb::PlanPathResponse {
    let p = out.found();
    pb::PlanPathResponse {
        outcome: convert::pb_plan_outcome(out) as i32,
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
            .map(|(p, f)| crate::export::export(inst, &p.waypoints, f))
            .unwrap_or_default(),
        versions: Some(versions(v)),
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
        let inst = self.guard.snapshot().instrument.clone();
        let cmd = convert::drive(&inst, req.get_ref().command.as_ref(), "command")?;
        // Inline when short (the common move keeps its latency), on the pool when not.
        let inline = Budget::new(INLINE_STEPS, INLINE_STEPS);
        let (mut v, mut ver) = self
            .guard
            .validate(&cmd, &inline)
            .map_err(|e| motion(&FieldPath::of("command"), &e))?;
        if v.outcome == Outcome::Undecided {
            let deadline = deadline_of(req.metadata().as_ref());
            let _slot = self.gates.heavy(deadline).await?;
            let guard = self.guard.clone();
            (v, ver) = self
                .work(deadline, move |b| {
                    guard
                        .validate(&cmd, b)
                        .map_err(|e| motion(&FieldPath::of("command"), &e))
                })
                .await?;
        }
        self.metrics.verdict(convert::pb_outcome(v.outcome));
        Ok(Response::new(pb::ValidateMoveResponse {
            verdict: Some(convert::verdict(&v)),
            versions: Some(versions(&ver)),
        }))
    }

    async fn validate_moves(
        &self,
        req: Request<pb::ValidateMovesRequest>,
    ) -> Result<Response<pb::ValidateMovesResponse>, Status> {
        let inst = self.guard.snapshot().instrument.clone();
        let deadline = deadline_of(req.metadata().as_ref());
        let r = req.into_inner();
        let max = crate::engine::BATCH;
        if r.commands.len() > max {
            return Err(invalid(
                "commands",
                format!("at most {max} commands per call, got {}", r.commands.len()),
            ));
        }
        let guard = self.guard.clone();
        let metrics = self.metrics.clone();
        // In chunks: converted, checked and encoded a few hundred at a time, so the core's
        // commands and verdicts never exist for the whole batch at once.
        let (verdicts, ver) = self
            .work(deadline, move |budget| {
                let mut out = Vec::with_capacity(r.commands.len());
                let mut ver = None;
                for (c, chunk) in r.commands.chunks(CHUNK).enumerate() {
                    let at = c * CHUNK;
                    let cmds: Vec<DriveCommand> = chunk
                        .iter()
                        .enumerate()
                        .map(|(i, c)| {
                            convert::drive(&inst, Some(c), &format!("commands[{}]", at + i))
                        })
                        .collect::<Result<_, _>>()?;
                    let (results, v) = guard.validate_batch(&cmds, budget);
                    ver.get_or_insert(v);
                    for (i, v) in results.into_iter().enumerate() {
                        let v =
                            v.map_err(|e| motion(&FieldPath::of("commands").index(at + i), &e))?;
                        metrics.verdict(convert::pb_outcome(v.outcome));
                        out.push(convert::verdict(&v));
                    }
                }
                let ver = ver.unwrap_or_else(|| Versions::of(&guard.snapshot()));
                Ok((out, ver))
            })
            .await?;
        Ok(Response::new(pb::ValidateMovesResponse {
            verdicts,
            versions: Some(versions(&ver)),
        }))
    }

    async fn plan_path(
        &self,
        req: Request<pb::PlanPathRequest>,
    ) -> Result<Response<pb::PlanPathResponse>, Status> {
        let deadline = deadline_of(req.metadata().as_ref());
        let inst = self.guard.snapshot().instrument.clone();
        let (preq, fmt) = plan_request(&inst, req.get_ref())?;
        let answer = |out: PlanOutcome, ver: Versions| {
            if let PlanOutcome::Invalid(e) = &out {
                return Err(motion(&FieldPath::root(), e));
            }
            self.metrics.plan(convert::pb_plan_outcome(&out));
            Ok(Response::new(plan_response(&inst, &out, fmt, &ver)))
        };
        // Inline when short and ready (the common plan keeps its latency), on the pool when not.
        if let Some(_inline) = self.gates.inline_plan() {
            let inline = Budget::new(INLINE_STEPS, INLINE_PLAN_STEPS)
                .with_deadline(std::time::Instant::now() + INLINE_PLAN_TIME);
            if let Some((out, ver)) = self.guard.plan_now(&preq, &inline) {
                return answer(out, ver);
            }
        }
        let _slot = self.gates.heavy(deadline).await?;
        let guard = self.guard.clone();
        let (out, ver) = self
            .work(deadline, move |budget| {
                guard.plan(&preq, MAP_WAIT, budget).map_err(Status::from)
            })
            .await?;
        answer(out, ver)
    }

    async fn evaluate_targets(
        &self,
        req: Request<pb::EvaluateTargetsRequest>,
    ) -> Result<Response<pb::EvaluateTargetsResponse>, Status> {
        let deadline = deadline_of(req.metadata().as_ref());
        let r = req.into_inner();
        let max = crate::engine::BATCH;
        if r.targets.len() > max {
            return Err(invalid(
                "targets",
                format!("at most {max} targets per call, got {}", r.targets.len()),
            ));
        }
        let guard = self.guard.clone();
        let resp = self
            .work(deadline, move |budget| {
                let inst = guard.snapshot().instrument.clone();
                let current = convert::completed(
                    &inst,
                    &inst.current,
                    &partial(r.current.as_ref(), "current")?,
                    "current",
                )?;
                let mode = convert::mode(&inst, r.mode, &[], "")?;
                // Targets that do not decode are answered in place (reason), not as an RPC error.
                let decoded: Vec<Result<_, Status>> = r
                    .targets
                    .iter()
                    .enumerate()
                    .map(|(i, t)| {
                        convert::position(&inst, &current, Some(t), &format!("targets[{i}]"))
                    })
                    .collect();
                let poses: Vec<_> = decoded
                    .iter()
                    .filter_map(|d| d.as_ref().ok())
                    .copied()
                    .collect();
                let (judged, ver) = guard
                    .evaluate(current, &poses, &mode, r.plan_paths, MAP_WAIT, budget)
                    .map_err(Status::from)?;
                let mut judged = judged.into_iter();
                let evaluations = decoded
                    .iter()
                    .map(|d| match d {
                        Err(st) => pb::TargetEvaluation {
                            reason: st.message().to_string(),
                            ..Default::default()
                        },
                        Ok(target) => {
                            let e = judged.next().unwrap_or_default();
                            pb::TargetEvaluation {
                                target_angles: Some(angles(target)),
                                safe_directly: e.safe_directly,
                                direct_travel_time_s: e.direct_travel_time_s,
                                reachable: e.reachable,
                                path_travel_time_s: e.path_travel_time_s,
                                path_length_deg: e.path_length_deg,
                                reason: e.reason,
                            }
                        }
                    })
                    .collect();
                Ok(pb::EvaluateTargetsResponse {
                    evaluations,
                    versions: Some(versions(&ver)),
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
            versions: Some(versions(&Versions::of(&s))),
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
        let out = self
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
        let deadline = deadline_of(req.metadata().as_ref());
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
        let resp = self
            .work(deadline, move |budget| {
                let inst = guard.snapshot().instrument.clone();
                let mut path = None;
                if r.path_from.is_some() && r.path_to.is_some() {
                    let base = inst.current;
                    let a = convert::completed(
                        &inst,
                        &base,
                        &partial(r.path_from.as_ref(), "path_from")?,
                        "path_from",
                    )?;
                    let b = convert::completed(
                        &inst,
                        &base,
                        &partial(r.path_to.as_ref(), "path_to")?,
                        "path_to",
                    )?;
                    path = Some((a, b));
                }
                let (png, ver) = guard
                    .render_cspace(path, (w, h), MAP_WAIT, budget)
                    .map_err(Status::from)?;
                Ok(pb::RenderConfigSpaceResponse {
                    png,
                    versions: Some(versions(&ver)),
                })
            })
            .await?;
        Ok(Response::new(resp))
    }

    async fn get_scene(
        &self,
        req: Request<pb::GetSceneRequest>,
    ) -> Result<Response<pb::GetSceneResponse>, Status> {
        let s = self.guard.snapshot();
        let q = s
            .instrument
            .complete_pose(&partial(req.get_ref().pose.as_ref(), "pose")?);
        Ok(Response::new(
            blocking(move || Ok(super::scene::scene(&s, &q))).await?,
        ))
    }

    async fn get_map(
        &self,
        _req: Request<pb::GetMapRequest>,
    ) -> Result<Response<pb::GetMapResponse>, Status> {
        let guard = self.guard.clone();
        let (p, v) = blocking(move || guard.map_picture(MAP_WAIT).map_err(Status::from)).await?;
        Ok(Response::new(super::scene::map(&p, &v)))
    }

    async fn get_audit_log(
        &self,
        req: Request<pb::GetAuditLogRequest>,
    ) -> Result<Response<pb::GetAuditLogResponse>, Status> {
        let limit = match req.get_ref().limit {
            0 => 100,
            n @ 1..=1000 => n as usize,
            n => {
                return Err(super::status::out_of_range(
                    "limit",
                    format!("must be 0..1000 entries, got {n}"),
                ))
            }
        };
        let guard = self.guard.clone();
        let (entries, total) = blocking(move || guard.audit(limit).map_err(Status::from)).await?;
        Ok(Response::new(pb::GetAuditLogResponse {
            entries: entries.into_iter().map(super::scene::audit).collect(),
            total: total as u32,
        }))
    }
}
