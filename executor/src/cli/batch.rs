//! `executor batch PATH... [--jobs N] [--junit FILE] [--logs DIR]`: every scenario planned,
//! every plan validated and executed on the simulation, headless, several at a time; one line
//! per input (plan, validate, outcome, states done/total, reason, fall from ground truth), the
//! success rate, and a JUnit report.
//!
//! Each execution is exactly `executor run`'s on the simulator ([`super::simulate`]), and its
//! verdict comes from its log read back ([`executor::log::summarize`]), so a batch line says
//! what `executor run` on the same plan says.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use clap::Args;

use executor::control::RunOptions;
use executor::log::summary::PlanOutcome as RunOutcome;
use executor::log::{read_log, summarize};
use executor::sim::SimOptions;
use planner::plan::{check_plan, load_plan_file, validate_against};
use planner::robot::{description_file, load_robot, LoadOptions};
use planner::scenario::Expectation;
use planner::search::PlanOutcome;

use super::simulate::{controller_settings, search_scenario, simulate};
use super::{interrupt_flag, CliError, Outcome};

/// Arguments of `executor batch`.
#[derive(Debug, Args)]
pub struct BatchArgs {
    /// Scenario files (`*.scenario.json`: planned, validated, executed), plan files
    /// (`*.plan.json`: validated, executed), or directories holding them (not recursive).
    #[arg(required = true, value_name = "PATH")]
    pub paths: Vec<PathBuf>,
    /// How many runs at a time (default: the machine's cores).
    #[arg(short = 'j', long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Also write a JUnit XML report here (one testcase per input).
    #[arg(long, value_name = "FILE")]
    pub junit: Option<PathBuf>,
    /// Where the run logs (`NAME.mcap`) and the plans of planned scenarios
    /// (`NAME.plan.json`) go.
    #[arg(long, value_name = "DIR", default_value = "target/batch")]
    pub logs: PathBuf,
    /// Give up a run after this much simulated time, s.
    #[arg(long, value_name = "S", default_value_t = 600.0)]
    pub max_duration_s: f64,
    /// Controller settings for every run (as `executor run --settings`).
    #[arg(long, value_name = "FILE")]
    pub settings: Option<PathBuf>,
}

/// What happened to one input at each stage; `None`: the stage was not reached.
#[derive(Clone, Debug, Default)]
struct Report {
    input: PathBuf,
    name: String,
    expect: Expectation,
    /// `Ok(states)` planned or given; `Err(reason)` no plan; a bad input is `error`.
    plan: Option<Result<usize, String>>,
    /// `Ok(())` valid; `Err("state, check: detail")`.
    validate: Option<Result<(), String>>,
    run: Option<RunVerdict>,
    /// Bad input or a failure outside the plan (unreadable file, simulator error).
    error: Option<String>,
}

#[derive(Clone, Debug)]
struct RunVerdict {
    outcome: RunOutcome,
    states_done: usize,
    states_total: usize,
    /// From the simulator's ground truth.
    fell: Option<bool>,
    log: PathBuf,
}

impl Report {
    /// Whether the input did what its author expects: a feasible scenario (or a plan) planned,
    /// validated and executed to completion without a fall; an infeasible one found no plan.
    fn passed(&self) -> bool {
        if self.error.is_some() {
            return false;
        }
        match self.expect {
            Expectation::Infeasible => matches!(self.plan, Some(Err(_))),
            Expectation::Feasible => {
                matches!(self.validate, Some(Ok(())))
                    && self
                        .run
                        .as_ref()
                        .is_some_and(|r| r.outcome.is_completed() && r.fell != Some(true))
            }
        }
    }

    fn line(&self, name_width: usize) -> String {
        let plan = match &self.plan {
            None => "-".to_owned(),
            Some(Ok(n)) => format!("{n} states"),
            Some(Err(_)) => "NO PLAN".to_owned(),
        };
        let validate = match &self.validate {
            None => "-",
            Some(Ok(())) => "valid",
            Some(Err(_)) => "INVALID",
        };
        let (outcome, states, fall) = match &self.run {
            None => ("-".to_owned(), "-".to_owned(), "-"),
            Some(r) => (
                outcome_word(&r.outcome).to_owned(),
                format!("{}/{}", r.states_done, r.states_total),
                match r.fell {
                    None => "unknown",
                    Some(true) => "FELL",
                    Some(false) => "no",
                },
            ),
        };
        let reason = self.reason().unwrap_or_default();
        let verdict = if self.passed() { "pass" } else { "FAIL" };
        format!(
            "{verdict:<4}  {:<name_width$}  {plan:<10} {validate:<8} {outcome:<12} {states:>7}  fall: {fall:<7}  {reason}",
            self.name
        )
    }

    /// Why the input did not pass (or, for an infeasible scenario, why it has no plan).
    fn reason(&self) -> Option<String> {
        if let Some(e) = &self.error {
            return Some(e.clone());
        }
        if let Some(Err(r)) = &self.plan {
            return Some(r.clone());
        }
        if let Some(Err(r)) = &self.validate {
            return Some(r.clone());
        }
        self.run.as_ref().and_then(|r| match &r.outcome {
            RunOutcome::Completed => None,
            RunOutcome::Fell { time_s, reason } => Some(format!("fell at {time_s:.2} s: {reason}")),
            RunOutcome::SafetyStop { state, reason } | RunOutcome::Failed { state, reason } => {
                Some(format!("{state}: {reason}"))
            }
            RunOutcome::Unfinished { .. } => Some("the log ends before the plan".to_owned()),
        })
    }
}

fn outcome_word(o: &RunOutcome) -> &'static str {
    match o {
        RunOutcome::Completed => "COMPLETED",
        RunOutcome::Fell { .. } => "FELL",
        RunOutcome::SafetyStop { .. } => "SAFETY STOP",
        RunOutcome::Failed { .. } => "FAILED",
        RunOutcome::Unfinished { .. } => "UNFINISHED",
    }
}

/// Runs `executor batch`.
pub fn run(args: &BatchArgs) -> Result<Outcome, CliError> {
    let stop = interrupt_flag();
    if !(args.max_duration_s.is_finite() && args.max_duration_s > 0.0) {
        return Err(CliError::Other(format!(
            "--max-duration-s {}: must be finite and > 0",
            args.max_duration_s
        )));
    }
    let inputs = collect_inputs(&args.paths)?;
    std::fs::create_dir_all(&args.logs)
        .map_err(|e| CliError::Other(format!("--logs {}: {e}", args.logs.display())))?;
    if let Some(junit) = &args.junit {
        check_writable(junit)?;
    }
    let jobs = args
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, inputs.len().max(1));
    let name_width = inputs
        .iter()
        .map(|p| input_name(p).len())
        .max()
        .unwrap_or(0);
    let next = AtomicUsize::new(0);
    let reports: Mutex<Vec<Option<Report>>> = Mutex::new(vec![None; inputs.len()]);
    std::thread::scope(|scope| {
        for _ in 0..jobs {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(input) = inputs.get(i) else { break };
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let report = run_one(input, args, stop);
                planner::outln!("{}", report.line(name_width));
                if let Ok(mut all) = reports.lock() {
                    all[i] = Some(report);
                }
            });
        }
    });
    let reports: Vec<Report> = reports
        .into_inner()
        .map_err(|_| CliError::Other("a batch worker panicked".into()))?
        .into_iter()
        .flatten()
        .collect();
    let passed = reports.iter().filter(|r| r.passed()).count();
    planner::outln!("{}", totals(&reports, inputs.len()));
    if let Some(junit) = &args.junit {
        std::fs::write(junit, junit_report(&reports))
            .map_err(|e| CliError::Other(format!("cannot write {}: {e}", junit.display())))?;
        planner::outln!("JUnit report: {}", junit.display());
    }
    Ok(if reports.len() == inputs.len() && passed == inputs.len() {
        Outcome::Ok
    } else {
        Outcome::PlanFailed
    })
}

/// The closing lines: passes, and the completion rate of the feasible inputs.
fn totals(reports: &[Report], inputs: usize) -> String {
    let passed = reports.iter().filter(|r| r.passed()).count();
    let feasible: Vec<&Report> = reports
        .iter()
        .filter(|r| r.expect == Expectation::Feasible)
        .collect();
    let completed = feasible.iter().filter(|r| r.passed()).count();
    let fell = reports
        .iter()
        .filter(|r| r.run.as_ref().is_some_and(|v| v.fell == Some(true)))
        .count();
    let mut s = format!(
        "batch: {passed} of {inputs} passed; {completed} of {} feasible inputs executed to \
         completion ({:.0} %), {fell} fell",
        feasible.len(),
        if feasible.is_empty() {
            100.0
        } else {
            100.0 * completed as f64 / feasible.len() as f64
        }
    );
    if reports.len() < inputs {
        let _ = write!(s, "; {} not run (interrupted)", inputs - reports.len());
    }
    s
}

/// The inputs named by `paths`: files as given, directories' `*.scenario.json` and
/// `*.plan.json` files in name order.
fn collect_inputs(paths: &[PathBuf]) -> Result<Vec<PathBuf>, CliError> {
    let mut inputs = Vec::new();
    for p in paths {
        if p.is_dir() {
            let entries = std::fs::read_dir(p)
                .map_err(|e| CliError::Other(format!("cannot read {}: {e}", p.display())))?;
            let mut found: Vec<PathBuf> = entries
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| is_scenario(f) || is_plan(f))
                .collect();
            found.sort();
            inputs.extend(found);
        } else if is_scenario(p) || is_plan(p) {
            inputs.push(p.clone());
        } else {
            return Err(CliError::Other(format!(
                "{}: expected a *.scenario.json or *.plan.json file, or a directory",
                p.display()
            )));
        }
    }
    if inputs.is_empty() {
        return Err(CliError::Other(
            "no *.scenario.json or *.plan.json file among the paths".into(),
        ));
    }
    Ok(inputs)
}

fn is_scenario(path: &Path) -> bool {
    path.to_str().is_some_and(|n| n.ends_with(".scenario.json"))
}

fn is_plan(path: &Path) -> bool {
    path.to_str().is_some_and(|n| n.ends_with(".plan.json"))
}

/// A file's name without its `.scenario.json` / `.plan.json` ending.
fn input_name(path: &Path) -> String {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    name.trim_end_matches(".scenario.json")
        .trim_end_matches(".plan.json")
        .to_owned()
}

/// Fails now, before any work, when `path` cannot be written.
fn check_writable(path: &Path) -> Result<(), CliError> {
    std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map(drop)
        .map_err(|e| CliError::Other(format!("cannot write {}: {e}", path.display())))
}

/// Plans (a scenario), validates and executes one input; never fails: whatever went wrong is
/// in the report.
fn run_one(input: &Path, args: &BatchArgs, stop: &AtomicBool) -> Report {
    let mut report = Report {
        input: input.to_owned(),
        name: input_name(input),
        ..Report::default()
    };
    if let Err(e) = stages(input, args, stop, &mut report) {
        report.error = Some(e.to_string());
    }
    report
}

fn stages(
    input: &Path,
    args: &BatchArgs,
    stop: &AtomicBool,
    report: &mut Report,
) -> Result<(), CliError> {
    let plan_path = if is_scenario(input) {
        let Some(path) = plan_scenario_into(input, &args.logs, report)? else {
            return Ok(());
        };
        path
    } else {
        input.to_owned()
    };
    let plan = load_plan_file(&plan_path)?;
    report.plan.get_or_insert(Ok(plan.plan.states.len()));
    let robot_dir = plan.plan.robot.as_ref().map(PathBuf::from).ok_or_else(|| {
        CliError::Other(format!(
            "{}: robot: the plan names no robot directory",
            plan_path.display()
        ))
    })?;
    let robot = load_robot(&description_file(&robot_dir)?, &LoadOptions::default())
        .map_err(|e| CliError::Other(format!("{}: {e}", robot_dir.display())))?;
    let origin = robot_dir.display().to_string();
    let validation = validate_against(&plan, Some((&robot, &origin)))?;
    report.validate = Some(match validation.first_failure() {
        None => Ok(()),
        Some((state, check)) => Err(format!(
            "{}, {}: {}",
            state.name,
            check.check.as_str(),
            check.failure.clone().unwrap_or_default()
        )),
    });
    if !validation.is_feasible() {
        return Ok(());
    }
    let log_path = args.logs.join(format!("{}.mcap", report.name));
    let settings = controller_settings(&robot, args.settings.as_deref())?;
    let options = RunOptions::for_execution(args.max_duration_s);
    simulate(
        &plan,
        &plan_path,
        &robot,
        &robot_dir,
        &log_path,
        SimOptions::default(),
        None,
        &settings,
        &options,
        stop,
    )?;
    let summary = summarize(&read_log(&log_path)?);
    report.run = Some(RunVerdict {
        states_done: summary
            .states
            .iter()
            .filter(|s| s.result == executor::log::summary::StateResult::Done)
            .count(),
        states_total: plan.plan.states.len(),
        fell: summary.fall.fell,
        outcome: summary.outcome,
        log: log_path,
    });
    Ok(())
}

/// Plans the scenario at `path` as `planner plan` does and writes the plan into `dir`; `None`
/// (with the reason in `report.plan`) when the search finds none.
fn plan_scenario_into(
    path: &Path,
    dir: &Path,
    report: &mut Report,
) -> Result<Option<PathBuf>, CliError> {
    let (scenario, outcome, _) = search_scenario(path, 0)?;
    report.expect = scenario.file.expect;
    let plan = match outcome {
        PlanOutcome::Planned(plan) => plan,
        PlanOutcome::NoPlan(n) => {
            report.plan = Some(Err(n.reason));
            return Ok(None);
        }
    };
    let plan_path = dir.join(format!("{}.plan.json", report.name));
    let loaded = check_plan((*plan).clone()).map_err(|source| planner::Error::Invalid {
        file: plan_path.clone(),
        source,
    })?;
    let text = serde_json::to_string_pretty(&loaded.plan)
        .map_err(|e| CliError::Other(format!("{}: {e}", plan_path.display())))?;
    std::fs::write(&plan_path, text + "\n")
        .map_err(|e| CliError::Other(format!("cannot write {}: {e}", plan_path.display())))?;
    Ok(Some(plan_path))
}

/// JUnit XML: one testsuite, one testcase per input, a failure carrying the line's reason.
fn junit_report(reports: &[Report]) -> String {
    let failures = reports.iter().filter(|r| !r.passed()).count();
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    let _ = writeln!(
        x,
        "<testsuites tests=\"{}\" failures=\"{failures}\">\n  <testsuite name=\"executor batch\" tests=\"{}\" failures=\"{failures}\">",
        reports.len(),
        reports.len()
    );
    for r in reports {
        let _ = write!(
            x,
            "    <testcase classname=\"{}\" name=\"{}\"",
            xml_escape(&r.input.display().to_string()),
            xml_escape(&r.name)
        );
        if r.passed() {
            x.push_str("/>\n");
        } else {
            let log = r
                .run
                .as_ref()
                .map(|v| format!("\nlog: {}", v.log.display()))
                .unwrap_or_default();
            let _ = writeln!(
                x,
                ">\n      <failure message=\"{}\">{}{}</failure>\n    </testcase>",
                xml_escape(&r.reason().unwrap_or_else(|| "did not pass".into())),
                xml_escape(&r.line(0)),
                xml_escape(&log)
            );
        }
    }
    x.push_str("  </testsuite>\n</testsuites>\n");
    x
}

fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => {}
            c => out.push(c),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn completed(fell: Option<bool>) -> RunVerdict {
        RunVerdict {
            outcome: RunOutcome::Completed,
            states_done: 3,
            states_total: 3,
            fell,
            log: PathBuf::from("x.mcap"),
        }
    }

    #[test]
    fn a_pass_needs_every_stage_and_no_fall() {
        let mut r = Report {
            name: "step".into(),
            plan: Some(Ok(3)),
            validate: Some(Ok(())),
            run: Some(completed(Some(false))),
            ..Report::default()
        };
        assert!(r.passed());
        r.run = Some(completed(Some(true)));
        assert!(!r.passed(), "a completed run that fell is a failure");
        r.run = Some(completed(Some(false)));
        r.validate = Some(Err("s, balance: r < margin".into()));
        assert!(!r.passed());
        // An infeasible scenario passes exactly when it has no plan.
        let mut inf = Report {
            expect: Expectation::Infeasible,
            plan: Some(Err("blocked by friction".into())),
            ..Report::default()
        };
        assert!(inf.passed());
        inf.plan = Some(Ok(4));
        assert!(!inf.passed());
    }

    #[test]
    fn the_junit_report_escapes_and_counts_failures() {
        let ok = Report {
            name: "a".into(),
            plan: Some(Ok(1)),
            validate: Some(Ok(())),
            run: Some(completed(Some(false))),
            ..Report::default()
        };
        let bad = Report {
            name: "b<&>".into(),
            error: Some("x \"y\"".into()),
            ..Report::default()
        };
        let x = junit_report(&[ok, bad]);
        assert!(x.contains("tests=\"2\" failures=\"1\""), "{x}");
        assert!(x.contains("name=\"b&lt;&amp;&gt;\""), "{x}");
        assert!(x.contains("message=\"x &quot;y&quot;\""), "{x}");
        assert_eq!(x.matches("<testcase").count(), 2);
    }
}
