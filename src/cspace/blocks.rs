//! Exact signed distances of vertical prisms, for the grid's block certificates.
//!
//! Every frame turns about +z, so a vertical cylinder stays a vertical cylinder and a box with
//! only a yaw stays a box standing upright: both are prisms, a floor footprint (circle or
//! rectangle) extruded over a z interval. For two prisms the Minkowski difference is the 2-D
//! difference of the footprints times an interval, so the 3-D distance is the hypotenuse of
//! the footprint distance and the z gap, and the penetration depth is the smaller of the
//! footprint depth and the z depth, all in closed form: circle–circle, circle–rectangle
//! (the rounded rectangle), rectangle–rectangle (separating axes, complete in 2-D, for the
//! depth; corner to rectangle for the distance). This replaces GJK and EPA (the expensive
//! part of `parry3d::query::contact`) in the block tests for these shapes; balls, capsules
//! and tilted shapes return `None` and go to parry. Single cells are always checked by the
//! collision checker itself.

use parry3d::math::{Pose as Iso, Vector};

use crate::model::{Body, BodyShape};

/// Largest allowed tilt of a prism's axis (|sin|): the depth error it causes is below
/// 1e-9 × the body's size, far inside the certificates' margin.
const TILT_EPS: f64 = 1e-9;

#[derive(Copy, Clone, Debug, PartialEq)]
enum Footprint {
    Circle { r: f64 },
    Rect { hx: f64, hy: f64 },
}

/// A body that is a vertical prism in every pose (unpadded).
#[derive(Copy, Clone, Debug, PartialEq)]
pub(crate) struct Prism {
    foot: Footprint,
    /// Half height.
    hz: f64,
}

/// A prism placed in the world: footprint centre, in-plane axes (rectangles), z range.
struct Placed {
    foot: Footprint,
    c: [f64; 2],
    ex: [f64; 2],
    ey: [f64; 2],
    z: (f64, f64),
}

impl Prism {
    /// The prism of a body, if its shape is one (boxes and cylinders).
    pub(crate) fn of(body: &Body) -> Option<Prism> {
        match &body.shape {
            BodyShape::Cuboid(c) => Some(Prism {
                foot: Footprint::Rect {
                    hx: c.half_extents.x,
                    hy: c.half_extents.y,
                },
                hz: c.half_extents.z,
            }),
            BodyShape::Cylinder(c) => Some(Prism {
                foot: Footprint::Circle { r: c.radius },
                hz: c.half_height,
            }),
            BodyShape::Ball(_)
            | BodyShape::Capsule(_)
            | BodyShape::Hull(_)
            | BodyShape::Mesh(_) => None,
        }
    }

    /// The prism at a world pose of its shape, `None` when the pose tilts its axis.
    fn place(&self, iso: &Iso) -> Option<Placed> {
        // The shape's own vertical axis: z for a box, y for parry's cylinder.
        let (axis, ex, ey) = match self.foot {
            Footprint::Rect { .. } => (Vector::Z, Vector::X, Vector::Y),
            Footprint::Circle { .. } => (Vector::Y, Vector::X, Vector::Z),
        };
        let a = iso.transform_vector(axis);
        if a.x.hypot(a.y) > TILT_EPS {
            return None;
        }
        let ex = iso.transform_vector(ex);
        let ey = iso.transform_vector(ey);
        let t = iso.translation;
        Some(Placed {
            foot: self.foot,
            c: [t.x, t.y],
            ex: [ex.x, ex.y],
            ey: [ey.x, ey.y],
            z: (t.z - self.hz, t.z + self.hz),
        })
    }
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

/// Signed distance of a point to a placed rectangle (negative inside: minus the depth).
fn point_rect(p: [f64; 2], rect: &Placed, hx: f64, hy: f64) -> f64 {
    let d = sub(p, rect.c);
    let qx = dot(d, rect.ex).abs() - hx;
    let qy = dot(d, rect.ey).abs() - hy;
    if qx <= 0.0 && qy <= 0.0 {
        qx.max(qy)
    } else {
        qx.max(0.0).hypot(qy.max(0.0))
    }
}

fn corners(r: &Placed, hx: f64, hy: f64) -> [[f64; 2]; 4] {
    let corner = |sx: f64, sy: f64| {
        [
            r.c[0] + sx * hx * r.ex[0] + sy * hy * r.ey[0],
            r.c[1] + sx * hx * r.ex[1] + sy * hy * r.ey[1],
        ]
    };
    [
        corner(1.0, 1.0),
        corner(-1.0, 1.0),
        corner(-1.0, -1.0),
        corner(1.0, -1.0),
    ]
}

/// Signed distance of two rectangles: minus the separating-axes depth when they overlap,
/// else the distance (attained at a corner of one of them).
fn rect_rect(a: &Placed, (ahx, ahy): (f64, f64), b: &Placed, (bhx, bhy): (f64, f64)) -> f64 {
    let d = sub(b.c, a.c);
    let depth = [a.ex, a.ey, b.ex, b.ey]
        .into_iter()
        .map(|u| {
            let ra = ahx * dot(a.ex, u).abs() + ahy * dot(a.ey, u).abs();
            let rb = bhx * dot(b.ex, u).abs() + bhy * dot(b.ey, u).abs();
            ra + rb - dot(d, u).abs()
        })
        .fold(f64::INFINITY, f64::min);
    if depth > 0.0 {
        return -depth;
    }
    let from_a = corners(a, ahx, ahy)
        .into_iter()
        .map(|p| point_rect(p, b, bhx, bhy));
    let from_b = corners(b, bhx, bhy)
        .into_iter()
        .map(|p| point_rect(p, a, ahx, ahy));
    from_a.chain(from_b).fold(f64::INFINITY, f64::min).max(0.0)
}

/// Exact signed distance of two prisms at their world poses: the distance when apart (0 when
/// touching), minus the penetration depth when they overlap; `None` when either is not a
/// vertical prism there.
pub(crate) fn prism_signed_distance(a: &Prism, pa: &Iso, b: &Prism, pb: &Iso) -> Option<f64> {
    let (a, b) = (a.place(pa)?, b.place(pb)?);
    // z: minus the depth when the intervals overlap, else the gap.
    let z = -(a.z.1 - b.z.0).min(b.z.1 - a.z.0);
    let foot = match (a.foot, b.foot) {
        (Footprint::Circle { r: ra }, Footprint::Circle { r: rb }) => {
            let d = sub(a.c, b.c);
            d[0].hypot(d[1]) - ra - rb
        }
        (Footprint::Circle { r }, Footprint::Rect { hx, hy }) => point_rect(a.c, &b, hx, hy) - r,
        (Footprint::Rect { hx, hy }, Footprint::Circle { r }) => point_rect(b.c, &a, hx, hy) - r,
        (Footprint::Rect { hx: ax, hy: ay }, Footprint::Rect { hx: bx, hy: by }) => {
            rect_rect(&a, (ax, ay), &b, (bx, by))
        }
    };
    // The Minkowski difference is (footprint difference) × (z interval).
    Some(if foot < 0.0 && z < 0.0 {
        foot.max(z)
    } else {
        foot.max(0.0).hypot(z.max(0.0))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{BodyParams, BoxParams, CylinderParams};
    use crate::model::Shape;

    fn body(p: BodyParams) -> Body {
        Body::from_params(&p, true, &"t".into()).unwrap()
    }

    fn boxed(c: [f64; 3], s: [f64; 3], yaw: f64) -> Body {
        let cuboid = BoxParams {
            center_m: c,
            size_m: s,
            yaw_deg: yaw,
        };
        body(BodyParams::with_shape("box", Shape::Box(cuboid)))
    }

    fn cyl(base: [f64; 3], r: f64, h: f64) -> Body {
        let cylinder = CylinderParams {
            base_m: base,
            radius_m: r,
            height_m: h,
        };
        body(BodyParams::with_shape("cyl", Shape::Cylinder(cylinder)))
    }

    /// Our signed distance against parry's distance (apart) and depth (overlapping), at a
    /// frame pose turned by `theta` and shifted.
    fn compare(a: &Body, b: &Body, theta: f64, shift: [f64; 2]) -> (f64, f64) {
        let frame = Iso::from_parts(
            Vector::new(shift[0], shift[1], 0.0),
            parry3d::math::Rotation::from_rotation_z(theta),
        );
        let (pa, pb) = (frame * a.local, b.local);
        let ours = prism_signed_distance(&Prism::of(a).unwrap(), &pa, &Prism::of(b).unwrap(), &pb)
            .unwrap();
        let (sa, sb) = (a.shape.as_shape().unwrap(), b.shape.as_shape().unwrap());
        // GJK, not parry's dispatcher: its cuboid–cuboid distance (SAT axis + double
        // projection) can overestimate, see `parry_cuboid_distance_overestimates`.
        let pos12 = pa.inv_mul(&pb);
        let dist = parry3d::query::details::distance_support_map_support_map(
            &pos12,
            sa.as_support_map().unwrap(),
            sb.as_support_map().unwrap(),
        );
        let theirs = if dist > 0.0 {
            dist
        } else {
            // EPA (the dispatcher's cuboid–cuboid contact can also miss the depth).
            parry3d::query::details::contact_support_map_support_map(
                &pos12,
                sa.as_support_map().unwrap(),
                sb.as_support_map().unwrap(),
                0.0,
            )
            .map_or(f64::NAN, |c| c.dist.min(0.0))
        };
        (ours, theirs)
    }

    #[test]
    fn signed_distances_match_parry() {
        let shapes = [
            boxed([0.3, 0.1, 1.0], [2.0, 0.6, 2.0], 20.0),
            boxed([0.0, 0.0, 0.5], [0.5, 0.5, 1.0], 0.0),
            boxed([1.5, 0.5, 2.5], [0.3, 1.5, 0.4], -65.0),
            cyl([0.1, -0.2, 0.0], 0.7, 2.0),
            cyl([0.0, 0.0, 1.2], 0.3, 0.5),
            cyl([2.0, 1.0, 2.1], 0.4, 1.0),
        ];
        let (mut apart, mut deep, mut worst, mut misses) = (0, 0, 0.0f64, 0);
        for a in &shapes {
            for b in &shapes {
                for k in 0..60 {
                    let theta = k as f64 * 0.37;
                    let shift = [(k % 7) as f64 * 0.3 - 0.9, (k % 5) as f64 * 0.4 - 0.8];
                    let (ours, theirs) = compare(a, b, theta, shift);
                    if theirs.is_nan() || (ours < -1e-9 && theirs > -1e-12) {
                        // EPA failed (nearly coincident boxes, shallow cylinder overlaps): no depth to
                        // compare. Its depth is a lower bound, so this only costs a block.
                        misses += 1;
                        continue;
                    }
                    if ours > 0.0 {
                        // GJK converges to a relative tolerance on curved shapes.
                        assert!(
                            (ours - theirs).abs() < 2e-5 * (1.0 + ours),
                            "distance {ours} vs GJK {theirs} (k = {k}): {:?} / {:?}",
                            a.geometry,
                            b.geometry
                        );
                    } else {
                        // EPA's depth is a polytope's inside the Minkowski difference: never
                        // deeper than the true one, and close to it.
                        assert!(
                            theirs >= ours - 1e-9 && theirs - ours < 0.01 * (1.0 - ours),
                            "depth {} vs EPA {} (k = {k}): {:?} / {:?}",
                            -ours,
                            -theirs,
                            a.geometry,
                            b.geometry
                        );
                    }
                    worst = worst.max((ours - theirs).abs());
                    if ours > 1e-3 {
                        apart += 1;
                    } else if ours < -1e-3 {
                        deep += 1;
                    }
                }
            }
        }
        println!(
            "{apart} apart, {deep} overlapping, {misses} EPA failures, largest difference {worst:e} m"
        );
        assert!(apart > 200 && deep > 200 && misses < 20);
    }

    #[test]
    fn known_distances() {
        let a = cyl([0.0, 0.0, 0.0], 1.0, 2.0);
        let b = cyl([1.5, 0.0, 0.0], 1.0, 2.0);
        let sd = |a: &Body, b: &Body| {
            prism_signed_distance(
                &Prism::of(a).unwrap(),
                &a.local,
                &Prism::of(b).unwrap(),
                &b.local,
            )
            .unwrap()
        };
        assert!((sd(&a, &b) + 0.5).abs() < 1e-12);
        // A thin slab above: the z depth decides.
        let c = boxed([0.0, 0.0, 1.9], [4.0, 4.0, 0.4], 30.0);
        assert!((sd(&a, &c) + 0.3).abs() < 1e-12);
        // Apart in the floor plane and in z: the hypotenuse.
        let e = cyl([3.3, 0.0, 2.4], 1.0, 1.0);
        assert!((sd(&a, &e) - 1.3f64.hypot(0.4)).abs() < 1e-12);
        // A tilted pose is not a prism.
        let tilt = Iso::from_parts(Vector::ZERO, parry3d::math::Rotation::from_rotation_x(0.1));
        assert!(prism_signed_distance(
            &Prism::of(&a).unwrap(),
            &(tilt * a.local),
            &Prism::of(&b).unwrap(),
            &b.local
        )
        .is_none());
    }

    /// parry3d-f64 0.31's `query::distance` for two cuboids is `closest_points_cuboid_cuboid`:
    /// the best SAT axis and a double projection, which can return points farther apart than
    /// the closest ones. This records how often and how much on a sweep (printed; it is a
    /// property of parry, not asserted).
    #[test]
    fn parry_cuboid_distance_overestimates() {
        let a = boxed([0.3, 0.1, 1.0], [2.0, 0.6, 2.0], 20.0);
        let b = boxed([1.5, 0.5, 2.5], [0.3, 1.5, 0.4], -65.0);
        let c = boxed([1.2, -0.4, 1.0], [0.4, 1.0, 2.0], 10.0);
        let (mut n, mut over, mut worst) = (0, 0, 0.0f64);
        for (x, y) in [(&a, &b), (&a, &c), (&b, &c)] {
            for k in 0..400 {
                let theta = k as f64 * 0.173;
                let shift = [(k % 11) as f64 * 0.2 - 1.0, (k % 13) as f64 * 0.2 - 1.2];
                let frame = Iso::from_parts(
                    Vector::new(shift[0], shift[1], 0.0),
                    parry3d::math::Rotation::from_rotation_z(theta),
                );
                let (pa, pb) = (frame * x.local, y.local);
                let (sa, sb) = (x.shape.as_shape().unwrap(), y.shape.as_shape().unwrap());
                let dispatched = parry3d::query::distance(&pa, sa, &pb, sb).unwrap().distance;
                let ours =
                    prism_signed_distance(&Prism::of(x).unwrap(), &pa, &Prism::of(y).unwrap(), &pb)
                        .unwrap()
                        .max(0.0);
                if ours > 0.0 {
                    n += 1;
                    // Never below the true distance (points on the shapes) ...
                    assert!(dispatched >= ours - 1e-9, "{dispatched} < {ours}");
                    // ... but sometimes above it.
                    if dispatched > ours + 1e-6 {
                        over += 1;
                        worst = worst.max(dispatched - ours);
                    }
                } else {
                    // Overlap is detected exactly (SAT).
                    assert!(dispatched <= 1e-9 || ours > -1e-9, "{dispatched} vs {ours}");
                }
            }
        }
        println!(
            "parry cuboid-cuboid distance: {over} of {n} separated poses overestimated, worst by {worst:.4} m"
        );
        // Two upright boxes at the same height: true distance 0.0545 m; parry3d-f64 0.31.1
        // says 0.5119 m here (and 0.0545 m with the centre at exactly 0.8).
        let v = -2.0 + 40.0 * 0.07; // 0.8000000000000003
        let a = boxed([0.0, 0.0, 1.0], [2.0, 0.6, 2.0], 0.0);
        let b = boxed([v, v, 1.0], [0.4, 1.0, 2.0], 50.0);
        let (sa, sb) = (a.shape.as_shape().unwrap(), b.shape.as_shape().unwrap());
        let dispatched = parry3d::query::distance(&a.local, sa, &b.local, sb)
            .unwrap()
            .distance;
        let gjk = parry3d::query::details::distance_support_map_support_map(
            &a.local.inv_mul(&b.local),
            sa.as_support_map().unwrap(),
            sb.as_support_map().unwrap(),
        );
        let ours = prism_signed_distance(
            &Prism::of(&a).unwrap(),
            &a.local,
            &Prism::of(&b).unwrap(),
            &b.local,
        )
        .unwrap();
        assert!((ours - gjk).abs() < 1e-9 && (ours - 0.0545).abs() < 1e-3);
        println!("example: true {ours:.6} m, GJK {gjk:.6} m, parry's distance {dispatched:.6} m");
    }
}
