//! `executor plot LOG.mcap -o DIR`: the log's PNG plots.

use executor::log::plot::plot_log;
use executor::log::read_log;

use super::output::print_stdout;
use super::{CliError, Outcome, PlotArgs};

pub fn run(args: &PlotArgs) -> Result<Outcome, CliError> {
    let file = read_log(&args.log)?;
    let mut listing = String::new();
    for path in plot_log(&file, &args.output)? {
        listing.push_str(&format!("{}\n", path.display()));
    }
    print_stdout(&listing)?;
    Ok(Outcome::Ok)
}
