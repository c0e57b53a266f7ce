//! Planning time per shipped scenario (`planner plan`'s search, without writing the file),
//! stance checks per second during the search, and validation time per committed plan.

use std::hint::black_box;
use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use planner::plan::{load_plan_file, validate_plan, IkReachability, StanceCheck};
use planner::robot::{load_robot, LoadOptions};
use planner::scenario::load_scenario_file;
use planner::search::{plan_scenario, PlanOutcome, SearchSettings};

const SCENARIOS: [&str; 4] = [
    "paper-experiment",
    "narrow-corridor",
    "steep-slope",
    "no-way-through",
];
const PLANS: [&str; 3] = ["paper-experiment", "narrow-corridor", "steep-slope"];

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn planning(c: &mut Criterion) {
    let robot = match load_robot(
        &root().join("environments/robots/hrp4/hrp4.robot.json"),
        &LoadOptions::default(),
    ) {
        Ok(r) => r,
        Err(e) => panic!("{e}"),
    };
    let mut group = c.benchmark_group("plan");
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(20));
    for name in SCENARIOS {
        let path = root().join(format!("environments/scenarios/{name}.scenario.json"));
        let scenario = match load_scenario_file(&path) {
            Ok(s) => s,
            Err(e) => panic!("{e}"),
        };
        let settings = SearchSettings::with_file(scenario.file.planning.as_ref());
        // One run for the counters: stance checks per second of search.
        match plan_scenario(&scenario, Path::new(&path), &robot, &settings, 0) {
            Ok((outcome, stats)) => eprintln!(
                "{name}: {} ({} stances expanded, {} moves, {} nodes rejected by their path check before expansion, {} balance checks in {:.3} s: {:.0} checks/s including the IK)",
                match outcome {
                    PlanOutcome::Planned(p) => format!("{} states", p.states.len()),
                    PlanOutcome::NoPlan(_) => "no plan".to_owned(),
                },
                stats.nodes_expanded,
                stats.moves_tried,
                stats.nodes_rejected,
                stats.stance_checks,
                stats.elapsed_s,
                stats.stance_checks as f64 / stats.elapsed_s
            ),
            Err(e) => panic!("{e}"),
        }
        group.bench_function(name, |b| {
            b.iter(|| {
                black_box(plan_scenario(
                    black_box(&scenario),
                    Path::new(&path),
                    &robot,
                    &settings,
                    0,
                ))
                .map(|(_, s)| s.nodes_expanded)
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("validate");
    group.sample_size(10);
    for name in PLANS {
        let path = root().join(format!("plans/{name}.plan.json"));
        let plan = match load_plan_file(&path) {
            Ok(p) => p,
            Err(e) => panic!("{e}"),
        };
        group.bench_function(name, |b| {
            b.iter(|| {
                let mut checker = match IkReachability::new(&robot, &plan) {
                    Ok(c) => c,
                    Err(e) => panic!("{e}"),
                };
                black_box(validate_plan(
                    black_box(&plan),
                    Some(&mut checker as &mut dyn StanceCheck),
                ))
                .is_feasible()
            })
        });
    }
    group.finish();
}

criterion_group!(benches, planning);
criterion_main!(benches);
