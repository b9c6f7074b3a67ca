//! Mesh files (STL binary and ASCII, OBJ) as the instrument file reads them: the same mesh in
//! every format gives the same solid, and broken files and meshes are refused with the reason,
//! the file, the key and the line. Helpers to write meshes are shared with `mesh.rs`.

use std::path::Path;

use tasguard::import::mesh::read_mesh_file;
use tasguard::instrument_file::load_instrument;
use tasguard::model::mesh::{LengthUnit, MeshParams};
use tasguard::model::params::{BodyParams, InstrumentParams, SphereParams};
use tasguard::model::solid;
use tasguard::model::{shape_distance, Body, FieldPath, Shape};

/// Corner coordinates of every triangle, scaled by `s`.
pub fn corners(m: &MeshParams, s: f64) -> Vec<[[f64; 3]; 3]> {
    m.triangles
        .iter()
        .map(|t| t.map(|k| m.vertices_m[k as usize].map(|x| x * s)))
        .collect()
}

pub fn write_binary_stl(path: &Path, tris: &[[[f64; 3]; 3]]) {
    let mut b = vec![0u8; 80];
    b.extend((tris.len() as u32).to_le_bytes());
    for t in tris {
        b.extend([0u8; 12]);
        for p in t {
            for x in p {
                b.extend((*x as f32).to_le_bytes());
            }
        }
        b.extend([0u8; 2]);
    }
    std::fs::write(path, b).unwrap();
}

pub fn write_ascii_stl(path: &Path, tris: &[[[f64; 3]; 3]]) {
    let mut s = String::from("solid test\n");
    for t in tris {
        s.push_str("  facet normal 0 0 0\n    outer loop\n");
        for p in t {
            // f32 values, as a binary file holds them, so both formats agree exactly.
            let p = p.map(|x| x as f32);
            s.push_str(&format!("      vertex {} {} {}\n", p[0], p[1], p[2]));
        }
        s.push_str("    endloop\n  endfacet\n");
    }
    s.push_str("endsolid test\n");
    std::fs::write(path, s).unwrap();
}

/// An L-shaped prism (not convex): the L of [0,2]×[0,1] ∪ [0,1]×[0,2] from z0 to z1, as
/// vertices and polygons (side quads, one L-shaped cap each end, counter-clockwise outside).
pub fn l_prism(z0: f64, z1: f64) -> (Vec<[f64; 3]>, Vec<Vec<u32>>) {
    let ring = [
        (0.0, 0.0),
        (2.0, 0.0),
        (2.0, 1.0),
        (1.0, 1.0),
        (1.0, 2.0),
        (0.0, 2.0),
    ];
    let mut v: Vec<[f64; 3]> = ring.iter().map(|&(x, y)| [x, y, z0]).collect();
    v.extend(ring.iter().map(|&(x, y)| [x, y, z1]));
    let mut faces: Vec<Vec<u32>> = (0..6u32)
        .map(|k| {
            let j = (k + 1) % 6;
            vec![k, j, 6 + j, 6 + k]
        })
        .collect();
    faces.push(vec![0, 5, 4, 3, 2, 1]);
    faces.push(vec![6, 7, 8, 9, 10, 11]);
    (v, faces)
}

/// The polygons as a mesh (fans from each polygon's first corner: right for the L).
pub fn fan_mesh(v: &[[f64; 3]], faces: &[Vec<u32>]) -> MeshParams {
    let t = faces
        .iter()
        .flat_map(|f| (1..f.len() - 1).map(move |j| [f[0], f[j], f[j + 1]]))
        .collect();
    MeshParams::inline(v.to_vec(), t)
}

pub fn write_obj(path: &Path, v: &[[f64; 3]], faces: &[Vec<u32>]) {
    let mut s = String::from("# test\no L\n");
    for p in v {
        let p = p.map(|x| x as f32);
        s.push_str(&format!("v {} {} {}\n", p[0], p[1], p[2]));
    }
    s.push_str("vn 0 0 1\n");
    for f in faces {
        let idx: Vec<String> = f.iter().map(|k| format!("{}//1", k + 1)).collect();
        s.push_str(&format!("f {}\n", idx.join(" ")));
    }
    std::fs::write(path, s).unwrap();
}

fn body(name: &str, shape: Shape, frame: &str) -> Body {
    let p = BodyParams {
        frame: Some(frame.into()),
        ..BodyParams::with_shape(name, shape)
    };
    Body::from_params(&p, false, &FieldPath::of("b")).expect("valid body")
}

/// The same L in OBJ (quads and hexagon caps, in cm) and binary and ASCII STL (triangles, in
/// mm) reads as the same mesh: the same volume, and the same distance to a ball anywhere
/// around it, to round-off.
#[test]
fn obj_and_stl_of_the_same_mesh_agree() {
    let dir = tempfile::tempdir().unwrap();
    let (v, faces) = l_prism(0.0, 1.0);
    let m = fan_mesh(&v, &faces);
    write_obj(
        &dir.path().join("l.obj"),
        &v.iter().map(|p| p.map(|x| 100.0 * x)).collect::<Vec<_>>(),
        &faces,
    );
    write_binary_stl(&dir.path().join("l.stl"), &corners(&m, 1000.0));
    write_ascii_stl(&dir.path().join("l_ascii.stl"), &corners(&m, 1000.0));
    let obj = read_mesh_file(&dir.path().join("l.obj"), LengthUnit::Cm).unwrap();
    let stl = read_mesh_file(&dir.path().join("l.stl"), LengthUnit::Mm).unwrap();
    let ascii = read_mesh_file(&dir.path().join("l_ascii.stl"), LengthUnit::Mm).unwrap();
    assert_eq!(
        (obj.vertices_m.len(), stl.vertices_m.len()),
        (12, 12),
        "corners welded"
    );
    assert_eq!(stl, ascii);
    let shape = |d: &tasguard::import::mesh::MeshData| {
        Shape::Mesh(MeshParams::inline(
            d.vertices_m.clone(),
            d.triangles.clone(),
        ))
    };
    let (a, b) = (
        body("obj", shape(&obj), "floor"),
        body("stl", shape(&stl), "floor"),
    );
    for x in [&a, &b] {
        let tasguard::model::BodyShape::Mesh(s) = &x.shape else {
            panic!("a mesh")
        };
        assert_eq!(s.pieces.len(), 1);
        assert!(
            matches!(s.pieces[0], solid::Piece::Solid(_)),
            "an L is not convex"
        );
        assert!((s.volumes_m3[0].0 - 3.0).abs() < 1e-5, "{:?}", s.volumes_m3);
        assert!(
            (s.volumes_m3[0].1 - 3.5).abs() < 1e-5,
            "hull {:?}",
            s.volumes_m3
        );
    }
    let ball = body(
        "ball",
        Shape::Sphere(SphereParams {
            center_m: [0.0; 3],
            radius_m: 0.1,
        }),
        "floor",
    );
    let mut seed = 7u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..300 {
        let p = [4.0 * rnd() - 1.0, 4.0 * rnd() - 1.0, 2.0 * rnd() - 0.5];
        let at =
            parry3d::math::Pose::from_translation(parry3d::math::Vector::new(p[0], p[1], p[2]));
        let da = shape_distance(&a.local, &a.shape, &at, &ball.shape);
        let db = shape_distance(&b.local, &b.shape, &at, &ball.shape);
        assert!((da - db).abs() < 1e-6, "{p:?}: obj {da}, stl {db}");
    }
}

fn load_with(
    dir: &Path,
    files: &[(&str, &[u8])],
    edit: impl Fn(&mut InstrumentParams),
) -> Result<tasguard::model::Instrument, tasguard::instrument_file::ConfigError> {
    for (name, bytes) in files {
        std::fs::write(dir.join(name), bytes).unwrap();
    }
    let mut p = tasguard::instrument_file::parse_instrument_toml(
        tasguard::instrument_file::DEFAULT_INSTRUMENT_TOML,
        "default",
    )
    .unwrap();
    edit(&mut p);
    let path = dir.join("inst.toml");
    std::fs::write(&path, tasguard::import::to_toml(&p)).unwrap();
    load_instrument(Some(&path))
}

fn mesh_file(file: &str, unit: LengthUnit) -> Shape {
    Shape::Mesh(MeshParams {
        file: Some(file.into()),
        unit,
        offset_m: [-6.0, 6.0, 0.0],
        ..MeshParams::default()
    })
}

/// Broken meshes and files are refused naming the instrument file, the line and key of the
/// mesh, the mesh file and what is wrong with it.
#[test]
fn malformed_or_open_meshes_are_refused_with_the_reason() {
    let dir = tempfile::tempdir().unwrap();
    let cube = MeshParams::cuboid([1.0, 1.0, 1.0]);
    let ascii = |tris: &[[[f64; 3]; 3]]| {
        let p = dir.path().join("tmp.stl");
        write_ascii_stl(&p, tris);
        std::fs::read(&p).unwrap()
    };
    let good = corners(&cube, 1.0);
    let mut open = good.clone();
    open.pop();
    let mut flipped = good.clone();
    flipped[3].swap(1, 2);
    let mut flat = good.clone();
    flat[0][2] = flat[0][1];
    // A second cube sharing one edge of the first: that edge has four triangles.
    let twin: Vec<[[f64; 3]; 3]> = good
        .iter()
        .map(|t| t.map(|p| [p[0] + 1.0, p[1] + 1.0, p[2]]))
        .chain(good.iter().copied())
        .collect();
    let mut truncated = Vec::new();
    {
        let p = dir.path().join("t.stl");
        write_binary_stl(&p, &good);
        truncated.extend_from_slice(&std::fs::read(&p).unwrap()[..300]);
        truncated[0..5].copy_from_slice(b"xolid");
    }
    let cases: Vec<(&str, Vec<u8>, &str, &str)> = vec![
        ("open.stl", ascii(&open), "triangles", "open mesh: edge"),
        (
            "flipped.stl",
            ascii(&flipped),
            "triangles",
            "runs the same way",
        ),
        ("flat.stl", ascii(&flat), "triangles", "uses a vertex twice"),
        (
            "twin.stl",
            ascii(&twin),
            "triangles",
            "more than two triangles",
        ),
        ("truncated.stl", truncated, "file", "not an STL file"),
        (
            "bad.obj",
            b"v 0 0 0\nv 1 0 0\nf 1 2 3\n".to_vec(),
            "file",
            "line 3: vertex index 3",
        ),
        (
            "nan.obj",
            b"v 0 0 nan\n".to_vec(),
            "file",
            "line 1: a vertex needs three finite numbers",
        ),
        (
            "cube.ply",
            b"ply".to_vec(),
            "file",
            "must end in .stl or .obj",
        ),
        ("missing.stl", Vec::new(), "file", "cannot read"),
    ];
    for (name, bytes, key, why) in cases {
        let files: Vec<(&str, &[u8])> = if name == "missing.stl" {
            vec![]
        } else {
            vec![(name, bytes.as_slice())]
        };
        let e = load_with(dir.path(), &files, |p| {
            p.obstacles.push(BodyParams::with_shape(
                "cad",
                mesh_file(name, LengthUnit::M),
            ));
        })
        .expect_err(name);
        let k = p_obstacle_key(key);
        assert_eq!(e.key.as_deref(), Some(k.as_str()), "{name}: {e}");
        assert!(e.message.contains(why), "{name}: {e}");
        assert!(
            e.line.is_some() && e.file.ends_with("inst.toml"),
            "{name}: {e}"
        );
        if key == "triangles" {
            assert!(
                e.message.contains(name),
                "{name}: the message names the mesh file: {e}"
            );
        }
    }
    // The good cube loads, and a mesh with both a file and inline triangles does not.
    let ok = load_with(dir.path(), &[("cube.stl", ascii(&good).as_slice())], |p| {
        p.obstacles.push(BodyParams::with_shape(
            "cad",
            mesh_file("cube.stl", LengthUnit::Mm),
        ));
    });
    assert!(ok.is_ok(), "{:?}", ok.err());
    let both = load_with(dir.path(), &[], |p| {
        let Shape::Mesh(m) = mesh_file("cube.stl", LengthUnit::M) else {
            unreachable!()
        };
        let m = MeshParams {
            triangles: cube.triangles.clone(),
            ..m
        };
        p.obstacles
            .push(BodyParams::with_shape("cad", Shape::Mesh(m)));
    })
    .unwrap_err();
    assert!(both.message.contains("not both"), "{both}");
}

fn p_obstacle_key(key: &str) -> String {
    // The default instrument has six obstacles; the test adds the seventh.
    format!("obstacles[6].mesh.{key}")
}

/// An obstacle's mesh is small (4,096 triangles; a body's may have 200,000), and the
/// obstacles' meshes together have at most 100,000 vertices: over either, the obstacle that
/// goes over is named.
#[test]
fn obstacle_meshes_are_bounded() {
    let base = tasguard::instrument_file::parse_instrument_toml(
        tasguard::instrument_file::DEFAULT_INSTRUMENT_TOML,
        "default",
    )
    .unwrap();
    let big = |k: usize| MeshParams {
        offset_m: [-8.0 + 0.01 * k as f64, 8.0, 0.0],
        ..MeshParams::prism(0.004, 0.5, 1100)
    };
    let mut p = base.clone();
    p.obstacles
        .push(BodyParams::with_shape("big", Shape::Mesh(big(0))));
    let e = tasguard::model::Instrument::from_params(p).unwrap_err();
    assert_eq!(e.path.to_string(), "obstacles[6].mesh.triangles", "{e}");
    assert!(
        e.message.contains("at most 4096 triangles, got 4396"),
        "{e}"
    );
    let mut p = base.clone();
    p.bodies.push(BodyParams {
        frame: Some("floor".into()),
        ..BodyParams::with_shape("big", Shape::Mesh(big(0)))
    });
    tasguard::model::Instrument::from_params(p).expect("a body may be large");
    let mut p = base;
    for k in 0..49 {
        let m = MeshParams {
            offset_m: [-9.0 + 0.3 * k as f64, 8.0, 0.0],
            ..MeshParams::prism(0.1, 0.5, 1024)
        };
        p.obstacles
            .push(BodyParams::with_shape(format!("m{k}"), Shape::Mesh(m)));
    }
    let e = tasguard::model::Instrument::from_params(p).unwrap_err();
    assert_eq!(e.path.to_string(), "obstacles[54].mesh", "{e}");
    assert!(e.message.contains("100000 vertices together"), "{e}");
}
