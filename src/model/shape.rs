//! A body's shape as one value. The instrument file (and the obstacle store, which keeps the
//! file's format) gives a body's shape as one of six optional keys of [`BodyParams`]
//! (`box`, `cylinder`, `sphere`, `capsule`, `mesh`, `hull`); [`BodyParams::shape`] is the one
//! place that checks exactly one is given and turns it into a [`Shape`]. The body builder, the obstacle
//! ops and the api match on the enum, exhaustively.

use super::mesh::{HullParams, MeshParams, Shared};
use super::params::{BodyParams, BoxParams, CapsuleParams, CylinderParams, SphereParams};
use super::{FieldPath, ModelError};
use crate::math::Planar;

/// One shape in its frame. Units as in the parameter structs: metres, a box's yaw in degrees.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    Box(BoxParams),
    Cylinder(CylinderParams),
    Sphere(SphereParams),
    Capsule(CapsuleParams),
    /// A closed triangle mesh placed by its offset and yaw.
    Mesh(MeshParams),
    /// The convex hull of points.
    Hull(HullParams),
}

impl Shape {
    /// Its key in a file and in field paths: `box`, `cylinder`, `sphere`, `capsule`, `mesh`
    /// or `hull`.
    pub fn key(&self) -> &'static str {
        match self {
            Shape::Box(_) => "box",
            Shape::Cylinder(_) => "cylinder",
            Shape::Sphere(_) => "sphere",
            Shape::Capsule(_) => "capsule",
            Shape::Mesh(_) => "mesh",
            Shape::Hull(_) => "hull",
        }
    }

    /// The shape after a rigid motion that turns about +z by `turn_deg` degrees: every
    /// defining point (metres) mapped by `point`, a box's yaw turned with it. (A vertical
    /// cylinder and a sphere are symmetric about z; a capsule is its two end points; a mesh
    /// is placed by its offset and yaw, its vertices are not touched; a hull is its points.)
    pub fn moved(&self, turn_deg: f64, point: impl Fn([f64; 3]) -> [f64; 3]) -> Shape {
        match self {
            Shape::Box(b) => Shape::Box(BoxParams {
                center_m: point(b.center_m),
                size_m: b.size_m,
                yaw_deg: b.yaw_deg + turn_deg,
            }),
            Shape::Cylinder(c) => Shape::Cylinder(CylinderParams {
                base_m: point(c.base_m),
                ..c.clone()
            }),
            Shape::Sphere(s) => Shape::Sphere(SphereParams {
                center_m: point(s.center_m),
                ..s.clone()
            }),
            Shape::Capsule(c) => Shape::Capsule(CapsuleParams {
                a_m: point(c.a_m),
                b_m: point(c.b_m),
                radius_m: c.radius_m,
            }),
            Shape::Mesh(m) => Shape::Mesh(MeshParams {
                offset_m: point(m.offset_m),
                yaw_deg: m.yaw_deg + turn_deg,
                ..m.clone()
            }),
            Shape::Hull(h) => Shape::Hull(HullParams {
                points_m: Shared::new(h.points_m.iter().map(|p| point(*p)).collect()),
            }),
        }
    }

    /// The shape in the coordinates the frame placement `f` maps its frame to (frames turn
    /// about +z only).
    pub fn placed(&self, f: &Planar) -> Shape {
        self.moved(f.theta.to_degrees(), |v| {
            let (x, y) = f.apply(v[0], v[1]);
            [x, y, v[2]]
        })
    }

    /// The shape shifted by `delta_m` (metres).
    pub fn translated(&self, delta_m: [f64; 3]) -> Shape {
        self.moved(0.0, |p| std::array::from_fn(|k| p[k] + delta_m[k]))
    }
}

impl BodyParams {
    /// A body with this name and shape: no frame (the floor for an obstacle), no padding.
    pub fn with_shape(name: impl Into<String>, shape: Shape) -> BodyParams {
        let mut b = BodyParams::named(name);
        b.set_shape(shape);
        b
    }

    /// Gives the body this shape (its key set, the other five cleared).
    pub fn set_shape(&mut self, shape: Shape) {
        (self.cuboid, self.cylinder, self.sphere, self.capsule) = (None, None, None, None);
        (self.mesh, self.hull) = (None, None);
        match shape {
            Shape::Box(b) => self.cuboid = Some(b),
            Shape::Cylinder(c) => self.cylinder = Some(c),
            Shape::Sphere(s) => self.sphere = Some(s),
            Shape::Capsule(c) => self.capsule = Some(c),
            Shape::Mesh(m) => self.mesh = Some(m),
            Shape::Hull(h) => self.hull = Some(h),
        }
    }

    /// The body's shape, if exactly one of the six keys is given; otherwise an error at
    /// `path` (the body's entry, e.g. `obstacles[2]`). Its values are checked where the body
    /// is built ([`crate::model::Body::from_params`]).
    pub fn shape(&self, path: &FieldPath) -> Result<Shape, ModelError> {
        let given = [
            self.cuboid.clone().map(Shape::Box),
            self.cylinder.clone().map(Shape::Cylinder),
            self.sphere.clone().map(Shape::Sphere),
            self.capsule.clone().map(Shape::Capsule),
            self.mesh.clone().map(Shape::Mesh),
            self.hull.clone().map(Shape::Hull),
        ];
        let mut given = given.into_iter().flatten();
        match (given.next(), given.next()) {
            (Some(shape), None) => Ok(shape),
            _ => Err(ModelError::new(
                path.clone(),
                "needs exactly one shape: box, cylinder, sphere, capsule, mesh or hull",
            )),
        }
    }
}

#[cfg(test)]
impl Shape {
    /// One shape of each kind, for tests.
    pub(crate) fn examples() -> [Shape; 6] {
        [
            Shape::Box(BoxParams {
                center_m: [1.0, 2.0, 0.5],
                size_m: [0.4, 0.2, 1.0],
                yaw_deg: 30.0,
            }),
            Shape::Cylinder(CylinderParams {
                base_m: [-1.0, 0.0, 0.0],
                radius_m: 0.3,
                height_m: 1.2,
            }),
            Shape::Sphere(SphereParams {
                center_m: [0.0, -2.0, 0.5],
                radius_m: 0.25,
            }),
            Shape::Capsule(CapsuleParams {
                a_m: [0.0, 0.0, 0.25],
                b_m: [1.0, 0.0, 0.25],
                radius_m: 0.1,
            }),
            Shape::Mesh(MeshParams {
                offset_m: [2.0, -1.0, 0.0],
                yaw_deg: 15.0,
                ..MeshParams::prism(0.3, 0.8, 6)
            }),
            Shape::Hull(HullParams {
                points_m: Shared::new(vec![
                    [0.0, 3.0, 0.0],
                    [0.5, 3.0, 0.0],
                    [0.0, 3.5, 0.0],
                    [0.0, 3.0, 0.5],
                ]),
            }),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each shape set on a body is the one key it has (in the file under the shape's key),
    /// and comes back as itself.
    #[test]
    fn a_shape_set_on_a_body_comes_back() {
        let mut b = BodyParams::named("b");
        for s in Shape::examples() {
            b.set_shape(s.clone());
            let keys = [
                b.cuboid.is_some(),
                b.cylinder.is_some(),
                b.sphere.is_some(),
                b.capsule.is_some(),
                b.mesh.is_some(),
                b.hull.is_some(),
            ];
            assert_eq!(keys.iter().filter(|k| **k).count(), 1, "{s:?}");
            assert_eq!(b.shape(&FieldPath::of("b")), Ok(s.clone()));
            let json = serde_json::to_value(&b).unwrap();
            assert!(json.get(s.key()).is_some(), "{json}");
        }
    }

    /// No shape, or two, is refused at the body's own path.
    #[test]
    fn exactly_one_shape_or_the_body_is_named() {
        let at = FieldPath::of("obstacles").index(2);
        let none = BodyParams::named("nothing");
        let e = none.shape(&at).unwrap_err();
        assert_eq!(e.path, "obstacles[2]");
        assert!(e.message.contains("exactly one shape"), "{}", e.message);
        let [cube, _, ball, ..] = Shape::examples();
        let mut two = BodyParams::with_shape("two", cube);
        if let Shape::Sphere(s) = ball {
            two.sphere = Some(s);
        }
        assert_eq!(two.shape(&at).unwrap_err().path, "obstacles[2]");
    }

    /// A translation moves every defining point and nothing else; a turn about z turns a
    /// box's yaw along with its centre.
    #[test]
    fn moved_shapes_keep_their_sizes() {
        let d = [0.5, -1.0, 0.25];
        let [cube, cyl, ball, cap, mesh, hull] = Shape::examples().map(|s| s.translated(d));
        assert_eq!(
            cube,
            Shape::Box(BoxParams {
                center_m: [1.5, 1.0, 0.75],
                size_m: [0.4, 0.2, 1.0],
                yaw_deg: 30.0,
            })
        );
        let Shape::Cylinder(c) = cyl else { panic!() };
        assert_eq!(
            (c.base_m, c.radius_m, c.height_m),
            ([-0.5, -1.0, 0.25], 0.3, 1.2)
        );
        let Shape::Sphere(s) = ball else { panic!() };
        assert_eq!((s.center_m, s.radius_m), ([0.5, -3.0, 0.75], 0.25));
        let Shape::Capsule(c) = cap else { panic!() };
        assert_eq!((c.a_m, c.b_m), ([0.5, -1.0, 0.5], [1.5, -1.0, 0.5]));
        let Shape::Mesh(m) = mesh else { panic!() };
        let Shape::Mesh(m0) = &Shape::examples()[4] else {
            panic!()
        };
        assert_eq!((m.offset_m, m.yaw_deg), ([2.5, -2.0, 0.25], 15.0));
        assert_eq!(
            (&m.vertices_m, &m.triangles),
            (&m0.vertices_m, &m0.triangles)
        );
        let Shape::Hull(h) = hull else { panic!() };
        assert_eq!(h.points_m[3], [0.5, 2.0, 0.75]);
        let turned = Shape::examples()[0].moved(90.0, |p| [-p[1], p[0], p[2]]);
        let Shape::Box(b) = turned else { panic!() };
        assert_eq!((b.center_m, b.yaw_deg), ([-2.0, 1.0, 0.5], 120.0));
    }
}
