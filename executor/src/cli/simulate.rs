//! A plan executed on the rapier simulation, every cycle logged: the one path `executor run`
//! (on the simulator) and `executor batch` share, so that a batch verdict is the verdict of
//! `executor run` on the same plan.

use std::path::Path;
use std::sync::atomic::AtomicBool;

use executor::control::{Controller, ControllerSettings, RobotScale, RunOptions, RunSummary};
use executor::execution::{execute, first_state_configuration, CycleLogger, RunScene};
use executor::log::{Recorder, RunBackend, RunInfo};
use executor::sim::{SimEnvironment, SimOptions, SimRobot};
use planner::plan::LoadedPlan;
use planner::robot::LoadedRobot;

use super::CliError;

/// The controller settings for `robot`: the defaults derived from its model
/// ([`ControllerSettings::for_robot`]), with the fields a `--settings` file gives replacing them.
/// Errors name the file and the field.
pub(super) fn controller_settings(
    robot: &LoadedRobot,
    file: Option<&Path>,
) -> Result<ControllerSettings, CliError> {
    let derived = ControllerSettings::for_robot(&RobotScale::of(&robot.model, &robot.description));
    let Some(file) = file else {
        return Ok(derived);
    };
    let text = planner::json_file::read_text(file)?;
    let json: serde_json::Value = planner::json_file::parse_json(&text, file)?;
    derived
        .overridden_by(json)
        .map_err(|e| CliError::Other(format!("{}: {e}", file.display())))
}

/// The controller for `plan` on `robot` with `settings`.
pub(super) fn controller_for(
    robot: &LoadedRobot,
    plan: &LoadedPlan,
    plan_path: &Path,
    settings: &ControllerSettings,
) -> Result<Controller, CliError> {
    Controller::new(
        &robot.model,
        &robot.description,
        plan.clone(),
        settings.clone(),
    )
    .map_err(|e| CliError::Other(format!("{}: {e}", plan_path.display())))
}

/// Runs `plan` on a new simulation of its environment (the robot standing at the plan's first
/// posture), logging to `log_path`; returns how the run ended. The log is closed whatever
/// happened; `stop` ends the run early (Ctrl-C).
#[allow(clippy::too_many_arguments)]
pub(super) fn simulate<'p>(
    plan: &'p LoadedPlan,
    plan_path: &Path,
    robot: &LoadedRobot,
    robot_dir: &Path,
    log_path: &Path,
    sim_options: SimOptions,
    scene: Option<&'p LoadedRobot>,
    settings: &ControllerSettings,
    options: &RunOptions,
    stop: &AtomicBool,
) -> Result<RunSummary, CliError> {
    let mut controller = controller_for(robot, plan, plan_path, settings)?;
    let q0 = first_state_configuration(robot, plan)
        .map_err(|e| CliError::Other(format!("{}: {e}", plan_path.display())))?;
    let environment = SimEnvironment::from_plan(plan);
    let mut sim = SimRobot::new(robot, &environment, &q0, sim_options)
        .map_err(|e| CliError::Other(format!("simulator: {e}")))?;
    let mut logger = logger(
        log_path,
        plan,
        robot_dir,
        RunBackend::Simulation,
        &controller,
        scene,
    )?;
    let result = execute(
        &mut sim,
        &mut controller,
        &mut logger,
        |s: &SimRobot| Some(s.ground_truth()),
        options,
        stop,
    );
    finish(logger, result)
}

/// The run log's writer, its header naming the plan, the robot and the backend; with `scene`,
/// it also logs the robot in 3D.
pub(super) fn logger<'p>(
    path: &Path,
    plan: &'p LoadedPlan,
    robot_dir: &Path,
    backend: RunBackend,
    controller: &Controller,
    scene: Option<&'p LoadedRobot>,
) -> Result<CycleLogger<'p>, CliError> {
    let recorder = recorder(path, plan, robot_dir, backend, controller)?;
    with_scene(CycleLogger::new(recorder, plan), plan, scene)
}

/// `logger`, logging the robot's 3D channels too when `scene` is given.
pub(super) fn with_scene<'p>(
    logger: CycleLogger<'p>,
    plan: &'p LoadedPlan,
    scene: Option<&'p LoadedRobot>,
) -> Result<CycleLogger<'p>, CliError> {
    Ok(match scene {
        Some(robot) => logger.with_scene(RunScene::new(robot, plan).map_err(CliError::Other)?),
        None => logger,
    })
}

/// The run log, created (with its directory) with the run's metadata.
pub(super) fn recorder(
    path: &Path,
    plan: &LoadedPlan,
    robot_dir: &Path,
    backend: RunBackend,
    controller: &Controller,
) -> Result<Recorder, CliError> {
    if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(parent)
            .map_err(|e| CliError::Other(format!("cannot write {}: {e}", parent.display())))?;
    }
    Ok(Recorder::create(
        path,
        &RunInfo {
            plan_name: plan.plan.name.clone(),
            plan_state_count: plan.plan.states.len(),
            robot: robot_dir.display().to_string(),
            backend,
            control_period_s: controller.settings().control_period_s,
            joint_names: controller.joint_names().to_vec(),
        },
    )?)
}

/// Closes the log whatever happened, then reports the run's error if there was one.
pub(super) fn finish(
    logger: CycleLogger<'_>,
    result: Result<RunSummary, executor::execution::ExecutionError>,
) -> Result<RunSummary, CliError> {
    let closed = logger.finish();
    closed?;
    Ok(result.unwrap_or_else(|e| {
        // The robot stopped answering, the link broke or the log failed mid-run: the plan
        // failed (exit 1); the log holds what happened until then.
        planner::errln!("executor: run stopped: {e}");
        RunSummary {
            status: executor::control::CycleStatus::Failed {
                state: String::new(),
                reason: e.to_string(),
            },
            cycles: 0,
            duration_s: 0.0,
        }
    }))
}

/// Loads the scenario at `path` and its robot and runs the planner's search on it, as
/// `planner plan` does (progress lines every `progress_every` expansions; 0: none).
pub(super) fn search_scenario(
    path: &Path,
    progress_every: usize,
) -> Result<
    (
        planner::scenario::Scenario,
        planner::search::PlanOutcome,
        planner::search::SearchStats,
    ),
    CliError,
> {
    let scenario = planner::scenario::load_scenario_file(path)?;
    let robot = planner::robot::load_robot(
        &planner::robot::description_file(&scenario.robot_dir)?,
        &planner::robot::LoadOptions::default(),
    )
    .map_err(|e| CliError::Other(format!("{}: {e}", scenario.robot_dir.display())))?;
    let settings = planner::search::SearchSettings::with_file(scenario.file.planning.as_ref());
    let (outcome, stats) =
        planner::search::plan_scenario(&scenario, path, &robot, &settings, progress_every)?;
    Ok((scenario, outcome, stats))
}
