//! Obstacles and their shapes on the wire: the proto's `oneof shape` decoded straight into a
//! [`Shape`], and every shape encoded by one exhaustive match.

use tonic::Status;

use super::convert::pb_vec3;
use super::pb;
use super::status::invalid;
use crate::model::mesh::OBSTACLE_MESH_VERTICES;
use crate::model::mesh::{HullParams, MeshParams, Shared, HULL_POINTS, OBSTACLE_MESH_TRIANGLES};
use crate::model::params::{BodyParams, BoxParams, CapsuleParams, CylinderParams, SphereParams};
use crate::model::{Body, FieldPath, Shape};

fn vec3(v: Option<&pb::Vec3>) -> [f64; 3] {
    v.map_or([0.0; 3], |v| [v.x_m, v.y_m, v.z_m])
}

/// An obstacle message → body parameters: the oneof decoded into a [`Shape`] (none:
/// INVALID_ARGUMENT at `at.shape`); its values are the engine's to check, where it names
/// them under the op (`ops[0].add.box.size_m`).
pub fn obstacle(o: &pb::Obstacle, at: &FieldPath) -> Result<BodyParams, Status> {
    use pb::obstacle::Shape as Pb;
    let shape = match &o.shape {
        Some(Pb::Box(x)) => Shape::Box(BoxParams {
            center_m: vec3(x.center.as_ref()),
            size_m: vec3(x.size.as_ref()),
            yaw_deg: x.yaw_deg,
        }),
        Some(Pb::Cylinder(c)) => Shape::Cylinder(CylinderParams {
            base_m: vec3(c.base.as_ref()),
            radius_m: c.radius_m,
            height_m: c.height_m,
        }),
        Some(Pb::Sphere(s)) => Shape::Sphere(SphereParams {
            center_m: vec3(s.center.as_ref()),
            radius_m: s.radius_m,
        }),
        Some(Pb::Capsule(c)) => Shape::Capsule(CapsuleParams {
            a_m: vec3(c.a.as_ref()),
            b_m: vec3(c.b.as_ref()),
            radius_m: c.radius_m,
        }),
        Some(Pb::Mesh(m)) => {
            let at = at.clone().key("mesh");
            let vertices = triples(
                &m.vertices_m,
                OBSTACLE_MESH_VERTICES,
                &at.clone().key("vertices_m"),
            )?;
            let tris = &m.triangles;
            if !tris.len().is_multiple_of(3) || tris.len() / 3 > OBSTACLE_MESH_TRIANGLES {
                return Err(invalid(
                    at.key("triangles"),
                    format!(
                        "needs index triples, at most {OBSTACLE_MESH_TRIANGLES} triangles; got {} indices",
                        tris.len()
                    ),
                ));
            }
            let triangles = tris.chunks_exact(3).map(|t| [t[0], t[1], t[2]]).collect();
            Shape::Mesh(MeshParams {
                offset_m: vec3(m.offset.as_ref()),
                yaw_deg: m.yaw_deg,
                ..MeshParams::inline(vertices, triangles)
            })
        }
        Some(Pb::Hull(h)) => {
            let at = at.clone().key("hull").key("points_m");
            Shape::Hull(HullParams {
                points_m: Shared::new(triples(&h.points_m, HULL_POINTS, &at)?),
            })
        }
        None => {
            return Err(invalid(
                at.clone().key("shape"),
                "missing: box, cylinder, sphere, capsule, mesh or hull",
            ))
        }
    };
    Ok(BodyParams {
        padding_m: o.padding_m,
        ..BodyParams::with_shape(o.name.clone(), shape)
    })
}

/// Flat (x, y, z) numbers as points, at most `max` of them (INVALID_ARGUMENT at `at`). Their
/// values are checked where the body is built.
fn triples(v: &[f64], max: usize, at: &FieldPath) -> Result<Vec<[f64; 3]>, Status> {
    if !v.len().is_multiple_of(3) || v.len() / 3 > max {
        return Err(invalid(
            at.clone(),
            format!(
                "needs (x, y, z) triples in metres, at most {max} points; got {} numbers",
                v.len()
            ),
        ));
    }
    Ok(v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect())
}

fn flat<const N: usize, T: Copy>(v: &[[T; N]]) -> Vec<T> {
    v.iter().flatten().copied().collect()
}

/// A shape on the wire.
pub fn pb_shape(s: &Shape) -> pb::obstacle::Shape {
    use pb::obstacle::Shape as Pb;
    match s {
        Shape::Box(x) => Pb::Box(pb::Box {
            center: pb_vec3(x.center_m),
            size: pb_vec3(x.size_m),
            yaw_deg: x.yaw_deg,
        }),
        Shape::Cylinder(c) => Pb::Cylinder(pb::Cylinder {
            base: pb_vec3(c.base_m),
            radius_m: c.radius_m,
            height_m: c.height_m,
        }),
        Shape::Sphere(s) => Pb::Sphere(pb::Sphere {
            center: pb_vec3(s.center_m),
            radius_m: s.radius_m,
        }),
        Shape::Capsule(c) => Pb::Capsule(pb::Capsule {
            a: pb_vec3(c.a_m),
            b: pb_vec3(c.b_m),
            radius_m: c.radius_m,
        }),
        Shape::Mesh(m) => Pb::Mesh(pb::Mesh {
            vertices_m: flat(&m.vertices_m),
            triangles: flat(&m.triangles),
            offset: pb_vec3(m.offset_m),
            yaw_deg: m.yaw_deg,
        }),
        Shape::Hull(h) => Pb::Hull(pb::Hull {
            points_m: flat(&h.points_m),
        }),
    }
}

/// An obstacle (a validated floor body) on the wire.
pub fn pb_obstacle(b: &Body) -> pb::Obstacle {
    pb::Obstacle {
        name: b.name.clone(),
        padding_m: b.padding_m,
        shape: Some(pb_shape(&b.geometry)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::api::status::FIELD_KEY;

    /// Every shape goes on the wire and comes back as the same body parameters; the oneof's
    /// variant is the shape's kind.
    #[test]
    fn every_obstacle_shape_round_trips_through_the_wire() {
        let at = FieldPath::of("ops").index(0).key("add");
        for (k, shape) in Shape::examples().into_iter().enumerate() {
            let p = BodyParams {
                padding_m: 0.05 * k as f64,
                ..BodyParams::with_shape(format!("o{k}"), shape.clone())
            };
            let body = Body::from_params(&p, true, &FieldPath::of("obstacles").index(k)).unwrap();
            let wire = pb_obstacle(&body);
            let kind = match wire.shape.as_ref().unwrap() {
                pb::obstacle::Shape::Box(_) => "box",
                pb::obstacle::Shape::Cylinder(_) => "cylinder",
                pb::obstacle::Shape::Sphere(_) => "sphere",
                pb::obstacle::Shape::Capsule(_) => "capsule",
                pb::obstacle::Shape::Mesh(_) => "mesh",
                pb::obstacle::Shape::Hull(_) => "hull",
            };
            assert_eq!(kind, shape.key());
            assert_eq!(
                (wire.name.as_str(), wire.padding_m),
                (p.name.as_str(), p.padding_m)
            );
            assert_eq!(obstacle(&wire, &at).unwrap(), p);
        }
    }

    /// An obstacle without a shape is refused at `<op>.shape`.
    #[test]
    fn an_obstacle_without_a_shape_names_the_field() {
        let none = pb::Obstacle {
            name: "ghost".into(),
            padding_m: 0.0,
            shape: None,
        };
        let at = FieldPath::of("ops").index(2).key("replace").key("obstacle");
        let e = obstacle(&none, &at).unwrap_err();
        assert_eq!(e.code(), tonic::Code::InvalidArgument);
        assert_eq!(
            e.metadata().get(FIELD_KEY).unwrap(),
            "ops[2].replace.obstacle.shape"
        );
    }

    /// A mesh or hull beyond its size on the wire is refused at its field, before any
    /// geometry is built.
    #[test]
    fn oversized_meshes_and_hulls_name_the_field() {
        let at = FieldPath::of("ops").index(0).key("add");
        let cases = [
            (
                pb::obstacle::Shape::Mesh(pb::Mesh {
                    vertices_m: vec![0.0; 9],
                    triangles: vec![0; 3 * (OBSTACLE_MESH_TRIANGLES + 1)],
                    offset: None,
                    yaw_deg: 0.0,
                }),
                "ops[0].add.mesh.triangles",
            ),
            (
                pb::obstacle::Shape::Mesh(pb::Mesh {
                    vertices_m: vec![0.0; 3 * OBSTACLE_MESH_VERTICES + 3],
                    triangles: vec![0; 3],
                    offset: None,
                    yaw_deg: 0.0,
                }),
                "ops[0].add.mesh.vertices_m",
            ),
            (
                pb::obstacle::Shape::Mesh(pb::Mesh {
                    vertices_m: vec![0.0; 10],
                    triangles: vec![0; 3],
                    offset: None,
                    yaw_deg: 0.0,
                }),
                "ops[0].add.mesh.vertices_m",
            ),
            (
                pb::obstacle::Shape::Hull(pb::Hull {
                    points_m: vec![0.0; 3 * HULL_POINTS + 3],
                }),
                "ops[0].add.hull.points_m",
            ),
        ];
        for (shape, field) in cases {
            let o = pb::Obstacle {
                name: "big".into(),
                padding_m: 0.0,
                shape: Some(shape),
            };
            let e = obstacle(&o, &at).unwrap_err();
            assert_eq!(e.code(), tonic::Code::InvalidArgument);
            assert_eq!(
                e.metadata().get(FIELD_KEY).unwrap(),
                field,
                "{}",
                e.message()
            );
        }
    }
}
