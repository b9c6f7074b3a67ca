//! Where two bodies touch: a point for pictures of a contact (not used by any check).

use parry3d::math::Pose as Iso;

use crate::model::{Frame, Instrument};

/// The midpoint of the closest points of bodies `a` and `b` at the frame poses `frames`
/// (of the deepest points when they overlap, to about 1e-5 m), world metres. GJK / EPA on the
/// unpadded shapes; `None` when they are more than 100 m apart.
pub fn witness_point(
    inst: &Instrument,
    a: usize,
    b: usize,
    frames: &[Iso; Frame::COUNT],
) -> Option<[f64; 3]> {
    let (pa, pb) = (inst.body_pose(a, frames), inst.body_pose(b, frames));
    let (sa, sb) = (&inst.bodies[a].shape, &inst.bodies[b].shape);
    let mut c = match (sa.as_support_map(), sb.as_support_map()) {
        (Some(x), Some(y)) => {
            parry3d::query::details::contact_support_map_support_map(&pa.inv_mul(&pb), x, y, 100.0)?
        }
        // A mesh: the closest points of its nearest piece (GJK-free, parry's own query).
        _ => return mesh_witness(&pa, sa, &pb, sb),
    };
    c.transform_by_mut(&pa, &pb);
    let m = (c.point1 + c.point2) * 0.5;
    Some([m.x, m.y, m.z])
}

/// The midpoint of the closest points when one body is a mesh: parry's `closest_points`
/// between each part (a convex piece or the triangles of a solid piece) and the other body.
fn mesh_witness(
    pa: &Iso,
    sa: &crate::model::BodyShape,
    pb: &Iso,
    sb: &crate::model::BodyShape,
) -> Option<[f64; 3]> {
    use crate::model::solid::Piece;
    use crate::model::BodyShape;
    use parry3d::query::ClosestPoints;
    use parry3d::shape::Shape as ParryShape;
    fn parts(s: &BodyShape) -> Vec<&dyn ParryShape> {
        match s {
            BodyShape::Mesh(m) => m
                .pieces
                .iter()
                .map(|p| -> &dyn ParryShape {
                    match p {
                        Piece::Convex(h) => h,
                        Piece::Solid(s) => &s.mesh,
                    }
                })
                .collect(),
            other => other.as_shape().into_iter().collect(),
        }
    }
    let mut best: Option<(f64, [f64; 3])> = None;
    for x in parts(sa) {
        for y in parts(sb) {
            let (p, q) = match parry3d::query::closest_points(pa, x, pb, y, 100.0) {
                Ok(ClosestPoints::WithinMargin(p, q)) => (p, q),
                Ok(ClosestPoints::Intersecting) => (pa.translation, pb.translation),
                _ => continue,
            };
            let d = (p - q).length();
            let m = (p + q) * 0.5;
            if best.is_none_or(|b| d < b.0) {
                best = Some((d, [m.x, m.y, m.z]));
            }
        }
    }
    best.map(|b| b.1)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::{BodyParams, SphereParams};
    use crate::model::Pose;

    fn sphere(name: &str, x: f64, r: f64) -> BodyParams {
        BodyParams {
            sphere: Some(SphereParams {
                center_m: [x, 0.0, 0.5],
                radius_m: r,
            }),
            ..BodyParams::named(name)
        }
    }

    /// Spheres at x = 1 (r 0.5) and x = 3 (r 0.5): closest points (1.5, 0, 0.5) and
    /// (2.5, 0, 0.5), midpoint (2, 0, 0.5). Overlapping (x = 1, r 1.5 and x = 3, r 1.0):
    /// deepest points (2.5, 0, .5) and (2, 0, .5), midpoint 2.25 (EPA: to about 1e-5 m).
    #[test]
    fn midpoint_of_closest_and_of_deepest_points() {
        let p = crate::instrument_file::parse_instrument_toml(
            crate::instrument_file::DEFAULT_INSTRUMENT_TOML,
            crate::instrument_file::DEFAULT_INSTRUMENT_NAME,
        )
        .expect("default instrument");
        let base = Instrument::from_params(p).expect("valid");
        for (ra, rb, x, tol) in [(0.5, 0.5, 2.0, 1e-9), (1.5, 1.0, 2.25, 1e-4)] {
            let mut obstacles = base.params.obstacles.clone();
            obstacles.extend([sphere("s1", 1.0, ra), sphere("s2", 3.0, rb)]);
            let inst = base.with_obstacles(obstacles).expect("valid");
            let frames = inst.frame_poses(&Pose::default());
            let (a, b) = (
                inst.body_index("s1").unwrap(),
                inst.body_index("s2").unwrap(),
            );
            let w = witness_point(&inst, a, b, &frames).expect("within 100 m");
            assert!(
                (w[0] - x).abs() < tol && w[1].abs() < tol,
                "{w:?} vs x = {x}"
            );
            assert!((w[2] - 0.5).abs() < tol, "{w:?}");
        }
    }
}
