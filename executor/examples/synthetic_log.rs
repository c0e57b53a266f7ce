//! Writes the synthetic run log of `executor::log::synthetic` (closed-form signals, no
//! simulator), to try `executor summary` and `executor plot`:
//!
//! ```sh
//! cargo run -p executor --example synthetic_log -- target/synthetic.mcap [completed|safety-stop|fall]
//! cargo run -p executor -- summary target/synthetic.mcap
//! cargo run -p executor -- plot target/synthetic.mcap -o target/synthetic-plots
//! ```

use std::path::PathBuf;
use std::process::ExitCode;

use executor::log::synthetic::{write_synthetic_log, SyntheticEnding};

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let Some(path) = args.next().map(PathBuf::from) else {
        eprintln!("usage: synthetic_log OUT.mcap [completed|safety-stop|fall]");
        return ExitCode::from(2);
    };
    let ending = match args.next().as_deref() {
        None | Some("completed") => SyntheticEnding::Completed,
        Some("safety-stop") => SyntheticEnding::SafetyStop,
        Some("fall") => SyntheticEnding::Fall,
        Some(other) => {
            eprintln!("synthetic_log: unknown ending {other:?} (completed, safety-stop, fall)");
            return ExitCode::from(2);
        }
    };
    match write_synthetic_log(&path, ending) {
        Ok(()) => {
            println!("{}", path.display());
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("synthetic_log: {e}");
            ExitCode::from(2)
        }
    }
}
