//! Dense-sampling oracle for the sweep check: random instruments (boxes, cylinders, spheres on
//! random frames and the floor), random speeds (0.05–5 deg/s), accelerations, modes and moves.
//! Each motion is sampled at 0.001° steps of its fastest axis. The validator must never call
//! a motion safe where a sample collides; where it reports a contact, the contact pose must be
//! within the tolerance and no sample before it may collide.
//!
//! Cases: `TASGUARD_ORACLE_CASES` (default 1000); the bench-sized run uses more.

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use tasguard::collision::{
    check_motion, DriveCommand, MotionMode, Outcome, Scratch, StateChecker, Trajectory,
};
use tasguard::model::params::*;
use tasguard::model::{Axis, Instrument, PartialPose, Pose};

fn axis(speed: f64, accel: Option<f64>) -> AxisParams {
    AxisParams {
        motor: "m".into(),
        lower_deg: -180.0,
        upper_deg: 180.0,
        speed_deg_per_s: speed,
        accel_deg_per_s2: accel,
        sense: None,
        wrap: false,
    }
}

const FRAMES: [&str; 8] = [
    "mono.internal",
    "mono.out",
    "sample.in",
    "sample.internal",
    "sample.out",
    "analyser.in",
    "analyser.internal",
    "analyser.out",
];

fn shape() -> impl Strategy<Value = (u8, [f64; 3], [f64; 3], f64)> {
    (
        0u8..3,
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(0.05f64..0.6),
        -90.0f64..90.0,
    )
}

fn body(
    name: String,
    frame: Option<String>,
    s: (u8, [f64; 3], [f64; 3], f64),
    offset: [f64; 2],
) -> BodyParams {
    let (kind, c, size, yaw) = s;
    let centre = [
        c[0] * 1.5 + offset[0],
        c[1] * 0.6 + offset[1],
        0.5 + c[2] * 0.5,
    ];
    let mut b = BodyParams {
        name,
        frame,
        padding_m: 0.0,
        cuboid: None,
        cylinder: None,
        sphere: None,
        capsule: None,
    };
    match kind {
        0 => {
            b.cuboid = Some(BoxParams {
                center_m: centre,
                size_m: size,
                yaw_deg: yaw,
            })
        }
        1 => {
            b.cylinder = Some(CylinderParams {
                base_m: [centre[0], centre[1], 0.0],
                radius_m: size[0],
                height_m: 0.5 + size[2],
            })
        }
        _ => {
            b.sphere = Some(SphereParams {
                center_m: centre,
                radius_m: size[0],
            })
        }
    }
    b
}

#[derive(Debug, Clone)]
struct Case {
    inst: InstrumentParams,
    start: [f64; 6],
    delta: [Option<f64>; 6],
    mode: u8,
    order: Vec<usize>,
    /// Optionally put a ball where a body passes mid-move: (body, fraction, offset, radius).
    probe: Option<(usize, f64, [f64; 2], f64)>,
}

fn case() -> impl Strategy<Value = Case> {
    let speeds = prop::array::uniform6((0.05f64..5.0, prop::option::of(0.5f64..5.0)));
    let bodies = prop::collection::vec((0usize..8, shape()), 1..4);
    let obstacles = prop::collection::vec((shape(), (0.0f64..5.0, -2.5f64..2.5)), 1..4);
    let start = prop::array::uniform6(-150.0f64..150.0);
    let delta = prop::array::uniform6(prop::option::weighted(0.6, -20.0f64..20.0));
    let tables = (1.5f64..3.0, 0.8f64..2.0);
    let probe = prop::option::weighted(
        0.5,
        (
            0usize..3,
            0.2f64..0.8,
            prop::array::uniform2(-0.4f64..0.4),
            0.05f64..0.3,
        ),
    );
    (
        (
            speeds,
            bodies,
            obstacles,
            start,
            delta,
            0u8..3,
            Just(()).prop_perturb(|_, mut rng| {
                let mut o: Vec<usize> = (0..6).collect();
                for i in (1..6).rev() {
                    o.swap(i, (rng.next_u32() as usize) % (i + 1));
                }
                o
            }),
            tables,
        ),
        probe,
    )
        .prop_map(
            |((speeds, bodies, obstacles, start, delta, mode, order, (ds, da)), probe)| {
                let ax = |i: usize| axis(speeds[i].0, speeds[i].1);
                let inst = InstrumentParams {
                    instrument: InfoParams {
                        name: "random".into(),
                        description: None,
                    },
                    axes: AxesParams {
                        a1: ax(0),
                        a2: ax(1),
                        a3: ax(2),
                        a4: ax(3),
                        a5: ax(4),
                        a6: ax(5),
                    },
                    tables: TablesParams {
                        monochromator: TableParams {
                            pos_m: [0.0, 0.0],
                            angle_in_deg: 0.0,
                        },
                        sample: TableParams {
                            pos_m: [ds, 0.0],
                            angle_in_deg: 0.0,
                        },
                        analyser: TableParams {
                            pos_m: [da, 0.0],
                            angle_in_deg: 0.0,
                        },
                    },
                    pose: PoseParams::default(),
                    bodies: bodies
                        .into_iter()
                        .enumerate()
                        .map(|(i, (f, s))| {
                            body(format!("b{i}"), Some(FRAMES[f].into()), s, [0.0, 0.0])
                        })
                        .collect(),
                    obstacles: obstacles
                        .into_iter()
                        .enumerate()
                        .map(|(i, (s, (x, y)))| body(format!("o{i}"), None, s, [x, y]))
                        .collect(),
                    allowed_contacts: vec![
                        ["@mono".into(), "@mono".into()],
                        ["@sample".into(), "@sample".into()],
                        ["@analyser".into(), "@analyser".into()],
                    ],
                    motion: MotionParams::default(),
                    cspace: CspaceParams::default(),
                    kinematics: KinematicsParams::default(),
                };
                Case {
                    inst,
                    start,
                    delta,
                    mode,
                    order,
                    probe,
                }
            },
        )
}

#[derive(Default, Debug)]
struct Tally {
    safe: usize,
    contact: usize,
    start: usize,
    samples: usize,
}

fn command(c: &Case) -> DriveCommand {
    let mut target = PartialPose::default();
    for a in Axis::ALL {
        if let Some(d) = c.delta[a.index()] {
            target.set(a, c.start[a.index()] + d);
        }
    }
    let mut cmd = DriveCommand::new(Pose(c.start), target);
    cmd.mode = match c.mode {
        0 => MotionMode::Simultaneous,
        1 => MotionMode::Linear,
        _ => MotionMode::Sequential(c.order.iter().map(|i| Axis::ALL[*i]).collect()),
    };
    cmd
}

fn run_case(c: &Case, tally: &mut Tally) -> Result<(), TestCaseError> {
    let Ok(mut inst) = Instrument::from_params(c.inst.clone()) else {
        return Ok(()); // an invalid random instrument is not a case
    };
    let start = Pose(c.start);
    if let Some((b, f, off, r)) = c.probe {
        // A detector arm on the analyser, and a ball where its tip passes mid-move.
        let mut params = c.inst.clone();
        let frame = ["analyser.out", "sample.out", "mono.out"][b];
        params.bodies.push(body(
            "arm".into(),
            Some(frame.into()),
            (0, [0.0; 3], [1.7, 0.2, 0.6], 0.0),
            [0.4, 0.0],
        ));
        let Ok(with_arm) = Instrument::from_params(params.clone()) else {
            return Ok(());
        };
        let traj = Trajectory::new(&with_arm, &command(c)).unwrap();
        let mid = traj.pose_at(f * traj.duration_s());
        let arm = params.bodies.len() - 1; // bodies precede obstacles
        let tip = with_arm.body_pose(arm, &with_arm.frame_poses(&mid))
            * parry3d::math::Vector::new(0.5 + off[0], off[1], 0.0);
        params.obstacles.push(body(
            "probe".into(),
            None,
            (2, [0.0; 3], [r; 3], 0.0),
            [0.0; 2],
        ));
        params
            .obstacles
            .last_mut()
            .unwrap()
            .sphere
            .as_mut()
            .unwrap()
            .center_m = [tip.x, tip.y, tip.z];
        match Instrument::from_params(params) {
            Ok(i) => inst = i,
            Err(_) => return Ok(()),
        }
    }
    let checker = StateChecker::new(Arc::new(inst));
    let cmd = command(c);
    let v = check_motion(&checker, &cmd).map_err(|e| TestCaseError::fail(e.to_string()))?;
    let traj = Trajectory::new(checker.instrument(), &cmd).unwrap();
    let mut s = Scratch::default();
    let collides =
        |t: f64, s: &mut Scratch| checker.clearance(&traj.pose_at(t), s).distance_m <= 0.0;
    match v.outcome {
        Outcome::StartInCollision => {
            tally.start += 1;
            prop_assert!(checker.clearance(&start, &mut s).distance_m <= v.tolerance_m);
            return Ok(());
        }
        Outcome::Contact => {
            tally.contact += 1;
            let c = v.contact.as_ref().unwrap();
            let d = checker.clearance(&c.pose, &mut s).distance_m;
            prop_assert!(
                d <= v.tolerance_m + 1e-9,
                "reported contact is {} m apart",
                d
            );
        }
        Outcome::Safe => tally.safe += 1,
    }
    let fastest = traj
        .max_speed_rad()
        .iter()
        .cloned()
        .fold(0.0, f64::max)
        .to_degrees();
    if fastest == 0.0 {
        return Ok(());
    }
    let dt = 0.001 / fastest;
    let horizon = v.contact.as_ref().map_or(v.duration_s, |c| c.time_s);
    let n = (horizon / dt).ceil() as usize;
    for i in 0..=n {
        let t = (i as f64 * dt).min(horizon);
        tally.samples += 1;
        if collides(t, &mut s) {
            return Err(TestCaseError::fail(format!(
                "validator said {:?} (contact at {:?}) but the motion collides at t = {t} s: {}",
                v.outcome,
                v.contact.as_ref().map(|c| c.time_s),
                traj.pose_at(t)
            )));
        }
    }
    Ok(())
}

#[test]
fn validator_never_calls_a_colliding_motion_safe() {
    let cases = std::env::var("TASGUARD_ORACLE_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(1000);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        ..Config::default()
    });
    let tally = std::cell::RefCell::new(Tally::default());
    runner
        .run(&case(), |c| run_case(&c, &mut tally.borrow_mut()))
        .unwrap_or_else(|e| panic!("{e}"));
    let t = tally.into_inner();
    eprintln!("oracle: {t:?}");
    // The random instruments must exercise both answers, or the test proves nothing.
    assert!(t.safe * 20 >= cases as usize, "too few safe motions: {t:?}");
    assert!(t.contact * 20 >= cases as usize, "too few contacts: {t:?}");
}
