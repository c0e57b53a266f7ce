//! The lazy path checks against the eager search, on a shipped scenario where some generated
//! nodes fail their path check when verified.

use std::path::PathBuf;

use super::{plan_scenario_with, PlanOutcome, SearchSettings};
use crate::plan::{check_plan, validate_plan, IkReachability, StanceCheck};
use crate::robot::test_util::hrp4;
use crate::scenario::load_scenario_file;

#[test]
fn lazily_rejected_nodes_are_searched_around_and_the_plan_is_the_eager_search_s() {
    let robot = hrp4();
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/scenarios/steep-slope.scenario.json");
    let scenario = load_scenario_file(&path).expect("shipped scenario loads");
    let settings = SearchSettings::with_file(scenario.file.planning.as_ref());
    let plan = |lazy: bool| match plan_scenario_with(&scenario, &path, &robot, &settings, 0, lazy) {
        Ok((PlanOutcome::Planned(p), stats)) => (*p, stats),
        Ok((PlanOutcome::NoPlan(n), _)) => panic!("no plan (lazy: {lazy}): {}", n.reason),
        Err(e) => panic!("{e}"),
    };
    let (lazy, stats) = plan(true);
    // Nodes were generated that the path check rejects: the search went on without them...
    assert!(stats.nodes_rejected > 0, "{stats:?}");
    let (eager, eager_stats) = plan(false);
    assert_eq!(eager_stats.nodes_rejected, 0);
    assert_eq!(stats.nodes_expanded, eager_stats.nodes_expanded);
    // ... to the plan the search checking every path at generation finds, state for state.
    assert_eq!(
        serde_json::to_string(&lazy).unwrap(),
        serde_json::to_string(&eager).unwrap()
    );
    // And `planner validate`'s checks (a fresh checker) accept it, paths included.
    let loaded = check_plan(lazy).expect("the plan is well-formed");
    let mut checker = IkReachability::new(&robot, &loaded).expect("checker");
    let report = validate_plan(&loaded, Some(&mut checker as &mut dyn StanceCheck));
    assert!(report.is_feasible());
}
