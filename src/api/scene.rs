//! Read models for pictures: the instrument as world-space shapes at a pose
//! ([`scene`]), the configuration-space map as cells and road-map segments ([`map`], from
//! the engine's [`MapPicture`]), and the audit trail ([`audit`]). The web console draws from these; so can any client.

use std::collections::HashSet;

use super::convert::{angles, pb_vec3, versions};
use super::pb;
use super::shape::pb_shape;
use parry3d::math::Pose as Iso;

use crate::collision::witness::witness_point;
use crate::collision::StateChecker;
use crate::engine::{AuditEntry, MapPicture, Snapshot, Versions};
use crate::math::Planar;
use crate::model::{Axis, Body, Frame, Instrument, Part, Pose, Table};

/// Every frame, in [`Frame::index`] order.
fn all_frames() -> Vec<Frame> {
    let mut v = vec![Frame::Floor];
    for t in Table::ALL {
        for p in [Part::In, Part::Internal, Part::Out] {
            v.push(Frame::Table(t, p));
        }
    }
    v
}

fn placement(p: &Planar) -> pb::Placement {
    pb::Placement {
        origin: pb_vec3([p.x, p.y, 0.0]),
        yaw_deg: p.theta.to_degrees(),
    }
}

/// The body's shape in world coordinates at the frame placement `f`.
fn world_shape(b: &Body, f: &Planar) -> pb::scene_body::Shape {
    use pb::obstacle::Shape as O;
    use pb::scene_body::Shape as S;
    match pb_shape(&b.geometry.placed(f)) {
        O::Box(x) => S::Box(x),
        O::Cylinder(c) => S::Cylinder(c),
        O::Sphere(s) => S::Sphere(s),
        O::Capsule(c) => S::Capsule(c),
        O::Mesh(m) => S::Mesh(m),
        O::Hull(h) => S::Hull(h),
    }
}

/// A named pair with its witness point at `frames`.
fn pair(inst: &Instrument, frames: &[Iso; Frame::COUNT], names: &[String; 2]) -> pb::BodyPair {
    let point = match (inst.body_index(&names[0]), inst.body_index(&names[1])) {
        (Some(a), Some(b)) => witness_point(inst, a, b, frames).and_then(pb_vec3),
        _ => None,
    };
    pb::BodyPair {
        a: names[0].clone(),
        b: names[1].clone(),
        point,
    }
}

/// The instrument at pose `q` (complete, any finite angles): bodies in world coordinates,
/// axes, frames, the touching pairs and the clearance, from the snapshot's exact checker.
pub fn scene(s: &Snapshot, q: &Pose) -> pb::GetSceneResponse {
    let inst = &s.instrument;
    let checker: &StateChecker = &s.checker;
    let report = checker.check_pose(q);
    let frames = inst.planar_frames(q);
    let isos = frames.map(Planar::to_iso);
    let touching: HashSet<&str> = report
        .contacts
        .iter()
        .flat_map(|[a, b]| [a.as_str(), b.as_str()])
        .collect();
    let checked: HashSet<(usize, usize)> = inst.pairs.iter().map(|p| (p.a, p.b)).collect();
    let n = inst.bodies.len();
    let bodies = inst
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let f = &frames[b.frame.index()];
            pb::SceneBody {
                name: b.name.clone(),
                frame: b.frame.to_string(),
                obstacle: b.is_obstacle,
                padding_m: b.padding_m,
                shape: Some(world_shape(b, f)),
                frame_placement: Some(placement(f)),
                unchecked_with: (0..n)
                    .filter(|&j| j != i && !checked.contains(&(i.min(j), i.max(j))))
                    .map(|j| inst.bodies[j].name.clone())
                    .collect(),
                in_contact: touching.contains(b.name.as_str()),
            }
        })
        .collect();
    let axes = Axis::ALL
        .iter()
        .map(|&a| {
            let sp = inst.axis(a);
            pb::AxisInfo {
                axis: a.to_string(),
                motor: sp.motor.clone(),
                lower_deg: sp.lower_deg,
                upper_deg: sp.upper_deg,
                speed_deg_per_s: sp.speed_deg_per_s,
                accel_deg_per_s2: sp.accel_deg_per_s2.unwrap_or(0.0),
                sense: sp.sense as i32,
                wrap: sp.wrap,
                value_deg: q.get(a),
            }
        })
        .collect();
    pb::GetSceneResponse {
        instrument: inst.name().to_string(),
        pose: Some(angles(q)),
        bodies,
        axes,
        frames: all_frames()
            .into_iter()
            .map(|f| pb::SceneFrame {
                name: f.to_string(),
                placement: Some(placement(&frames[f.index()])),
            })
            .collect(),
        contacts: report
            .contacts
            .iter()
            .map(|p| pair(inst, &isos, p))
            .collect(),
        clearance_m: report.clearance_m,
        closest: report.closest.as_ref().map(|p| pair(inst, &isos, p)),
        limit_violations: report
            .limit_violations
            .iter()
            .map(|v| {
                format!(
                    "{} = {} deg is outside the limits [{}, {}] deg",
                    v.axis, v.value_deg, v.lower_deg, v.upper_deg
                )
            })
            .collect(),
        allowed_contacts: inst
            .params
            .allowed_contacts
            .iter()
            .map(|[a, b]| pb::BodyPair {
                a: a.clone(),
                b: b.clone(),
                point: None,
            })
            .collect(),
        versions: Some(versions(&Versions::of(s))),
    }
}

/// The map picture as the wire carries it.
pub fn map(p: &MapPicture, v: &Versions) -> pb::GetMapResponse {
    let sp = &p.plane;
    pb::GetMapResponse {
        x_axis: sp.x_axis.to_string(),
        y_axis: sp.y_axis.to_string(),
        x0_deg: sp.x0_deg,
        dx_deg: sp.dx_deg,
        nx: sp.nx as u32,
        y0_deg: sp.y0_deg,
        dy_deg: sp.dy_deg,
        ny: sp.ny as u32,
        cell_runs: p
            .cell_runs
            .iter()
            .flat_map(|&(s, k)| [u32::from(s), k])
            .collect(),
        road_segments_deg: p.road_segments_deg.iter().flatten().copied().collect(),
        base_pose: Some(angles(&sp.base)),
        a3_follows_a4: p.a3_follows_a4(),
        min_clearance_deg: p.min_clearance_deg,
        versions: Some(versions(v)),
    }
}

pub fn audit(e: AuditEntry) -> pb::AuditEntry {
    pb::AuditEntry {
        time: e.time,
        time_unix_s: e.time_unix_s,
        actor: e.actor,
        request_id: e.request_id.unwrap_or_default(),
        ops: e.ops,
        etag_before: e.etag_before,
        etag_after: e.etag_after,
        obstacles_version: e.obstacles_version,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::params::BodyParams;
    use crate::model::{FieldPath, Shape};
    use parry3d::math::Vector;

    fn close(a: Option<pb::Vec3>, b: Vector) -> bool {
        let a = a.expect("a point");
        (a.x_m - b.x).abs() < 1e-12 && (a.y_m - b.y).abs() < 1e-12 && (a.z_m - b.z).abs() < 1e-12
    }

    /// A body's world shape is its shape placed by its frame: the points agree with the
    /// body's parry pose (frame ∘ local) and a box's yaw turns with the frame.
    #[test]
    fn world_shapes_follow_their_frame() {
        use pb::scene_body::Shape as S;
        let f = Planar {
            theta: 0.7,
            x: 1.5,
            y: -0.5,
        };
        for shape in Shape::examples() {
            let p = BodyParams {
                frame: Some("sample.out".into()),
                ..BodyParams::with_shape("b", shape.clone())
            };
            let b = Body::from_params(&p, false, &FieldPath::of("b")).unwrap();
            let pose = f.to_iso() * b.local;
            match (world_shape(&b, &f), shape) {
                (S::Box(w), Shape::Box(s)) => {
                    assert!(close(w.center, pose.translation));
                    assert!((w.yaw_deg - (s.yaw_deg + 0.7f64.to_degrees())).abs() < 1e-12);
                    assert_eq!(w.size, pb_vec3(s.size_m));
                }
                (S::Cylinder(w), Shape::Cylinder(s)) => {
                    let mid = pose.translation - Vector::new(0.0, 0.0, 0.5 * s.height_m);
                    assert!(close(w.base, mid));
                    assert_eq!((w.radius_m, w.height_m), (s.radius_m, s.height_m));
                }
                (S::Sphere(w), Shape::Sphere(s)) => {
                    assert!(close(w.center, pose.translation));
                    assert_eq!(w.radius_m, s.radius_m);
                }
                (S::Capsule(w), Shape::Capsule(s)) => {
                    let [a, c] = [s.a_m, s.b_m].map(|v| pose * Vector::new(v[0], v[1], v[2]));
                    assert!(close(w.a, a) && close(w.b, c));
                    assert_eq!(w.radius_m, s.radius_m);
                }
                (S::Mesh(w), Shape::Mesh(s)) => {
                    // Its placement is the body's pose: vertex 1 lands where parry puts it.
                    assert!(close(w.offset, pose.translation));
                    let v = s.vertices_m[1];
                    let world = pose * Vector::new(v[0], v[1], v[2]);
                    let (sn, cs) = w.yaw_deg.to_radians().sin_cos();
                    let o = w.offset.unwrap();
                    let placed = Vector::new(
                        o.x_m + cs * v[0] - sn * v[1],
                        o.y_m + sn * v[0] + cs * v[1],
                        o.z_m + v[2],
                    );
                    assert!((placed - world).length() < 1e-12);
                    assert_eq!(w.vertices_m.len(), 3 * s.vertices_m.len());
                }
                (S::Hull(w), Shape::Hull(s)) => {
                    let v = s.points_m[2];
                    let world = f.to_iso() * Vector::new(v[0], v[1], v[2]);
                    assert!(close(
                        Some(pb::Vec3 {
                            x_m: w.points_m[6],
                            y_m: w.points_m[7],
                            z_m: w.points_m[8]
                        }),
                        world
                    ));
                }
                (w, s) => panic!("{s:?} drawn as {w:?}"),
            }
        }
    }
}
