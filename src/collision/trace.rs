//! The plane trace of a drive command: the path the two configuration-plane axes really
//! follow, from the same [`Trajectory`] the sweep check proves safe.
//!
//! Without accelerations every axis moves at constant speed between its start and its
//! arrival, so the trace is a polyline with a vertex wherever one of the two axes starts or
//! stops: at most three pieces (simultaneous: the diagonal until the faster axis arrives, then
//! the slower one alone, a dog-leg; sequential: an L; linear: the chord).
//!
//! With trapezoid ramps each axis has constant acceleration between its breakpoints (start,
//! end of ramp-up, start of ramp-down, arrival), so between consecutive breakpoints of the two
//! axes the trace is a parabola arc p(t) (a quadratic Bézier curve). The trace is returned as
//! a polyline through points of the true curve, and [`PlaneTrace::error_deg`] bounds the
//! distance of every point of the true curve from the polyline:
//!
//! For an arc with end points P0, P2 and midpoint B = p((t1 + t2)/2), the offset of the curve
//! from its chord at parameter s ∈ [0, 1] is s(1 − s)·w with w = 4·(B − (P0 + P2)/2). Its
//! largest distance from the chord segment is |w⊥|/4 (the part of w across the chord) when the
//! curve's projection stays on the segment (|w·(P2 − P0)| ≤ |P2 − P0|²), else at most |w|/4.
//! Arcs whose bound exceeds the tolerance are cut into n equal time steps, n = ⌈√(|w|/(4·tol))⌉
//! (|w| falls with 1/n²), and the bound is recomputed per step. A clearance measured on the
//! polyline is therefore within `error_deg` of the clearance of the motion.

use super::trajectory::{AxisPath, Trajectory};
use crate::model::Axis;

/// Most steps an arc is cut into (bounds the work; `error_deg` stays honest if it is reached).
const MAX_STEPS_PER_ARC: usize = 256;

/// The path of the two plane axes during one drive command.
#[derive(Clone, Debug, PartialEq)]
pub struct PlaneTrace {
    /// Polyline vertices (x, y), motor degrees, start first and end last. Every vertex lies on
    /// the true trace. Consecutive vertices differ (a motion that does not move the plane axes
    /// has one vertex).
    pub points: Vec<[f64; 2]>,
    /// Time of each vertex, seconds from the start of the command.
    pub times_s: Vec<f64>,
    /// Largest distance of the true trace from the polyline, degrees; 0 without accelerations.
    pub error_deg: f64,
}

impl PlaneTrace {
    /// The straight pieces of the polyline.
    pub fn pieces(&self) -> impl Iterator<Item = ([f64; 2], [f64; 2])> + '_ {
        self.points.windows(2).map(|w| (w[0], w[1]))
    }

    /// Length of the polyline, degrees.
    pub fn length_deg(&self) -> f64 {
        self.pieces()
            .map(|(a, b)| (b[0] - a[0]).hypot(b[1] - a[1]))
            .sum()
    }

    /// Largest distance of the polyline from the straight chord start → end, degrees.
    pub fn deviation_from_chord_deg(&self) -> f64 {
        let (a, b) = (self.points[0], *self.points.last().expect("one vertex"));
        self.points
            .iter()
            .map(|p| point_segment_distance(*p, a, b))
            .fold(0.0, f64::max)
    }
}

/// Euclidean distance from `p` to the segment a–b, degrees.
pub fn point_segment_distance(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let l2 = dx * dx + dy * dy;
    let s = if l2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - s * dx).hypot(p[1] - a[1] - s * dy)
}

impl AxisPath {
    /// Times at which this axis' acceleration changes (start, ramp ends, arrival).
    fn breakpoints(&self, out: &mut Vec<f64>) {
        if self.delta == 0.0 || self.reference.dist == 0.0 {
            return;
        }
        let (t0, r, d) = (self.t0, self.reference.t_ramp, self.reference.duration);
        out.extend([t0, t0 + d]);
        if self.reference.a.is_some() {
            out.extend([t0 + r, t0 + d - r]);
        }
    }
}

/// Bound of the distance of the arc p0 → p2 (midpoint `mid`) from its chord; see the module
/// notes. Also returns |w|/4, the bound that shrinks with 1/n² under subdivision.
fn arc_error(p0: [f64; 2], mid: [f64; 2], p2: [f64; 2]) -> (f64, f64) {
    let w = [
        4.0 * (mid[0] - 0.5 * (p0[0] + p2[0])),
        4.0 * (mid[1] - 0.5 * (p0[1] + p2[1])),
    ];
    let full = 0.25 * w[0].hypot(w[1]);
    let c = [p2[0] - p0[0], p2[1] - p0[1]];
    let l2 = c[0] * c[0] + c[1] * c[1];
    let along = w[0] * c[0] + w[1] * c[1];
    if l2 > 0.0 && along.abs() <= l2 {
        let across = (w[0] * c[1] - w[1] * c[0]).abs() / l2.sqrt();
        (0.25 * across, full)
    } else {
        (full, full)
    }
}

impl Trajectory {
    /// The trace of axes `x` and `y` (motor degrees, unwrapped: a wrapping axis may run past
    /// ±180°), as a polyline within `tol_deg` of the true curve (`tol_deg` > 0; see the module
    /// notes for the bound). Axes other than `x` and `y` only matter through their timing
    /// (sequential mode).
    pub fn plane_trace(&self, x: Axis, y: Axis, tol_deg: f64) -> PlaneTrace {
        let tol = if tol_deg.is_finite() && tol_deg > 0.0 {
            tol_deg
        } else {
            1e-6
        };
        let (px, py) = (&self.paths[x.index()], &self.paths[y.index()]);
        let at = |t: f64| [px.at(t), py.at(t)];
        let mut ts = vec![0.0];
        px.breakpoints(&mut ts);
        py.breakpoints(&mut ts);
        ts.sort_by(f64::total_cmp);
        ts.dedup_by(|b, a| *b - *a <= 1e-12);
        let mut trace = PlaneTrace {
            points: vec![at(0.0)],
            times_s: vec![0.0],
            error_deg: 0.0,
        };
        let push = |trace: &mut PlaneTrace, t: f64, p: [f64; 2]| {
            if *trace.points.last().expect("start") != p {
                trace.points.push(p);
                trace.times_s.push(t);
            }
        };
        for w in ts.windows(2) {
            let (t1, t2) = (w[0], w[1]);
            let (p1, p2) = (at(t1), at(t2));
            let (err, full) = arc_error(p1, at(0.5 * (t1 + t2)), p2);
            if err <= tol {
                trace.error_deg = trace.error_deg.max(err);
                push(&mut trace, t2, p2);
                continue;
            }
            let n = ((full / tol).sqrt().ceil() as usize).clamp(2, MAX_STEPS_PER_ARC);
            let mut prev = p1;
            for k in 1..=n {
                let (ta, tb) = (
                    t1 + (t2 - t1) * (k - 1) as f64 / n as f64,
                    t1 + (t2 - t1) * k as f64 / n as f64,
                );
                let next = if k == n { p2 } else { at(tb) };
                let (e, _) = arc_error(prev, at(0.5 * (ta + tb)), next);
                trace.error_deg = trace.error_deg.max(e);
                push(&mut trace, tb, next);
                prev = next;
            }
        }
        trace
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::collision::{DriveCommand, MotionMode};
    use crate::model::{Instrument, Pose};

    /// The embedded default instrument with the given a2/a4 speeds and accelerations (the
    /// trajectory reads only the axis specs).
    fn inst(v2: f64, v4: f64, acc: Option<(f64, f64)>) -> Instrument {
        let mut i = crate::instrument_file::load_instrument(None).expect("default instrument");
        for a in &mut i.axes {
            a.accel_deg_per_s2 = None;
        }
        i.axes[Axis::A2.index()].speed_deg_per_s = v2;
        i.axes[Axis::A4.index()].speed_deg_per_s = v4;
        i.axes[Axis::A2.index()].accel_deg_per_s2 = acc.map(|a| a.0);
        i.axes[Axis::A4.index()].accel_deg_per_s2 = acc.map(|a| a.1);
        i
    }

    /// The motion from `from` to `to` in the (a4, a2) plane, every other axis at 0.
    fn motion(inst: &Instrument, from: [f64; 2], to: [f64; 2], mode: MotionMode) -> Trajectory {
        let q = |p: [f64; 2]| {
            let mut q = Pose([0.0; 6]);
            q.set(Axis::A4, p[0]);
            q.set(Axis::A2, p[1]);
            q
        };
        let mut cmd = DriveCommand::to_pose(q(from), &q(to));
        cmd.mode = mode;
        Trajectory::new(inst, &cmd).unwrap()
    }

    fn trace(inst: &Instrument, from: [f64; 2], to: [f64; 2], mode: MotionMode) -> PlaneTrace {
        motion(inst, from, to, mode).plane_trace(Axis::A4, Axis::A2, 0.01)
    }

    fn close(a: [f64; 2], b: [f64; 2]) -> bool {
        (a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9
    }

    #[test]
    fn simultaneous_is_a_dog_leg() {
        // a4 at 1 deg/s, a2 at 0.25 deg/s, both 10°: a4 arrives after 10 s, when a2 has done
        // 2.5°; then a2 runs alone for 30 s.
        let i = inst(0.25, 1.0, None);
        let t = trace(&i, [0.0, 0.0], [10.0, 10.0], MotionMode::Simultaneous);
        assert_eq!(t.points.len(), 3, "{t:?}");
        assert!(close(t.points[1], [10.0, 2.5]), "{t:?}");
        assert!((t.times_s[1] - 10.0).abs() < 1e-9 && (t.times_s[2] - 40.0).abs() < 1e-9);
        assert_eq!(t.error_deg, 0.0);
        assert!((t.deviation_from_chord_deg() - 7.5 / 2f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn sequential_is_an_l_and_linear_the_chord() {
        let i = inst(0.25, 1.0, None);
        let seq = MotionMode::Sequential(vec![Axis::A4, Axis::A2]);
        let t = trace(&i, [0.0, 0.0], [10.0, -4.0], seq);
        assert_eq!(t.points.len(), 3);
        assert!(close(t.points[1], [10.0, 0.0]), "{t:?}");
        let t = trace(&i, [0.0, 0.0], [10.0, -4.0], MotionMode::Linear);
        assert_eq!(t.points.len(), 2);
        assert!(t.deviation_from_chord_deg() < 1e-12);
        // Unlisted axes follow in a1..a6 order: a2 (with a1) before a4.
        let t = trace(&i, [0.0, 0.0], [10.0, -4.0], MotionMode::Sequential(vec![]));
        assert!(close(t.points[1], [0.0, -4.0]), "{t:?}");
    }

    /// Without ramps: at most three pieces, every vertex on the motion, every sample of the
    /// motion on the polyline.
    #[test]
    fn constant_speed_traces_have_at_most_three_exact_pieces() {
        let i = inst(0.3, 1.7, None);
        let modes = [
            MotionMode::Simultaneous,
            MotionMode::Linear,
            MotionMode::Sequential(vec![Axis::A4]),
        ];
        for (n, m) in modes.into_iter().enumerate() {
            let to = [-37.0 + n as f64, 12.5];
            let t = trace(&i, [5.0, -3.0], to, m.clone());
            assert!(t.points.len() <= 4, "{m:?}: {t:?}");
            assert_eq!(t.error_deg, 0.0);
            check_samples(&i, [5.0, -3.0], to, m, &t, 1e-9);
        }
    }

    /// Samples the motion densely and asserts every sample lies within the stated error of
    /// the polyline.
    fn check_samples(
        inst: &Instrument,
        from: [f64; 2],
        to: [f64; 2],
        m: MotionMode,
        t: &PlaneTrace,
        slack: f64,
    ) {
        let traj = motion(inst, from, to, m);
        let n = 4000;
        for k in 0..=n {
            let pose = traj.pose_at(traj.duration_s() * k as f64 / n as f64);
            let p = [pose.get(Axis::A4), pose.get(Axis::A2)];
            let d = t
                .pieces()
                .map(|(a, b)| point_segment_distance(p, a, b))
                .fold(f64::INFINITY, f64::min)
                .min(point_segment_distance(p, t.points[0], t.points[0]));
            assert!(
                d <= t.error_deg + slack,
                "sample {p:?} is {d} from the trace"
            );
        }
    }

    #[test]
    fn ramps_are_bounded_by_the_stated_error() {
        let i = inst(0.25, 1.5, Some((0.1, 0.5)));
        for m in [
            MotionMode::Simultaneous,
            MotionMode::Linear,
            MotionMode::Sequential(vec![Axis::A4]),
        ] {
            for to in [[-20.0, 4.0], [3.0, 0.2], [60.0, -15.0]] {
                let t = trace(&i, [0.0, 0.0], to, m.clone());
                assert!(t.error_deg <= 0.01, "{m:?} {to:?}: {}", t.error_deg);
                check_samples(&i, [0.0, 0.0], to, m.clone(), &t, 1e-9);
            }
        }
        // Simultaneous with ramps is curved: the corner of the dog-leg is rounded, so the
        // polyline needs more than three pieces.
        let t = trace(&i, [0.0, 0.0], [60.0, -15.0], MotionMode::Simultaneous);
        assert!(t.points.len() > 4, "{}", t.points.len());
    }

    #[test]
    fn a_move_off_the_plane_has_one_vertex() {
        let i = inst(1.0, 1.0, None);
        let t = trace(&i, [3.0, 4.0], [3.0, 4.0], MotionMode::Simultaneous);
        assert_eq!(t.points, vec![[3.0, 4.0]]);
        assert_eq!(t.pieces().count(), 0);
        assert_eq!(t.length_deg(), 0.0);
    }
}
