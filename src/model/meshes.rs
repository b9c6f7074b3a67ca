//! Checks of `mesh` and `hull` values, where a body is built: sizes within their bounds
//! ([`super::mesh`]), finite numbers, a closed mesh, a solid hull. Errors name the key.

use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose as Iso, Rotation};
use parry3d::shape::{ConvexPolyhedron, Shape as ParryShape};

use super::body::finite3;
use super::mesh::{
    HullParams, MeshParams, HULL_POINTS, MESH_TRIANGLES, OBSTACLE_MESH_TRIANGLES,
    OBSTACLE_MESH_VERTICES, OBSTACLE_VERTICES_TOTAL,
};
use super::params::BodyParams;
use super::solid::{self, Hull, MeshSolid};
use super::{FieldPath, ModelError};

/// The hull of `h.points_m`: at least 4 points not in one plane, at most [`HULL_POINTS`].
pub(super) fn hull(h: &HullParams, _obstacle: bool, at: &FieldPath) -> Result<Hull, ModelError> {
    let key = at.clone().key("points_m");
    let n = h.points_m.len();
    if !(4..=HULL_POINTS).contains(&n) {
        return Err(ModelError::new(
            key,
            format!("needs 4 to {HULL_POINTS} points (m), got {n}"),
        ));
    }
    let mut pts = Vec::with_capacity(n);
    for (k, p) in h.points_m.iter().enumerate() {
        pts.push(finite3(*p, key.clone().index(k))?);
    }
    let poly = ConvexPolyhedron::from_convex_hull(&pts)
        .filter(|p| p.mass_properties(1.0).mass() > 0.0)
        .ok_or_else(|| {
            ModelError::new(
                key,
                "the points lie in one plane (or on a line): their hull encloses no volume",
            )
        })?;
    let local_aabb = Aabb::from_points(pts.iter().copied());
    Ok(Hull { poly, local_aabb })
}

/// A mesh's solid and its pose in the frame (`offset_m`, `yaw_deg`).
pub(super) fn mesh(
    m: &MeshParams,
    obstacle: bool,
    at: &FieldPath,
) -> Result<(MeshSolid, Iso), ModelError> {
    let key = |k: &'static str| at.clone().key(k);
    if m.vertices_m.is_empty() || m.triangles.is_empty() {
        return Err(match &m.file {
            Some(f) => ModelError::new(
                key("file"),
                format!("'{f}' was not read: mesh files are read with an instrument file on disk (give vertices_m and triangles inline otherwise)"),
            ),
            None => ModelError::new(key("triangles"), "missing: file, or vertices_m and triangles"),
        });
    }
    let (max_t, max_v) = if obstacle {
        (OBSTACLE_MESH_TRIANGLES, OBSTACLE_MESH_VERTICES)
    } else {
        (MESH_TRIANGLES, 3 * MESH_TRIANGLES)
    };
    let what = if obstacle {
        "an obstacle's mesh"
    } else {
        "a mesh"
    };
    if m.triangles.len() > max_t {
        return Err(ModelError::new(
            key("triangles"),
            format!(
                "{what} has at most {max_t} triangles, got {}",
                m.triangles.len()
            ),
        ));
    }
    if m.vertices_m.len() > max_v {
        return Err(ModelError::new(
            key("vertices_m"),
            format!(
                "{what} has at most {max_v} vertices, got {}",
                m.vertices_m.len()
            ),
        ));
    }
    let offset = finite3(m.offset_m, key("offset_m"))?;
    if !m.yaw_deg.is_finite() {
        return Err(ModelError::new(key("yaw_deg"), "must be finite"));
    }
    let solid = solid::build(&m.vertices_m, &m.triangles).map_err(|e| {
        let k = if e.starts_with("vertex") {
            "vertices_m"
        } else {
            "triangles"
        };
        let shown = m.file.as_ref().map_or(e.clone(), |f| format!("{f}: {e}"));
        ModelError::new(key(k), shown)
    })?;
    let local = Iso::from_parts(offset, Rotation::from_rotation_z(m.yaw_deg.to_radians()));
    Ok((solid, local))
}

/// The mesh vertices and hull points of all obstacles together are at most
/// [`OBSTACLE_VERTICES_TOTAL`] (the error names the obstacle that goes over).
pub(super) fn check_obstacle_total(obstacles: &[BodyParams]) -> Result<(), ModelError> {
    let mut total = 0;
    for (i, o) in obstacles.iter().enumerate() {
        let (n, key) = match (&o.mesh, &o.hull) {
            (Some(m), _) => (m.vertices_m.len(), "mesh"),
            (_, Some(h)) => (h.points_m.len(), "hull"),
            _ => continue,
        };
        total += n;
        if total > OBSTACLE_VERTICES_TOTAL {
            return Err(ModelError::new(
                FieldPath::of("obstacles").index(i).key(key),
                format!(
                    "the obstacles' meshes and hulls have at most {OBSTACLE_VERTICES_TOTAL} vertices together; this one brings them to {total} (use a body on the floor frame for a large CAD model)"
                ),
            ));
        }
    }
    Ok(())
}
