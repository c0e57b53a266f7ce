//! `planner plan SCENARIO -o PLAN`: search a scenario's stance graph and write the timed FSM plan.

use std::path::Path;

use planner::output_file::{check_writable, write_output};
use planner::plan::{check_plan, validate_against};
use planner::robot::{load_robot, LoadOptions};
use planner::scenario::load_scenario_file;
use planner::search::{plan_scenario, PlanOutcome, SearchSettings};
use planner::{errln, outln};

use super::pose::description_file;
use super::Outcome;

pub fn run(scenario_path: &Path, output: &Path, quiet: bool) -> Result<Outcome, planner::Error> {
    check_writable(output)?;
    let scenario = load_scenario_file(scenario_path)?;
    let robot = load_robot(
        &description_file(&scenario.robot_dir)?,
        &LoadOptions::default(),
    )?;
    super::robot::warn_collision_gaps("planner plan", &robot, quiet);
    let settings = SearchSettings::with_file(scenario.file.planning.as_ref());
    let (outcome, stats) = plan_scenario(
        &scenario,
        scenario_path,
        &robot,
        &settings,
        if quiet { 0 } else { 10 },
    )?;
    errln!(
        "planner plan: {} stances expanded, {} moves tried ({} blocked, {} of them when their paths were checked before expansion), {} balance checks in {:.2} s",
        stats.nodes_expanded, stats.moves_tried, stats.moves_blocked, stats.nodes_rejected, stats.stance_checks, stats.elapsed_s
    );
    match outcome {
        PlanOutcome::NoPlan(n) => {
            outln!("NO PLAN for `{}`: {}", scenario.file.name, n.reason);
            outln!(
                "deepest stance: step {} `{}`, contacts: {}",
                n.step + 1,
                n.step_name,
                n.contacts.join(", ")
            );
            outln!("reached by: {}", n.path.join(" → "));
            let solver_failed = n
                .blocked
                .iter()
                .any(|(_, b)| b.detail.contains("solver failed") || b.detail.contains("QP failed"));
            for (m, b) in &n.blocked {
                outln!("  blocked: {m}: {b}");
            }
            Ok(
                if solver_failed && n.blocked.iter().all(|(_, b)| b.detail.contains("failed")) {
                    Outcome::SolverFailure
                } else {
                    Outcome::Infeasible
                },
            )
        }
        PlanOutcome::Planned(plan) => {
            // The plan must pass the independent validator before it is written.
            let loaded = check_plan((*plan).clone()).map_err(|source| planner::Error::Invalid {
                file: output.to_owned(),
                source,
            })?;
            let origin = scenario.robot_dir.display().to_string();
            let report = validate_against(&loaded, Some((&robot, &origin)))?;
            let text =
                serde_json::to_string_pretty(&*plan).map_err(|e| planner::Error::Invalid {
                    file: output.to_owned(),
                    source: planner::InvalidValue::new("plan", e.to_string()),
                })? + "\n";
            write_output(output, text)?;
            let duration: f64 = plan.states.iter().map(|s| s.duration_s).sum();
            outln!(
                "plan `{}`: {} states, {:.1} s, written to {}",
                plan.name,
                plan.states.len(),
                duration,
                output.display()
            );
            for s in &plan.states {
                outln!(
                    "  {:<48} {:<17} {:>6.2} s  r = {:.4}",
                    s.name,
                    s.kind.as_str(),
                    s.duration_s,
                    s.chebyshev_radius
                );
            }
            match report.first_failure() {
                None => Ok(Outcome::Feasible),
                Some((state, check)) => {
                    outln!(
                        "INTERNAL: the plan fails validation at `{}`, {}: {}",
                        state.name,
                        check.check.as_str(),
                        check.failure.clone().unwrap_or_default()
                    );
                    Ok(Outcome::SolverFailure)
                }
            }
        }
    }
}
