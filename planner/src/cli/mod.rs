//! Command-line interface of the planner: argument parsing and one module per command.

mod balance;
mod plan;
mod pose;
mod preview;
mod robot;
mod strip;
mod svg;
mod validate;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand, ValueEnum};

/// Multi-contact planning for humanoids with fixed and sliding contacts.
#[derive(Debug, Parser)]
#[command(name = "planner", version, about)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Solve the Chebyshev QP of one stance: CoM, contact wrenches and balance margin.
    ///
    /// Exit 0: feasible with r > 0; 1: infeasible or r ≤ 0; 2: bad input; 3: solver failure.
    Balance {
        /// Stance file (JSON; format in README.md).
        stance: PathBuf,
        /// Print the result as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// QP backend.
        #[arg(long, value_enum, default_value_t = SolverChoice::ActiveSet)]
        solver: SolverChoice,
    },
    /// Balance one stance, then find the robot's posture for it (whole-body IK).
    ///
    /// Exit 0: balanced and reached collision-free; 1: infeasible balance, unreachable target or
    /// collision; 2: bad input (stance, URDF or description); 3: solver failure.
    Pose {
        /// Stance file (JSON; format in README.md), with optional `obstacles`.
        stance: PathBuf,
        /// Directory holding the robot's `*.robot.json` (and the URDF it names).
        #[arg(long, default_value = pose::DEFAULT_ROBOT_DIR)]
        robot: PathBuf,
        /// Print the result as JSON instead of a table.
        #[arg(long)]
        json: bool,
        /// Write a drawing of the posture (front, side and top views) to this SVG file.
        #[arg(long, value_name = "OUT.svg")]
        svg: Option<PathBuf>,
    },
    /// Search a scenario's stances and write the timed FSM plan (checked by `validate` first).
    ///
    /// Exit 0: plan written; 1: no plan (the deepest stance and what blocked it); 2: bad input;
    /// 3: solver failure (or a plan that fails validation: a planner bug).
    Plan {
        /// Scenario file (`multicontact.scenario/1`, format in environments/scenarios/README.md).
        scenario: PathBuf,
        /// Where to write the plan (`multicontact.plan/1`).
        #[arg(short = 'o', long = "output", value_name = "PLAN")]
        output: PathBuf,
        /// No progress lines on stderr.
        #[arg(long)]
        quiet: bool,
    },
    /// Write a plan's 3D preview for Foxglove (MCAP: the robot at its IK postures, contacts by
    /// mode, planned forces, CoM and margin, paths, state names; log time = plan time) and/or
    /// an SVG strip of its key postures.
    ///
    /// Exit 0: written, every posture reached; 1: written, but some IK posture not reached (on
    /// stderr); 2: bad input (file, field, problem) or an output that cannot be written.
    Preview {
        /// Plan file (`multicontact.plan/1`).
        plan: PathBuf,
        /// Where to write the preview (MCAP; open it in Foxglove).
        #[arg(short = 'o', long = "output", value_name = "PREVIEW.mcap")]
        output: Option<PathBuf>,
        /// Also write an SVG strip of the postures at the end of each state.
        #[arg(long, value_name = "STRIP.svg")]
        svg: Option<PathBuf>,
        /// Robot directory (default: the plan's `robot`).
        #[arg(long)]
        robot: Option<PathBuf>,
        /// Frames per second of plan time (every state boundary is a frame too).
        #[arg(long, default_value_t = 20.0, value_parser = positive_f64)]
        rate: f64,
        /// Period of the IK keyframes along swings and slides, s (interpolated in between).
        #[arg(long, default_value_t = 0.25, value_parser = positive_f64)]
        ik_period: f64,
    },
    /// Re-check every state of plans against their sources of truth: balance margin, friction
    /// and sliding law, equilibrium of the stored forces, surfaces, continuity, trajectory and
    /// force-ramp limits, swing clearance, completion, and the robot's mass, patches,
    /// reachability and collision when the plan names a robot (docs/validate.md).
    ///
    /// Exit 0: every plan feasible; 1: some state infeasible; 2: bad input (file, field, problem).
    Validate {
        /// Plan files (`multicontact.plan/1`, schema in plans/plan.schema.json).
        #[arg(required = true)]
        plans: Vec<PathBuf>,
        /// Report format.
        #[arg(long, value_enum, default_value_t = validate::ReportFormat::Text)]
        format: validate::ReportFormat,
        /// Write the report to this file instead of standard output.
        #[arg(short = 'o', long = "output", value_name = "REPORT")]
        output: Option<PathBuf>,
    },
    /// Robot descriptions: `planner robot check DIR` (exit 0 ok, 1 problems found, 2 bad input).
    #[command(subcommand)]
    Robot(robot::RobotCommand),
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum SolverChoice {
    /// Our Goldfarb–Idnani dual active-set solver (fast, for the control loop and the search).
    ActiveSet,
    /// Clarabel's interior-point solver (robust, slower).
    Clarabel,
}

/// How a command ended, mapped to the process exit code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    Feasible = 0,
    Infeasible = 1,
    BadInput = 2,
    SolverFailure = 3,
}

impl From<Outcome> for ExitCode {
    fn from(o: Outcome) -> Self {
        ExitCode::from(o as u8)
    }
}

pub fn run(cli: Cli) -> Result<Outcome, planner::Error> {
    match cli.command {
        Command::Balance {
            stance,
            json,
            solver,
        } => balance::run(&stance, json, solver),
        Command::Pose {
            stance,
            robot,
            json,
            svg,
        } => pose::run(&stance, &robot, json, svg.as_deref()),
        Command::Plan {
            scenario,
            output,
            quiet,
        } => plan::run(&scenario, &output, quiet),
        Command::Robot(command) => robot::run(&command),
        Command::Validate {
            plans,
            format,
            output,
        } => validate::run(&plans, format, output.as_deref()),
        Command::Preview {
            plan,
            output,
            svg,
            robot,
            rate,
            ik_period,
        } => preview::run(&preview::PreviewArgs {
            plan: &plan,
            output: output.as_deref(),
            svg: svg.as_deref(),
            robot: robot.as_deref(),
            options: planner::preview::PreviewOptions {
                rate_hz: rate,
                ik_period_s: ik_period,
            },
        }),
    }
}

/// A finite number > 0 (clap refuses the argument otherwise, exit 2).
fn positive_f64(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("must be a finite number > 0, got {v}")),
        Err(e) => Err(e.to_string()),
    }
}
