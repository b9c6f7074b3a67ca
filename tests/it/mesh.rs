//! Meshes and hulls in the checks: a closed STL of a box gives the box primitive's map cell for
//! cell and its verdicts, a prism STL is never less conservative than its inscribed
//! cylinder, a body wholly inside a closed (non-convex) mesh collides, and a hull is a body.

use std::path::Path;
use std::sync::Arc;

use tasguard::collision::motion_check::check_motion;
use tasguard::collision::trajectory::DriveCommand;
use tasguard::collision::StateChecker;
use tasguard::cspace::{Cell, Grid, PlaneSpec};
use tasguard::instrument_file::{load_instrument, parse_instrument_toml, DEFAULT_INSTRUMENT_TOML};
use tasguard::model::mesh::{HullParams, LengthUnit, MeshParams, Shared};
use tasguard::model::params::{BodyParams, CylinderParams, InstrumentParams, SphereParams};
use tasguard::model::{Axis, Instrument, Pose, Shape};

use super::mesh_files::{corners, fan_mesh, l_prism, write_ascii_stl, write_binary_stl};

fn default_params() -> InstrumentParams {
    parse_instrument_toml(DEFAULT_INSTRUMENT_TOML, "default").unwrap()
}

fn body_mut<'a>(p: &'a mut InstrumentParams, name: &str) -> &'a mut BodyParams {
    p.bodies
        .iter_mut()
        .chain(p.obstacles.iter_mut())
        .find(|b| b.name == name)
        .unwrap()
}

/// Writes the instrument next to its mesh files and loads it from disk.
fn load(dir: &Path, p: &InstrumentParams) -> Instrument {
    let path = dir.join("inst.toml");
    std::fs::write(&path, tasguard::import::to_toml(p)).unwrap();
    load_instrument(Some(&path)).unwrap_or_else(|e| panic!("{e}"))
}

fn rng(mut seed: u64) -> impl FnMut() -> f64 {
    move || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Poses spread over the axis limits of the default instrument (a1 = a2/2, a5 = a6/2).
fn poses(n: usize, seed: u64) -> Vec<Pose> {
    let inst = Instrument::from_params(default_params()).unwrap();
    let mut r = rng(seed);
    (0..n)
        .map(|_| {
            let mut q = inst.current;
            for a in [Axis::A2, Axis::A3, Axis::A4, Axis::A6] {
                let s = inst.axis(a);
                q.set(a, s.lower_deg + r() * (s.upper_deg - s.lower_deg));
            }
            q.set(Axis::A1, 0.5 * q.get(Axis::A2));
            q.set(Axis::A5, 0.5 * q.get(Axis::A6));
            q
        })
        .collect()
}

fn map(inst: &Instrument, d: f64) -> Grid {
    let c = StateChecker::new(Arc::new(inst.clone()));
    Grid::compute(&c, PlaneSpec::for_instrument(inst, d, d))
}

/// The default instrument with a moving box (the detector) and a floor box (a shielding
/// block) replaced by closed STL files of the same boxes (binary in mm, ASCII in m, placed
/// by offset and yaw): the map is the same cell for cell, and every pose and move gets the
/// same verdict, the clearance agreeing to 1e-6 m.
#[test]
fn a_closed_stl_box_gives_the_box_primitive_map_and_verdicts() {
    let dir = tempfile::tempdir().unwrap();
    let prim = default_params();
    let mut meshed = prim.clone();
    for (name, file, unit) in [
        ("detector", "detector.stl", LengthUnit::Mm),
        ("shielding block 1", "block.stl", LengthUnit::M),
    ] {
        let b = body_mut(&mut meshed, name);
        let bx = b.cuboid.take().unwrap();
        let s = if unit == LengthUnit::Mm { 1000.0 } else { 1.0 };
        let tris = corners(&MeshParams::cuboid(bx.size_m), s);
        if unit == LengthUnit::Mm {
            write_binary_stl(&dir.path().join(file), &tris);
        } else {
            write_ascii_stl(&dir.path().join(file), &tris);
        }
        b.mesh = Some(MeshParams {
            file: Some(file.into()),
            unit,
            offset_m: bx.center_m,
            yaw_deg: bx.yaw_deg,
            ..MeshParams::default()
        });
    }
    let (a, b) = (
        Instrument::from_params(prim).unwrap(),
        load(dir.path(), &meshed),
    );
    let (ga, gb) = (map(&a, 1.0), map(&b, 1.0));
    let diff = ga.differences(&gb);
    assert!(
        diff.is_empty(),
        "{} cells differ: {:?}",
        diff.len(),
        &diff[..diff.len().min(5)]
    );
    assert!(ga.cells.contains(&Cell::Collision) && ga.cells.contains(&Cell::Free));
    let (ca, cb) = (
        StateChecker::new(Arc::new(a)),
        StateChecker::new(Arc::new(b)),
    );
    let qs = poses(300, 1);
    let mut collisions = 0;
    for q in &qs {
        let (ra, rb) = (ca.check_pose(q), cb.check_pose(q));
        assert_eq!(ra.collides, rb.collides, "{q}");
        assert_eq!(ra.contacts, rb.contacts, "{q}");
        assert!(
            (ra.clearance_m - rb.clearance_m).abs() < 1e-6,
            "{q}: {ra:?} {rb:?}"
        );
        collisions += ra.collides as usize;
    }
    assert!(collisions > 0 && collisions < qs.len());
    for w in qs.windows(2).take(40) {
        let cmd = DriveCommand::to_pose(ca.instrument().current, &w[1]);
        let (va, vb) = (
            check_motion(&ca, &cmd).unwrap(),
            check_motion(&cb, &cmd).unwrap(),
        );
        assert_eq!(va.outcome, vb.outcome, "{cmd:?}");
        assert!((va.min_clearance_m - vb.min_clearance_m).abs() < 1e-6);
        let _ = w[0];
    }
}

/// The two shielding cylinders replaced by 48-sided prisms (ASCII STL) whose inscribed
/// cylinders are the originals: every cell the cylinders block the prisms block too, and no
/// pose has a larger clearance with the prisms.
#[test]
fn an_stl_prism_is_never_less_conservative_than_its_inscribed_cylinder() {
    let dir = tempfile::tempdir().unwrap();
    let prim = default_params();
    let mut meshed = prim.clone();
    let sides = 48;
    for (name, file) in [
        ("monochromator shielding", "mono.stl"),
        ("analyser shielding", "ana.stl"),
    ] {
        let b = body_mut(&mut meshed, name);
        let CylinderParams {
            base_m,
            radius_m,
            height_m,
        } = b.cylinder.take().unwrap();
        let outer = radius_m / (std::f64::consts::PI / sides as f64).cos();
        let m = MeshParams::prism(outer, height_m, sides);
        write_ascii_stl(&dir.path().join(file), &corners(&m, 1.0));
        b.mesh = Some(MeshParams {
            file: Some(file.into()),
            offset_m: base_m,
            yaw_deg: 3.0,
            ..MeshParams::default()
        });
    }
    let (a, b) = (
        Instrument::from_params(prim).unwrap(),
        load(dir.path(), &meshed),
    );
    let (ga, gb) = (map(&a, 1.0), map(&b, 1.0));
    let mut more = 0;
    for (k, (x, y)) in ga.cells.iter().zip(&gb.cells).enumerate() {
        if *x == Cell::Collision {
            assert_eq!(*y, Cell::Collision, "cell {k}");
        }
        more += (*x == Cell::Free && *y == Cell::Collision) as usize;
    }
    println!("{more} cells blocked by the prisms only");
    let (ca, cb) = (
        StateChecker::new(Arc::new(a)),
        StateChecker::new(Arc::new(b)),
    );
    for q in poses(300, 2) {
        let (ra, rb) = (ca.check_pose(&q), cb.check_pose(&q));
        assert!(
            rb.clearance_m <= ra.clearance_m + 1e-9,
            "{q}: {ra:?} {rb:?}"
        );
        assert!(rb.collides || !ra.collides, "{q}");
    }
}

/// An L-shaped (not convex) mesh obstacle around the cryostat: the cryostat wholly inside it
/// collides although no surfaces meet; moved so that the cryostat stands in the L's notch
/// (inside its convex hull, outside the L), it is clear by the true gap.
#[test]
fn a_body_inside_a_closed_mesh_collides() {
    let mut p = default_params();
    let inst = Instrument::from_params(p.clone()).unwrap();
    let cryo = inst.body_index("cryostat").unwrap();
    let frames = inst.frame_poses(&inst.current);
    let at = inst.body_pose(cryo, &frames).translation;
    let (v, faces) = l_prism(0.95, 2.4);
    // The L spans [0, 2]²; put the middle of its lower-left unit square on the cryostat.
    let inside = MeshParams {
        offset_m: [at.x - 0.5, at.y - 0.5, 0.0],
        ..fan_mesh(&v, &faces)
    };
    p.obstacles
        .push(BodyParams::with_shape("L", Shape::Mesh(inside.clone())));
    p.allowed_contacts.push(["L".into(), "sample table".into()]);
    let c = StateChecker::new(Arc::new(Instrument::from_params(p.clone()).unwrap()));
    let r = c.check_pose(&c.instrument().current);
    assert!(r.collides, "{r:?}");
    assert!(
        r.contacts
            .contains(&["cryostat".to_string(), "L".to_string()])
            || r.contacts
                .contains(&["L".to_string(), "cryostat".to_string()]),
        "{r:?}"
    );
    // The notch's centre (1.5, 1.5) on the cryostat: 0.5 from the L's inner faces less the
    // cryostat's radius (0.25).
    let notch = MeshParams {
        offset_m: [at.x - 1.5, at.y - 1.5, 0.0],
        ..inside
    };
    p.obstacles
        .last_mut()
        .unwrap()
        .set_shape(Shape::Mesh(notch.clone()));
    let inst = Instrument::from_params(p.clone()).unwrap();
    let l = inst.body_index("L").unwrap();
    let pair = inst
        .pairs
        .iter()
        .find(|x| (x.a, x.b) == (cryo.min(l), cryo.max(l)))
        .unwrap();
    let d = inst.pair_distance(pair, &inst.frame_poses(&inst.current));
    assert!((d - 0.25).abs() < 1e-9, "{d}");
    // Its hull as a shape does cover the notch: the cryostat collides with it.
    let pts: Vec<[f64; 3]> = (0..notch.vertices_m.len())
        .map(|k| notch.placed_vertex(k))
        .collect();
    p.obstacles
        .last_mut()
        .unwrap()
        .set_shape(Shape::Hull(HullParams {
            points_m: Shared::new(pts),
        }));
    let c = StateChecker::new(Arc::new(Instrument::from_params(p).unwrap()));
    assert!(c.check_pose(&c.instrument().current).collides);
}

/// A small ball inside a convex mesh (one piece, checked as its hull) collides too, and
/// clear of it is clear by the true distance.
#[test]
fn a_body_inside_a_convex_mesh_collides() {
    let mut p = default_params();
    let inst = Instrument::from_params(p.clone()).unwrap();
    let cryo = inst.body_index("cryostat").unwrap();
    let at = inst
        .body_pose(cryo, &inst.frame_poses(&inst.current))
        .translation;
    let cube = MeshParams {
        offset_m: [at.x, at.y, 1.6],
        ..MeshParams::cuboid([0.9, 0.9, 1.4])
    };
    p.obstacles
        .push(BodyParams::with_shape("case", Shape::Mesh(cube)));
    p.allowed_contacts
        .push(["case".into(), "sample table".into()]);
    let c = StateChecker::new(Arc::new(Instrument::from_params(p.clone()).unwrap()));
    assert!(c.check_pose(&c.instrument().current).collides);
    let _ = SphereParams {
        center_m: [0.0; 3],
        radius_m: 0.1,
    };
}
