//! End-to-end tests of `executor summary`, `executor plot` and the `executor run` placeholder,
//! on the synthetic run log of `executor::log::synthetic` (closed-form signals).

use std::f64::consts::SQRT_2;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use executor::log::synthetic::{self, write_synthetic_log, SyntheticEnding};
use scenario_tests::{binary, scratch_dir, stderr, stdout, workspace_root};

fn executor(args: &[&str]) -> Output {
    Command::new(binary("executor"))
        .current_dir(workspace_root())
        .args(args)
        .output()
        .expect("run executor")
}

fn synthetic_log(name: &str, ending: SyntheticEnding) -> (PathBuf, String) {
    let dir = scratch_dir("executor_cli", name);
    let path = dir.join("run.mcap");
    write_synthetic_log(&path, ending).expect("write the synthetic log");
    let s = path.to_str().expect("UTF-8 path").to_owned();
    (path, s)
}

#[test]
fn summary_table_of_a_completed_run() {
    let (_, log) = synthetic_log("summary-table", SyntheticEnding::Completed);
    let o = executor(&["summary", &log]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(&o));
    assert!(out.starts_with("plan synthetic: COMPLETED"), "{out}");
    // 10 + sin against 10 N over whole periods: RMS 1/√2 = 0.707 N; 15 + 0.5 cos: 0.354 N.
    let row = |state: &str, contact: &str| {
        out.lines()
            .find(|l| l.split_whitespace().take(2).eq([state, contact]))
            .unwrap_or_else(|| panic!("no {state} {contact} row in\n{out}"))
            .to_owned()
    };
    assert!(row("wipe", "RightHandPad").contains(" 0.707 "), "{out}");
    assert!(row("wipe", "LeftHandBlock").contains(" 0.354 "), "{out}");
    assert!(out.contains("minimum Chebyshev radius: 0.03000"), "{out}");
    assert!(out.contains("median 0.140 ms, max 0.190 ms"), "{out}");
}

#[test]
fn summary_json_matches_the_closed_forms() {
    let (_, log) = synthetic_log("summary-json", SyntheticEnding::Completed);
    let o = executor(&["summary", &log, "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON summary");
    assert_eq!(v["outcome"]["outcome"], "completed");
    let force = v["normal_force"]
        .as_array()
        .unwrap()
        .iter()
        .find(|f| f["state"] == "wipe" && f["contact"] == "RightHandPad")
        .expect("wipe / RightHandPad");
    let rms = force["rms_error_n"].as_f64().unwrap();
    assert!(
        (rms - synthetic::RIGHT_FORCE_AMPLITUDE_N / SQRT_2).abs() < 1e-9,
        "{rms}"
    );
    let traj = &v["trajectory"][0];
    assert!(
        (traj["rms_error_m"].as_f64().unwrap() - synthetic::CIRCLE_RADIAL_ERROR_M).abs() < 1e-12
    );
    assert_eq!(v["fall"]["fell"], false);
    assert_eq!(v["states"].as_array().unwrap().len(), 4);
}

#[test]
fn a_safety_stop_or_a_fall_exits_1() {
    let (_, log) = synthetic_log("summary-stop", SyntheticEnding::SafetyStop);
    let o = executor(&["summary", &log]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stdout(&o)
        .starts_with("plan synthetic: SAFETY STOP in wipe: measured normal force left its bounds"));
    let (_, log) = synthetic_log("summary-fall", SyntheticEnding::Fall);
    let o = executor(&["summary", &log]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stdout(&o).starts_with("plan synthetic: FELL at 8.000 s"),
        "{}",
        stdout(&o)
    );
}

fn png_size(path: &Path) -> (u32, u32, usize) {
    let bytes = std::fs::read(path).expect("read PNG");
    assert!(
        bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is not a PNG",
        path.display()
    );
    assert_eq!(&bytes[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([bytes[i], bytes[i + 1], bytes[i + 2], bytes[i + 3]]);
    (be(16), be(20), bytes.len())
}

#[test]
fn plot_writes_every_figure_as_a_png() {
    let (path, log) = synthetic_log("plot", SyntheticEnding::Completed);
    let dir = path.parent().unwrap().join("plots");
    let o = executor(&["plot", &log, "-o", dir.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let listed: Vec<PathBuf> = stdout(&o).lines().map(PathBuf::from).collect();
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names.len(), listed.len());
    for expected in [
        "chebyshev_radius.png",
        "com.png",
        "friction_RightHandPad.png",
        "normal_force_RightHandPad.png",
        "normal_force_LeftFoot.png",
        "trajectory_RightHandPad.png",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "{expected} missing from {names:?}"
        );
    }
    for p in &listed {
        let (w, h, bytes) = png_size(p);
        assert_eq!(w, 1400, "{}", p.display());
        assert!((400..=1600).contains(&h), "{}: height {h}", p.display());
        assert!(
            (10_000..5_000_000).contains(&bytes),
            "{}: {bytes} bytes",
            p.display()
        );
    }
}

#[test]
fn bad_logs_exit_2_naming_the_file_and_the_problem() {
    let (path, log) = synthetic_log("bad", SyntheticEnding::Completed);
    let o = executor(&["summary", "Cargo.toml"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("Cargo.toml: not an MCAP file"),
        "{}",
        stderr(&o)
    );

    // Cut before its run metadata, a log has nothing to recover.
    let bytes = std::fs::read(&path).unwrap();
    let cut = path.with_file_name("cut.mcap");
    std::fs::write(&cut, &bytes[..30]).unwrap();
    let o = executor(&[
        "plot",
        cut.to_str().unwrap(),
        "-o",
        "target/executor_cli/never",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cut.mcap: truncated or corrupt MCAP file"),
        "{}",
        stderr(&o)
    );

    let o = executor(&["summary", "no/such/run.mcap"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("no/such/run.mcap: cannot read"),
        "{}",
        stderr(&o)
    );

    // The output directory is a file.
    let o = executor(&["plot", &log, "-o", &log]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains(&format!("cannot write {log}: ")),
        "{}",
        stderr(&o)
    );
}

#[test]
fn run_refuses_bad_options_naming_them() {
    let plan = "planner/src/plan/testdata/example.plan.json";
    for (args, needle) in [
        (
            vec!["--robot", "tcp://robot:1"],
            "--robot tcp://robot:1: expected",
        ),
        (
            vec!["--friction", "board"],
            "--friction board: expected SURFACE=MU",
        ),
        (
            vec!["--friction", "board=-0.2"],
            "--friction board=-0.2: μ must be finite and ≥ 0",
        ),
        (
            vec!["--friction", "board=nan"],
            "--friction board=nan: μ must be finite",
        ),
        (
            vec!["--max-duration-s", "0"],
            "--max-duration-s 0: must be finite and > 0",
        ),
        (vec!["--dry-run"], "--dry-run: only with --robot udp://"),
        (vec!["--robot-model", "environments"], "environments"),
    ] {
        let mut all = vec!["run", plan];
        all.extend(args.iter().copied());
        let o = executor(&all);
        assert_eq!(o.status.code(), Some(2), "{all:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(needle), "{all:?}: {}", stderr(&o));
    }
    let o = executor(&["run", "no/such.plan.json"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("no/such.plan.json"), "{}", stderr(&o));

    // A settings file: every problem names the file and the field (the defaults derived from
    // the robot model stand for the fields it does not give).
    let dir = scratch_dir("executor_cli", "run-bad-settings");
    for (name, text, needle) in [
        (
            "unknown.json",
            r#"{"com_gian_per_s": 3}"#,
            "unknown field `com_gian_per_s`",
        ),
        (
            "type.json",
            r#"{"com_gain_per_s": "fast"}"#,
            "com_gain_per_s",
        ),
        (
            "range.json",
            r#"{"com_gain_per_s": -1}"#,
            "com_gain_per_s: must be finite and > 0",
        ),
        (
            "trailing.json",
            r#"{"com_gain_per_s": 3} x"#,
            "trailing characters",
        ),
        ("array.json", "[]", "must be a JSON object of settings"),
    ] {
        let file = dir.join(name);
        std::fs::write(&file, text).unwrap();
        let o = executor(&["run", plan, "--settings", file.to_str().unwrap()]);
        assert_eq!(o.status.code(), Some(2), "{name}: {}", stderr(&o));
        assert!(
            stderr(&o).contains(name) && stderr(&o).contains(needle),
            "{name}: {}",
            stderr(&o)
        );
    }

    let dir = scratch_dir("executor_cli", "run-bad-plan");
    let plan = dir.join("bad.plan.json");
    std::fs::write(&plan, "{\"format\": 3}").unwrap();
    let o = executor(&["run", plan.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("bad.plan.json:1:12: format"),
        "{}",
        stderr(&o)
    );
}

/// Polls (every 20 ms, for at most `limit`: a hang guard, not a speed requirement) until
/// `done` holds.
fn wait_until(limit: std::time::Duration, mut done: impl FnMut() -> bool) -> bool {
    let start = std::time::Instant::now();
    while !done() {
        if start.elapsed() > limit {
            return false;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    true
}

#[test]
fn sigint_sigterm_and_sighup_stop_a_run_cleanly_with_a_readable_log() {
    // The example plan runs ~17 s of robot time. Each signal, sent once the run is logging, must
    // stop it after the current cycle, exit 1 (the plan did not complete), and leave a closed,
    // readable log whose running state is marked failed with the interruption. (SIGTERM and
    // SIGHUP used to kill the process and leave an unreadable log.)
    let limit = std::time::Duration::from_secs(600);
    for signal in ["INT", "TERM", "HUP"] {
        let dir = scratch_dir("executor_cli", &format!("signal-{signal}"));
        let log = dir.join("interrupted.mcap");
        let mut child = Command::new(binary("executor"))
            .current_dir(workspace_root())
            .args([
                "run",
                "planner/src/plan/testdata/example.plan.json",
                "--robot-model",
                "environments/robots/hrp4",
                "--log",
                log.to_str().unwrap(),
            ])
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .expect("executor starts");
        // The run is under way once its cycles have filled the log past 64 KiB (some 40 cycles).
        let size = || std::fs::metadata(&log).map_or(0, |m| m.len());
        let logging = wait_until(limit, || {
            size() >= 64 * 1024 || child.try_wait().unwrap().is_some()
        });
        assert!(
            logging && size() >= 64 * 1024,
            "SIG{signal}: the run never logged"
        );
        let sent = Command::new("kill")
            .args([&format!("-{signal}"), &child.id().to_string()])
            .status()
            .expect("kill runs");
        assert!(sent.success());
        let out = child.wait_with_output().expect("executor exits");
        assert_eq!(out.status.code(), Some(1), "SIG{signal}: {}", stderr(&out));
        let read = executor::log::read_log(&log).expect("the log reads back");
        assert_eq!(
            read.damage, None,
            "SIG{signal}: the log was closed properly"
        );
        let summary = executor(&["summary", log.to_str().unwrap()]);
        assert_eq!(summary.status.code(), Some(1), "{}", stderr(&summary));
        assert!(
            stderr(&summary).is_empty(),
            "no warning: {}",
            stderr(&summary)
        );
        assert!(
            stdout(&summary).contains("interrupted (Ctrl-C, SIGTERM or SIGHUP)"),
            "SIG{signal}: {}",
            stdout(&summary)
        );
    }
}

#[test]
fn a_truncated_log_is_summarized_up_to_the_damage_with_a_warning() {
    let (path, log) = synthetic_log("truncated", SyntheticEnding::Completed);
    let bytes = std::fs::read(&path).unwrap();
    let full = executor(&["summary", &log, "--json"]);
    assert_eq!(full.status.code(), Some(0), "{}", stderr(&full));
    // The last 8 bytes lost: every record is still there, the summary is the same.
    let cut = path.with_file_name("cut8.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() - 8]).unwrap();
    let o = executor(&["summary", cut.to_str().unwrap(), "--json"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o), stdout(&full));
    let err = stderr(&o);
    assert!(
        err.starts_with(&format!("executor: warning: {}: ", cut.display()))
            && err.contains("every record was read"),
        "{err}"
    );
    let plots = scratch_dir("executor_cli", "truncated-plots");
    let o = executor(&["plot", cut.to_str().unwrap(), "-o", plots.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning"), "{}", stderr(&o));
}

#[test]
fn run_refuses_a_plan_that_fails_validation_unless_forced() {
    // The example plan claiming a 45 kg robot (the HRP-4 model weighs 39 kg): `executor run`
    // validates it first and refuses it before anything moves, exit 1, naming the state and the
    // check; with --force it runs (here for 0.05 s of robot time, then gives up: exit 1).
    let dir = scratch_dir("executor_cli", "preflight");
    let text = std::fs::read_to_string(
        workspace_root().join("planner/src/plan/testdata/example.plan.json"),
    )
    .unwrap();
    let mut plan: serde_json::Value = serde_json::from_str(&text).unwrap();
    plan["mass_kg"] = serde_json::json!(45.0);
    let path = dir.join("heavy.plan.json");
    std::fs::write(&path, plan.to_string()).unwrap();
    let log = dir.join("forced.mcap");
    let args = [
        "run",
        path.to_str().unwrap(),
        "--robot-model",
        "environments/robots/hrp4",
        "--log",
        log.to_str().unwrap(),
        "--max-duration-s",
        "0.05",
    ];
    let o = executor(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("refused: fails validation")
            && e.contains("state `stand` (1 of 8), check robot_mass: mass_kg = 45 kg")
            && e.contains("--force"),
        "{e}"
    );
    assert!(!log.exists(), "a refused plan must not run");
    let o = executor(&[&args[..], &["--force"]].concat());
    let e = stderr(&o);
    assert!(
        e.contains("warning: --force: running a plan that fails validation"),
        "{e}"
    );
    assert!(log.exists(), "the forced run must start and log: {e}");
    let s = executor(&["summary", log.to_str().unwrap(), "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&s)).expect("JSON summary");
    assert_ne!(v["outcome"]["outcome"], "completed", "{v}");
}
