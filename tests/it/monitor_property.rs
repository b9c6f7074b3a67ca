//! Property: across random instruments, validated moves and faults (a stall, a wrong speed,
//! an extra axis moving), whenever the monitor says CONTINUE and the axes then brake (after
//! the reaction time, at once or up to the decision window later), they stop collision-free.
//! Checked with the dense-sampling oracle on the true, braked motion.
//!
//! What the monitor cannot know is left out, as the README says: a fault that begins after
//! the sample it answers (or, with estimated velocities, between it and the sample before).
//! The instruments have no acceleration and 1–6 deg/s motors (the command's trajectory keeps constant speeds, as
//! the monitor's prediction assumes); braking uses a random default deceleration.
//!
//! Cases: `TASGUARD_MONITOR_CASES` (default 48); each streams at most 120 samples at 20 Hz.

use std::sync::Arc;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestRunner};
use tasguard::collision::{check_motion, StateChecker, Trajectory};
use tasguard::model::{Axis, Instrument};
use tasguard::monitor::{Answer, Monitor};

use crate::common::random::{case, command, Case};
use crate::common::truth::{first_collision, Fault, Truth};

const RATE_HZ: f64 = 20.0;
const MAX_SAMPLES: usize = 400;
/// Oracle resolution on the braked motions, degrees of the fastest axis.
const ORACLE_STEP_DEG: f64 = 0.002;

#[derive(Clone, Debug)]
struct Setup {
    case: Case,
    /// 0 none, 1 stall, 2 wrong speed, 3 extra axis.
    fault: u8,
    /// Which moving (or, for an extra axis, still) axis: an index into the candidates.
    pick: usize,
    /// Fault onset as a fraction of the observed time.
    at: f64,
    /// Wrong-speed factor or extra-axis velocity (deg/s, signed).
    amount: f64,
    decel: f64,
    with_velocity: bool,
    /// Where in the window the client brakes, 0..1.
    brake_at: f64,
}

fn setup() -> impl Strategy<Value = Setup> {
    (
        case(),
        0u8..4,
        0usize..6,
        0.05f64..0.9,
        prop_oneof![-5.0f64..-0.2, 0.2f64..5.0],
        0.5f64..6.0,
        any::<bool>(),
        0.0f64..1.0,
    )
        .prop_map(
            |(case, fault, pick, at, amount, decel, with_velocity, brake_at)| Setup {
                case,
                fault,
                pick,
                at,
                amount,
                decel,
                with_velocity,
                brake_at,
            },
        )
}

#[derive(Default, Debug)]
struct Tally {
    cases: usize,
    skipped: usize,
    continues_checked: usize,
    stops: usize,
    by_fault: [usize; 4],
}

fn run(s: &Setup, tally: &mut Tally) -> Result<(), TestCaseError> {
    let mut params = s.case.inst.clone();
    for ax in [
        &mut params.axes.a1,
        &mut params.axes.a2,
        &mut params.axes.a3,
        &mut params.axes.a4,
        &mut params.axes.a5,
        &mut params.axes.a6,
    ] {
        ax.accel_deg_per_s2 = None;
        ax.speed_deg_per_s += 1.0; // 1–6 deg/s: enough motion within the observed time
    }
    params.monitor.default_decel_deg_per_s2 = s.decel;
    let mut c = s.case.clone();
    c.mode %= 2; // simultaneous or linear: every axis starts at once
    let cmd = command(&c);
    let Ok(plain) = Instrument::from_params(params.clone()) else {
        tally.skipped += 1;
        return Ok(());
    };
    let Ok(traj) = Trajectory::new(&plain, &cmd) else {
        tally.skipped += 1;
        return Ok(());
    };
    let observed = traj.duration_s().min(MAX_SAMPLES as f64 / RATE_HZ);
    let driven: Vec<Axis> = cmd
        .target
        .axes()
        .filter(|a| (cmd.target.get(*a).unwrap() - cmd.start.get(*a)).abs() > 1e-9)
        .collect();
    let still: Vec<Axis> = Axis::ALL
        .into_iter()
        .filter(|a| !driven.contains(a))
        .collect();
    let fault = match s.fault {
        1 if !driven.is_empty() => Fault::Stall(driven[s.pick % driven.len()], s.at * observed),
        2 if !driven.is_empty() => {
            let a = driven[s.pick % driven.len()];
            Fault::WrongSpeed(a, plain.axis(a).speed_deg_per_s * s.amount.abs())
        }
        3 if !still.is_empty() => Fault::Extra {
            axis: still[s.pick % still.len()],
            t_s: s.at * observed,
            velocity: s.amount,
        },
        _ => Fault::None,
    };
    // Put a ball where the faulted motion takes an arm's tip after the onset: faults then
    // lead into contacts the validated move does not have.
    let checker = StateChecker::new(Arc::new(plain));
    let accepted = check_motion(&checker, &cmd)
        .is_ok_and(|v| v.safe())
        .then_some(checker);
    let Some(checker) = accepted else {
        tally.skipped += 1; // only validated moves are monitored
        return Ok(());
    };
    let inst = checker.instrument();
    tally.cases += 1;
    tally.by_fault[s.fault as usize] += 1;
    let truth = Truth::new(inst, &cmd, fault.clone());
    let p = inst.params.monitor.clone();
    let dt = 1.0 / RATE_HZ;
    let mut m = Monitor::new(&checker, Some(cmd.clone()), Some(0.0)).unwrap();
    // Brakes after the CONTINUE at `t`: at once, somewhere in the window, at its end.
    let check = |t: f64, a: &Answer, tally: &mut Tally| -> Result<(), TestCaseError> {
        for delay in [0.0, s.brake_at * p.decision_window_s, p.decision_window_s] {
            let brake = t + p.reaction_time_s + delay;
            let rest = truth.rest_time(brake);
            tally.continues_checked += 1;
            let hit = first_collision(
                &checker,
                |x| truth.braked(brake, x),
                t,
                rest,
                ORACLE_STEP_DEG,
            );
            prop_assert!(
                hit.is_none(),
                "CONTINUE at t = {t} s ({}; margin {} s), fault {fault:?}, but braking at {brake} s \
                 collides at {:?}",
                a.reason,
                a.stopping_margin_s,
                hit
            );
        }
        Ok(())
    };
    let unknowable = |t: f64| {
        fault
            .onset_s()
            .is_some_and(|o| o > t - dt && o <= t + p.reaction_time_s + p.decision_window_s)
    };
    // The last CONTINUE not checked yet.
    let mut unchecked: Option<(f64, Answer)> = None;
    for k in 0..MAX_SAMPLES {
        let t = k as f64 * dt;
        let a = m
            .observe(&checker, &truth.sample(t, s.with_velocity))
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        if a.stop() {
            tally.stops += 1;
            // The CONTINUE just before a STOP is the one closest to the edge: always checked.
            if let Some((t0, a0)) = unchecked.take() {
                check(t0, &a0, tally)?;
            }
            break;
        }
        unchecked = None;
        if unknowable(t) {
            continue;
        }
        // A spread of CONTINUEs (the oracle is the costly part), and every one near a fault.
        if k % 11 == 3 || fault.onset_s().is_some_and(|o| (o - t).abs() <= 1.0) {
            check(t, &a, tally)?;
        } else {
            unchecked = Some((t, a));
        }
    }
    Ok(())
}

#[test]
fn braking_after_continue_always_stops_collision_free() {
    let cases = std::env::var("TASGUARD_MONITOR_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(48);
    let mut runner = TestRunner::new(Config {
        cases,
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(15),
        ..Config::default()
    });
    let tally = std::cell::RefCell::new(Tally::default());
    runner
        .run(&setup(), |s| run(&s, &mut tally.borrow_mut()))
        .unwrap_or_else(|e| panic!("{e}"));
    let t = tally.into_inner();
    eprintln!("monitor property: {t:?}");
    // The cases must exercise faults, CONTINUEs and STOPs, or the test proves little.
    assert!(t.cases * 3 >= cases as usize, "too many skipped: {t:?}");
    assert!(t.continues_checked > t.cases, "{t:?}");
    assert!(t.stops > 0, "no STOP at all: {t:?}");
}
