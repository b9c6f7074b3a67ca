//! Drive-command scenarios: the continuous check of real (unequal-speed) motions.

use tasguard::collision::{
    check_batch, check_motion, DriveCommand, MotionError, MotionMode, Outcome,
};
use tasguard::model::{Axis, PartialPose, Pose};

use crate::common::checker;

/// The Thales case (TAS-Paths paper, Sect. 3.1). An analyser arm (0.2..1.5 m along the
/// sample's outgoing beam) and a stub wall (pillar r = 0.2 m at (1.75, 0.4)) just beside the
/// start position:
/// ```text
///   y                     target: a2 = 30°, a4 = 90° (arm points back, up-left)
///   ^     arm@(0°,90°) ↑  <- the corner a fast a4 reaches first: through the pillar
///   |       (o) pillar
///   +--mono------sample==arm==>  start: a2 = 0, a4 = 0
/// ```
/// Both end points are free. Equal speeds or a straight line in angle space pass beside the
/// pillar; a monochromator ten times slower than the sample axis lets a4 swing the arm
/// through it first. Driving a2 first, then a4, is safe again.
const THALES: &str = r#"
[[bodies]]
name = "analyser arm"
frame = "sample.out"
box = { center_m = [0.85, 0.0, 0.5], size_m = [1.3, 0.2, 1.0] }
[[obstacles]]
name = "wall stub"
cylinder = { base_m = [1.75, 0.4, 0.0], radius_m = 0.2, height_m = 2.0 }
"#;

fn thales_cmd() -> DriveCommand {
    let mut target = PartialPose::default();
    target.set(Axis::A2, 30.0);
    target.set(Axis::A4, 90.0);
    DriveCommand::new(Pose::default(), target)
}

#[test]
fn thales_move_is_safe_with_equal_speeds() {
    let c = checker(THALES);
    let v = check_motion(&c, &thales_cmd()).unwrap();
    assert_eq!(v.outcome, Outcome::Safe, "{}", v.reason);
    assert!((v.duration_s - 90.0).abs() < 1e-9);
    assert!(v.min_clearance_m > 0.05, "{}", v.min_clearance_m);
}

#[test]
fn thales_move_is_safe_as_a_straight_line() {
    let c = checker(THALES);
    let mut cmd = thales_cmd();
    cmd.mode = MotionMode::Linear;
    let v = check_motion(&c, &cmd).unwrap();
    assert!(v.safe(), "{}", v.reason);
}

#[test]
fn slow_monochromator_swings_the_arm_into_the_wall() {
    let c = checker(THALES);
    let mut cmd = thales_cmd();
    cmd.speeds[Axis::A2.index()] = Some(0.1);
    let v = check_motion(&c, &cmd).unwrap();
    assert_eq!(v.outcome, Outcome::Contact, "{}", v.reason);
    let contact = v.contact.as_ref().unwrap();
    assert_eq!(
        contact.bodies,
        vec!["analyser arm".to_string(), "wall stub".to_string()]
    );
    assert!(contact.time_s > 0.0 && contact.time_s < 90.0);
    assert!(v.last_safe_time_s <= contact.time_s);
    // Both ends are free: only the sweep finds this.
    assert!(!c.check_pose(&Pose::default()).collides);
    assert!(!c.check_pose(&cmd.target.apply_to(&cmd.start)).collides);
    // The reported contact pose really is within the tolerance.
    assert!(c.check_pose(&contact.pose).clearance_m <= v.tolerance_m);
}

#[test]
fn sequential_in_the_right_order_is_safe() {
    let c = checker(THALES);
    let mut cmd = thales_cmd();
    cmd.speeds[Axis::A2.index()] = Some(0.1);
    cmd.mode = MotionMode::Sequential(vec![Axis::A2, Axis::A4]);
    let v = check_motion(&c, &cmd).unwrap();
    assert!(v.safe(), "{}", v.reason);
    assert!((v.duration_s - (300.0 + 90.0)).abs() < 1e-9);
    cmd.mode = MotionMode::Sequential(vec![Axis::A4, Axis::A2]);
    assert!(!check_motion(&c, &cmd).unwrap().safe());
}

/// Detector (0.75..1.75 m, 0.2 m wide) on the analyser at (3, 0) turns from a6 = 90° down to
/// 0° towards a wall whose face is at x = 4.5. Its leading corner (1.75, −0.1) sits at radius
/// r = √(1.75² + 0.1²) and angle a6 − atan(0.1/1.75); contact when 3 + r·cos(a6 − 3.2705°) =
/// 4.5, i.e. a6 = 3.2705° + acos(1.5/r) ≈ 34.43°, t = (90 − a6)/1 deg/s.
#[test]
fn first_contact_time_matches_geometry() {
    let c = checker(
        r#"
[[bodies]]
name = "detector"
frame = "analyser.out"
box = { center_m = [1.25, 0.0, 0.5], size_m = [1.0, 0.2, 1.0] }
[[obstacles]]
name = "wall"
box = { center_m = [4.75, 0.0, 1.5], size_m = [0.5, 20.0, 3.0] }
"#,
    );
    let start = Pose::default().with(Axis::A6, 90.0);
    let mut target = PartialPose::default();
    target.set(Axis::A6, 0.0);
    let v = check_motion(&c, &DriveCommand::new(start, target)).unwrap();
    let r = (1.75f64 * 1.75 + 0.01).sqrt();
    let a6 = (0.1f64 / 1.75).atan().to_degrees() + (1.5 / r).acos().to_degrees();
    let expected_t = 90.0 - a6;
    let contact = v.contact.expect("contact");
    // Contact is reported when the gap falls to the tolerance (0.1 mm ≈ 0.0033° at 1.75 m).
    assert!(
        (contact.time_s - expected_t).abs() < 0.01,
        "{} vs {}",
        contact.time_s,
        expected_t
    );
    assert!(
        contact.time_s <= expected_t + 1e-9,
        "never after the real contact"
    );
}

#[test]
fn start_in_collision_is_reported_distinctly() {
    let c = checker(THALES);
    let start = Pose::default().with(Axis::A4, 122.0); // arm through the stub
    assert!(c.check_pose(&start).collides);
    let mut target = PartialPose::default();
    target.set(Axis::A4, 150.0);
    let v = check_motion(&c, &DriveCommand::new(start, target)).unwrap();
    assert_eq!(v.outcome, Outcome::StartInCollision);
    assert!(v.reason.contains("already in collision"), "{}", v.reason);
}

#[test]
fn wrapping_axis_takes_the_short_way() {
    // Build directly: a3 wrap with speed 2 deg/s; 170 -> -170 is 20 deg, 10 s.
    let text = crate::common::BASE.replacen(
        "[axes.a3]\nmotor = \"a3\"\nlower_deg = -180.0\nupper_deg = 180.0\nspeed_deg_per_s = 1.0",
        "[axes.a3]\nmotor = \"a3\"\nlower_deg = -180.0\nupper_deg = 180.0\nspeed_deg_per_s = 2.0\nwrap = true",
        1,
    );
    let inst = tasguard::instrument_file::instrument_from_toml(&text, "t.toml").unwrap();
    let c = tasguard::collision::StateChecker::new(std::sync::Arc::new(inst));
    let mut target = PartialPose::default();
    target.set(Axis::A3, -170.0);
    let v = check_motion(
        &c,
        &DriveCommand::new(Pose::default().with(Axis::A3, 170.0), target),
    )
    .unwrap();
    assert!((v.duration_s - 10.0).abs() < 1e-9, "{}", v.duration_s);
}

#[test]
fn bad_input_names_the_field() {
    let c = checker(THALES);
    let mut cmd = thales_cmd();
    cmd.target.set(Axis::A4, f64::NAN);
    let e = check_motion(&c, &cmd).unwrap_err();
    assert_eq!(e.field(), "target.a4");

    let mut cmd = thales_cmd();
    cmd.target.set(Axis::A2, 200.0);
    let e = check_motion(&c, &cmd).unwrap_err();
    assert!(matches!(e, MotionError::OutOfLimits { .. }));
    assert_eq!(e.field(), "target.a2");

    let mut cmd = thales_cmd();
    cmd.start.set(Axis::A6, f64::INFINITY);
    assert_eq!(check_motion(&c, &cmd).unwrap_err().field(), "start.a6");

    let mut cmd = thales_cmd();
    cmd.speeds[Axis::A4.index()] = Some(-1.0);
    assert_eq!(check_motion(&c, &cmd).unwrap_err().field(), "speeds.a4");

    let mut cmd = thales_cmd();
    cmd.mode = MotionMode::Sequential(vec![Axis::A4, Axis::A4]);
    assert_eq!(check_motion(&c, &cmd).unwrap_err().field(), "order[1]");
}

#[test]
fn batch_answers_in_order() {
    let c = checker(THALES);
    let mut slow = thales_cmd();
    slow.speeds[Axis::A2.index()] = Some(0.1);
    let mut bad = thales_cmd();
    bad.target.set(Axis::A2, f64::NAN);
    let out = check_batch(&c, &[thales_cmd(), slow, bad]);
    assert!(out[0].as_ref().unwrap().safe());
    assert!(!out[1].as_ref().unwrap().safe());
    assert!(out[2].is_err());
}
