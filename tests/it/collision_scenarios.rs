//! Pose-check scenarios on small instruments whose answers are computed by hand.

use std::sync::Arc;

use proptest::prelude::*;
use tasguard::collision::{Scratch, StateChecker};
use tasguard::instrument_file::load_instrument;
use tasguard::model::{Axis, Pose};

use crate::common::{checker, instrument};

const DETECTOR: &str = r#"
[[bodies]]
name = "detector"
frame = "analyser.out"
box = { center_m = [1.25, 0.0, 0.5], size_m = [1.0, 0.2, 1.0] }
"#;

fn zero() -> Pose {
    Pose::default()
}

/// ```text
///   analyser (3,0) ──[detector 3.75..4.75]──|wall 4.5..5.0|
/// ```
/// At a6 = 0 the detector reaches x = 4.75 and overlaps the wall face at 4.5; at a6 = 90° it
/// points along +y, 1.4 m from the wall (4.5 − 3.1).
#[test]
fn analyser_hits_room_wall() {
    let c = checker(&format!(
        r#"{DETECTOR}
[[obstacles]]
name = "room wall"
box = {{ center_m = [4.75, 0.0, 1.5], size_m = [0.5, 20.0, 3.0] }}
"#
    ));
    let r = c.check_pose(&zero());
    assert!(r.collides);
    assert_eq!(
        r.contacts,
        vec![["detector".to_string(), "room wall".to_string()]]
    );
    assert_eq!(r.clearance_m, 0.0);

    let r = c.check_pose(&zero().with(Axis::A6, 90.0));
    assert!(!r.collides);
    assert!((r.clearance_m - 1.4).abs() < 1e-9, "{}", r.clearance_m);
}

/// Sample table (r = 0.5 m, at (2, 0)) and a pillar (r = 0.2 m, at (2, 1)): gap 1 − 0.7 = 0.3 m.
/// Turning a2 by 10° moves the table to (1.9696, 0.3473): centre distance 0.6534 m < 0.7 m.
const PILLAR: &str = r#"
[[bodies]]
name = "sample table"
frame = "sample.in"
cylinder = { base_m = [0.0, 0.0, 0.0], radius_m = 0.5, height_m = 1.0 }
[[obstacles]]
name = "pillar"
cylinder = { base_m = [2.0, 1.0, 0.0], radius_m = 0.2, height_m = 3.0 }
"#;

#[test]
fn sample_table_clears_pillar() {
    let c = checker(PILLAR);
    let r = c.check_pose(&zero());
    assert!(!r.collides);
    assert!((r.clearance_m - 0.3).abs() < 1e-9, "{}", r.clearance_m);
    assert_eq!(
        r.closest,
        Some(["sample table".to_string(), "pillar".to_string()])
    );

    let r = c.check_pose(&zero().with(Axis::A2, 10.0));
    assert!(r.collides);
    assert_eq!(r.contacts.len(), 1);
}

#[test]
fn allowed_contact_is_ignored() {
    let inst = instrument(
        PILLAR,
        Some(
            r#"[["@mono", "@mono"], ["@sample", "@sample"], ["@analyser", "@analyser"], ["sample table", "pillar"]]"#,
        ),
    );
    let c = StateChecker::new(Arc::new(inst));
    let r = c.check_pose(&zero().with(Axis::A2, 10.0));
    assert!(!r.collides);
    assert_eq!(r.clearance_m, f64::INFINITY, "no pair is left to check");
}

#[test]
fn padding_turns_near_miss_into_collision() {
    let padded = |p: f64| {
        checker(&PILLAR.replace(
            "radius_m = 0.2, height_m = 3.0 }",
            &format!("radius_m = 0.2, height_m = 3.0 }}\npadding_m = {p}"),
        ))
    };
    let r = padded(0.25).check_pose(&zero());
    assert!(!r.collides);
    assert!((r.clearance_m - 0.05).abs() < 1e-9, "{}", r.clearance_m);
    assert!(padded(0.35).check_pose(&zero()).collides);
}

/// A low kerb (0.4 m high) under the detector (which starts at z = 0): the footprints overlap,
/// so a 2-D check would refuse; in 3-D a detector lifted to z ≥ 0.5 clears it by 0.1 m.
#[test]
fn detector_passes_over_low_kerb() {
    let c = checker(
        r#"
[[bodies]]
name = "detector"
frame = "analyser.out"
box = { center_m = [1.25, 0.0, 1.0], size_m = [1.0, 0.2, 1.0] }
[[obstacles]]
name = "kerb"
box = { center_m = [4.25, 0.0, 0.2], size_m = [0.3, 2.0, 0.4] }
"#,
    );
    let r = c.check_pose(&zero());
    assert!(!r.collides);
    assert!((r.clearance_m - 0.1).abs() < 1e-9, "{}", r.clearance_m);
}

#[test]
fn limits_are_reported_with_the_axis() {
    let c = checker(PILLAR);
    let r = c.check_pose(&zero().with(Axis::A4, 200.0));
    assert!(!r.limits_ok);
    assert_eq!(r.limit_violations[0].axis, Axis::A4);
}

#[test]
fn rigidly_joined_overlap_must_be_declared() {
    let text = format!(
        "{}{}",
        crate::common::BASE.replacen(r#"["@sample", "@sample"], "#, "", 1),
        r#"
[[bodies]]
name = "table"
frame = "sample.in"
cylinder = { base_m = [0.0, 0.0, 0.0], radius_m = 0.5, height_m = 1.0 }
[[bodies]]
name = "shield"
frame = "sample.in"
sphere = { center_m = [0.0, 0.0, 0.5], radius_m = 0.2 }
"#
    );
    let e = tasguard::instrument_file::instrument_from_toml(&text, "t.toml").expect_err("overlap");
    assert!(e.to_string().contains("allowed_contacts"), "{e}");
    assert!(
        e.to_string().contains("'table'") && e.to_string().contains("'shield'"),
        "{e}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]
    /// On the default instrument: collides ⇔ clearance 0, and a positive clearance means no
    /// checked pair intersects (parry's independent intersection test agrees).
    #[test]
    fn clearance_agrees_with_collides(a2 in 0.0f64..180.0, a4 in -180.0f64..180.0, a6 in 0.0f64..180.0, a3 in -180.0f64..180.0) {
        let inst = Arc::new(load_instrument(None).unwrap());
        let c = StateChecker::new(inst.clone());
        let q = Pose([a2 / 2.0, a2, a3, a4, a6 / 2.0, a6]);
        let r = c.check_pose(&q);
        prop_assert_eq!(r.collides, r.clearance_m == 0.0);
        prop_assert_eq!(r.collides, !r.contacts.is_empty());
        let frames = inst.frame_poses(&q);
        let mut any = false;
        for p in &inst.pairs {
            let (a, b) = (&inst.bodies[p.a], &inst.bodies[p.b]);
            let hit = parry3d::query::intersection_test(
                &inst.body_pose(p.a, &frames), a.shape.as_shape().unwrap(),
                &inst.body_pose(p.b, &frames), b.shape.as_shape().unwrap()).unwrap().intersecting;
            let padded_hit = inst.pair_distance(p, &frames) <= 0.0;
            prop_assert!(!hit || padded_hit, "intersecting pair not seen as touching");
            any |= padded_hit;
        }
        prop_assert_eq!(any, r.collides);
        let mut s = Scratch::default();
        prop_assert_eq!(c.clearance(&q, &mut s).collides(), r.collides);
    }
}
