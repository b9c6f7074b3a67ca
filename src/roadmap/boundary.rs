//! The exact boundary of the forbidden region (the traced, unsimplified contours, on the cell
//! corners) in degrees, and distance queries against it: from a point, and from a straight
//! segment, exactly, by a branch-and-bound descent of the R-tree.
//!
//! The segment queries replaced a Lipschitz bisection (sample the point distance, halve a
//! piece until (ca + cb − L)/2 settles it): next to a wall that runs parallel to the segment
//! that needs pieces of a tolerance's length along the whole wall, so at 0.1° it spent
//! thousands of point queries on one trace and was two thirds of a plan query's time.

use rstar::primitives::Line;
use rstar::{ParentNode, PointDistance, RTree, RTreeNode};

use super::contour::Contour;
use super::graph::Plane;

type Seg = Line<[f64; 2]>;

pub struct Boundary {
    tree: RTree<Seg>,
}

impl Boundary {
    pub fn new(contours: &[Contour], plane: &Plane) -> Boundary {
        let corner = |c: [i32; 2]| plane.to_deg([c[0] as f64 - 0.5, c[1] as f64 - 0.5]);
        let lines: Vec<Seg> = contours
            .iter()
            .flat_map(|c| {
                let n = c.pts.len();
                (0..n).map(move |k| Line::new(corner(c.pts[k]), corner(c.pts[(k + 1) % n])))
            })
            .collect();
        Boundary {
            tree: RTree::bulk_load(lines),
        }
    }

    /// Distance (degrees) from `p` to the nearest forbidden point; infinite without any.
    pub fn distance(&self, p: [f64; 2]) -> f64 {
        self.tree
            .nearest_neighbor(p)
            .map_or(f64::INFINITY, |l| l.distance_2(&p).sqrt())
    }

    /// A lower bound, within `tol` degrees, of the distance to the forbidden region along the
    /// straight move a–b. The distance is 1-Lipschitz along the move, so on a piece of length
    /// L with end values ca, cb it is at least (ca + cb − L)/2; pieces are halved until that
    /// bound is within `tol` of the smallest value seen. (Used for the road-map edges, which
    /// are short; [`Boundary::segment_distance`] is exact.)
    pub fn min_along(&self, a: [f64; 2], b: [f64; 2], ca: f64, cb: f64, tol: f64) -> f64 {
        let mut best = ca.min(cb);
        let mut bound = f64::INFINITY;
        let mut stack = vec![(a, b, ca, cb)];
        let mut budget = 4096;
        while let Some((p, q, cp, cq)) = stack.pop() {
            let len = (q[0] - p[0]).hypot(q[1] - p[1]);
            let lb = 0.5 * (cp + cq - len);
            if lb >= best - tol || len <= tol || budget == 0 {
                bound = bound.min(lb);
                continue;
            }
            budget -= 1;
            let m = [0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])];
            let cm = self.distance(m);
            best = best.min(cm);
            stack.push((p, m, cp, cm));
            stack.push((m, q, cm, cq));
        }
        bound.min(best).max(0.0)
    }

    /// The exact distance (degrees) from the straight segment a–b to the boundary: the
    /// smallest plane clearance of any point of the segment. Infinite without any boundary;
    /// 0 for non-finite input (fail closed).
    pub fn segment_distance(&self, a: [f64; 2], b: [f64; 2]) -> f64 {
        if !finite(a, b) {
            return 0.0;
        }
        let mut best = f64::INFINITY;
        descend(self.tree.root(), a, b, &mut best, f64::NEG_INFINITY);
        best.sqrt()
    }

    /// Whether some boundary point lies closer than `r` degrees to the segment a–b, i.e.
    /// `segment_distance(a, b) < r`, stopping at the first such piece. True for non-finite
    /// input (fail closed).
    pub fn within(&self, a: [f64; 2], b: [f64; 2], r: f64) -> bool {
        if !finite(a, b) || r.is_nan() {
            return true;
        }
        if r <= 0.0 {
            return false;
        }
        let r2 = r * r;
        let mut best = r2;
        descend(self.tree.root(), a, b, &mut best, r2);
        best < r2
    }
}

fn finite(a: [f64; 2], b: [f64; 2]) -> bool {
    a.iter().chain(&b).all(|v| v.is_finite())
}

/// Depth-first, nearer boxes first, on squared distances: lowers `best` to the squared
/// distance of every leaf closer than it, skips boxes at least `best` away, and returns as
/// soon as `best < stop` (both squared).
fn descend(node: &ParentNode<Seg>, a: [f64; 2], b: [f64; 2], best: &mut f64, stop: f64) {
    const N: usize = 16;
    let mut near = [(0.0f64, 0usize); N];
    let mut n = 0;
    let kids = node.children();
    let (slo, shi) = (
        [a[0].min(b[0]), a[1].min(b[1])],
        [a[0].max(b[0]), a[1].max(b[1])],
    );
    for (k, c) in kids.iter().enumerate() {
        match c {
            RTreeNode::Leaf(l) => {
                let d = segment_segment_2(a, b, l.from, l.to);
                if d < *best {
                    *best = d;
                    if *best < stop {
                        return;
                    }
                }
            }
            RTreeNode::Parent(p) => {
                let bx = p.envelope();
                // The gap between the two bounding boxes first: cheap, and a lower bound.
                if box_gap_2(slo, shi, bx.lower(), bx.upper()) >= *best {
                    continue;
                }
                let d = segment_box_2(a, b, bx.lower(), bx.upper());
                if n < N {
                    near[n] = (d, k);
                    n += 1;
                } else if d < *best {
                    // More children than the default tree has (6): taken in tree order.
                    descend(p, a, b, best, stop);
                    if *best < stop {
                        return;
                    }
                }
            }
        }
    }
    let near = &mut near[..n];
    near.sort_unstable_by(|x, y| x.0.total_cmp(&y.0));
    for &(d, k) in near.iter() {
        if d >= *best {
            break;
        }
        if let RTreeNode::Parent(p) = &kids[k] {
            descend(p, a, b, best, stop);
            if *best < stop {
                return;
            }
        }
    }
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

/// Squared gap between two boxes (0 where they overlap).
fn box_gap_2(alo: [f64; 2], ahi: [f64; 2], blo: [f64; 2], bhi: [f64; 2]) -> f64 {
    let dx = (blo[0] - ahi[0]).max(alo[0] - bhi[0]).max(0.0);
    let dy = (blo[1] - ahi[1]).max(alo[1] - bhi[1]).max(0.0);
    dx * dx + dy * dy
}

/// Squared distance from p to the segment a–b.
fn point_segment_2(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (d, w) = (sub(b, a), sub(p, a));
    let l2 = d[0] * d[0] + d[1] * d[1];
    let s = if l2 > 0.0 {
        ((w[0] * d[0] + w[1] * d[1]) / l2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    let (ex, ey) = (w[0] - s * d[0], w[1] - s * d[1]);
    ex * ex + ey * ey
}

/// Squared distance between the segments a–b and c–d: 0 where they cross, else the least
/// distance from an end point of one to the other (where two disjoint segments come
/// closest).
fn segment_segment_2(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> f64 {
    let (ab, cd) = (sub(b, a), sub(d, c));
    let (o1, o2) = (cross(ab, sub(c, a)), cross(ab, sub(d, a)));
    let (o3, o4) = (cross(cd, sub(a, c)), cross(cd, sub(b, c)));
    if ((o1 < 0.0 && o2 > 0.0) || (o1 > 0.0 && o2 < 0.0))
        && ((o3 < 0.0 && o4 > 0.0) || (o3 > 0.0 && o4 < 0.0))
    {
        return 0.0;
    }
    point_segment_2(a, c, d)
        .min(point_segment_2(b, c, d))
        .min(point_segment_2(c, a, b))
        .min(point_segment_2(d, a, b))
}

/// Squared distance between the segment a–b and the box [lo, hi]: 0 where they meet
/// (Liang–Barsky clip), else the least of the end points' distances to the box and the
/// corners' distances to the segment (two disjoint convex sets come closest at a vertex of
/// one of them).
fn segment_box_2(a: [f64; 2], b: [f64; 2], lo: [f64; 2], hi: [f64; 2]) -> f64 {
    let d = sub(b, a);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    let mut meets = true;
    for k in 0..2 {
        if d[k] == 0.0 {
            if a[k] < lo[k] || a[k] > hi[k] {
                meets = false;
                break;
            }
        } else {
            let (u, v) = ((lo[k] - a[k]) / d[k], (hi[k] - a[k]) / d[k]);
            t0 = t0.max(u.min(v));
            t1 = t1.min(u.max(v));
            if t0 > t1 {
                meets = false;
                break;
            }
        }
    }
    if meets {
        return 0.0;
    }
    let corners = [lo, [hi[0], lo[1]], hi, [lo[0], hi[1]]];
    corners.iter().map(|c| point_segment_2(*c, a, b)).fold(
        box_gap_2(a, a, lo, hi).min(box_gap_2(b, b, lo, hi)),
        f64::min,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A boundary from plain segments (degrees), for tests.
    fn boundary(lines: &[[f64; 4]]) -> Boundary {
        Boundary {
            tree: RTree::bulk_load(
                lines
                    .iter()
                    .map(|l| Line::new([l[0], l[1]], [l[2], l[3]]))
                    .collect(),
            ),
        }
    }

    fn brute(lines: &[[f64; 4]], a: [f64; 2], b: [f64; 2]) -> f64 {
        lines
            .iter()
            .map(|l| segment_segment_2(a, b, [l[0], l[1]], [l[2], l[3]]))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }

    /// Dense sampling of the point distance along a–b (an upper bound of the true minimum).
    fn sampled(bd: &Boundary, a: [f64; 2], b: [f64; 2]) -> f64 {
        (0..=20_000)
            .map(|k| {
                let s = k as f64 / 20_000.0;
                bd.distance([a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])])
            })
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn segment_distances_are_exact() {
        // A staircase of unit cell edges (many short lines, as the 0.1° contours are) and a
        // long wall.
        let mut lines: Vec<[f64; 4]> = (0..400)
            .map(|k| {
                let (x, y) = ((k / 2) as f64 * 0.1, ((k + 1) / 2) as f64 * 0.1);
                if k % 2 == 0 {
                    [x, y, x + 0.1, y]
                } else {
                    [x, y - 0.1, x, y]
                }
            })
            .collect();
        lines.push([-30.0, -10.0, 40.0, -10.0]);
        let bd = boundary(&lines);
        // A deterministic spread of segments: parallel, crossing, far, degenerate.
        let mut seed = 0x2545_f491_u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed % 100_000) as f64 / 100_000.0
        };
        for k in 0..300 {
            let a = [rnd() * 60.0 - 25.0, rnd() * 40.0 - 15.0];
            let b = if k % 10 == 0 {
                a
            } else {
                [rnd() * 60.0 - 25.0, rnd() * 40.0 - 15.0]
            };
            let d = bd.segment_distance(a, b);
            assert!((d - brute(&lines, a, b)).abs() < 1e-12, "{a:?} {b:?}");
            let s = sampled(&bd, a, b);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            assert!(d <= s + 1e-12 && s <= d + len / 20_000.0 + 1e-12, "{d} {s}");
            for r in [0.5 * d, d + 1e-9, d + 0.3] {
                assert_eq!(bd.within(a, b, r), d < r, "{a:?} {b:?} r = {r} d = {d}");
            }
        }
        // Parallel to the wall, 2° above it: exactly 2.
        assert!((bd.segment_distance([-25.0, -8.0], [-5.0, -8.0]) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn non_finite_input_fails_closed_and_an_empty_boundary_is_far() {
        let bd = boundary(&[[0.0, 0.0, 1.0, 0.0]]);
        assert_eq!(bd.segment_distance([f64::NAN, 0.0], [3.0, 3.0]), 0.0);
        assert!(bd.within([0.0, f64::INFINITY], [3.0, 3.0], 1.0));
        assert!(bd.within([0.0, 5.0], [3.0, 3.0], f64::NAN));
        let empty = boundary(&[]);
        assert_eq!(
            empty.segment_distance([0.0, 0.0], [1.0, 1.0]),
            f64::INFINITY
        );
        assert!(!empty.within([0.0, 0.0], [1.0, 1.0], 1e9));
    }
}
