//! End-to-end tests of `executor run` on the rapier simulator: the hand-written example plan
//! (`planner/src/plan/testdata/example.plan.json`, HRP-4) and every committed plan in `plans/`
//! (paper experiment, steep slope, narrow corridor) executed by the whole-body admittance
//! controller, their logs read back by `executor summary --json`.
//!
//! The example runs simulate 15–18 s of physics (1 ms steps, 10 PGS sweeps) in about as much
//! wall time with the workspace's optimised dev profile; the paper plan 68 s, the corridor 35 s
//! and the steep slope 24 s: no `--release` needed.

use std::path::Path;
use std::process::{Command, Output};

use scenario_tests::{binary, scratch_dir, stderr, stdout, workspace_root};

const EXAMPLE: &str = "planner/src/plan/testdata/example.plan.json";
const ROBOT: &str = "environments/robots/hrp4";

fn executor(args: &[&str]) -> Output {
    Command::new(binary("executor"))
        .current_dir(workspace_root())
        .args(args)
        .output()
        .expect("run executor")
}

/// Runs the example plan with `extra` arguments, returns the run's output and its summary.
fn run_example(name: &str, extra: &[&str]) -> (Output, serde_json::Value) {
    run_plan(EXAMPLE, name, &[&["--robot-model", ROBOT], extra].concat())
}

/// Runs `plan` with `extra` arguments, returns the run's output and its summary.
fn run_plan(plan: &str, name: &str, extra: &[&str]) -> (Output, serde_json::Value) {
    let dir = scratch_dir("executor_run", name);
    let log = dir.join("run.mcap");
    let log = log.to_str().expect("UTF-8 path");
    let mut args = vec!["run", plan, "--log", log];
    args.extend_from_slice(extra);
    let o = executor(&args);
    assert!(
        Path::new(log).exists(),
        "no log: {}{}",
        stdout(&o),
        stderr(&o)
    );
    let s = executor(&["summary", log, "--json"]);
    // `summary` exits with the run's code: 0 completed, 1 failed or stopped.
    assert!(matches!(s.status.code(), Some(0 | 1)), "{}", stderr(&s));
    let v = serde_json::from_str(&stdout(&s)).expect("JSON summary");
    (o, v)
}

/// Asserts that a run completed: exit 0, outcome `completed`, every state done, no fall.
/// Returns the run's stdout for further messages.
fn assert_completed(o: &Output, v: &serde_json::Value) -> String {
    let out = stdout(o);
    assert_eq!(o.status.code(), Some(0), "{out}{}", stderr(o));
    assert_eq!(v["outcome"]["outcome"], "completed", "{out}");
    for s in v["states"].as_array().expect("states") {
        assert_eq!(s["result"], "done", "{s}\n{out}");
    }
    assert_eq!(v["fall"]["fell"], false, "{out}");
    out
}

/// Asserts issue 5's "the CoM stays within the Chebyshev margin": at every evaluated cycle the
/// measured CoM can be balanced by the cycle's contacts (radius ≥ 0 with the CoM held there).
fn assert_com_within_the_margin(v: &serde_json::Value, out: &str) {
    let m = &v["chebyshev"]["at_measured_com"];
    assert_eq!(m["outside_cycles"], 0, "{m}\n{out}");
    let cycles = m["cycles"].as_u64().expect("cycles");
    let skipped = m["not_evaluated_cycles"].as_u64().expect("not evaluated");
    assert!(cycles > 4 * skipped, "{m}\n{out}");
}

/// Asserts that the online Chebyshev QP was feasible in every cycle and the CoM within the
/// margin ([`assert_com_within_the_margin`]).
fn assert_balanced_every_cycle(v: &serde_json::Value, out: &str) {
    assert_eq!(v["chebyshev"]["not_feasible_cycles"], 0, "{out}");
    assert_com_within_the_margin(v, out);
}

fn force_rms_n(v: &serde_json::Value, state: &str, contact: &str) -> f64 {
    v["normal_force"]
        .as_array()
        .expect("normal_force")
        .iter()
        .find(|f| f["state"] == state && f["contact"] == contact)
        .and_then(|f| f["rms_error_n"].as_f64())
        .unwrap_or_else(|| panic!("no {state}/{contact} force row in {v}"))
}

#[test]
fn the_example_plan_completes_its_swing_press_and_wipe() {
    let (o, v) = run_example("nominal", &[]);
    // The swing starts 0.5 m from the plan's start (the arm's rest pose is behind the board's
    // plane): it must reach the board without catching its edge and land at 10 N; then the press
    // to 15 N, the wipe of a 5 cm circle, the release.
    let out = assert_completed(&o, &v);
    // The ramp to 15 N tracked by the normal admittance on the simulated F/T sensor.
    let rms = force_rms_n(&v, "press_right_hand", "RightHandPad");
    assert!(rms < 2.0, "press RMS {rms} N\n{out}");
    let rms = force_rms_n(&v, "wipe_circle", "RightHandPad");
    assert!(rms < 1.5, "wipe RMS {rms} N\n{out}");
    // The board's μ = 1 seen by the estimator while wiping (the safety trips 15 % below it).
    let friction = v["friction"].as_array().expect("friction");
    assert_eq!(friction.len(), 1, "{friction:?}");
    let e = friction[0]["relative_error"].as_f64().expect("error");
    assert!(e.abs() <= 0.10, "{friction:?}");
    assert!(v["fall"]["max_tilt_rad"].as_f64().unwrap() < 0.1, "{out}");
}

#[test]
fn a_board_more_slippery_than_planned_ends_in_a_safety_stop_not_a_fall() {
    // The plan assumes μ = 1 on the board; the simulator gets 0.3. The friction estimator must
    // see it while wiping and the controller stop and hold: exit code 1, no fall.
    let (o, v) = run_example("slippery", &["--friction", "board=0.3"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}{}", stderr(&o));
    assert_eq!(v["outcome"]["outcome"], "safety_stop", "{out}");
    let reason = v["outcome"]["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("friction at RightHandPad"), "{reason}");
    assert_eq!(v["outcome"]["state"], "wipe_circle", "{out}");
    assert_eq!(v["fall"]["fell"], false, "{out}");
}

#[test]
fn the_paper_plan_completes_within_the_acceptance_figures() {
    // Issue 5's acceptance on the paper's scenario: every state done, no fall; co-wiping normal
    // force RMS ≤ 1.5 N at 15 N / 10 N and circle RMS ≤ 1 cm; friction estimates within 10 %
    // of the simulated μ; the shuffle done; the online Chebyshev QP feasible every cycle.
    let (o, v) = run_plan("plans/paper-experiment.plan.json", "paper", &[]);
    let out = assert_completed(&o, &v);
    let wipe = "07_co_wiping_slide_right_hand_and_left_hand";
    for hand in ["LeftHandBlock", "RightHandPad"] {
        let rms = force_rms_n(&v, wipe, hand);
        assert!(rms <= 1.5, "{hand} co-wiping force RMS {rms} N\n{out}");
        let circle = v["trajectory"]
            .as_array()
            .expect("trajectory")
            .iter()
            .find(|t| t["state"] == wipe && t["contact"] == hand)
            .and_then(|t| t["rms_error_m"].as_f64())
            .expect("circle tracking row");
        assert!(circle <= 0.01, "{hand} circle RMS {circle} m\n{out}");
    }
    let friction = v["friction"].as_array().expect("friction");
    assert_eq!(friction.len(), 3, "{friction:?}");
    for f in friction {
        let e = f["relative_error"].as_f64().expect("error");
        assert!(e.abs() <= 0.10, "{f}");
    }
    assert_balanced_every_cycle(&v, &out);
}

#[test]
fn the_steep_slope_plan_completes_with_the_hand_on_the_rail() {
    // The committed steep-slope plan (left foot onto the ramp, right hand onto the rail, right
    // foot onto the ramp) runs to its end in simulation: every state done, no fall, the online
    // Chebyshev QP feasible every cycle, and the hand's measured normal force never past the
    // plan's 150 N bound by more than the executor's 20 N tolerance (which would stop it).
    let (o, v) = run_plan("plans/steep-slope.plan.json", "steep", &[]);
    let out = assert_completed(&o, &v);
    assert_eq!(v["states"].as_array().expect("states").len(), 6, "{out}");
    assert_balanced_every_cycle(&v, &out);
}

#[test]
fn the_corridor_plan_completes_by_sliding_both_feet_between_the_braced_hands() {
    // The committed corridor plan (both hands braced on the walls, each foot unloaded to 38 N and
    // slid 0.30 m along the floor between the ledges) runs to its end in simulation: every state
    // done, no fall, the online Chebyshev QP feasible every cycle, each slide within 1 cm of its
    // trajectory, and each foot's friction estimate within 10 % of the floor's simulated μ.
    let (o, v) = run_plan("plans/narrow-corridor.plan.json", "corridor", &[]);
    let out = assert_completed(&o, &v);
    assert_eq!(v["states"].as_array().expect("states").len(), 19, "{out}");
    assert_balanced_every_cycle(&v, &out);
    let slides: Vec<_> = v["trajectory"]
        .as_array()
        .expect("trajectory")
        .iter()
        .filter(|t| t["motion"] == "slide")
        .collect();
    for foot in ["RightFoot", "LeftFoot"] {
        assert!(slides.iter().any(|t| t["contact"] == foot), "{foot}: {out}");
    }
    for t in &slides {
        let rms = t["rms_error_m"].as_f64().expect("rms");
        assert!(rms <= 0.01, "{t}\n{out}");
    }
    // Every slipping run of each foot's estimator (a foot's slide can split into two runs where
    // its measured slip dips below 5 mm/s) ends within 10 % of the floor's μ.
    let friction = v["friction"].as_array().expect("friction");
    for foot in ["RightFoot", "LeftFoot"] {
        assert!(
            friction.iter().any(|f| f["contact"] == foot),
            "{foot}: {friction:?}"
        );
    }
    for f in friction {
        let e = f["relative_error"].as_f64().expect("error");
        assert!(e.abs() <= 0.10, "{f}");
    }
}

#[test]
fn a_floor_more_slippery_than_planned_stops_the_corridor_in_its_first_slide_not_a_fall() {
    // The corridor plan assumes μ = 0.5 on the floor; the simulator gets 0.3. The sliding foot's
    // friction estimate falls below 85 % of the plan's in the first slide: the controller stops
    // and holds there (exit 1), and the robot does not fall.
    let (o, v) = run_plan(
        "plans/narrow-corridor.plan.json",
        "corridor-slippery",
        &["--friction", "floor=0.3"],
    );
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(1), "{out}{}", stderr(&o));
    assert_eq!(v["outcome"]["outcome"], "safety_stop", "{out}");
    let reason = v["outcome"]["reason"].as_str().unwrap_or_default();
    assert!(reason.contains("friction at RightFoot"), "{reason}");
    assert_eq!(
        v["outcome"]["state"], "05_advance_slide_right_foot",
        "{out}"
    );
    assert_eq!(v["fall"]["fell"], false, "{out}");
}

#[test]
fn on_a_floor_10_percent_more_slippery_than_planned_the_feet_estimate_it_and_the_corridor_completes(
) {
    // The plan assumes μ = 0.5 on the floor; the simulator gets 0.45, above the 85 % safety
    // threshold. The sliding feet's estimates must find the simulator's μ, not the plan's (the
    // online Chebyshev QP runs on them), and the plan complete.
    let (o, v) = run_plan(
        "plans/narrow-corridor.plan.json",
        "corridor-045",
        &["--friction", "floor=0.45"],
    );
    let out = assert_completed(&o, &v);
    let friction = v["friction"].as_array().expect("friction");
    assert_eq!(friction.len(), 2, "{friction:?}");
    for f in friction {
        let estimate = f["estimate"].as_f64().expect("estimate");
        assert_eq!(f["truth"].as_f64(), Some(0.45), "{f}");
        assert!((estimate - 0.45).abs() <= 0.01, "{f}\n{out}");
    }
    assert_com_within_the_margin(&v, &out);
}
