//! `executor run PLAN [--robot sim|udp://HOST:PORT] [--log OUT.mcap] [--plots DIR]`: the plan
//! executed by the whole-body admittance controller on the simulator (default) or on the robot
//! over its UDP link, every cycle logged, then the end-of-run summary (from the log read back)
//! and the plots.

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use clap::Args;

use executor::control::{CycleStatus, RunOptions, RunSummary};
use executor::execution::{execute, first_state_configuration, move_to_posture, CycleLogger};
use executor::log::records::{FsmEvent, FsmRecord};
use executor::log::{plot::plot_log, summarize, Recorder, RunBackend};
use executor::sim::SimOptions;
use executor::udp::{
    check_start, ExpectedContact, LinkModel, StartCheckSettings, UdpRobot, UdpRobotOptions,
};
use nalgebra::{DVector, UnitQuaternion};
use planner::input_bounds::MAX_FRICTION;
use planner::output_file::{check_writable_creating_dirs, check_writable_dir, write_output};
use planner::plan::{load_plan_file, LoadedPlan};
use planner::robot::{description_file, load_robot, LoadOptions, LoadedRobot};
use planner::search::PlanOutcome;
use planner::{errln, outln};

use super::simulate::{
    controller_for, controller_settings, finish, recorder, search_scenario, simulate, with_scene,
};
use super::{interrupt_flag, read_log_warning, CliError, Outcome};

/// Arguments of `executor run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The plan to execute (`multicontact.plan/1`, schema in plans/plan.schema.json), or a
    /// scenario (`*.scenario.json`): it is planned first (as `planner plan` does) and its plan
    /// written beside the log.
    #[arg(value_name = "PLAN|SCENARIO")]
    pub plan: PathBuf,
    /// Where to run: `sim` (rapier, the default) or `udp://HOST[:PORT]` (HRP-4's mc_udp link;
    /// `udp://HOST` uses the robot's split ports 4444/4445).
    #[arg(long, value_name = "sim|udp://HOST:PORT", default_value = "sim")]
    pub robot: String,
    /// With `--robot udp://…`: run the whole controller on the live sensors but send back the
    /// joint angles measured when the link came up (the robot holds where it was).
    #[arg(long)]
    pub dry_run: bool,
    /// Robot directory holding one `*.robot.json` (default: the plan's `robot`).
    #[arg(long, value_name = "DIR")]
    pub robot_model: Option<PathBuf>,
    /// Simulator only: set an environment surface's friction coefficient, overriding the
    /// plan's (`SURFACE=MU`, repeatable), e.g. to check that a plan run on a slipperier floor
    /// than it assumed ends in a safety stop.
    #[arg(long = "friction", value_name = "SURFACE=MU")]
    pub friction: Vec<String>,
    /// Write the run log here (MCAP; open it in Foxglove, or with `executor summary` / `plot`).
    /// Default: `target/runs/<plan name>.mcap`.
    #[arg(long, value_name = "OUT.mcap")]
    pub log: Option<PathBuf>,
    /// Also draw the run's plots into this directory.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
    /// Give up after this much robot time, s.
    #[arg(long, value_name = "S", default_value_t = 600.0)]
    pub max_duration_s: f64,
    /// With `--robot udp://…`: the outage threshold. No valid sensors for more than this many
    /// control periods, or the robot's ids skipping more, is a lost link: hold and stop. Shorter
    /// gaps (a lost, late or reordered datagram, a short stall) are degraded cycles, counted and
    /// ridden through. 20 = 100 ms on HRP-4.
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub watchdog_cycles: u32,
    /// With `--robot udp://…`: the robot's name in the datagrams (default: the description's
    /// `name`, else the URDF's robot name).
    #[arg(long, value_name = "NAME")]
    pub robot_name: Option<String>,
    /// With `--robot udp://…`: speed of the initial move from the measured posture to the
    /// plan's first posture, rad/s (of the joint that moves most).
    #[arg(long, value_name = "RAD_PER_S", default_value_t = 0.1)]
    pub start_speed_radps: f64,
    #[command(flatten)]
    pub preflight: super::preflight::PreflightArgs,
    /// Leave the robot's 3D channels (`/3d/…`, `/tf`, `/scene`) out of the log.
    /// Controller settings (JSON object, every field optional) replacing the defaults derived
    /// from the robot model (docs/controller.md).
    #[arg(long, value_name = "FILE")]
    pub settings: Option<PathBuf>,
    #[arg(long = "no-3d")]
    pub no_3d: bool,
}

/// Runs `executor run`.
pub fn run_command(args: &RunArgs) -> Result<Outcome, CliError> {
    // First: a Ctrl-C (or SIGTERM, SIGHUP) during the set-up must not kill the process before
    // the log exists.
    let stop = interrupt_flag();
    // Then the outputs named on the command line: a path that cannot be written fails now, not
    // after the planning and the run.
    if let Some(log) = &args.log {
        check_writable_creating_dirs(log)?;
    }
    if let Some(dir) = &args.plots {
        check_writable_dir(dir)?;
    }
    let default_log = |name: &str| {
        Path::new("target")
            .join("runs")
            .join(format!("{name}.mcap"))
    };
    let plan_path = if is_scenario(&args.plan) {
        match plan_scenario_file(&args.plan, args.log.as_deref(), &default_log)? {
            Some(path) => path,
            None => return Ok(Outcome::PlanFailed),
        }
    } else {
        args.plan.clone()
    };
    let plan = load_plan_file(&plan_path)?;
    let robot_dir = robot_directory(&plan_path, args.robot_model.as_ref(), &plan)?;
    let robot = load_robot(&description_file(&robot_dir)?, &LoadOptions::default())
        .map_err(|e| CliError::Other(format!("{}: {e}", robot_dir.display())))?;
    let settings = controller_settings(&robot, args.settings.as_deref())?;
    if !(args.max_duration_s.is_finite() && args.max_duration_s > 0.0) {
        return Err(CliError::Other(format!(
            "--max-duration-s {}: must be finite and > 0",
            args.max_duration_s
        )));
    }
    if !super::preflight::plan_may_run(&plan_path, &plan, &robot, &robot_dir, &args.preflight)? {
        return Ok(Outcome::PlanFailed);
    }
    let log_path = args
        .log
        .clone()
        .unwrap_or_else(|| default_log(&plan.plan.name));
    check_writable_creating_dirs(&log_path)?;
    let options = RunOptions::for_execution(args.max_duration_s);
    let summary = if args.robot == "sim" {
        if args.dry_run {
            return Err(CliError::Other(
                "--dry-run: only with --robot udp://… (the simulator has nothing to protect)"
                    .into(),
            ));
        }
        let mut sim_options = SimOptions::default();
        for spec in &args.friction {
            let (surface, mu) = parse_friction(spec)?;
            sim_options.friction_override.insert(surface, mu);
        }
        simulate(
            &plan,
            &plan_path,
            &robot,
            &robot_dir,
            &log_path,
            sim_options,
            (!args.no_3d).then_some(&robot),
            &settings,
            &options,
            stop,
        )?
    } else if args.robot.starts_with("udp://") {
        if !args.friction.is_empty() {
            return Err(CliError::Other(
                "--friction: only with the simulator".into(),
            ));
        }
        let controller = controller_for(&robot, &plan, &args.plan, &settings)?;
        let q0 = first_state_configuration(&robot, &plan)
            .map_err(|e| CliError::Other(format!("{}: {e}", args.plan.display())))?;
        // The log first: a failed handshake or a refused start is on record.
        let recorder = recorder(
            &log_path,
            &plan,
            &robot_dir,
            RunBackend::Robot {
                link: args.robot.clone(),
            },
            &controller,
        )?;
        let link_options = UdpRobotOptions {
            robot_name: args
                .robot_name
                .clone()
                .unwrap_or_else(|| robot.description.link_robot_name(&robot.model).to_string()),
            dry_run: args.dry_run,
            watchdog_cycles: args.watchdog_cycles,
            max_missed_sensors: u64::from(args.watchdog_cycles),
            ..Default::default()
        };
        match udp_start(args, &robot, &plan, &q0, link_options, stop) {
            Err(reason) => {
                errln!("executor: --robot {}: {reason}", args.robot);
                record_start_failure(recorder, &plan, &reason)?;
                RunSummary {
                    status: CycleStatus::Failed {
                        state: plan
                            .plan
                            .states
                            .first()
                            .map(|s| s.name.clone())
                            .unwrap_or_default(),
                        reason,
                    },
                    cycles: 0,
                    duration_s: 0.0,
                }
            }
            Ok(mut hrp4) => {
                let mut logger = with_scene(
                    CycleLogger::new(recorder, &plan),
                    &plan,
                    (!args.no_3d).then_some(&robot),
                )?;
                let mut controller = controller;
                let result = execute(
                    &mut hrp4,
                    &mut controller,
                    &mut logger,
                    |_| None,
                    &options,
                    stop,
                );
                errln!("executor: link: {}", hrp4.stats());
                finish(logger, result)?
            }
        }
    } else {
        return Err(CliError::Other(format!(
            "--robot {}: expected `sim` or `udp://HOST[:PORT]`",
            args.robot
        )));
    };

    // The summary and the plots come from the log read back, not from the controller.
    let file = read_log_warning(&log_path)?;
    let report = summarize(&file);
    outln!("{report}");
    outln!("log: {}", log_path.display());
    if let Some(dir) = &args.plots {
        let pngs = plot_log(&file, dir)?;
        outln!("plots: {} PNG files in {}", pngs.len(), dir.display());
    }
    Ok(match summary.status {
        CycleStatus::Completed if report.outcome.is_completed() => Outcome::Ok,
        _ => Outcome::PlanFailed,
    })
}

/// Whether `path` names a scenario file rather than a plan.
fn is_scenario(path: &Path) -> bool {
    path.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.ends_with(".scenario.json"))
}

/// Plans the scenario at `path` with the planner's search and writes the plan beside the log
/// (`<log stem>.plan.json`); `None` when the scenario has no plan (said on stdout, as
/// `planner plan` says it).
fn plan_scenario_file(
    path: &Path,
    log: Option<&Path>,
    default_log: &dyn Fn(&str) -> PathBuf,
) -> Result<Option<PathBuf>, CliError> {
    if let Some(log) = log {
        check_writable_creating_dirs(&log.with_extension("plan.json"))?;
    }
    let (scenario, outcome, stats) = search_scenario(path, 10)?;
    errln!(
        "executor: planned `{}`: {} stances expanded, {} balance checks in {:.2} s",
        scenario.file.name,
        stats.nodes_expanded,
        stats.stance_checks,
        stats.elapsed_s
    );
    let plan = match outcome {
        PlanOutcome::Planned(plan) => plan,
        PlanOutcome::NoPlan(n) => {
            outln!("NO PLAN for `{}`: {}", scenario.file.name, n.reason);
            return Ok(None);
        }
    };
    let log = log.map_or_else(|| default_log(&plan.name), Path::to_path_buf);
    let plan_path = log.with_extension("plan.json");
    check_writable_creating_dirs(&plan_path)?;
    let text = serde_json::to_string_pretty(&*plan)
        .map_err(|e| CliError::Other(format!("{}: {e}", plan_path.display())))?;
    write_output(&plan_path, text + "\n")?;
    outln!(
        "plan: {} states, written to {}",
        plan.states.len(),
        plan_path.display()
    );
    Ok(Some(plan_path))
}

/// The robot directory: `--robot-model`, else the plan's `robot`.
pub(super) fn robot_directory(
    plan_path: &Path,
    robot_model: Option<&PathBuf>,
    plan: &LoadedPlan,
) -> Result<PathBuf, CliError> {
    match (robot_model, &plan.plan.robot) {
        (Some(dir), _) => Ok(dir.clone()),
        (None, Some(dir)) => Ok(PathBuf::from(dir)),
        (None, None) => Err(CliError::Other(format!(
            "{}: robot: the plan names no robot directory; pass --robot-model DIR",
            plan_path.display()
        ))),
    }
}

/// The robot over its UDP link, up to the plan's start: the handshake, the start check of its
/// first sensors against the assumed joint order, and the slow move to the plan's first posture
/// `q0`. `Err` says why it did not get there.
fn udp_start(
    args: &RunArgs,
    robot: &LoadedRobot,
    plan: &LoadedPlan,
    q0: &DVector<f64>,
    options: UdpRobotOptions,
    stop: &AtomicBool,
) -> Result<UdpRobot, String> {
    let link = LinkModel::from_robot(robot);
    let mut hrp4 = UdpRobot::connect_to(&args.robot, link, options).map_err(|e| e.to_string())?;
    let contacts: Vec<ExpectedContact> = plan
        .plan
        .states
        .first()
        .map(|state| {
            state
                .contacts
                .iter()
                .map(|c| {
                    let [r, p, y] = c.rpy_world_rad;
                    ExpectedContact {
                        surface: c.name.clone(),
                        orientation_world: UnitQuaternion::from_euler_angles(r, p, y),
                    }
                })
                .collect()
        })
        .unwrap_or_default();
    let check = check_start(
        robot,
        q0,
        &contacts,
        hrp4.first_sensors(),
        &StartCheckSettings::default(),
    )
    .map_err(|e| e.to_string())?;
    errln!(
        "executor: start check passed: contact tilts within {:.1}° of the plan's, {:.3} rad from a \
         standing posture",
        check.surface_tilt_error_rad.to_degrees(),
        check.posture_distance_rad
    );
    let start_joints: Vec<f64> = robot.model.actuated_joints().map(|j| q0[j.idx_q]).collect();
    let motion = move_to_posture(&mut hrp4, &start_joints, args.start_speed_radps, stop)
        .map_err(|e| format!("moving to the start posture: {e}; link: {}", hrp4.stats()))?;
    errln!(
        "executor: moved to the plan's first posture ({:.3} rad in {:.1} s)",
        motion.largest_move_rad,
        motion.duration_s
    );
    Ok(hrp4)
}

/// Records in the log that the run failed before its first cycle (its first state failed at time
/// 0 with `reason`), and closes it.
fn record_start_failure(
    mut recorder: Recorder,
    plan: &LoadedPlan,
    reason: &str,
) -> Result<(), CliError> {
    if let Some(first) = plan.plan.states.first() {
        for event in [
            FsmEvent::Started,
            FsmEvent::Failed {
                reason: reason.to_string(),
            },
        ] {
            recorder.write_fsm(
                0.0,
                &FsmRecord {
                    state_index: 0,
                    state_name: first.name.clone(),
                    kind: first.kind,
                    event,
                },
            )?;
        }
    }
    recorder.finish()?;
    Ok(())
}

/// `SURFACE=MU` with μ in [0, [`MAX_FRICTION`]].
pub(super) fn parse_friction(spec: &str) -> Result<(String, f64), CliError> {
    let bad = |problem: &str| CliError::Other(format!("--friction {spec}: {problem}"));
    let (surface, mu) = spec
        .split_once('=')
        .ok_or_else(|| bad("expected SURFACE=MU"))?;
    let mu: f64 = mu.trim().parse().map_err(|_| bad("μ is not a number"))?;
    if planner::input_bounds::friction("", mu).is_err() {
        return Err(bad(&format!(
            "μ must be finite and ≥ 0, at most {MAX_FRICTION}"
        )));
    }
    Ok((surface.trim().to_string(), mu))
}
