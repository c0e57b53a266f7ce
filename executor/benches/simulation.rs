//! One control period (5 ms = 5 physics steps of 1 ms) of the HRP-4-class robot standing at
//! half-sitting on the floor, through the `Robot` backend (targets in, sensors out).
//! The real-time factor is the control period divided by the median time of one period.

use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use executor::backend::{JointTargets, Robot};
use executor::sim::{half_sitting_on_floor, SimEnvironment, SimOptions, SimRobot};
use planner::robot::{load_robot, LoadOptions};

fn standing_period(c: &mut Criterion) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    let robot = match load_robot(&path, &LoadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    let q0 = half_sitting_on_floor(&robot);
    let options = SimOptions::default();
    let period_s = options.control_period_s;
    let mut sim = match SimRobot::new(&robot, &SimEnvironment::flat_floor(0.5, 3.0), &q0, options) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let targets = JointTargets {
        positions_rad: robot.model.actuated_joints().map(|j| q0[j.idx_q]).collect(),
    };
    // Settle onto the floor first (0.5 s), so the benchmark measures resting contacts.
    for _ in 0..100 {
        if let Err(e) = sim.write_targets(&targets) {
            panic!("{e}");
        }
    }
    c.bench_function(
        "sim: one 5 ms control period of the standing robot (5 x 1 ms steps)",
        |b| {
            b.iter(|| {
                if let Err(e) = sim.write_targets(&targets) {
                    panic!("{e}");
                }
                let s = match sim.read_sensors() {
                    Ok(s) => s,
                    Err(e) => panic!("{e}"),
                };
                std::hint::black_box(s.force_sensors.len());
            })
        },
    );
    // The real-time factor from our own median over 400 periods (criterion's is in its report).
    let mut periods_s: Vec<f64> = (0..400)
        .map(|_| {
            let start = std::time::Instant::now();
            if let Err(e) = sim.write_targets(&targets) {
                panic!("{e}");
            }
            start.elapsed().as_secs_f64()
        })
        .collect();
    periods_s.sort_by(f64::total_cmp);
    let median_s = periods_s[periods_s.len() / 2];
    if let Some(fall) = &sim.ground_truth().fall {
        panic!("the robot fell during the benchmark: {fall}");
    }
    println!(
        "one {:.1} ms control period: median {:.3} ms over 400 periods, real-time factor {:.2}",
        period_s * 1e3,
        median_s * 1e3,
        period_s / median_s
    );
}

criterion_group!(benches, standing_period);
criterion_main!(benches);
