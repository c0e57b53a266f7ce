//! Shared test fixtures: the shipped HRP-4-class robot and the example plan.

use std::path::PathBuf;

use planner::robot::{load_robot, LoadOptions, LoadedRobot};

pub fn hrp4() -> LoadedRobot {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    match load_robot(&path, &LoadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("shipped robot does not load: {e}"),
    }
}

pub fn example_plan() -> planner::plan::LoadedPlan {
    let text = include_str!("../../../planner/src/plan/testdata/example.plan.json");
    match planner::plan::parse_plan_json(text, std::path::Path::new("example.plan.json")) {
        Ok(p) => p,
        Err(e) => panic!("example plan: {e}"),
    }
}
