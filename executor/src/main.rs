//! `executor`: run a plan (simulator by default), print a run log's summary, plot a run log.
//!
//! Exit codes: 0 ok (the plan completed), 1 the plan failed (fell, a state failed or timed
//! out, safety stop, unfinished), 2 bad input (the message names the file and the problem).

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let args = cli::Cli::parse();
    match cli::run(args) {
        Ok(outcome) => outcome.into(),
        Err(e) => {
            eprintln!("executor: error: {e}");
            cli::Outcome::BadInput.into()
        }
    }
}
