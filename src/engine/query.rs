//! The questions the edges ask the guard: validate a move, plan a path, evaluate candidate
//! targets, draw the configuration space. This is where the request policy lives (which
//! snapshot answers, how long to wait for a road map, when a stale map is not good enough);
//! the api only decodes, calls one of these and encodes.
//!
//! Every answer carries the [`Versions`] it was computed against.

use std::sync::Arc;
use std::time::Duration;

use rayon::prelude::*;

use super::{EngineError, Guard, MapSnapshot, RebuildState, Snapshot};
use crate::collision::{
    check_batch_within, check_motion_within, Budget, DriveCommand, MotionError, MotionMode, Verdict,
};
use crate::model::Pose;
use crate::planner::{
    map_at, maps_ready, off_plane_axis, plan_with, takes_direct, PlanOutcome, PlanRequest, Strategy,
};

/// What an answer was computed against: the obstacle set always, the road map when one was
/// used.
#[derive(Clone, Debug, PartialEq)]
pub struct Versions {
    pub obstacles_etag: String,
    pub obstacles_version: u64,
    /// `(map version, obstacle version the map was built from)` when a road map was used.
    pub roadmap: Option<(u64, u64)>,
}

impl Versions {
    /// The obstacle set of `s` only (no road map used).
    pub fn of(s: &Snapshot) -> Versions {
        Versions {
            obstacles_etag: s.etag.clone(),
            obstacles_version: s.obstacles_version,
            roadmap: None,
        }
    }

    /// The obstacle set of `s` and its newest road map, if it has one.
    pub fn with_newest_map(s: &Snapshot) -> Versions {
        Versions {
            roadmap: s.map.as_ref().map(|m| (m.version, m.obstacles_version)),
            ..Versions::of(s)
        }
    }
}

/// A snapshot that has a road map: what planning needs, so no caller has to unwrap one.
#[derive(Clone, Debug)]
pub struct MappedSnapshot {
    snapshot: Arc<Snapshot>,
    map: Arc<MapSnapshot>,
}

impl MappedSnapshot {
    /// `None` when the snapshot has no map yet.
    pub fn new(snapshot: Arc<Snapshot>) -> Option<MappedSnapshot> {
        let map = snapshot.map.clone()?;
        Some(MappedSnapshot { snapshot, map })
    }

    pub fn snapshot(&self) -> &Snapshot {
        &self.snapshot
    }

    pub fn map(&self) -> &MapSnapshot {
        &self.map
    }

    /// The obstacle set and the road map.
    pub fn versions(&self) -> Versions {
        Versions::with_newest_map(&self.snapshot)
    }

    /// Plans on this map against this snapshot's (newest) obstacles. Maps at other values
    /// of the off-plane arm are built when first needed and kept with the map. Within `budget`.
    /// A request the planner refuses is an error naming its field.
    pub fn plan(&self, req: &PlanRequest, budget: &Budget) -> Result<PlanOutcome, MotionError> {
        let s = &self.snapshot;
        plan_with(
            &s.checker,
            &self.map.map,
            &self.map.arm_maps,
            s.obstacles_version,
            req,
            budget,
        )
    }

    /// Builds (or finds) the maps at the off-plane arm values of `poses` one after the other,
    /// up to the cache's size, so that parallel plans find them instead of each building.
    /// Values outside the arm's limits are left to the plans, which refuse them; the warm-up
    /// stops when `budget` does.
    fn warm_arm_maps(&self, poses: impl IntoIterator<Item = Pose>, budget: &Budget) {
        let s = &self.snapshot;
        let o = off_plane_axis(&self.map.map);
        let (lower, upper) = s.instrument.axis(o).range();
        let mut values: Vec<f64> = poses
            .into_iter()
            .map(|q| q.get(o))
            .filter(|v| (lower..=upper).contains(v))
            .collect();
        values.sort_by(f64::total_cmp);
        values.dedup();
        for v in values.into_iter().take(crate::planner::ARM_MAP_CAPACITY) {
            if budget.stopped().is_some() {
                return;
            }
            // A failed build is reported by the plan that needs the map.
            let _ = map_at(
                &s.checker,
                &self.map.map,
                &self.map.arm_maps,
                s.obstacles_version,
                v,
            );
        }
    }

    /// True when the map was built from older obstacles than the snapshot's.
    fn stale(&self) -> bool {
        self.map.obstacles_version < self.snapshot.obstacles_version
    }
}

/// One candidate target, judged from the current pose.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct TargetEvaluation {
    /// The direct move is safe.
    pub safe_directly: bool,
    /// Duration of the direct move, seconds (also when it is not safe).
    pub direct_travel_time_s: f64,
    /// A safe way exists: the direct move, or a planned path.
    pub reachable: bool,
    /// Travel time of that way, seconds (0 when unreachable): the direct move's when the
    /// sweep check passes it ([`takes_direct`]), else the planned path's.
    pub path_travel_time_s: f64,
    /// Its length in the configuration plane (a4 × a2 for fixed kf, a4 × a6 for fixed ki),
    /// degrees (0 when unreachable).
    pub path_length_deg: f64,
    /// Smallest padded body distance the sweep check measured along that way, metres (0
    /// when unreachable).
    pub min_clearance_m: f64,
    /// Why, in words.
    pub reason: String,
}

impl Guard {
    /// Checks a drive command against the newest accepted obstacles. Never waits for the
    /// road map.
    pub fn validate(
        &self,
        cmd: &DriveCommand,
        budget: &Budget,
    ) -> Result<(Verdict, Versions), MotionError> {
        let s = self.snapshot();
        let v = check_motion_within(&s.checker, cmd, budget)?;
        Ok((v, Versions::of(&s)))
    }

    /// Checks many drive commands against one snapshot, in parallel.
    pub fn validate_batch(
        &self,
        cmds: &[DriveCommand],
        budget: &Budget,
    ) -> (Vec<Result<Verdict, MotionError>>, Versions) {
        let s = self.snapshot();
        (
            check_batch_within(&s.checker, cmds, budget),
            Versions::of(&s),
        )
    }

    /// A snapshot with a road map; waits up to `wait` for the first one.
    pub fn mapped(&self, wait: Duration) -> Result<MappedSnapshot, EngineError> {
        if let Some(m) = MappedSnapshot::new(self.snapshot()) {
            return Ok(m);
        }
        self.wait_for_map(0, wait)
            .and_then(MappedSnapshot::new)
            .ok_or_else(|| self.not_ready("the road map is being built; retry in 1 s"))
    }

    /// A plan answered at once: no wait for a map, no map built (at another value of the
    /// off-plane arm), and no more work than `budget` (give it a short deadline). `None` when
    /// it would need any of these: plan with [`Guard::plan`] then (on the work pool). An
    /// answer (an error for a request the planner refuses) is the one [`Guard::plan`] gives,
    /// since the planner is deterministic.
    pub fn plan_now(
        &self,
        req: &PlanRequest,
        budget: &Budget,
    ) -> Option<Result<(PlanOutcome, Versions), EngineError>> {
        let m = MappedSnapshot::new(self.snapshot())?;
        let tag = m.snapshot.obstacles_version;
        if !maps_ready(&m.map.map, &m.map.arm_maps, tag, req) {
            return None;
        }
        match m.plan(req, budget) {
            Ok(PlanOutcome::Undecided(_)) => None,
            Ok(PlanOutcome::NoPath(_)) if m.stale() => None,
            Ok(out) => Some(Ok((out, m.versions()))),
            Err(e) => Some(Err(e.into())),
        }
    }

    /// Plans on the newest map, verified against the newest obstacles. A map older than the
    /// obstacles that finds no path waits (within `wait`) for the rebuild and plans again on
    /// it; if none comes, the answer is [`EngineError::NotReady`], never an unverified path.
    pub fn plan(
        &self,
        req: &PlanRequest,
        wait: Duration,
        budget: &Budget,
    ) -> Result<(PlanOutcome, Versions), EngineError> {
        let m = self.mapped(wait)?;
        let out = m.plan(req, budget)?;
        if m.stale() && matches!(out, PlanOutcome::NoPath(_)) {
            let fresh = self
                .wait_for_map(m.snapshot.obstacles_version, wait)
                .and_then(MappedSnapshot::new)
                .ok_or_else(|| {
                    self.not_ready(
                        "the road map is older than the obstacles and is being rebuilt; \
                         retry in 1 s",
                    )
                })?;
            return Ok((fresh.plan(req, budget)?, fresh.versions()));
        }
        Ok((out, m.versions()))
    }

    /// Judges candidate targets from `current`: is the direct move safe, and (with
    /// `plan_paths`, on the road map) is there a planned path, with travel times and
    /// lengths. The way costed is the one PlanPath (`shortest`) returns: the direct move when
    /// the sweep check passes it, else the planned path. One snapshot for all targets; targets in parallel.
    pub fn evaluate(
        &self,
        current: Pose,
        targets: &[Pose],
        mode: &MotionMode,
        plan_paths: bool,
        wait: Duration,
        budget: &Budget,
    ) -> Result<(Vec<TargetEvaluation>, Versions), EngineError> {
        let mapped = if plan_paths {
            Some(self.mapped(wait)?)
        } else {
            None
        };
        let s = match &mapped {
            Some(m) => m.snapshot.clone(),
            None => self.snapshot(),
        };
        if let Some(m) = &mapped {
            m.warm_arm_maps(targets.iter().copied().chain([current]), budget);
        }
        let inst = &s.instrument;
        let (x, y) = inst.params.kinematics.fixed.plane_axes();
        let evaluations = targets
            .par_iter()
            .map(|target| {
                let mut e = TargetEvaluation::default();
                let mut cmd = DriveCommand::to_pose(current, target);
                cmd.mode = mode.clone();
                let direct = match check_motion_within(&s.checker, &cmd, budget) {
                    Ok(v) => {
                        e.safe_directly = v.safe();
                        e.direct_travel_time_s = v.duration_s;
                        e.reason = v.reason.clone();
                        Some(v)
                    }
                    Err(err) => {
                        e.reason = err.to_string();
                        None
                    }
                };
                // The one rule of what will be driven (the planner's, so PlanPath answers the
                // same): the direct move when the sweep check passes it, else the planned path.
                if direct
                    .as_ref()
                    .is_some_and(|v| takes_direct(Strategy::Shortest, v))
                {
                    e.reachable = true;
                    e.path_travel_time_s = e.direct_travel_time_s;
                    e.path_length_deg =
                        (target.get(x) - current.get(x)).hypot(target.get(y) - current.get(y));
                    e.min_clearance_m = direct.map_or(0.0, |v| v.min_clearance_m);
                } else if let Some(m) = &mapped {
                    let mut req = PlanRequest::new(current, *target);
                    req.mode = mode.clone();
                    match m.plan(&req, budget) {
                        Ok(out) => {
                            if let Some(p) = out.found() {
                                e.reachable = true;
                                e.path_travel_time_s = p.travel_time_s;
                                e.path_length_deg = p.length_deg;
                                e.min_clearance_m = p.min_clearance_m;
                            }
                            e.reason = out.reason();
                        }
                        Err(err) => e.reason = err.to_string(),
                    }
                }
                e
            })
            .collect();
        let versions = match &mapped {
            Some(m) => m.versions(),
            None => Versions::of(&s),
        };
        Ok((evaluations, versions))
    }

    /// The configuration plane with the road map as a PNG of `size` pixels, with the planned
    /// path between `path` (start, goal) drawn (its driven trace) when given and found.
    pub fn render_cspace(
        &self,
        path: Option<(Pose, Pose)>,
        size: (u32, u32),
        wait: Duration,
        budget: &Budget,
    ) -> Result<(Vec<u8>, Versions), EngineError> {
        let m = self.mapped(wait)?;
        // The driven trace of the planned path, not the chords between its waypoints.
        let trace = path.and_then(|(a, b)| {
            let req = PlanRequest::new(a, b);
            let out = m.plan(&req, budget).ok()?;
            out.found().map(|p| {
                crate::planner::driven_trace(&m.snapshot.checker, &m.map.map, &req, &p.waypoints)
            })
        });
        let svg = crate::render::cspace_svg(&m.map.map, trace.as_deref(), size)
            .map_err(EngineError::Internal)?;
        let png = crate::render::svg_to_png(&svg).map_err(EngineError::Internal)?;
        Ok((png, m.versions()))
    }

    /// [`EngineError::NotReady`], naming the failed build when that is why no map is there.
    fn not_ready(&self, otherwise: &str) -> EngineError {
        match self.status().rebuild {
            RebuildState::Failed { message, .. } => EngineError::NotReady(format!(
                "the road map for the current obstacles failed to build ({message}); \
                 GetStatus shows the error, and a new build starts with the next obstacle update"
            )),
            _ => EngineError::NotReady(otherwise.to_string()),
        }
    }
}
