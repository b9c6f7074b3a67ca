//! Live-monitor scenarios on the trajectory model: the motors move as the command's trajectory
//! says, except for an injected fault; a client streams samples at 20 Hz and brakes at the
//! first STOP (after the reaction time); a dense-sampling oracle checks the braked motion.

use tasguard::collision::{check_motion, DriveCommand, StateChecker};
use tasguard::model::{Axis, PartialPose, Pose};
use tasguard::monitor::{Advice, Answer, Monitor, StopCause};

use crate::common::checker;
use crate::common::truth::{first_collision, within_limits, Fault, Truth};

/// The Thales geometry with the obstacle as shielding. An analyser arm (0.2..1.5 m along the
/// sample's outgoing beam) and shielding (pillar r = 0.2 m at (1.75, 0.4)):
/// ```text
///   y              target: a2 = 30°, a4 = 90°
///   ^    arm swings up-left  ↑
///   |       (o) shielding        a2 stalls at 3°: a4 alone swings the arm into it
///   +--mono------sample==arm==>  start: a2 = 0, a4 = 0
/// ```
/// Equal speeds (1 deg/s) pass beside the shielding: the validated move is safe.
const SHIELDED: &str = r#"
[[bodies]]
name = "analyser arm"
frame = "sample.out"
box = { center_m = [0.85, 0.0, 0.5], size_m = [1.3, 0.2, 1.0] }
[[obstacles]]
name = "shielding"
cylinder = { base_m = [1.75, 0.4, 0.0], radius_m = 0.2, height_m = 2.0 }
"#;

const RATE_HZ: f64 = 20.0;

fn shielded_cmd() -> DriveCommand {
    let mut target = PartialPose::default();
    target.set(Axis::A2, 30.0);
    target.set(Axis::A4, 90.0);
    DriveCommand::new(Pose::default(), target)
}

/// What happened to a monitored move.
struct Run {
    answers: Vec<Answer>,
    /// Time of the first STOP.
    stop_at: Option<f64>,
}

/// Streams the truth at 20 Hz until the first STOP or the end of the move (+1 s).
fn monitor_run(c: &StateChecker, cmd: Option<DriveCommand>, truth: &Truth, v: bool) -> Run {
    let mut m = Monitor::new(c, cmd, Some(0.0)).unwrap();
    let mut answers = Vec::new();
    let end = truth.duration_s() + 1.0;
    let mut k = 0;
    loop {
        let t = k as f64 / RATE_HZ;
        if t > end {
            return Run {
                answers,
                stop_at: None,
            };
        }
        let a = m.observe(c, &truth.sample(t, v)).unwrap();
        let stop = a.stop();
        answers.push(a);
        if stop {
            return Run {
                answers,
                stop_at: Some(t),
            };
        }
        k += 1;
    }
}

#[test]
fn stalled_monochromator_is_stopped_before_the_arm_reaches_the_shielding() {
    let c = checker(SHIELDED);
    let cmd = shielded_cmd();
    assert!(
        check_motion(&c, &cmd).unwrap().safe(),
        "the validated move is safe"
    );
    let truth = Truth::new(c.instrument(), &cmd, Fault::Stall(Axis::A2, 3.0));
    // Without a monitor the stalled move hits the shielding.
    let hit = first_collision(&c, |t| truth.pose(t), 0.0, truth.duration_s(), 0.001);
    let (t_hit, _) = hit.expect("the stall leads into the shielding");

    for with_velocity in [false, true] {
        let run = monitor_run(&c, Some(cmd.clone()), &truth, with_velocity);
        let t_stop = run.stop_at.expect("the monitor says STOP");
        let last = run.answers.last().unwrap();
        assert!(
            matches!(
                last.cause,
                Some(StopCause::OffTrajectory | StopCause::ContactAhead)
            ),
            "{:?}: {}",
            last.cause,
            last.reason
        );
        assert!(last.stop_axes.contains(&Axis::A4), "{:?}", last.stop_axes);
        assert!(last.reason.contains("shielding"), "{}", last.reason);
        assert!(
            t_stop > 3.0 && t_stop < t_hit,
            "stop at {t_stop} s, hit at {t_hit} s"
        );
        // Every answer before the STOP was CONTINUE.
        assert!(run.answers[..run.answers.len() - 1]
            .iter()
            .all(|a| a.advice == Advice::Continue));
        // Braking from the advised instant (after the reaction time) stops clear.
        let brake = t_stop + c.instrument().params.monitor.reaction_time_s;
        let rest = truth.rest_time(brake);
        let braked = |t: f64| truth.braked(brake, t);
        assert_eq!(first_collision(&c, braked, 0.0, rest, 0.001), None);
    }
}

#[test]
fn nominal_validated_move_is_never_stopped_at_20_hz() {
    let c = checker(SHIELDED);
    let cmd = shielded_cmd();
    let truth = Truth::new(c.instrument(), &cmd, Fault::None);
    for with_velocity in [false, true] {
        let run = monitor_run(&c, Some(cmd.clone()), &truth, with_velocity);
        assert_eq!(run.stop_at, None, "{}", run.answers.last().unwrap().reason);
        assert!(run.answers.len() as f64 >= 90.0 * RATE_HZ);
        for a in &run.answers {
            let dev = a.deviation_deg.unwrap();
            assert!(
                dev.iter().all(|d| d.abs() < 1e-6),
                "on the trajectory: {dev:?}"
            );
            assert!(a.warnings.is_empty(), "{:?}", a.warnings);
        }
        // While a4 moves, the answers carry a finite, positive stopping margin.
        let moving = &run.answers[20];
        assert!(moving.moving[Axis::A4.index()]);
        assert!(
            moving.stopping_margin_s > 0.3,
            "{}",
            moving.stopping_margin_s
        );
        assert!(
            (moving.braking_time_s - 0.5).abs() < 1e-6,
            "1 deg/s at 2 deg/s²"
        );
    }
}

#[test]
fn hand_move_towards_a_limit_is_stopped_inside_the_limits() {
    // No command (moved from a hand box): a4 runs at 2 deg/s towards its +180° limit.
    let c = checker("");
    let start = Pose::default().with(Axis::A4, 170.0);
    let cmd = DriveCommand::new(start, PartialPose::default());
    let fault = Fault::Extra {
        axis: Axis::A4,
        t_s: 0.0,
        velocity: 2.0,
    };
    let truth = Truth::new(c.instrument(), &cmd, fault);
    let mut m = Monitor::new(&c, None, None).unwrap();
    let mut stop = None;
    for k in 0..200 {
        let t = k as f64 / RATE_HZ;
        let a = m.observe(&c, &truth.sample(t, false)).unwrap();
        if a.stop() {
            assert_eq!(a.cause, Some(StopCause::Limit), "{}", a.reason);
            assert!(
                a.reason.contains("a4") && a.reason.contains("limit"),
                "{}",
                a.reason
            );
            assert_eq!(a.stop_axes, vec![Axis::A4]);
            stop = Some(t);
            break;
        }
    }
    let t_stop = stop.expect("stopped before the limit");
    let brake = t_stop + c.instrument().params.monitor.reaction_time_s;
    let inst = c.instrument();
    let end = truth.rest_time(brake);
    assert!(within_limits(inst, |t| truth.braked(brake, t), 0.0, end));
    assert!(
        truth.braked(brake, end).get(Axis::A4) > 179.0,
        "not stopped needlessly early"
    );
}

#[test]
fn sample_outside_a_limit_is_stopped() {
    let c = checker("");
    let mut m = Monitor::new(&c, None, None).unwrap();
    let truth_sample = |t: f64, a4: f64| {
        let mut s = tasguard::monitor::Sample {
            t_s: t,
            ..Default::default()
        };
        s.pose = PartialPose(Pose::default().with(Axis::A4, a4).0.map(Some));
        s.moving[Axis::A4.index()] = true;
        s
    };
    let a = m.observe(&c, &truth_sample(0.0, 100.0)).unwrap();
    assert_eq!(a.advice, Advice::Continue, "{}", a.reason);
    let a = m.observe(&c, &truth_sample(0.05, 180.5)).unwrap();
    assert_eq!(a.cause, Some(StopCause::Limit));
    assert!(a.reason.contains("outside its limits"), "{}", a.reason);
    // A STOP is final for the stream.
    let a = m.observe(&c, &truth_sample(0.1, 100.0)).unwrap();
    assert!(a.stop());
}

#[test]
fn silent_stream_is_stopped_while_axes_move() {
    let c = checker(SHIELDED);
    let cmd = shielded_cmd();
    let truth = Truth::new(c.instrument(), &cmd, Fault::None);
    let mut m = Monitor::new(&c, Some(cmd), None).unwrap();
    m.observe(&c, &truth.sample(0.0, false)).unwrap();
    m.observe(&c, &truth.sample(0.05, false)).unwrap();
    let timeout = m.params().silence_timeout_s;
    assert_eq!(m.silence(0.5 * timeout), None, "not silent long enough");
    let a = m.silence(timeout).expect("STOP after the silence");
    assert_eq!(a.cause, Some(StopCause::Silence));
    assert_eq!(a.stop_axes, vec![Axis::A2, Axis::A4]);
    assert!(a.reason.contains("no sample"), "{}", a.reason);
    assert_eq!(m.silence(2.0 * timeout), None, "reported once");
    // Nothing moving: silence is fine.
    let mut idle = Monitor::new(&c, None, None).unwrap();
    idle.observe(
        &c,
        &Truth::new(c.instrument(), &shielded_cmd(), Fault::None).sample(200.0, false),
    )
    .unwrap();
    assert_eq!(idle.silence(10.0), None);
}

#[test]
fn command_that_is_no_longer_safe_is_stopped_at_once() {
    let c = checker(SHIELDED);
    let mut cmd = shielded_cmd();
    cmd.speeds[Axis::A2.index()] = Some(0.1);
    let mut m = Monitor::new(&c, Some(cmd.clone()), None).unwrap();
    let truth = Truth::new(c.instrument(), &cmd, Fault::None);
    let a = m.observe(&c, &truth.sample(0.0, false)).unwrap();
    assert_eq!(a.cause, Some(StopCause::CommandUnsafe));
    assert!(a.reason.contains("not safe"), "{}", a.reason);
}
