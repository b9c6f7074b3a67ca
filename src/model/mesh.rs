//! Mesh and convex-hull shapes as the instrument file, the store and the wire give them.
//!
//! A `mesh` is a closed triangle mesh: read from an STL (binary or ASCII) or OBJ file named
//! relative to the instrument file (`crate::import::mesh`), scaled from its `unit` to metres
//! and kept inline as vertices and triangles (over gRPC the client sends them inline), then
//! placed in its frame by `offset_m` and `yaw_deg`. A `hull` is the convex hull of the points
//! it lists (metres, in the frame). How they are checked is [`super::solid`]'s business.

use std::ops::Deref;
use std::sync::Arc;

use serde::{Deserialize, Deserializer, Serialize, Serializer};

/// Triangles of one mesh in an instrument file (a CAD export of shielding), at most.
pub const MESH_TRIANGLES: usize = 200_000;
/// Triangles and vertices of one mesh obstacle (the obstacle store and `UpdateObstacles`), at
/// most: 4,096 triangles are about 100 kB on the wire and 250 kB in the store's JSON.
pub const OBSTACLE_MESH_TRIANGLES: usize = 4_096;
pub const OBSTACLE_MESH_VERTICES: usize = 2_048;
/// Points of one `hull`, at most.
pub const HULL_POINTS: usize = 1_024;
/// Mesh and hull vertices of all obstacles together, at most (keeps the store below its
/// 16 MiB read limit: about 60 bytes of JSON per vertex).
pub const OBSTACLE_VERTICES_TOTAL: usize = 100_000;

/// A list shared between clones (a mesh is cloned with its body; its triangles are not).
#[derive(Clone, Debug, PartialEq)]
pub struct Shared<T>(Arc<Vec<T>>);

impl<T> Shared<T> {
    pub fn new(v: Vec<T>) -> Shared<T> {
        Shared(Arc::new(v))
    }
}

impl<T> Default for Shared<T> {
    fn default() -> Self {
        Shared(Arc::new(Vec::new()))
    }
}

impl<T> Deref for Shared<T> {
    type Target = [T];
    fn deref(&self) -> &[T] {
        &self.0
    }
}

impl<T: Serialize> Serialize for Shared<T> {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.0.serialize(s)
    }
}

impl<'de, T: Deserialize<'de>> Deserialize<'de> for Shared<T> {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        Vec::<T>::deserialize(d).map(Shared::new)
    }
}

/// Length unit of a mesh file's coordinates.
#[derive(Copy, Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LengthUnit {
    #[default]
    M,
    Cm,
    Mm,
    In,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn metres(self) -> f64 {
        match self {
            LengthUnit::M => 1.0,
            LengthUnit::Cm => 0.01,
            LengthUnit::Mm => 0.001,
            LengthUnit::In => 0.0254,
        }
    }
}

fn is_default<T: Default + PartialEq>(v: &T) -> bool {
    *v == T::default()
}

/// A closed triangle mesh placed in its frame: vertex `v` (metres, the mesh's own
/// coordinates) sits at `offset_m + Rz(yaw_deg) v`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshParams {
    /// STL or OBJ file, relative to the instrument file; read (and `unit` applied) when the
    /// instrument file is loaded, into `vertices_m` and `triangles`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// Unit of the file's coordinates: `m` (default), `cm`, `mm` or `in`.
    #[serde(default, skip_serializing_if = "is_default")]
    pub unit: LengthUnit,
    /// Where the mesh's origin sits in the frame, metres.
    #[serde(default, skip_serializing_if = "is_default")]
    pub offset_m: [f64; 3],
    /// Turn of the mesh about +z (about its origin, before the offset), degrees.
    #[serde(default, skip_serializing_if = "is_default")]
    pub yaw_deg: f64,
    /// Vertices, metres, in the mesh's own coordinates (from `file`, or given inline).
    #[serde(default, skip_serializing_if = "is_empty")]
    pub vertices_m: Shared<[f64; 3]>,
    /// Triangles as vertex indices, counter-clockwise seen from outside (a mesh whose
    /// triangles all face inward is turned outward).
    #[serde(default, skip_serializing_if = "is_empty")]
    pub triangles: Shared<[u32; 3]>,
}

fn is_empty<T>(v: &Shared<T>) -> bool {
    v.is_empty()
}

impl MeshParams {
    /// Vertex `k` placed in the frame, metres.
    pub fn placed_vertex(&self, k: usize) -> [f64; 3] {
        let (s, c) = self.yaw_deg.to_radians().sin_cos();
        let [x, y, z] = self.vertices_m[k];
        let o = self.offset_m;
        [o[0] + c * x - s * y, o[1] + s * x + c * y, o[2] + z]
    }
}

/// The convex hull of the listed points (metres, in the frame).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HullParams {
    pub points_m: Shared<[f64; 3]>,
}

impl MeshParams {
    /// An inline mesh (no file), unplaced.
    pub fn inline(vertices_m: Vec<[f64; 3]>, triangles: Vec<[u32; 3]>) -> MeshParams {
        MeshParams {
            vertices_m: Shared::new(vertices_m),
            triangles: Shared::new(triangles),
            ..MeshParams::default()
        }
    }

    /// A box centred on the origin with edges `size_m` (12 triangles, facing out).
    pub fn cuboid(size_m: [f64; 3]) -> MeshParams {
        let h = size_m.map(|s| 0.5 * s);
        let v = (0..8)
            .map(|k| {
                let s = |b: usize| if k >> b & 1 == 1 { 1.0 } else { -1.0 };
                [s(0) * h[0], s(1) * h[1], s(2) * h[2]]
            })
            .collect();
        // Vertex k has x from bit 0, y from bit 1, z from bit 2.
        let quads = [
            [0, 2, 3, 1], // z-
            [4, 5, 7, 6], // z+
            [0, 1, 5, 4], // y-
            [2, 6, 7, 3], // y+
            [0, 4, 6, 2], // x-
            [1, 3, 7, 5], // x+
        ];
        let t = quads
            .iter()
            .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
            .collect();
        MeshParams::inline(v, t)
    }

    /// A vertical prism over a regular `sides`-gon of circumradius `radius_m`, from z = 0 to
    /// `height_m`, its axis on the origin (4·sides − 4 triangles): a cylinder's mesh.
    pub fn prism(radius_m: f64, height_m: f64, sides: u32) -> MeshParams {
        let mut v = Vec::with_capacity(2 * sides as usize);
        for z in [0.0, height_m] {
            for k in 0..sides {
                let a = std::f64::consts::TAU * k as f64 / sides as f64;
                v.push([radius_m * a.cos(), radius_m * a.sin(), z]);
            }
        }
        let mut t = Vec::new();
        let n = sides;
        for k in 0..n {
            let j = (k + 1) % n;
            t.push([k, j, n + j]);
            t.push([k, n + j, n + k]);
        }
        for k in 1..n - 1 {
            t.push([0, k + 1, k]); // bottom, facing down
            t.push([n, n + k, n + k + 1]); // top, facing up
        }
        MeshParams::inline(v, t)
    }
}
