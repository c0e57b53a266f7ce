//! `planner`: balance one stance, pose the robot for it, validate plans (later: plan).
//!
//! Exit codes: 0 feasible, 1 infeasible (or a margin r ≤ 0), 2 bad input, 3 solver failure.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(code) => code.into(),
        Err(e) => {
            eprintln!("planner: error: {e}");
            cli::Outcome::BadInput.into()
        }
    }
}
