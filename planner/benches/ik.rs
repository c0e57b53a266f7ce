//! Whole-body IK of the paper's four-contact stance, with its obstacles, from half-sitting (CoM target from the Chebyshev QP).

use std::hint::black_box;
use std::path::PathBuf;

use criterion::{criterion_group, criterion_main, Criterion};
use planner::balance::{ChebyshevQp, ChebyshevSettings};
use planner::ik::{seed_configuration, IkSettings, IkTargets, WholeBodyIk};
use planner::qp::ActiveSetSolver;
use planner::robot::collision::{Environment, RobotCollision};
use planner::robot::{load_robot, LoadOptions, RobotData};
use planner::stance::load_stance_file;

fn ik(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..");
    let robot = match load_robot(
        &root.join("environments/robots/hrp4/hrp4.robot.json"),
        &LoadOptions::default(),
    ) {
        Ok(robot) => robot,
        Err(e) => panic!("{e}"),
    };
    let (file, stance) =
        match load_stance_file(&root.join("environments/stances/paper-four-fixed.json")) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
    let model = &robot.model;
    let (collision, _) = RobotCollision::new(model, &robot.description.collision_ignore);
    let environment = match file.obstacles() {
        Ok(obstacles) => Environment::new(obstacles),
        Err(e) => panic!("{e}"),
    };
    let mut qp = match ChebyshevQp::new(ChebyshevSettings::default()) {
        Ok(qp) => qp,
        Err(e) => panic!("{e}"),
    };
    let balance = qp.solve(&stance, &mut ActiveSetSolver::default(), None);
    let com = balance.solution.as_ref().map(|s| s.com_world_m);
    let targets = IkTargets::from_stance(&stance, com);
    let posture = robot.description.half_sitting(model);
    let mut data = RobotData::new(model);
    let mut ik = match WholeBodyIk::new(model, IkSettings::default()) {
        Ok(ik) => ik,
        Err(e) => panic!("{e}"),
    };
    let check = ik.solve(
        model,
        &collision,
        &environment,
        &targets,
        &seed_configuration(model, &mut data, &posture, &targets),
        &posture,
    );
    match check {
        Ok(r) if r.is_reached() => {
            println!("paper-four-fixed: reached in {} iterations", r.iterations)
        }
        other => panic!("the paper stance must be reached: {other:?}"),
    }
    c.bench_function("ik_paper_four_fixed_from_half_sitting", |b| {
        b.iter(|| {
            let seed = seed_configuration(model, &mut data, &posture, &targets);
            let result = ik.solve(
                model,
                &collision,
                &environment,
                black_box(&targets),
                &seed,
                &posture,
            );
            black_box(result)
        })
    });
}

criterion_group!(benches, ik);
criterion_main!(benches);
