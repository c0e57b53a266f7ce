//! Timing of the paper's contact motions: the left foot's step-up swing to the slope (building
//! the path included) and one wiping circle of the right hand in 12 s, each sampled at 20 ms.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::{Point3, Vector3};
use planner::plan::{pose_from_file, MotionLimits};
use planner::timing::{swing, time_path, CirclePath, DurationGoal, Rotation, TimingOptions};

fn timing(c: &mut Criterion) {
    let foot = MotionLimits {
        max_velocity_mps: 0.3,
        max_acceleration_mps2: 1.0,
        max_jerk_mps3: 5.0,
    };
    let hand = MotionLimits {
        max_velocity_mps: 0.1,
        max_acceleration_mps2: 0.2,
        max_jerk_mps3: 1.0,
    };
    let from = pose_from_file([0.0, 0.09, 0.0], [0.0, 0.0, 0.0]);
    let to = pose_from_file([0.017, 0.25, 0.10], [0.226, 0.0, 0.0]);
    let swing_options = TimingOptions {
        duration: DurationGoal::AtLeast(3.0),
        approach_speed_mps: Some(0.05),
    };
    c.bench_function("timing/swing_step_up", |b| {
        b.iter(|| {
            let path = match swing(black_box(&from), black_box(&to), 0.05, 0.03) {
                Ok(p) => p,
                Err(e) => panic!("{e}"),
            };
            match time_path(&path, &foot, &swing_options) {
                Ok(t) => t.to_trajectory("LeftFoot", 0.02).map(|t| t.waypoints.len()),
                Err(e) => panic!("{e}"),
            }
        })
    });
    let patch = pose_from_file([0.3, -0.35, 0.95], [0.0, -0.873, -0.4]);
    let centre =
        Point3::from(patch.translation.vector + patch.rotation * Vector3::new(0.0, 0.1, 0.0));
    let circle_options = TimingOptions {
        duration: DurationGoal::Exactly(12.0),
        approach_speed_mps: None,
    };
    c.bench_function("timing/circle_12s", |b| {
        b.iter(|| {
            let path = match CirclePath::around(
                black_box(&patch),
                &centre,
                1.0,
                Rotation::CounterClockwise,
            ) {
                Ok(p) => p,
                Err(e) => panic!("{e}"),
            };
            match time_path(&path, &hand, &circle_options) {
                Ok(t) => t
                    .to_trajectory("RightHandPad", 0.02)
                    .map(|t| t.waypoints.len()),
                Err(e) => panic!("{e}"),
            }
        })
    });
}

criterion_group!(benches, timing);
criterion_main!(benches);
