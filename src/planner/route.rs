//! From a road-map path to the waypoints the motors drive: shortcuts and inserted waypoints,
//! chosen on the driven trace and by real travel time.
//!
//! The points are start, the road-map nodes A* chose, goal. Let m(i, j) be the smallest chord
//! clearance of the road-map path between points i and j. A segment i → j must keep
//!
//! * `shortest`: min(min_clearance_deg, m(i, j)) − half a cell: the configured clearance, or
//!   what the road map itself keeps there if that is less (end points, narrow passages), to
//!   the map's resolution;
//! * `clearance`: at least min(m(i, j), B) − a quarter cell, where B is the narrowest road-map
//!   edge of the route (the chords to and from the road map left out): the berth the road map
//!   keeps at the route's bottleneck, kept along the whole path; never less than `shortest`
//!   asks. (It asked for m(i, j) itself before, the berth of the road map at each place: in
//!   open areas that kept the path on the Voronoi bisector, far wider than its bottleneck,
//!   and cost 7–9 % more travel time than TAS-Paths' path on the reference pair for no
//!   larger minimum.)
//!
//! From each point the step goes either to the farthest point whose *trace* keeps the
//! corridor (one segment), or to one of the farthest points whose *chord* keeps it, with
//! waypoints inserted on the chord ([`Corridor::follow`]). The choice with the smallest real
//! travel time (ramps included, so every stop costs) plus [`STOP_PENALTY_S`] per waypoint plus
//! the cruise time of the rest of the road-map path wins. When a road-map edge cannot be followed within its corridor (a trace
//! tangent to a wall), the edge is taken as it is; the reported clearance, measured on the
//! trace, then says so. Where the corridor left is too narrow to tell free from forbidden
//! (an end point on the boundary, a road map hugging a wall: m(i, j) below 0.1 cell), the
//! route follows the road-map path point by point there instead of shortcutting.

use super::corridor::Corridor;
use super::Strategy;

/// What a waypoint must save to be worth a stop, seconds. The time model knows ramps but not
/// the control system's own stop and start (settling, status polls); without configured
/// accelerations a stop would otherwise be free.
pub const STOP_PENALTY_S: f64 = 1.0;
/// Chord candidates tried for inserted waypoints per step.
const CHORD_CANDIDATES: usize = 3;

/// What a segment i → j must keep, given m = m(i, j).
#[derive(Copy, Clone, Debug)]
pub struct Need {
    pub required_deg: f64,
    pub strategy: Strategy,
    /// Half a cell, degrees.
    pub slack_deg: f64,
    /// The narrowest road-map edge of the route (the chords to and from the road map left
    /// out), degrees: the berth `clearance` keeps.
    pub berth_deg: f64,
}

impl Need {
    pub fn of(&self, m: f64) -> f64 {
        let short = self.required_deg.min(m) - self.slack_deg;
        match self.strategy {
            Strategy::Shortest => short,
            Strategy::Clearance => short.max(m.min(self.berth_deg) - 0.5 * self.slack_deg),
        }
    }
}

/// The waypoints (plane points, first and last as given) for `pts`, where `chord[k]` is the
/// chord clearance of pts[k] → pts[k + 1]. When `stop()` says so (the plan's work budget ran
/// out), the rest of the road-map path is kept as it is; the caller then answers undecided.
pub fn shorten(
    cor: &Corridor<'_>,
    pts: &[[f64; 2]],
    chord: &[f64],
    need: Need,
    stop: &dyn Fn() -> bool,
) -> Vec<[f64; 2]> {
    // Two greedy walks: always the farthest point whose trace keeps the corridor, or the
    // cheapest of it and two nearer ones. Neither is best everywhere (the farthest can lie past
    // a turn the rest must undo; a nearer one can cost a staircase later), so the one with the
    // least travel time plus the stop penalty is taken.
    let far = walk(cor, pts, chord, need, stop, false);
    let near = walk(cor, pts, chord, need, stop, true);
    let total = |w: &[[f64; 2]]| {
        w.windows(2).map(|s| cor.time_s(s[0], s[1])).sum::<f64>()
            + STOP_PENALTY_S * w.len().saturating_sub(2) as f64
    };
    if total(&near) < total(&far) {
        near
    } else {
        far
    }
}

/// One greedy walk of [`shorten`]; `nearer`: also try two nearer trace-keeping points per step.
fn walk(
    cor: &Corridor<'_>,
    pts: &[[f64; 2]],
    chord: &[f64],
    need: Need,
    stop: &dyn Fn() -> bool,
    nearer: bool,
) -> Vec<[f64; 2]> {
    let n = pts.len();
    debug_assert_eq!(chord.len() + 1, n);
    let pace = cor.pace();
    // rest[j]: cruise time of the road-map path from point j to the goal.
    let mut rest = vec![0.0; n];
    for k in (0..n.saturating_sub(1)).rev() {
        let (a, b) = (pts[k], pts[k + 1]);
        rest[k] = rest[k + 1] + pace.time_s(b[0] - a[0], b[1] - a[1]);
    }
    let mut out = vec![pts[0]];
    let mut i = 0;
    let mut mins = Vec::with_capacity(n);
    while i + 1 < n {
        if stop() {
            out.extend_from_slice(&pts[i + 1..]);
            break;
        }
        // mins[j - i - 1] = m(i, j)
        mins.clear();
        let mut m = f64::INFINITY;
        for c in &chord[i..] {
            m = m.min(*c);
            mins.push(m);
        }
        let need_to = |j: usize| need.of(mins[j - i - 1]);
        // A corridor narrower than 2 tol cannot tell free from forbidden (the clearance is
        // unsigned, decided to within tol): such a step takes the next point only (a road-map
        // edge, or a retraction the sweep check verified), never a shortcut.
        let usable = |j: usize| j == i + 1 || need_to(j) >= 2.0 * cor.tol_deg;
        let keeps = |j: usize| usable(j) && cor.keeps(pts[i], pts[j], need_to(j));
        let a = farthest(i, n, keeps);
        let floor = a.unwrap_or(i);
        let cost = |w: &[[f64; 2]], j: usize| {
            let last = pts[n - 1];
            // The rest of the road-map path; the nearer walk also trusts the straight rest
            // (a nearer point's road-map rest can run past the turn the farthest one lies at).
            let ahead = if nearer {
                rest[j].min(pace.time_s(last[0] - pts[j][0], last[1] - pts[j][1]))
            } else {
                rest[j]
            };
            let mut t = ahead + STOP_PENALTY_S * w.len() as f64;
            let mut p = pts[i];
            for q in w {
                t += cor.time_s(p, *q);
                p = *q;
            }
            t
        };
        let chord_ok = |j: usize| usable(j) && cor.chord_keeps(pts[i], pts[j], need_to(j));
        let b = farthest(floor, n, chord_ok)
            .into_iter()
            .flat_map(|jc| {
                // The farthest chord and a few nearer ones (wider, fewer insertions).
                (0..CHORD_CANDIDATES).map(move |k| jc - (jc - floor - 1) * k / CHORD_CANDIDATES)
            })
            .filter(|&j| j > floor && (j == floor + 1 || chord_ok(j)))
            .filter_map(|j| cor.follow(pts[i], pts[j], need_to(j)).map(|w| (j, w)))
            .map(|(j, w)| (cost(&w, j), j, w))
            .min_by(|x, y| x.0.total_cmp(&y.0));
        // The farthest point whose trace keeps the corridor, or a nearer one that does if it
        // is cheaper (the farthest can lie past a turn the rest of the path must undo).
        let a = a.filter(|_| nearer).map_or(a, |ja| {
            let best = (1..CHORD_CANDIDATES)
                .map(|k| ja - (ja - i - 1) * k / CHORD_CANDIDATES)
                .filter(|&j| j > i && j < ja && keeps(j))
                .fold(ja, |best, j| {
                    if cost(&[pts[j]], j) < cost(&[pts[best]], best) {
                        j
                    } else {
                        best
                    }
                });
            Some(best)
        });
        match (a, b) {
            (Some(ja), Some((cb, jb, w))) if cb < cost(&[pts[ja]], ja) => {
                out.extend(w);
                i = jb;
            }
            (Some(ja), _) => {
                out.push(pts[ja]);
                i = ja;
            }
            (None, Some((_, jb, w))) => {
                out.extend(w);
                i = jb;
            }
            (None, None) => {
                out.push(pts[i + 1]);
                i += 1;
            }
        }
    }
    out
}

/// The farthest j in (i, n) with `ok(j)`: the goal end first, else galloping from i + 1
/// (1, 2, 4, ... points ahead) and bisection between the last success and the first failure.
/// O(log n) tests; it assumes that what is reachable from i is roughly a prefix, and may miss
/// an isolated far success behind a failure (the path is then merely less short).
fn farthest(i: usize, n: usize, ok: impl Fn(usize) -> bool) -> Option<usize> {
    if i + 1 >= n {
        return None;
    }
    if ok(n - 1) {
        return Some(n - 1);
    }
    let (mut good, mut bad) = (None, n - 1);
    let mut step = 1;
    while i + step < n - 1 {
        if ok(i + step) {
            good = Some(i + step);
            step *= 2;
        } else {
            bad = i + step;
            break;
        }
    }
    let mut lo = good?;
    while bad - lo > 1 {
        let m = lo + (bad - lo) / 2;
        if ok(m) {
            lo = m;
        } else {
            bad = m;
        }
    }
    Some(lo)
}
