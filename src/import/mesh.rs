//! Mesh files: STL (binary or ASCII) and Wavefront OBJ, as CAD tools export them.
//!
//! Both give triangles in the file's unit; [`read_mesh_file`] scales them to metres. Corners
//! with the same coordinates are one vertex (STL lists each triangle's corners separately),
//! so a closed surface comes out closed. OBJ faces with more than three corners are split
//! into a fan from their first corner (right for the convex faces CAD tools write); texture
//! and normal indices, groups, materials and lines are ignored. Files larger than
//! [`MESH_FILE_BYTES`] or with more than [`MESH_TRIANGLES`] triangles are refused.

use std::collections::HashMap;
use std::path::Path;

use crate::model::mesh::{LengthUnit, MESH_TRIANGLES};

/// Largest mesh file read, bytes (a binary STL of [`MESH_TRIANGLES`] takes 10 MB; ASCII
/// about 25 MB).
pub const MESH_FILE_BYTES: u64 = 64 * 1024 * 1024;

/// A mesh read from a file: welded vertices (metres) and triangles.
#[derive(Clone, Debug, PartialEq)]
pub struct MeshData {
    pub vertices_m: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
}

/// Reads an STL or OBJ file (by its extension; `.stl` binary or ASCII by its content) and
/// scales it by `unit`. Errors name the line (ASCII) or the triangle (binary).
pub fn read_mesh_file(path: &Path, unit: LengthUnit) -> Result<MeshData, String> {
    let meta = std::fs::metadata(path).map_err(|e| format!("cannot read: {e}"))?;
    if meta.len() > MESH_FILE_BYTES {
        return Err(format!(
            "{} bytes: mesh files are read up to {MESH_FILE_BYTES} bytes",
            meta.len()
        ));
    }
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read: {e}"))?;
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let corners = match ext.as_deref() {
        Some("stl") => parse_stl(&bytes)?,
        Some("obj") => parse_obj(&bytes)?,
        _ => return Err("unknown mesh format: the file name must end in .stl or .obj".into()),
    };
    Ok(weld(corners, unit.metres()))
}

/// Triangles as corner coordinates (file units), from a file's bytes.
type Corners = Vec<[[f64; 3]; 3]>;

fn too_many(n: usize) -> String {
    format!("{n} triangles: a mesh has at most {MESH_TRIANGLES}")
}

/// Binary when the size is exactly what the header's triangle count says; ASCII otherwise.
pub fn parse_stl(b: &[u8]) -> Result<Corners, String> {
    if b.len() >= 84 {
        let n = u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize;
        if b.len() as u64 == 84 + 50 * n as u64 {
            if n > MESH_TRIANGLES {
                return Err(too_many(n));
            }
            let f = |o: usize| f32::from_le_bytes([b[o], b[o + 1], b[o + 2], b[o + 3]]) as f64;
            return Ok((0..n)
                .map(|t| {
                    let o = 84 + 50 * t + 12;
                    std::array::from_fn(|c| std::array::from_fn(|k| f(o + 12 * c + 4 * k)))
                })
                .collect());
        }
    }
    let text = std::str::from_utf8(b).map_err(|_| {
        "not an STL file: its size does not match the triangle count of a binary STL, and it is not ASCII text".to_string()
    })?;
    if !text.trim_start().starts_with("solid") {
        return Err(
            "not an STL file: an ASCII STL starts with 'solid', and the size does not match a binary one"
                .into(),
        );
    }
    let mut out = Vec::new();
    let mut facet: Option<Vec<[f64; 3]>> = None;
    for (k, line) in text.lines().enumerate() {
        let at = |m: &str| format!("line {}: {m}", k + 1);
        let mut w = line.split_whitespace();
        match w.next() {
            Some("facet") => {
                if facet.is_some() {
                    return Err(at("'facet' inside a facet"));
                }
                facet = Some(Vec::with_capacity(3));
            }
            Some("vertex") => {
                let f = facet
                    .as_mut()
                    .ok_or_else(|| at("'vertex' outside a facet"))?;
                f.push(three(&mut w).ok_or_else(|| at("a vertex needs three numbers"))?);
            }
            Some("endfacet") => {
                let f = facet
                    .take()
                    .ok_or_else(|| at("'endfacet' without 'facet'"))?;
                if f.len() != 3 {
                    return Err(at(&format!("a facet has 3 vertices, this one {}", f.len())));
                }
                if out.len() == MESH_TRIANGLES {
                    return Err(too_many(out.len() + 1));
                }
                out.push([f[0], f[1], f[2]]);
            }
            Some("solid" | "endsolid" | "outer" | "endloop") | None => {}
            Some(x) => return Err(at(&format!("unexpected '{x}'"))),
        }
    }
    if facet.is_some() {
        return Err("the last facet has no 'endfacet'".into());
    }
    Ok(out)
}

fn three<'a>(w: &mut impl Iterator<Item = &'a str>) -> Option<[f64; 3]> {
    let mut v = [0.0; 3];
    for x in &mut v {
        *x = w.next()?.parse().ok().filter(|x: &f64| x.is_finite())?;
    }
    Some(v)
}

/// `v` and `f` lines (1-based indices, negative ones from the end; `a/b/c` forms).
pub fn parse_obj(b: &[u8]) -> Result<Corners, String> {
    let text = std::str::from_utf8(b).map_err(|_| "an OBJ file is text (UTF-8)".to_string())?;
    let mut vs: Vec<[f64; 3]> = Vec::new();
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let at = |m: &str| format!("line {}: {m}", k + 1);
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                vs.push(three(&mut w).ok_or_else(|| at("a vertex needs three finite numbers"))?)
            }
            Some("f") => {
                let mut idx = Vec::new();
                for c in w {
                    let s = c.split('/').next().unwrap_or("");
                    let i: i64 = s
                        .parse()
                        .map_err(|_| at(&format!("bad vertex index '{c}'")))?;
                    let n = vs.len() as i64;
                    let i = if i < 0 { n + i } else { i - 1 };
                    if !(0..n).contains(&i) {
                        return Err(at(&format!(
                            "vertex index {c} does not name one of the {n} vertices so far"
                        )));
                    }
                    idx.push(vs[i as usize]);
                }
                if idx.len() < 3 {
                    return Err(at("a face needs at least 3 vertices"));
                }
                for j in 1..idx.len() - 1 {
                    if out.len() == MESH_TRIANGLES {
                        return Err(too_many(out.len() + 1));
                    }
                    out.push([idx[0], idx[j], idx[j + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(out)
}

/// One vertex per distinct position (exact coordinates; -0 is 0), scaled to metres.
pub fn weld(corners: Corners, metres: f64) -> MeshData {
    let mut index: HashMap<[u64; 3], u32> = HashMap::new();
    let mut vertices_m = Vec::new();
    let triangles = corners
        .iter()
        .map(|t| {
            t.map(|p| {
                let key = p.map(|x| (x + 0.0).to_bits());
                *index.entry(key).or_insert_with(|| {
                    vertices_m.push(p.map(|x| x * metres));
                    vertices_m.len() as u32 - 1
                })
            })
        })
        .collect();
    MeshData {
        vertices_m,
        triangles,
    }
}
