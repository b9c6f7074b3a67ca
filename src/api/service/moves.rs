//! Moves: validate one or many, plan a path, evaluate targets, compute angles.

use tonic::{Request, Response, Status};

use super::{
    deadline_of, Service, CHUNK, INLINE_PLAN_STEPS, INLINE_PLAN_TIME, INLINE_STEPS, MAP_WAIT,
};
use crate::api::convert::{self, angles, partial, versions};
use crate::api::pb;
use crate::api::status::{self, invalid, motion};
use crate::collision::{Budget, DriveCommand, Outcome};
use crate::engine::Versions;
use crate::export::ExportFormat;
use crate::model::{FieldPath, Instrument};
use crate::planner::{PlanOutcome, PlanRequest, Strategy};

pub(super) async fn validate_move(
    svc: &Service,
    req: Request<pb::ValidateMoveRequest>,
) -> Result<Response<pb::ValidateMoveResponse>, Status> {
    let inst = svc.guard.snapshot().instrument.clone();
    let at = FieldPath::of("command");
    let cmd = convert::drive(&inst, req.get_ref().command.as_ref(), &at)?;
    // Inline when short (the common move keeps its latency), on the pool when not.
    let inline = Budget::new(INLINE_STEPS, INLINE_STEPS);
    let (mut v, mut ver) = svc
        .guard
        .validate(&cmd, &inline)
        .map_err(|e| motion(&at, &e))?;
    if v.outcome == Outcome::Undecided {
        let deadline = deadline_of(req.metadata().as_ref());
        let _slot = svc.gates.heavy(deadline).await?;
        let guard = svc.guard.clone();
        (v, ver) = svc
            .work(deadline, move |b| {
                guard.validate(&cmd, b).map_err(|e| motion(&at, &e))
            })
            .await?;
    }
    svc.metrics.verdict(convert::pb_outcome(v.outcome));
    Ok(Response::new(pb::ValidateMoveResponse {
        verdict: Some(convert::verdict(&v)),
        versions: Some(versions(&ver)),
    }))
}

pub(super) async fn validate_moves(
    svc: &Service,
    req: Request<pb::ValidateMovesRequest>,
) -> Result<Response<pb::ValidateMovesResponse>, Status> {
    let inst = svc.guard.snapshot().instrument.clone();
    let deadline = deadline_of(req.metadata().as_ref());
    let r = req.into_inner();
    let max = crate::engine::BATCH;
    if r.commands.len() > max {
        return Err(invalid(
            "commands",
            format!("at most {max} commands per call, got {}", r.commands.len()),
        ));
    }
    let guard = svc.guard.clone();
    let metrics = svc.metrics.clone();
    // In chunks: converted, checked and encoded a few hundred at a time, so the core's
    // commands and verdicts never exist for the whole batch at once.
    let (verdicts, ver) = svc
        .work(deadline, move |budget| {
            let mut out = Vec::with_capacity(r.commands.len());
            let mut ver = None;
            for (c, chunk) in r.commands.chunks(CHUNK).enumerate() {
                let at = c * CHUNK;
                let cmds: Vec<DriveCommand> = chunk
                    .iter()
                    .enumerate()
                    .map(|(i, c)| {
                        let f = FieldPath::of("commands").index(at + i);
                        convert::drive(&inst, Some(c), &f)
                    })
                    .collect::<Result<_, _>>()?;
                let (results, v) = guard.validate_batch(&cmds, budget);
                ver.get_or_insert(v);
                for (i, v) in results.into_iter().enumerate() {
                    let v = v.map_err(|e| motion(&FieldPath::of("commands").index(at + i), &e))?;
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

pub(super) async fn plan_path(
    svc: &Service,
    req: Request<pb::PlanPathRequest>,
) -> Result<Response<pb::PlanPathResponse>, Status> {
    let deadline = deadline_of(req.metadata().as_ref());
    let inst = svc.guard.snapshot().instrument.clone();
    let (preq, fmt) = plan_request(&inst, req.get_ref())?;
    let answer = |out: PlanOutcome, ver: Versions| {
        svc.metrics.plan(convert::pb_plan_outcome(&out));
        Ok(Response::new(plan_response(&inst, &out, fmt, &ver)))
    };
    // Inline when short and ready (the common plan keeps its latency), on the pool when not.
    if let Some(_inline) = svc.gates.inline_plan() {
        let inline = Budget::new(INLINE_STEPS, INLINE_PLAN_STEPS)
            .with_deadline(std::time::Instant::now() + INLINE_PLAN_TIME);
        if let Some(now) = svc.guard.plan_now(&preq, &inline) {
            let (out, ver) = now?;
            return answer(out, ver);
        }
    }
    let _slot = svc.gates.heavy(deadline).await?;
    let guard = svc.guard.clone();
    let (out, ver) = svc
        .work(deadline, move |budget| {
            guard.plan(&preq, MAP_WAIT, budget).map_err(Status::from)
        })
        .await?;
    answer(out, ver)
}

pub(super) async fn evaluate_targets(
    svc: &Service,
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
    let guard = svc.guard.clone();
    let resp = svc
        .work(deadline, move |budget| {
            let inst = guard.snapshot().instrument.clone();
            let at = FieldPath::of("current");
            let current = convert::completed(
                &inst,
                &inst.current,
                &partial(r.current.as_ref(), &at)?,
                &at,
            )?;
            let mode = convert::mode(&inst, r.mode, &[], &FieldPath::root())?;
            // Targets that do not decode are answered in place (reason), not as an RPC error.
            let decoded: Vec<Result<_, Status>> = r
                .targets
                .iter()
                .enumerate()
                .map(|(i, t)| {
                    let f = FieldPath::of("targets").index(i);
                    convert::position(&inst, &current, Some(t), &f)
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
                            min_clearance_m: e.min_clearance_m,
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

pub(super) async fn compute_angles(
    svc: &Service,
    req: Request<pb::ComputeAnglesRequest>,
) -> Result<Response<pb::ComputeAnglesResponse>, Status> {
    use crate::kinematics::Hkle;
    let s = svc.guard.snapshot();
    let r = req.into_inner();
    let kin = convert::kinematics(&s.instrument)?;
    match r.input {
        Some(pb::compute_angles_request::Input::Hkle(h)) => {
            let q = Hkle::new(h.h, h.k, h.l, h.energy_mev);
            let a = kin
                .angles_holding(q, r.ki_per_angstrom, r.kf_per_angstrom)
                .map_err(|e| status::kinematics(&"hkle".into(), &e))?;
            Ok(Response::new(pb::ComputeAnglesResponse {
                angles: Some(angles(&a.pose)),
                hkle: Some(h),
                ki_per_angstrom: a.ki_per_angstrom,
                kf_per_angstrom: a.kf_per_angstrom,
            }))
        }
        Some(pb::compute_angles_request::Input::Angles(a)) => {
            // From angles, a2 and a6 give ki and kf: an override would be ignored.
            for (given, field) in [
                (r.ki_per_angstrom, "ki_per_angstrom"),
                (r.kf_per_angstrom, "kf_per_angstrom"),
            ] {
                if given.is_some() {
                    return Err(invalid(
                        field,
                        "holds a wave number for hkle input only: from angles, a2 and a6 \
                         give ki and kf",
                    ));
                }
            }
            let q = s
                .instrument
                .complete_pose(&partial(Some(&a), &"angles".into())?);
            let (h, ki, kf) = kin
                .hkle_and_k(&q)
                .map_err(|e| status::kinematics(&"angles".into(), &e))?;
            Ok(Response::new(pb::ComputeAnglesResponse {
                angles: Some(angles(&q)),
                hkle: Some(pb::Hkle {
                    h: h.h,
                    k: h.k,
                    l: h.l,
                    energy_mev: h.e_mev,
                }),
                ki_per_angstrom: ki,
                kf_per_angstrom: kf,
            }))
        }
        None => Err(invalid("input", "give hkle or angles")),
    }
}

fn plan_request(
    inst: &Instrument,
    r: &pb::PlanPathRequest,
) -> Result<(PlanRequest, Option<ExportFormat>), Status> {
    let start = convert::position(inst, &inst.current, r.start.as_ref(), &"start".into())?;
    let goal = convert::position(inst, &start, r.goal.as_ref(), &"goal".into())?;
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
    req.mode = convert::mode(inst, r.mode, &r.order, &FieldPath::root())?;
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
