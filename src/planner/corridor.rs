//! The corridor: every promise of the planner about the plane is tested on the driven trace
//! of a segment ([`Trajectory::plane_trace`]) in the requested motor mode, speeds and ramps,
//! never on the straight chord between its waypoints.
//!
//! A segment a → b *keeps* a clearance `need` when every point of its trace is at least
//! `need` from the forbidden region, to within [`Corridor::tol_deg`] (0.05 cell): the trace
//! polyline is tested at `need + error_deg` (its stated distance from the true curve), and the
//! clearance decision itself is exact to 0.05 cell. Callers ask for the configured clearance
//! less [`Corridor::slack_deg`] (half a cell, the map's own resolution): demanding more buys
//! waypoints, i.e. motor stops, for what the map cannot resolve.
//!
//! Where the chord keeps the clearance but its trace does not (a dog-leg cuts a corner),
//! [`Corridor::follow`] inserts waypoints on the chord, each as far along as the trace of
//! the piece before it allows (greedy, so as few as the corridor allows along that chord).

use crate::collision::{DriveCommand, MotionMode, PlaneTrace, StateChecker, Trajectory};
use crate::model::Pose;
use crate::roadmap::Pace;

use super::{PlanRequest, PlannerMap};

/// Most waypoints inserted on one chord.
const MAX_INSERTED: usize = 24;
/// Bisection steps when searching how far along a chord a trace may go (1/1024 of the chord).
const BISECT_STEPS: u32 = 10;

/// Trace and clearance queries for one plan request.
pub struct Corridor<'a> {
    checker: &'a StateChecker,
    map: &'a PlannerMap,
    req: &'a PlanRequest,
    /// Accuracy of the trace polyline and of the clearance decisions, degrees (0.05 cell).
    pub tol_deg: f64,
    /// How far a trace may dip below the clearance it keeps, degrees (half a cell).
    pub slack_deg: f64,
}

impl<'a> Corridor<'a> {
    pub fn new(checker: &'a StateChecker, map: &'a PlannerMap, req: &'a PlanRequest) -> Self {
        let s = map.spec();
        Corridor {
            checker,
            map,
            req,
            tol_deg: 0.05 * s.dx_deg.min(s.dy_deg),
            slack_deg: 0.5 * s.dx_deg.min(s.dy_deg),
        }
    }

    /// The pose at plane point p (held angles as the map was sampled).
    pub fn pose(&self, p: [f64; 2]) -> Pose {
        self.map.spec().pose_at(p[0], p[1])
    }

    /// The drive command a → b as the request drives it.
    pub fn command(&self, a: &Pose, b: &Pose) -> DriveCommand {
        let mut cmd = DriveCommand::to_pose(*a, b);
        cmd.mode = self.req.mode.clone();
        cmd.speeds = self.req.speeds;
        cmd.use_acceleration = self.req.use_acceleration;
        cmd
    }

    /// The motion a → b (poses), or `None` for a command the trajectory model refuses (bad
    /// speeds or order; the planner checks those up front).
    pub fn trajectory(&self, a: &Pose, b: &Pose) -> Option<Trajectory> {
        Trajectory::new(self.checker.instrument(), &self.command(a, b)).ok()
    }

    /// The driven plane trace of the move between two poses.
    pub fn trace_poses(&self, a: &Pose, b: &Pose) -> Option<PlaneTrace> {
        let s = self.map.spec();
        self.trajectory(a, b)
            .map(|t| t.plane_trace(s.x_axis, s.y_axis, self.tol_deg))
    }

    fn trace(&self, a: [f64; 2], b: [f64; 2]) -> Option<PlaneTrace> {
        self.trace_poses(&self.pose(a), &self.pose(b))
    }

    /// Plane clearance at p, degrees.
    pub fn clearance(&self, p: [f64; 2]) -> f64 {
        self.map.roadmap.clearance_at(p[0], p[1])
    }

    /// Whether the plane clearance at p is at least `need` degrees (`clearance(p) >= need`,
    /// decided faster).
    pub fn clears(&self, p: [f64; 2], need: f64) -> bool {
        self.map.roadmap.clear_at(p[0], p[1], need)
    }

    /// Whether the trace keeps `need` degrees (within `tol_deg`).
    pub fn trace_keeps(&self, t: &PlaneTrace, need: f64) -> bool {
        let rm = &self.map.roadmap;
        if t.points.len() == 1 {
            return self.clearance(t.points[0]) >= need - self.tol_deg;
        }
        t.pieces()
            .all(|(p, q)| rm.clears_along(p, q, need + t.error_deg))
    }

    /// Whether the driven trace of the plane move a → b keeps `need`.
    pub fn keeps(&self, a: [f64; 2], b: [f64; 2], need: f64) -> bool {
        self.trace(a, b).is_some_and(|t| self.trace_keeps(&t, need))
    }

    /// Whether the straight chord a → b keeps `need` (the limit of what waypoints inserted on
    /// it can achieve).
    pub fn chord_keeps(&self, a: [f64; 2], b: [f64; 2], need: f64) -> bool {
        self.map.roadmap.clears_along(a, b, need)
    }

    /// The plane clearance along a trace, degrees: exact on its polyline, less the polyline's
    /// stated error (0 without ramps), so a lower bound for the motion.
    pub fn trace_clearance(&self, t: &PlaneTrace) -> f64 {
        let rm = &self.map.roadmap;
        if t.points.len() == 1 {
            return self.clearance(t.points[0]);
        }
        let m = t
            .pieces()
            .map(|(p, q)| rm.min_clearance_along(p, q))
            .fold(f64::INFINITY, f64::min);
        (m - t.error_deg).max(0.0)
    }

    /// Travel time of the plane move a → b with ramps, seconds (infinite if refused).
    pub fn time_s(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        self.trajectory(&self.pose(a), &self.pose(b))
            .map_or(f64::INFINITY, |t| t.duration_s())
    }

    /// The cruising pace of the plane axes in this request (for road-map edge costs).
    pub fn pace(&self) -> Pace {
        let inst = self.checker.instrument();
        let s = self.map.spec();
        let v = |a: crate::model::Axis| {
            self.req.speeds[a.index()].unwrap_or(inst.axis(a).speed_deg_per_s)
        };
        Pace {
            speeds: (v(s.x_axis), v(s.y_axis)),
            sequential: matches!(self.req.mode, MotionMode::Sequential(_)),
        }
    }

    /// The driven plane trace of a whole path (motor degrees): the traces of its segments
    /// joined, for pictures and samplers.
    pub fn path_trace(&self, waypoints: &[Pose]) -> Vec<[f64; 2]> {
        let mut out: Vec<[f64; 2]> = Vec::new();
        for w in waypoints.windows(2) {
            if let Some(t) = self.trace_poses(&w[0], &w[1]) {
                let skip = usize::from(out.last() == t.points.first());
                out.extend(t.points.into_iter().skip(skip));
            }
        }
        out
    }

    /// Waypoints on the chord a → b (b last, a not included) such that the trace of every
    /// piece keeps `need`; `None` if that takes more than [`MAX_INSERTED`] waypoints or the
    /// trace cannot leave a within the corridor.
    pub fn follow(&self, a: [f64; 2], b: [f64; 2], need: f64) -> Option<Vec<[f64; 2]>> {
        let at = |s: f64| [a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])];
        let mut out = Vec::new();
        let (mut p, mut s0) = (a, 0.0);
        for _ in 0..=MAX_INSERTED {
            if self.keeps(p, b, need) {
                out.push(b);
                return Some(out);
            }
            let (mut lo, mut hi) = (s0, 1.0);
            for _ in 0..BISECT_STEPS {
                let m = 0.5 * (lo + hi);
                if self.keeps(p, at(m), need) {
                    lo = m;
                } else {
                    hi = m;
                }
            }
            if lo <= s0 {
                return None;
            }
            (p, s0) = (at(lo), lo);
            out.push(p);
        }
        None
    }
}
