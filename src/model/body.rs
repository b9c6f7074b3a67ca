//! Bodies: named parry3d shapes fixed to a frame of the kinematic chain or to the floor.

use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose as Iso, Vector};
use parry3d::shape::{Ball, Capsule, Cuboid, Cylinder, Shape as ParryShape, SupportMap};

use super::axis::{Axis, Table};
use super::params::BodyParams;
use super::solid::{self, Convex, Hull, MeshSolid, Part as SolidPart};
use super::upright::Upright;
use super::{FieldPath, ModelError, Shape};

/// The three frames of a table (TAS-Paths convention): `In` is the table's incoming frame,
/// `Internal` turns with the crystal angle (a1/a3/a5), `Out` with the scattering angle
/// (a2/a4/a6), both measured from `In`.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Part {
    In,
    Internal,
    Out,
}

/// A frame bodies can be fixed to.
#[derive(Copy, Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Frame {
    Floor,
    Table(Table, Part),
}

impl Frame {
    /// Number of frames (floor + 3 tables × 3 parts).
    pub const COUNT: usize = 10;

    /// Dense index 0..10: floor, mono.in, mono.internal, mono.out, sample.in, ...
    pub fn index(self) -> usize {
        match self {
            Frame::Floor => 0,
            Frame::Table(t, p) => 1 + 3 * t.index() + p as usize,
        }
    }

    /// The axes whose motion moves this frame, in chain order.
    pub fn chain(self) -> &'static [Axis] {
        use Axis::*;
        match self {
            Frame::Floor => &[],
            Frame::Table(Table::Monochromator, Part::In) => &[],
            Frame::Table(Table::Monochromator, Part::Internal) => &[A1],
            Frame::Table(Table::Monochromator, Part::Out) => &[A2],
            Frame::Table(Table::Sample, Part::In) => &[A2],
            Frame::Table(Table::Sample, Part::Internal) => &[A2, A3],
            Frame::Table(Table::Sample, Part::Out) => &[A2, A4],
            Frame::Table(Table::Analyser, Part::In) => &[A2, A4],
            Frame::Table(Table::Analyser, Part::Internal) => &[A2, A4, A5],
            Frame::Table(Table::Analyser, Part::Out) => &[A2, A4, A6],
        }
    }

    /// The table this frame belongs to (none for the floor).
    pub fn table(self) -> Option<Table> {
        match self {
            Frame::Floor => None,
            Frame::Table(t, _) => Some(t),
        }
    }
}

impl fmt::Display for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Frame::Floor => f.write_str("floor"),
            Frame::Table(t, p) => {
                let part = match p {
                    Part::In => "in",
                    Part::Internal => "internal",
                    Part::Out => "out",
                };
                write!(f, "{}.{}", t.name(), part)
            }
        }
    }
}

impl FromStr for Frame {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        if s == "floor" {
            return Ok(Frame::Floor);
        }
        let (t, p) = s
            .split_once('.')
            .ok_or_else(|| format!("unknown frame '{s}' (expected floor or <table>.<part>)"))?;
        let table = match t {
            "mono" | "monochromator" => Table::Monochromator,
            "sample" => Table::Sample,
            "analyser" | "analyzer" | "ana" => Table::Analyser,
            _ => {
                return Err(format!(
                    "unknown table '{t}' (expected mono, sample or analyser)"
                ))
            }
        };
        let part = match p {
            "in" => Part::In,
            "internal" | "int" | "crystal" => Part::Internal,
            "out" => Part::Out,
            _ => {
                return Err(format!(
                    "unknown frame part '{p}' (expected in, internal or out)"
                ))
            }
        };
        Ok(Frame::Table(table, part))
    }
}

/// The concrete shape of a body (parry3d, local to the body's own pose).
#[derive(Clone, Debug)]
pub enum BodyShape {
    Cuboid(Cuboid),
    Cylinder(Cylinder),
    Ball(Ball),
    Capsule(Capsule),
    /// A convex hull of given points.
    Hull(Arc<Hull>),
    /// A closed mesh: convex pieces and non-convex solids ([`super::solid`]).
    Mesh(Arc<MeshSolid>),
}

/// Distance between two placed shapes, metres (0 when they touch or overlap, or when one is
/// inside a closed mesh).
///
/// Every convex pair goes through GJK on the support maps (exact to round-off for these
/// convex shapes), except ball–ball which is closed-form; meshes piece by piece
/// ([`solid::part_distance`]). parry 0.31's dedicated cuboid–cuboid
/// distance is NOT used: it transforms the second closest point twice and overestimates the
/// distance of rotated boxes (0.224 m reported for a true 0.095 m gap; see
/// `cuboid_distance_regression` in the tests), which would break conservative advancement.
pub fn shape_distance(pos1: &Iso, s1: &BodyShape, pos2: &Iso, s2: &BodyShape) -> f64 {
    match (s1, s2) {
        (BodyShape::Ball(a), BodyShape::Ball(b)) => {
            let d = (pos1.translation - pos2.translation).length() - a.radius - b.radius;
            d.max(0.0)
        }
        (BodyShape::Mesh(a), BodyShape::Mesh(b)) => {
            let mut best = f64::INFINITY;
            for x in &a.pieces {
                for y in &b.pieces {
                    best = best.min(solid::part_distance(
                        pos1,
                        SolidPart::of_piece(x),
                        pos2,
                        SolidPart::of_piece(y),
                    ));
                    if best <= 0.0 {
                        return 0.0;
                    }
                }
            }
            best
        }
        (BodyShape::Mesh(m), c) | (c, BodyShape::Mesh(m)) => {
            let (pm, pc) = if matches!(s1, BodyShape::Mesh(_)) {
                (pos1, pos2)
            } else {
                (pos2, pos1)
            };
            let c = SolidPart::Convex(c.convex().expect("only meshes are not convex"));
            let mut best = f64::INFINITY;
            for x in &m.pieces {
                best = best.min(solid::part_distance(pm, SolidPart::of_piece(x), pc, c));
                if best <= 0.0 {
                    return 0.0;
                }
            }
            best
        }
        (a, b) => {
            let (a, b) = (a.convex(), b.convex());
            let (a, b) = (a.expect("convex"), b.expect("convex"));
            parry3d::query::details::distance_support_map_support_map(
                &pos1.inv_mul(pos2),
                a.support,
                b.support,
            )
        }
    }
}

impl BodyShape {
    /// The support map and parry shape of a convex body (every shape but a mesh).
    pub fn convex(&self) -> Option<Convex<'_>> {
        Some(match self {
            BodyShape::Cuboid(s) => Convex {
                support: s,
                shape: s,
            },
            BodyShape::Cylinder(s) => Convex {
                support: s,
                shape: s,
            },
            BodyShape::Ball(s) => Convex {
                support: s,
                shape: s,
            },
            BodyShape::Capsule(s) => Convex {
                support: s,
                shape: s,
            },
            BodyShape::Hull(h) => Convex {
                support: &h.poly,
                shape: &h.poly,
            },
            BodyShape::Mesh(_) => return None,
        })
    }

    /// The support map of a convex body (`None` for a mesh).
    pub fn as_support_map(&self) -> Option<&dyn SupportMap> {
        self.convex().map(|c| c.support)
    }

    /// The parry shape of a convex body (`None` for a mesh).
    pub fn as_shape(&self) -> Option<&dyn ParryShape> {
        self.convex().map(|c| c.shape)
    }

    /// An axis-aligned box holding the shape at `iso` (exact for the primitives; a mesh's or
    /// hull's own box, turned, for the others).
    pub fn aabb(&self, iso: &Iso) -> Aabb {
        match self {
            BodyShape::Mesh(m) => m.local_aabb.transform_by(iso),
            BodyShape::Hull(h) => h.local_aabb.transform_by(iso),
            s => s.as_shape().expect("convex").compute_aabb(iso),
        }
    }
}

/// A validated body.
#[derive(Clone, Debug)]
pub struct Body {
    pub name: String,
    pub frame: Frame,
    pub shape: BodyShape,
    /// The shape's pose in its frame (metres).
    pub local: Iso,
    /// Safety padding, metres.
    pub padding_m: f64,
    /// True for floor obstacles (from the `obstacles` list).
    pub is_obstacle: bool,
    /// Largest horizontal distance from the frame origin to any point of the padded body, m.
    pub reach_m: f64,
    /// The shape as given, in the frame (metres, degrees; for pictures and the API).
    pub geometry: Shape,
    /// Closed-form description in the frame (every shape but the capsule).
    pub upright: Option<Upright>,
}

/// A position on the floor ([`super::extent::position`]) as a vector.
pub(super) fn finite3(v: [f64; 3], path: FieldPath) -> Result<Vector, ModelError> {
    let v = super::extent::position(v, path)?;
    Ok(Vector::new(v[0], v[1], v[2]))
}

/// A size in range ([`super::extent::size`]).
fn positive(x: f64, path: FieldPath, what: &str) -> Result<f64, ModelError> {
    super::extent::size(x, path, what)
}

/// A shape's parry3d form, its pose in the frame and its closed form (every shape but the
/// capsule), with its values checked; `at` is the shape's key path (`obstacles[2].box`).
fn placed(
    shape: &Shape,
    is_obstacle: bool,
    at: &FieldPath,
) -> Result<(BodyShape, Iso, Option<Upright>), ModelError> {
    let key = |k: &'static str| at.clone().key(k);
    Ok(match shape {
        Shape::Box(b) => {
            let c = finite3(b.center_m, key("center_m"))?;
            let [sx, sy, sz] = super::extent::edges(b.size_m, key("size_m"))?;
            let s = Vector::new(sx, sy, sz);
            super::extent::yaw(b.yaw_deg, key("yaw_deg"))?;
            let yaw = b.yaw_deg.to_radians();
            let (sin, cos) = yaw.sin_cos();
            let rot = parry3d::math::Rotation::from_rotation_z(yaw);
            let upright = Upright::Rect {
                x: b.center_m[0],
                y: b.center_m[1],
                c: cos,
                s: sin,
                hx: 0.5 * b.size_m[0],
                hy: 0.5 * b.size_m[1],
                z0: b.center_m[2] - 0.5 * b.size_m[2],
                z1: b.center_m[2] + 0.5 * b.size_m[2],
            };
            (
                BodyShape::Cuboid(Cuboid::new(s * 0.5)),
                Iso::from_parts(c, rot),
                Some(upright),
            )
        }
        Shape::Cylinder(c) => {
            let base = finite3(c.base_m, key("base_m"))?;
            let r = positive(c.radius_m, key("radius_m"), "radius (m)")?;
            let h = positive(c.height_m, key("height_m"), "height (m)")?;
            // parry's cylinder axis is +y; stand it up along +z.
            let rot = parry3d::math::Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
            let centre = base + Vector::new(0.0, 0.0, h * 0.5);
            let upright = Upright::Disk {
                x: c.base_m[0],
                y: c.base_m[1],
                r: c.radius_m,
                z0: c.base_m[2],
                z1: c.base_m[2] + c.height_m,
            };
            (
                BodyShape::Cylinder(Cylinder::new(h * 0.5, r)),
                Iso::from_parts(centre, rot),
                Some(upright),
            )
        }
        Shape::Sphere(s) => {
            let c = finite3(s.center_m, key("center_m"))?;
            let r = positive(s.radius_m, key("radius_m"), "radius (m)")?;
            let upright = Upright::Ball {
                x: s.center_m[0],
                y: s.center_m[1],
                z: s.center_m[2],
                r: s.radius_m,
            };
            (
                BodyShape::Ball(Ball::new(r)),
                Iso::from_translation(c),
                Some(upright),
            )
        }
        Shape::Capsule(c) => {
            let a = finite3(c.a_m, key("a_m"))?;
            let b = finite3(c.b_m, key("b_m"))?;
            let r = positive(c.radius_m, key("radius_m"), "radius (m)")?;
            (
                BodyShape::Capsule(Capsule::new(a, b, r)),
                Iso::IDENTITY,
                None,
            )
        }
        Shape::Hull(h) => {
            let hull = super::meshes::hull(h, is_obstacle, at)?;
            (BodyShape::Hull(Arc::new(hull)), Iso::IDENTITY, None)
        }
        Shape::Mesh(m) => {
            let (solid, local) = super::meshes::mesh(m, is_obstacle, at)?;
            (BodyShape::Mesh(Arc::new(solid)), local, None)
        }
    })
}

impl Body {
    /// Validates one body. `path` is the key path of the entry (e.g. `bodies[3]`).
    pub fn from_params(
        p: &BodyParams,
        is_obstacle: bool,
        path: &FieldPath,
    ) -> Result<Body, ModelError> {
        super::limits::check_name(&p.name)
            .map_err(|m| ModelError::new(path.clone().key("name"), m))?;
        if p.name.starts_with('@') {
            return Err(ModelError::new(
                path.clone().key("name"),
                "must not start with '@' (reserved for selectors)",
            ));
        }
        let frame = match (&p.frame, is_obstacle) {
            (None, true) => Frame::Floor,
            (None, false) => {
                return Err(ModelError::new(
                    path.clone().key("frame"),
                    "missing: floor or <table>.<part>",
                ))
            }
            (Some(f), _) => {
                let frame: Frame = f
                    .parse()
                    .map_err(|e: String| ModelError::new(path.clone().key("frame"), e))?;
                if is_obstacle && frame != Frame::Floor {
                    return Err(ModelError::new(
                        path.clone().key("frame"),
                        "obstacles stand on the floor: use frame = \"floor\" or omit it",
                    ));
                }
                frame
            }
        };
        super::extent::padding(p.padding_m, path.clone().key("padding_m"))?;
        let geometry = p.shape(path)?;
        let (shape, local, upright) =
            placed(&geometry, is_obstacle, &path.clone().key(geometry.key()))?;
        let aabb = shape.aabb(&local);
        let mut reach: f64 = 0.0;
        for x in [aabb.mins.x, aabb.maxs.x] {
            for y in [aabb.mins.y, aabb.maxs.y] {
                reach = reach.max(x.hypot(y));
            }
        }
        Ok(Body {
            upright,
            name: p.name.clone(),
            frame,
            shape,
            local,
            padding_m: p.padding_m,
            is_obstacle,
            reach_m: reach + p.padding_m,
            geometry,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use parry3d::math::Rotation;

    /// A rotated 1 × 0.2 × 1 m box near a wall face at x = 4.5: the gap is computed by hand
    /// from the leading corner (3 + 1.75 cos a + 0.1 sin a).
    #[test]
    fn cuboid_distance_regression() {
        let wall = BodyShape::Cuboid(Cuboid::new(Vector::new(0.25, 10.0, 1.5)));
        let wp = Iso::from_translation(Vector::new(4.75, 0.0, 1.5));
        let det = BodyShape::Cuboid(Cuboid::new(Vector::new(0.5, 0.1, 0.5)));
        for a in [40.0f64, 38.0, 36.0, 35.0, 34.5] {
            let r = a.to_radians();
            let c = Vector::new(3.0 + 1.25 * r.cos(), 1.25 * r.sin(), 0.5);
            let dp = Iso::from_parts(c, Rotation::from_rotation_z(r));
            let expected = 4.5 - (3.0 + 1.75 * r.cos() + 0.1 * r.sin());
            let d = shape_distance(&dp, &det, &wp, &wall);
            assert!((d - expected).abs() < 1e-9, "a = {a}: {d} vs {expected}");
        }
    }

    #[test]
    fn balls_and_cylinders_by_hand() {
        let b = BodyShape::Ball(Ball::new(0.5));
        let d = shape_distance(
            &Iso::IDENTITY,
            &b,
            &Iso::from_translation(Vector::new(2.0, 0.0, 0.0)),
            &b,
        );
        assert!((d - 1.0).abs() < 1e-12);
        let up = Rotation::from_rotation_x(std::f64::consts::FRAC_PI_2);
        let cyl = BodyShape::Cylinder(Cylinder::new(1.0, 0.3));
        let d = shape_distance(
            &Iso::from_parts(Vector::new(0.0, 0.0, 1.0), up),
            &cyl,
            &Iso::from_translation(Vector::new(0.0, 1.0, 1.5)),
            &b,
        );
        assert!((d - 0.2).abs() < 1e-9, "{d}");
    }
}
