//! Safe paths between two poses: the direct move when the sweep check passes it (`shortest`,
//! [`takes_direct`]), else along the road map (retract start and goal onto it, A*, shortcut),
//! and every returned segment
//! verified with the exact sweep check in the requested motor mode against the checker's
//! (current) obstacles. No unverified path is ever returned. Start and goal may differ in
//! the arm outside the plane (a6 for fixed kf, a2 for fixed ki): `arm` chooses where it moves.

use std::sync::Arc;
use std::time::Instant;

mod arm;
mod corridor;
mod route;

pub use arm::{map_at, maps_ready, off_plane_axis, ArmMaps, MapRef, ARM_MAP_CAPACITY};
pub use corridor::Corridor;

use crate::collision::{
    check_motion_within, check_speeds, within_limits, Budget, MotionError, MotionMode, Outcome,
    PlaneTrace, StateChecker, Trajectory, Verdict,
};
use crate::cspace::{Grid, PlaneSpec};
use crate::model::{Axis, FieldPath, Pose};
use crate::roadmap::{self, Cost, Roadmap, RoadmapError};

/// Which path to prefer.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq)]
pub enum Strategy {
    /// Least travel time: the direct move whenever the sweep check passes it (it asks for no
    /// clearance beyond the padded model, see [`takes_direct`]); otherwise a planned path
    /// that keeps the configured minimum clearance in the plane.
    #[default]
    Shortest,
    /// Wide berths: everywhere the path keeps what the road map keeps at the narrowest
    /// passage of its route (less a quarter cell), not just the configured minimum;
    /// shortcuts and waypoints within that, by least travel time. Never the direct move (it
    /// asks for the road map's berth, which a direct move is not measured against).
    Clearance,
}

/// The one rule for what will be driven, used by the planner (`PlanPath`) and by target
/// evaluation (`EvaluateTargets`, whose travel time is the cost agents use): the direct move
/// when the request's strategy is `shortest` and the sweep check `direct` (of the direct
/// command in the request's mode, speeds and ramps) passes it, i.e. it keeps the padded
/// model's contact tolerance at every instant; the clearance it keeps is stated in
/// [`PlannedPath::min_clearance_m`] and `min_clearance_deg`. Otherwise the planned path.
pub fn takes_direct(strategy: Strategy, direct: &Verdict) -> bool {
    strategy == Strategy::Shortest && direct.safe()
}

/// The configuration-plane grid and its road map, built together from one instrument.
pub struct PlannerMap {
    pub grid: Grid,
    pub roadmap: Roadmap,
    /// Seconds spent on the grid and on the road map.
    pub grid_time_s: f64,
    pub roadmap_time_s: f64,
}

impl PlannerMap {
    /// Samples the plane at `dx` × `dy` degrees and builds the road map.
    pub fn build(
        checker: &StateChecker,
        dx_deg: f64,
        dy_deg: f64,
    ) -> Result<PlannerMap, RoadmapError> {
        let spec = PlaneSpec::for_instrument(checker.instrument(), dx_deg, dy_deg);
        PlannerMap::build_spec(checker, spec)
    }

    /// Samples the plane `spec` and builds the road map.
    pub fn build_spec(checker: &StateChecker, spec: PlaneSpec) -> Result<PlannerMap, RoadmapError> {
        let inst = checker.instrument();
        let t = Instant::now();
        let grid = Grid::compute(checker, spec);
        let grid_time_s = t.elapsed().as_secs_f64();
        let speeds = (
            inst.axis(grid.spec.x_axis).speed_deg_per_s,
            inst.axis(grid.spec.y_axis).speed_deg_per_s,
        );
        let t = Instant::now();
        let roadmap = roadmap::build(&grid, speeds)?;
        Ok(PlannerMap {
            grid,
            roadmap,
            grid_time_s,
            roadmap_time_s: t.elapsed().as_secs_f64(),
        })
    }

    pub fn spec(&self) -> &PlaneSpec {
        &self.grid.spec
    }

    /// Plane coordinates (x, y) of a pose, motor degrees.
    pub fn plane_of(&self, q: &Pose) -> [f64; 2] {
        [q.get(self.spec().x_axis), q.get(self.spec().y_axis)]
    }
}

/// A planning question.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanRequest {
    pub start: Pose,
    pub goal: Pose,
    pub strategy: Strategy,
    /// How the motors run each segment (verified in this mode).
    pub mode: MotionMode,
    pub speeds: [Option<f64>; 6],
    pub use_acceleration: bool,
}

impl PlanRequest {
    pub fn new(start: Pose, goal: Pose) -> Self {
        PlanRequest {
            start,
            goal,
            strategy: Strategy::Shortest,
            mode: MotionMode::Simultaneous,
            speeds: [None; 6],
            use_acceleration: true,
        }
    }
}

/// A verified path.
#[derive(Clone, Debug, PartialEq)]
pub struct PlannedPath {
    /// Full poses, start first, goal last (motor degrees).
    pub waypoints: Vec<Pose>,
    /// True when the answer is the direct move.
    pub direct: bool,
    /// Length of the waypoint polyline in the configuration plane (its chords), degrees; the
    /// driven trace is longer where it dog-legs.
    pub length_deg: f64,
    /// Sum of the segments' motion durations, seconds.
    pub travel_time_s: f64,
    /// Smallest body distance along the verified motions, metres.
    pub min_clearance_m: f64,
    /// Smallest distance of the driven plane trace of the whole path to the forbidden region
    /// (the map's cell squares), degrees: exact without ramps, a lower bound within 0.05 cell
    /// with them.
    pub min_clearance_deg: f64,
}

/// The answer of the planner. Every variant but `Found` carries a reason a person can act on.
/// Its words at the edges are the proto's (`api::convert::pb_plan_outcome`, `api::vocab`).
#[derive(Clone, Debug, PartialEq)]
pub enum PlanOutcome {
    Found(PlannedPath),
    StartBlocked(String),
    GoalBlocked(String),
    /// Start and goal lie in different free regions (or cannot reach the road map).
    NoPath(String),
    /// The planner stopped (work budget, deadline, cancellation) before it found and verified a
    /// path: no path is returned.
    Undecided(String),
}

impl PlanOutcome {
    pub fn found(&self) -> Option<&PlannedPath> {
        match self {
            PlanOutcome::Found(p) => Some(p),
            _ => None,
        }
    }

    pub fn reason(&self) -> String {
        match self {
            PlanOutcome::Found(p) if p.direct => "direct move is safe".into(),
            PlanOutcome::Found(p) => format!("path with {} waypoints", p.waypoints.len()),
            PlanOutcome::StartBlocked(r)
            | PlanOutcome::GoalBlocked(r)
            | PlanOutcome::NoPath(r)
            | PlanOutcome::Undecided(r) => r.clone(),
        }
    }
}

/// Number of road-map nodes tried when retracting start and goal.
const RETRACT_CANDIDATES: usize = 48;
/// Depth of midpoint subdivision when a segment fails the sweep check in the motor mode.
const MAX_SPLIT_DEPTH: u32 = 6;

struct Ctx<'a> {
    checker: &'a StateChecker,
    cor: Corridor<'a>,
    budget: &'a Budget,
}

impl Ctx<'_> {
    fn sweep(&self, a: &Pose, b: &Pose) -> Verdict {
        match check_motion_within(self.checker, &self.cor.command(a, b), self.budget) {
            Ok(v) => v,
            Err(e) => Verdict {
                outcome: Outcome::Contact,
                reason: e.to_string(),
                contact: None,
                last_safe_time_s: 0.0,
                last_safe_fraction: 0.0,
                last_safe_pose: *a,
                min_clearance_m: 0.0,
                duration_s: 0.0,
                tolerance_m: 0.0,
                distance_queries: 0,
            },
        }
    }

    /// Verifies a -> b in the motor mode, splitting it at midpoints (in the plane) where the
    /// real motion fails the sweep check. Appends the verified poses after `a`.
    fn verify(&self, a: [f64; 2], b: [f64; 2], depth: u32, out: &mut Vec<(Pose, Verdict)>) -> bool {
        let (pa, pb) = (self.cor.pose(a), self.cor.pose(b));
        let v = self.sweep(&pa, &pb);
        if v.safe() {
            out.push((pb, v));
            return true;
        }
        if depth == 0 || self.budget.stopped().is_some() {
            return false;
        }
        let m = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
        self.verify(a, m, depth - 1, out) && self.verify(m, b, depth - 1, out)
    }
}

impl Ctx<'_> {
    /// The direct move from `req.start` to `req.goal` (plane points `s`, `g`): `Found` when
    /// [`takes_direct`] takes it (with `clearance_deg()`, its driven trace's plane
    /// clearance), `Undecided` when the budget ran out, `None` when it is not taken.
    fn direct(
        &self,
        req: &PlanRequest,
        (s, g): ([f64; 2], [f64; 2]),
        clearance_deg: impl FnOnce() -> f64,
    ) -> Option<PlanOutcome> {
        let direct = self.sweep(&req.start, &req.goal);
        if let Some(out) = self.stopped() {
            return Some(out);
        }
        takes_direct(req.strategy, &direct).then(|| {
            PlanOutcome::Found(PlannedPath {
                waypoints: vec![req.start, req.goal],
                direct: true,
                length_deg: (g[0] - s[0]).hypot(g[1] - s[1]),
                travel_time_s: direct.duration_s,
                min_clearance_m: direct.min_clearance_m,
                min_clearance_deg: clearance_deg(),
            })
        })
    }

    /// The reason to stop planning, as an outcome (`None`: go on).
    fn stopped(&self) -> Option<PlanOutcome> {
        self.budget.stopped().map(|stop| {
            PlanOutcome::Undecided(format!(
                "no path: the planner stopped before it found a verified path ({stop} after {} steps)",
                self.budget.spent()
            ))
        })
    }
}

fn limits(checker: &StateChecker, which: &'static str, q: &Pose) -> Result<(), MotionError> {
    let inst = checker.instrument();
    if let Some(a) = q.first_non_finite() {
        return Err(MotionError::NotFinite {
            field: FieldPath::of(which).axis(a),
            value: q.get(a),
        });
    }
    within_limits(inst, &FieldPath::of(which), q)
}

fn blocked(checker: &StateChecker, q: &Pose) -> Option<String> {
    let r = checker.check_pose(q);
    r.collides
        .then(|| format!("in collision at {q}: {}", r.contacts_text()))
}

/// Plans a path with the default [`Budget`]. The checker must carry the obstacles the answer
/// is for; the map may be older (every segment is re-verified). Maps at other values of the
/// off-plane arm are built for this call only; the daemon keeps them with its map
/// ([`plan_with`]). A request that cannot be planned (a pose out of limits or not finite, a
/// speed out of range, a bad order) is an error naming its field (`goal.a2`, `speeds.a4`),
/// not an outcome.
pub fn plan(
    checker: &StateChecker,
    map: &PlannerMap,
    req: &PlanRequest,
) -> Result<PlanOutcome, MotionError> {
    plan_with(checker, map, &ArmMaps::new(2), 0, req, &Budget::default())
}

/// [`plan`] with a cache of maps at other values of the off-plane arm (`tag` names the
/// obstacles the checker carries; cached maps are kept per tag), within `budget` (shared by
/// every sweep check of the plan): when it runs out the answer is
/// [`PlanOutcome::Undecided`], never an unverified path.
pub fn plan_with(
    checker: &StateChecker,
    map: &PlannerMap,
    arm_maps: &ArmMaps,
    tag: u64,
    req: &PlanRequest,
    budget: &Budget,
) -> Result<PlanOutcome, MotionError> {
    limits(checker, "start", &req.start)?;
    limits(checker, "goal", &req.goal)?;
    check_speeds(&req.speeds)?;
    let cor = Corridor::new(checker, map, req);
    Trajectory::new(checker.instrument(), &cor.command(&req.start, &req.goal)).map_err(|e| {
        MotionError::BadCommand {
            field: e.field,
            message: e.message,
        }
    })?;
    if let Some(r) = blocked(checker, &req.start) {
        return Ok(PlanOutcome::StartBlocked(format!("start {r}")));
    }
    if let Some(r) = blocked(checker, &req.goal) {
        return Ok(PlanOutcome::GoalBlocked(format!("goal {r}")));
    }
    // The plane map at the start's value of the off-plane arm; the arm moves on the way if
    // the goal's differs.
    Ok(match arm::maps_for(checker, map, arm_maps, tag, req) {
        Err(reason) => PlanOutcome::NoPath(reason),
        Ok((ms, None)) => plan_plane(checker, &ms, req, budget),
        Ok((ms, Some(mg))) => arm::plan(checker, &ms, &mg, req, budget),
    })
}

/// Plans start -> goal in one plane map (the off-plane arm at the map's value; start and goal
/// checked by [`plan_with`]), within `budget`.
fn plan_plane(
    checker: &StateChecker,
    map: &PlannerMap,
    req: &PlanRequest,
    budget: &Budget,
) -> PlanOutcome {
    let cor = Corridor::new(checker, map, req);
    let ctx = Ctx {
        checker,
        cor,
        budget,
    };
    let cor = &ctx.cor;
    let required = checker.instrument().params.cspace.min_clearance_deg;
    let (s, g) = (map.plane_of(&req.start), map.plane_of(&req.goal));
    let end_need = |p: [f64; 2], q: [f64; 2]| {
        required.min(cor.clearance(p)).min(cor.clearance(q)) - cor.slack_deg
    };

    // 1. The direct move (`shortest` only) when the sweep check passes it, whatever its plane
    //    clearance: the plane promise is the planned path's (a direct move the sweep check
    //    passes is what the caller's move would be, and a detour would cost it up to 10x the
    //    time, issue 26).
    if req.strategy == Strategy::Shortest {
        let clearance = || {
            cor.trace_poses(&req.start, &req.goal)
                .map_or(0.0, |t| cor.trace_clearance(&t))
        };
        if let Some(out) = ctx.direct(req, (s, g), clearance) {
            return out;
        }
    }

    // 2. Same free region?
    let rm = &map.roadmap;
    let (rs, rg) = (rm.region_near(s[0], s[1]), rm.region_near(g[0], g[1]));
    match (rs, rg) {
        (Some(a), Some(b)) if a != b => {
            return PlanOutcome::NoPath(format!(
                "start and goal lie in different free regions of the configuration plane ({a} and {b}): no collision-free motion joins them"
            ))
        }
        (None, _) | (_, None) => {
            return PlanOutcome::NoPath("start or goal is not in a free region of the map (map resolution too coarse here?)".into())
        }
        _ => {}
    }
    let region = rs.unwrap_or(0);

    // 3. Retract: the nearest road-map node reachable by a verified move whose driven trace
    //    keeps the plane clearance; else one whose chord keeps it (waypoints are inserted on
    //    it later); else any whose chord stays free.
    let retract = |p: [f64; 2]| {
        let candidates: Vec<_> = rm
            .nearest_nodes(p[0], p[1], RETRACT_CANDIDATES)
            .into_iter()
            .filter(|n| rm.node_region(*n) == Some(region))
            .collect();
        let at = |n: &petgraph::graph::NodeIndex| {
            let w = rm.node(*n).expect("node");
            [w.x_deg, w.y_deg]
        };
        let tiers: [&dyn Fn([f64; 2]) -> bool; 3] = [
            &|q| cor.keeps(p, q, end_need(p, q)),
            &|q| cor.chord_keeps(p, q, end_need(p, q)),
            &|q| cor.chord_keeps(p, q, 0.0),
        ];
        tiers.iter().find_map(|ok| {
            candidates
                .iter()
                .find(|n| {
                    ok(at(n))
                        && ctx.budget.stopped().is_none()
                        && ctx.verify(p, at(n), 2, &mut Vec::new())
                })
                .copied()
        })
    };
    let (entry, exit) = (retract(s), retract(g));
    if let Some(out) = ctx.stopped() {
        return out;
    }
    let (Some(entry), Some(exit)) = (entry, exit) else {
        return PlanOutcome::NoPath(
            "the road map cannot be reached from the start or the goal by a verified move".into(),
        );
    };
    // 4. A* at the request's speeds, on edges that keep the configured clearance, or if no
    //    route does, what the widest route keeps.
    let Some(widest) = rm.widest_bottleneck(entry, exit) else {
        return PlanOutcome::NoPath("start and goal are not joined by the road map".into());
    };
    let floor = required.min(widest);
    let cost = Cost::Berth {
        floor_deg: floor,
        weight: match req.strategy {
            Strategy::Shortest => 0.0,
            Strategy::Clearance => 4.0,
        },
    };
    let Some(nodes) = rm.shortest_path_paced(entry, exit, cost, cor.pace()) else {
        return PlanOutcome::NoPath("start and goal are not joined by the road map".into());
    };
    // Points with the road-map node they are (start and goal are none).
    let mut tagged = vec![(s, None)];
    tagged.extend(nodes.iter().map(|n| {
        let w = rm.node(*n).expect("node");
        ([w.x_deg, w.y_deg], Some(*n))
    }));
    tagged.push((g, None));
    tagged.dedup_by(|b, a| a.0 == b.0);
    let pts: Vec<[f64; 2]> = tagged.iter().map(|t| t.0).collect();

    // 5. Shortcuts and inserted waypoints, on the driven trace (see `route`). Chord clearances
    //    of road-map edges are the ones the map stored; the ends are measured.
    let chord: Vec<f64> = tagged
        .windows(2)
        .map(|w| match (w[0].1, w[1].1) {
            (Some(a), Some(b)) => rm
                .graph()
                .edges_connecting(a, b)
                .map(|e| e.weight().min_clearance_deg)
                .fold(f64::NEG_INFINITY, f64::max),
            _ => f64::NEG_INFINITY,
        })
        .zip(pts.windows(2))
        .map(|(c, w)| {
            if c.is_finite() {
                c
            } else {
                rm.min_clearance_along(w[0], w[1])
            }
        })
        .collect();
    let berth = tagged
        .windows(2)
        .zip(&chord)
        .filter(|(w, _)| w[0].1.is_some() && w[1].1.is_some())
        .map(|(_, c)| *c)
        .fold(f64::INFINITY, f64::min);
    let need = route::Need {
        required_deg: required,
        strategy: req.strategy,
        slack_deg: cor.slack_deg,
        berth_deg: berth,
    };
    let pts = route::shorten(cor, &pts, &chord, need, &|| ctx.budget.stopped().is_some());
    if let Some(out) = ctx.stopped() {
        return out;
    }

    // 6. Verify every segment in the motor mode (start and goal poses exactly as given).
    let mut verified: Vec<(Pose, Verdict)> = Vec::new();
    let start_plane = cor.pose(s);
    if start_plane != req.start {
        let v = ctx.sweep(&req.start, &start_plane);
        if let Some(out) = ctx.stopped() {
            return out;
        }
        if !v.safe() {
            return PlanOutcome::NoPath(format!(
                "cannot move into the planning plane: {}",
                v.reason
            ));
        }
        verified.push((start_plane, v));
    }
    for w in pts.windows(2) {
        if !ctx.verify(w[0], w[1], MAX_SPLIT_DEPTH, &mut verified) {
            if let Some(out) = ctx.stopped() {
                return out;
            }
            return PlanOutcome::NoPath(format!(
                "the road-map path from ({:.2}, {:.2}) to ({:.2}, {:.2}) deg fails the sweep check (map older than the obstacles?)",
                w[0][0], w[0][1], w[1][0], w[1][1]
            ));
        }
    }
    let goal_plane = cor.pose(g);
    if goal_plane != req.goal {
        let v = ctx.sweep(&goal_plane, &req.goal);
        if let Some(out) = ctx.stopped() {
            return out;
        }
        if !v.safe() {
            return PlanOutcome::NoPath(format!(
                "cannot move from the planning plane to the goal: {}",
                v.reason
            ));
        }
        verified.push((req.goal, v));
    }
    let mut waypoints = vec![req.start];
    waypoints.extend(verified.iter().map(|(p, _)| *p));
    let traces: Vec<PlaneTrace> = waypoints
        .windows(2)
        .filter_map(|w| cor.trace_poses(&w[0], &w[1]))
        .collect();
    PlanOutcome::Found(PlannedPath {
        length_deg: waypoints
            .windows(2)
            .map(|w| {
                let (a, b) = (map.plane_of(&w[0]), map.plane_of(&w[1]));
                (b[0] - a[0]).hypot(b[1] - a[1])
            })
            .sum(),
        travel_time_s: verified.iter().map(|(_, v)| v.duration_s).sum(),
        min_clearance_m: verified
            .iter()
            .map(|(_, v)| v.min_clearance_m)
            .fold(f64::INFINITY, f64::min),
        min_clearance_deg: traces
            .iter()
            .map(|t| cor.trace_clearance(t))
            .fold(f64::INFINITY, f64::min),
        waypoints,
        direct: false,
    })
}

/// The driven plane trace of a planned path as plane poses (for pictures: straight lines
/// between these poses follow the motion the motors drive, not the chords).
pub fn driven_trace(
    checker: &StateChecker,
    map: &PlannerMap,
    req: &PlanRequest,
    waypoints: &[Pose],
) -> Vec<Pose> {
    let cor = Corridor::new(checker, map, req);
    cor.path_trace(waypoints)
        .into_iter()
        .map(|p| cor.pose(p))
        .collect()
}

/// Axis names of the plane (for output).
pub fn plane_axes(map: &PlannerMap) -> (Axis, Axis) {
    (map.spec().x_axis, map.spec().y_axis)
}

/// Shared map handle.
pub type SharedMap = Arc<PlannerMap>;
