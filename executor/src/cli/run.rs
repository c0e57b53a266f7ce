//! `executor run PLAN [--log OUT.mcap] [--plots DIR]`: argument parsing and the entry point
//! the integration wires to the controller and the simulator.

use std::path::PathBuf;

use clap::Args;

use super::{CliError, Outcome};

/// Arguments of `executor run`.
#[derive(Debug, Args)]
pub struct RunArgs {
    /// The plan to execute (`multicontact.plan/1`, schema in plans/plan.schema.json).
    #[arg(value_name = "PLAN")]
    pub plan: PathBuf,
    /// Write the run log (MCAP; open it in Foxglove, or with `executor summary` / `plot`).
    #[arg(long, value_name = "OUT.mcap")]
    pub log: Option<PathBuf>,
    /// Also draw the run's plots into this directory.
    #[arg(long, value_name = "DIR")]
    pub plots: Option<PathBuf>,
}

/// Runs `executor run`. Checks the plan file (bad input names the file, line, column and field),
/// then, until the controller and the simulator are wired here, reports that it cannot run it.
///
/// The wiring replaces the part after the plan check: build the simulator and the controller,
/// create an [`executor::log::Recorder`] on `args.log`, run the cycles writing records, `finish`
/// the recorder, print [`executor::log::summarize`] of the log read back, draw
/// [`executor::log::plot::plot_log`] into `args.plots`, and return `Outcome::Ok` when the
/// summary's outcome is completed, `Outcome::PlanFailed` otherwise.
pub fn run_command(args: &RunArgs) -> Result<Outcome, CliError> {
    let _plan = planner_plan(&args.plan)?;
    Err(CliError::Other(format!(
        "{}: executor run is not wired yet (the controller and simulator are not connected to the command line); \
         `executor summary` and `executor plot` read existing logs",
        args.plan.display()
    )))
}

fn planner_plan(path: &std::path::Path) -> Result<planner::plan::LoadedPlan, CliError> {
    Ok(planner::plan::load_plan_file(path)?)
}
