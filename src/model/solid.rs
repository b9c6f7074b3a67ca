//! The solid a mesh or hull encloses, as collision queries see it.
//!
//! A mesh must be **closed and consistently oriented**: every edge is shared by exactly two
//! triangles that run along it in opposite directions (so no holes, no edge with three or more
//! triangles, no flipped triangle), with no repeated vertex in a triangle and no triangle of
//! zero area. Anything else is refused with the first offending triangle or edge. Each
//! connected piece of the surface is taken as the **filled** solid it bounds (a cavity is
//! filled, which only adds material); a piece whose triangles all face inward is turned
//! outward. Self-intersecting surfaces are not detected.
//!
//! Every piece is one of:
//! - **convex**: its convex hull has the piece's volume (within [`CONVEX_REL`]); the hull is
//!   the solid and distances are GJK on the hull (as for the primitives);
//! - **solid**: otherwise. The distance is parry's distance to the triangles (exact when the
//!   solids are apart: the closest points of two disjoint solids lie on their surfaces), and
//!   0 when one point of the other shape lies inside the piece (parry's pseudo-normal test on
//!   the oriented mesh) or one vertex of the piece lies inside the other shape: a convex shape
//!   (or another piece) that does not cross the surface is wholly inside or wholly outside.
//!
//! So a reported distance is never larger than the true one (the hull of a convex piece is the
//! piece up to [`CONVEX_REL`] of its volume and covers it); a body wholly inside a closed mesh
//! collides. No penetration depth is computed for meshes (0 when overlapping).

use parry3d::bounding_volume::Aabb;
use parry3d::math::{Pose as Iso, Vector};
use parry3d::query::PointQuery;
use parry3d::shape::{ConvexPolyhedron, Shape as ParryShape, SupportMap, TriMesh, TriMeshFlags};
use std::collections::HashMap;

/// A piece is convex when its hull's volume exceeds its own by at most this fraction.
pub const CONVEX_REL: f64 = 1e-6;

/// One connected piece of a mesh.
#[derive(Clone, Debug)]
pub enum Piece {
    Convex(ConvexPolyhedron),
    Solid(Box<SolidPiece>),
}

/// A non-convex piece: its oriented triangles, a vertex of it, its hull (for inspection).
#[derive(Clone, Debug)]
pub struct SolidPiece {
    pub mesh: TriMesh,
    pub seed: Vector,
}

/// What a mesh is made of, for `tasguard mesh inspect` and the checks.
#[derive(Clone, Debug)]
pub struct MeshSolid {
    pub pieces: Vec<Piece>,
    /// Per piece: enclosed volume and its hull's volume, m³.
    pub volumes_m3: Vec<(f64, f64)>,
    pub triangles: usize,
    pub vertices: usize,
    /// Bounds in the mesh's own coordinates.
    pub local_aabb: Aabb,
    /// Triangles turned outward (pieces that faced inward).
    pub flipped: usize,
}

/// Why a mesh is refused: the message names the triangle or edge.
pub type MeshError = String;

fn cross(a: Vector, b: Vector) -> Vector {
    a.cross(b)
}

/// Builds the solid of a mesh (vertices in metres). Refuses open, non-manifold, inconsistent,
/// degenerate or empty meshes with the reason.
pub fn build(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Result<MeshSolid, MeshError> {
    if triangles.len() < 4 || vertices.len() < 4 {
        return Err(format!(
            "a closed mesh needs at least 4 vertices and 4 triangles, got {} and {}",
            vertices.len(),
            triangles.len()
        ));
    }
    if let Some(k) = vertices
        .iter()
        .position(|v| !v.iter().all(|x| x.is_finite()))
    {
        return Err(format!("vertex {k} is not finite: {:?}", vertices[k]));
    }
    let pts: Vec<Vector> = vertices
        .iter()
        .map(|v| Vector::new(v[0], v[1], v[2]))
        .collect();
    let local_aabb = Aabb::from_points(pts.iter().copied());
    let scale = (local_aabb.maxs - local_aabb.mins).max_element();
    let n = vertices.len() as u32;
    let mut edges: HashMap<(u32, u32), usize> = HashMap::with_capacity(3 * triangles.len());
    for (t, tri) in triangles.iter().enumerate() {
        if let Some(i) = tri.iter().find(|i| **i >= n) {
            return Err(format!(
                "triangle {t} names vertex {i}, but there are {n} vertices"
            ));
        }
        let [a, b, c] = *tri;
        if a == b || b == c || a == c {
            return Err(format!("triangle {t} uses a vertex twice: {tri:?}"));
        }
        let (pa, pb, pc) = (pts[a as usize], pts[b as usize], pts[c as usize]);
        if cross(pb - pa, pc - pa).length() <= 1e-12 * scale * scale {
            return Err(format!("triangle {t} has zero area: {tri:?}"));
        }
        for e in [(a, b), (b, c), (c, a)] {
            if let Some(u) = edges.insert(e, t) {
                return Err(format!(
                    "not a closed, consistently oriented surface: edge ({}, {}) runs the same way in triangles {u} and {t} (a flipped triangle, or an edge of more than two triangles)",
                    e.0, e.1
                ));
            }
        }
    }
    // Closed: every edge has its reverse; pieces: triangles joined across their edges.
    let mut parent: Vec<usize> = (0..triangles.len()).collect();
    fn root(p: &mut [usize], mut i: usize) -> usize {
        while p[i] != i {
            p[i] = p[p[i]];
            i = p[i];
        }
        i
    }
    for (&(a, b), &t) in &edges {
        match edges.get(&(b, a)) {
            None => {
                return Err(format!(
                "open mesh: edge ({a}, {b}) of triangle {t} has no neighbour (a hole or a boundary)"
            ))
            }
            Some(&u) => {
                let (x, y) = (root(&mut parent, t), root(&mut parent, u));
                parent[x] = y;
            }
        }
    }
    let mut groups: HashMap<usize, Vec<usize>> = HashMap::new();
    for t in 0..triangles.len() {
        let r = root(&mut parent, t);
        groups.entry(r).or_default().push(t);
    }
    let mut groups: Vec<Vec<usize>> = groups.into_values().collect();
    groups.sort_by_key(|g| g[0]);
    let mut pieces = Vec::with_capacity(groups.len());
    let mut volumes = Vec::with_capacity(groups.len());
    let mut flipped = 0;
    for g in groups {
        // Re-index the piece's vertices.
        let mut index: HashMap<u32, u32> = HashMap::new();
        let mut verts: Vec<Vector> = Vec::new();
        let mut tris: Vec<[u32; 3]> = g
            .iter()
            .map(|&t| {
                triangles[t].map(|i| {
                    *index.entry(i).or_insert_with(|| {
                        verts.push(pts[i as usize]);
                        verts.len() as u32 - 1
                    })
                })
            })
            .collect();
        let c = verts[0];
        let six_v: f64 = tris
            .iter()
            .map(|t| {
                let [a, b, d] = t.map(|i| verts[i as usize] - c);
                a.dot(cross(b, d))
            })
            .sum();
        let mut volume = six_v / 6.0;
        if volume < 0.0 {
            for t in &mut tris {
                t.swap(1, 2);
            }
            flipped += tris.len();
            volume = -volume;
        }
        if volume <= 1e-12 * scale.powi(3) {
            return Err(format!(
                "the piece with triangle {} encloses no volume (a flat or folded surface)",
                g[0]
            ));
        }
        let hull = ConvexPolyhedron::from_convex_hull(&verts)
            .ok_or_else(|| format!("the piece with triangle {} has no convex hull", g[0]))?;
        let hull_volume = hull.mass_properties(1.0).mass();
        volumes.push((volume, hull_volume));
        if hull_volume - volume <= CONVEX_REL * hull_volume {
            pieces.push(Piece::Convex(hull));
        } else {
            let seed = verts[0];
            let mesh = TriMesh::with_flags(verts, tris, TriMeshFlags::ORIENTED)
                .map_err(|e| format!("the piece with triangle {}: {e:?}", g[0]))?;
            pieces.push(Piece::Solid(Box::new(SolidPiece { mesh, seed })));
        }
    }
    Ok(MeshSolid {
        pieces,
        volumes_m3: volumes,
        triangles: triangles.len(),
        vertices: vertices.len(),
        local_aabb,
        flipped,
    })
}

/// A convex shape as the distance queries see it: its support map and parry shape.
#[derive(Copy, Clone)]
pub struct Convex<'a> {
    pub support: &'a dyn SupportMap,
    pub shape: &'a dyn ParryShape,
}

/// One part of a body: convex, or a non-convex piece of a mesh.
#[derive(Copy, Clone)]
pub enum Part<'a> {
    Convex(Convex<'a>),
    Solid(&'a SolidPiece),
}

impl<'a> Part<'a> {
    pub fn of_piece(p: &'a Piece) -> Part<'a> {
        match p {
            Piece::Convex(h) => Part::Convex(Convex {
                support: h,
                shape: h,
            }),
            Piece::Solid(s) => Part::Solid(s),
        }
    }
}

/// Distance of two parts placed at `p1`, `p2` (0 when they touch, overlap or one holds the
/// other). A query parry cannot answer counts as contact.
pub fn part_distance(p1: &Iso, a: Part, p2: &Iso, b: Part) -> f64 {
    match (a, b) {
        (Part::Convex(x), Part::Convex(y)) => {
            parry3d::query::details::distance_support_map_support_map(
                &p1.inv_mul(p2),
                x.support,
                y.support,
            )
        }
        (Part::Solid(s), Part::Convex(c)) => solid_convex(p1, s, p2, c),
        (Part::Convex(c), Part::Solid(s)) => solid_convex(p2, s, p1, c),
        (Part::Solid(x), Part::Solid(y)) => {
            let d = parry3d::query::distance(p1, &x.mesh, p2, &y.mesh).map_or(0.0, |d| d.distance);
            if d <= 0.0
                || x.mesh.contains_point(p1, *p2 * y.seed)
                || y.mesh.contains_point(p2, *p1 * x.seed)
            {
                0.0
            } else {
                d
            }
        }
    }
}

fn solid_convex(ps: &Iso, s: &SolidPiece, pc: &Iso, c: Convex) -> f64 {
    let d = parry3d::query::distance(ps, &s.mesh, pc, c.shape).map_or(0.0, |d| d.distance);
    if d <= 0.0 {
        return 0.0;
    }
    let inside = *pc * c.support.local_support_point(Vector::X);
    if s.mesh.contains_point(ps, inside) || c.shape.contains_point(pc, *ps * s.seed) {
        0.0
    } else {
        d
    }
}

/// A convex hull of given points, with its bounds in its own coordinates.
#[derive(Clone, Debug)]
pub struct Hull {
    pub poly: ConvexPolyhedron,
    pub local_aabb: Aabb,
}
