//! The off-plane arm: a6 for fixed kf (the plane is a4 × a2), a2 for fixed ki (a4 × a6).
//!
//! A plane map is sampled with that arm at one value. A request whose start and goal hold it
//! at another value is planned on a map at that value ([`ArmMaps`], built on demand and
//! cached). When start and goal differ in it (after a change of kf, say), the arm has to move
//! somewhere, alone, at a plane point P: the path is start → P on the map at the start's
//! value, the arm move at P, then P → goal on the map at the goal's value. P must be a point
//! where the arm's sweep is free and where the two maps join (P lies in the start's free
//! region of the first map and in the goal's free region of the second). The candidates are
//! the start, the goal, points on the chord between them and the road-map nodes of both maps,
//! then a lattice over the plane (about 40 × 40), each list in order of the least cruise time
//! through them, those that keep the plane clearance in both maps first; at most 512 sweeps.
//! `no path` only when none of them has a free sweep (or none joins the maps), and the reason
//! says at the start, at the goal and how many points were tried.
//!
//! Unless the direct move is taken (`shortest` and the sweep check passes it): then the arm
//! moves with the plane axes, in one command. Its plane clearance is then measured in the maps of
//! the two end values of the arm; the values in between are covered by the sweep check only.

use std::collections::VecDeque;
use std::sync::{Arc, Mutex};

use super::corridor::Corridor;
use super::{plan_plane, Ctx, PlanOutcome, PlanRequest, PlannedPath, PlannerMap, Strategy};
use crate::collision::{Budget, StateChecker};
use crate::model::Axis;
use crate::roadmap::RoadmapError;

/// Values of the off-plane arm closer than this share a map, degrees (far below any cell;
/// such a difference is driven by the sweep-checked moves between the plane and the end
/// poses, e.g. a goal at a6 = 83.95688 from kinematics after a start typed as 83.957).
pub const SAME_ARM_DEG: f64 = 0.01;
/// Maps kept per snapshot for other values of the off-plane arm.
pub const ARM_MAP_CAPACITY: usize = 4;
/// Arm sweeps tried at most when looking for where the arm can move.
const MAX_ARM_SWEEPS: usize = 512;
/// Candidate points whose legs are planned at most (each costs two plane plans).
const MAX_LEG_TRIES: usize = 4;
/// Points on the chord start -> goal among the first candidates.
const CHORD_POINTS: usize = 16;
/// The lattice tried last has about this many points per side.
const LATTICE_SIDE: usize = 40;

/// The axis outside the plane of a map (a6 when the plane is a4 × a2, a2 when a4 × a6).
pub fn off_plane_axis(map: &PlannerMap) -> Axis {
    match map.spec().y_axis {
        Axis::A2 => Axis::A6,
        _ => Axis::A2,
    }
}

/// Plane maps at other values of the off-plane arm, built on demand: a small cache, least
/// recently used out first. Entries are keyed by the value and a caller's `tag` (the daemon
/// passes the obstacle version the checker carries), so a map is never reused for other
/// obstacles.
pub struct ArmMaps {
    capacity: usize,
    entries: Mutex<VecDeque<(u64, u64, Arc<PlannerMap>)>>,
}

impl ArmMaps {
    pub fn new(capacity: usize) -> ArmMaps {
        ArmMaps {
            capacity: capacity.max(1),
            entries: Mutex::new(VecDeque::new()),
        }
    }

    /// Maps held now.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, VecDeque<(u64, u64, Arc<PlannerMap>)>> {
        self.entries.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// True when the map at `value_deg` for obstacles `tag` is cached.
    pub fn contains(&self, value_deg: f64, tag: u64) -> bool {
        let key = value_deg.to_bits();
        self.lock().iter().any(|(v, t, _)| *v == key && *t == tag)
    }

    /// The map like `main` (same plane, resolution and held angles) with the off-plane arm
    /// at `value_deg`, for obstacles `tag`: from the cache, or built now (on the current rayon
    /// pool; the lock is not held while building, so two threads asking at once may both
    /// build, and one result is kept).
    pub fn get(
        &self,
        checker: &StateChecker,
        main: &PlannerMap,
        value_deg: f64,
        tag: u64,
    ) -> Result<Arc<PlannerMap>, RoadmapError> {
        let key = value_deg.to_bits();
        {
            let mut e = self.lock();
            if let Some(k) = e.iter().position(|(v, t, _)| *v == key && *t == tag) {
                let hit = e.remove(k).expect("entry");
                let map = hit.2.clone();
                e.push_front(hit);
                return Ok(map);
            }
        }
        let mut spec = main.spec().clone();
        spec.base.set(off_plane_axis(main), value_deg);
        let map = Arc::new(PlannerMap::build_spec(checker, spec)?);
        let mut e = self.lock();
        if let Some(k) = e.iter().position(|(v, t, _)| *v == key && *t == tag) {
            return Ok(e[k].2.clone());
        }
        e.push_front((key, tag, map.clone()));
        e.truncate(self.capacity);
        Ok(map)
    }
}

/// Either the main map or one from the cache.
pub enum MapRef<'a> {
    Main(&'a PlannerMap),
    Cached(Arc<PlannerMap>),
}

impl std::ops::Deref for MapRef<'_> {
    type Target = PlannerMap;
    fn deref(&self) -> &PlannerMap {
        match self {
            MapRef::Main(m) => m,
            MapRef::Cached(m) => m,
        }
    }
}

/// The map for the off-plane arm at `value_deg`: `main` when it was sampled there.
pub fn map_at<'a>(
    checker: &StateChecker,
    main: &'a PlannerMap,
    maps: &ArmMaps,
    tag: u64,
    value_deg: f64,
) -> Result<MapRef<'a>, String> {
    let o = off_plane_axis(main);
    if (main.spec().base.get(o) - value_deg).abs() <= SAME_ARM_DEG {
        return Ok(MapRef::Main(main));
    }
    maps.get(checker, main, value_deg, tag)
        .map(MapRef::Cached)
        .map_err(|e| format!("the plane map with {o} at {value_deg:.3} deg failed to build: {e}"))
}

/// True when planning `req` builds no map: the main map or the cache has one at the start's
/// and at the goal's value of the off-plane arm.
pub fn maps_ready(main: &PlannerMap, maps: &ArmMaps, tag: u64, req: &PlanRequest) -> bool {
    let o = off_plane_axis(main);
    let base = main.spec().base.get(o);
    [req.start.get(o), req.goal.get(o)]
        .into_iter()
        .all(|v| (base - v).abs() <= SAME_ARM_DEG || maps.contains(v, tag))
}

/// The maps for a request: at the start's value of the off-plane arm, and at the goal's when
/// that differs.
#[allow(clippy::type_complexity)]
pub(super) fn maps_for<'a>(
    checker: &StateChecker,
    main: &'a PlannerMap,
    maps: &ArmMaps,
    tag: u64,
    req: &PlanRequest,
) -> Result<(MapRef<'a>, Option<MapRef<'a>>), String> {
    let o = off_plane_axis(main);
    let (vs, vg) = (req.start.get(o), req.goal.get(o));
    let ms = map_at(checker, main, maps, tag, vs)?;
    if (vs - vg).abs() <= SAME_ARM_DEG {
        return Ok((ms, None));
    }
    Ok((ms, Some(map_at(checker, main, maps, tag, vg)?)))
}

/// Plans a request whose start and goal differ in the off-plane arm: `ms` is the map at the
/// start's value, `mg` the map at the goal's. Every sweep check and both legs share `budget`;
/// when it runs out the answer is [`PlanOutcome::Undecided`].
pub fn plan(
    checker: &StateChecker,
    ms: &PlannerMap,
    mg: &PlannerMap,
    req: &PlanRequest,
    budget: &Budget,
) -> PlanOutcome {
    let o = off_plane_axis(ms);
    let (cs, cg) = (
        Corridor::new(checker, ms, req),
        Corridor::new(checker, mg, req),
    );
    let required = checker.instrument().params.cspace.min_clearance_deg;
    let (s, g) = (ms.plane_of(&req.start), mg.plane_of(&req.goal));
    let need = required.min(cs.clearance(s)).min(cg.clearance(g)) - cs.slack_deg;

    let ctx = Ctx {
        checker,
        cor: cs,
        budget,
    };
    let cs = &ctx.cor;
    // 1. The direct move, arm and plane axes together (`shortest` only), when the sweep check
    //    passes it ([`super::takes_direct`]); its plane clearance is measured in both maps.
    if req.strategy == Strategy::Shortest {
        let clearance = || {
            cs.trace_poses(&req.start, &req.goal)
                .map_or(0.0, |t| cs.trace_clearance(&t).min(cg.trace_clearance(&t)))
        };
        if let Some(out) = ctx.direct(req, (s, g), clearance) {
            return out;
        }
    }

    // 2. Where the maps join: the start, the goal, the road-map nodes of both maps.
    let (rs, rg) = (
        ms.roadmap.region_near(s[0], s[1]),
        mg.roadmap.region_near(g[0], g[1]),
    );
    let (Some(rs), Some(rg)) = (rs, rg) else {
        return PlanOutcome::NoPath(
            "start or goal is not in a free region of its map (map resolution too coarse here?)"
                .into(),
        );
    };
    let nodes = |m: &PlannerMap| -> Vec<[f64; 2]> {
        let g = m.roadmap.graph();
        g.node_indices().map(|n| [g[n].x_deg, g[n].y_deg]).collect()
    };
    let pace = cs.pace();
    // Candidates that join the maps, those keeping the clearance in both first, then by the
    // least cruise time start -> P -> goal (stable: the start and the goal first among equals).
    let rank = |points: Vec<[f64; 2]>| {
        let mut c: Vec<(bool, f64, [f64; 2])> = points
            .into_iter()
            .filter(|p| {
                ms.roadmap.region_near(p[0], p[1]) == Some(rs)
                    && mg.roadmap.region_near(p[0], p[1]) == Some(rg)
            })
            .map(|p| {
                let wide = cs.clears(p, need) && cg.clears(p, need);
                let t =
                    pace.time_s(p[0] - s[0], p[1] - s[1]) + pace.time_s(g[0] - p[0], g[1] - p[1]);
                (!wide, t, p)
            })
            .collect();
        c.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        c.dedup_by(|b, a| a.2 == b.2);
        c
    };
    // First the start, the goal, points on the chord between them and the road-map nodes of
    // both maps; if none will do, a lattice over the whole plane.
    let mut first = vec![s, g];
    first.extend((1..CHORD_POINTS).map(|k| {
        let t = k as f64 / CHORD_POINTS as f64;
        [s[0] + t * (g[0] - s[0]), s[1] + t * (g[1] - s[1])]
    }));
    first.extend(nodes(ms));
    first.extend(nodes(mg));
    let spec = ms.spec();
    let (si, sj) = (
        spec.nx.div_ceil(LATTICE_SIDE).max(1),
        spec.ny.div_ceil(LATTICE_SIDE).max(1),
    );
    let lattice = || {
        (0..spec.nx)
            .step_by(si)
            .flat_map(|i| {
                (0..spec.ny)
                    .step_by(sj)
                    .map(move |j| [spec.x_of(i), spec.y_of(j)])
            })
            .collect::<Vec<_>>()
    };

    // 3. The first candidate whose arm sweep is free and whose legs are found.
    let mut at_start = None;
    let mut at_goal = None;
    let (mut swept, mut legs_tried) = (0, 0);
    let mut last_leg_failure = None;
    let mut tried: Vec<[f64; 2]> = Vec::new();
    for phase in 0..2 {
        let cands = if phase == 0 {
            rank(first.clone())
        } else {
            rank(lattice())
        };
        for &(_, _, p) in &cands {
            if swept == MAX_ARM_SWEEPS || legs_tried == MAX_LEG_TRIES {
                break;
            }
            if tried.contains(&p) {
                continue;
            }
            tried.push(p);
            swept += 1;
            let (ps, pg) = (cs.pose(p), cg.pose(p));
            let v = ctx.sweep(&ps, &pg);
            if let Some(out) = ctx.stopped() {
                return out;
            }
            if !v.safe() {
                if p == s {
                    at_start = Some(v.reason);
                } else if p == g {
                    at_goal = Some(v.reason);
                }
                continue;
            }
            legs_tried += 1;
            let to_p = PlanRequest {
                goal: ps,
                ..req.clone()
            };
            let from_p = PlanRequest {
                start: pg,
                ..req.clone()
            };
            match (
                plan_plane(checker, ms, &to_p, budget),
                plan_plane(checker, mg, &from_p, budget),
            ) {
                (PlanOutcome::Found(a), PlanOutcome::Found(b)) => {
                    let arm_deg = cs.clearance(p).min(cg.clearance(p));
                    return PlanOutcome::Found(join(a, (pg, v), b, arm_deg));
                }
                (out @ PlanOutcome::Undecided(_), _) | (_, out @ PlanOutcome::Undecided(_)) => {
                    return out
                }
                (PlanOutcome::Found(_), other) | (other, _) => {
                    last_leg_failure = Some(other.reason())
                }
            }
        }
    }
    if swept == 0 {
        return PlanOutcome::NoPath(format!(
            "{o} must move from {:.3} to {:.3} deg, but the plane maps at the two values do not join: no point lies in the start's free region at the one and in the goal's at the other",
            req.start.get(o),
            req.goal.get(o)
        ));
    }
    let mut why = format!(
        "{o} must move from {:.3} to {:.3} deg and there is no point on the way where it can",
        req.start.get(o),
        req.goal.get(o)
    );
    if let Some(r) = at_start {
        why += &format!("; at the start: {r}");
    }
    if let Some(r) = at_goal {
        why += &format!("; at the goal: {r}");
    }
    match last_leg_failure {
        Some(r) => why += &format!("; where its sweep is free, the path there fails: {r}"),
        None => {
            why += &format!(
                "; its sweep collides at all {swept} points tried where the plane maps at both values join (start, goal, chord, road-map nodes, a {LATTICE_SIDE} x {LATTICE_SIDE} lattice)"
            )
        }
    }
    PlanOutcome::NoPath(why)
}

/// start → P (path a), the arm move at P (ending at pose `pg`), P → goal (path b).
fn join(
    a: PlannedPath,
    (pg, v): (crate::model::Pose, crate::collision::Verdict),
    b: PlannedPath,
    arm_point_deg: f64,
) -> PlannedPath {
    let mut waypoints = a.waypoints.clone();
    waypoints.push(pg);
    waypoints.extend(b.waypoints.iter().skip(1));
    waypoints.dedup();
    PlannedPath {
        waypoints,
        direct: false,
        length_deg: a.length_deg + b.length_deg,
        travel_time_s: a.travel_time_s + v.duration_s + b.travel_time_s,
        min_clearance_m: a
            .min_clearance_m
            .min(v.min_clearance_m)
            .min(b.min_clearance_m),
        min_clearance_deg: a
            .min_clearance_deg
            .min(b.min_clearance_deg)
            .min(arm_point_deg),
    }
}
