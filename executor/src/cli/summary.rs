//! `executor summary LOG.mcap [--json]`: the end-of-run summary of a log, from its records.

use executor::log::{read_log, summarize};

use super::output::print_stdout;
use super::{CliError, Outcome, SummaryArgs};

pub fn run(args: &SummaryArgs) -> Result<Outcome, CliError> {
    let file = read_log(&args.log)?;
    let summary = summarize(&file);
    if args.json {
        let text = serde_json::to_string_pretty(&summary).map_err(|e| {
            CliError::Other(format!("{}: summary as JSON: {e}", args.log.display()))
        })?;
        print_stdout(&format!("{text}\n"))?;
    } else {
        print_stdout(&summary.to_string())?;
    }
    Ok(if summary.outcome.is_completed() {
        Outcome::Ok
    } else {
        Outcome::PlanFailed
    })
}
