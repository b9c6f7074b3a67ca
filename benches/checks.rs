//! Pose check and sweep check on the embedded default instrument (release, one thread).
use std::hint::black_box;
use std::sync::Arc;

use criterion::{criterion_group, criterion_main, Criterion};
use tasguard::collision::{axis_ranges, check_motion, Budget, DriveCommand, Scratch, StateChecker};
use tasguard::instrument_file::load_instrument;
use tasguard::model::{Axis, PartialPose, Pose};

fn checker() -> StateChecker {
    StateChecker::new(Arc::new(load_instrument(None).expect("default instrument")))
}

fn pose_check(c: &mut Criterion) {
    let checker = checker();
    let poses: Vec<Pose> = (0..64)
        .map(|i| {
            let a2 = 40.0 + (i % 8) as f64 * 15.0;
            let a4 = -170.0 + (i / 8) as f64 * 45.0;
            Pose([a2 / 2.0, a2, a4 / 2.0, a4, 45.0, 90.0])
        })
        .collect();
    let mut s = Scratch::default();
    let mut i = 0;
    c.bench_function("pose_check/default_instrument", |b| {
        b.iter(|| {
            i = (i + 1) % poses.len();
            black_box(checker.clearance(black_box(&poses[i]), &mut s))
        })
    });
}

fn sweep_check(c: &mut Criterion) {
    let checker = checker();
    // A typical 30° two-axis move: a2 90 -> 60 (and a1 with it), a4 -90 -> -60.
    let start = checker.instrument().current;
    let mut target = PartialPose::default();
    target.set(Axis::A2, 60.0);
    target.set(Axis::A1, 30.0);
    target.set(Axis::A4, -60.0);
    let cmd = DriveCommand::new(start, target);
    let v = check_motion(&checker, &cmd).unwrap();
    eprintln!(
        "sweep: {} ({} distance queries)",
        v.reason, v.distance_queries
    );
    c.bench_function("sweep_check/30deg_two_axis", |b| {
        b.iter(|| black_box(check_motion(&checker, black_box(&cmd)).unwrap()))
    });
    // Into the shielding: a4 sweeps towards the monochromator until contact.
    let mut target = PartialPose::default();
    target.set(Axis::A4, -175.0);
    let cmd = DriveCommand::new(start, target);
    let v = check_motion(&checker, &cmd).unwrap();
    eprintln!(
        "sweep into contact: {} ({} distance queries)",
        v.reason, v.distance_queries
    );
    c.bench_function("sweep_check/into_contact", |b| {
        b.iter(|| black_box(check_motion(&checker, black_box(&cmd)).unwrap()))
    });
}

/// GetAxisRanges' work: the free interval of all six axes at the default pose (twelve sweeps,
/// the contact ends narrowed to 0.01 deg and re-checked).
fn axis_ranges_default(c: &mut Criterion) {
    let checker = checker();
    let q = checker.instrument().current;
    c.bench_function("axis_ranges/default_pose_six_axes", |b| {
        b.iter(|| black_box(axis_ranges(&checker, black_box(&q), &Budget::default())))
    });
}

criterion_group!(benches, pose_check, sweep_check, axis_ranges_default);
criterion_main!(benches);
