//! Tamper tests (issue 15): the committed paper plan with one declared value changed is
//! rejected by the check that owns that value, a check that passed before the change; the
//! committed plans pass; analytic cases for the equilibrium's torque bounds.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use serde_json::{json, Value};

use super::*;
use crate::robot::{description_file, load_robot, LoadOptions, LoadedRobot};

const PAPER: &str = "plans/paper-experiment.plan.json";
const ROBOT_DIR: &str = "environments/robots/hrp4";

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn committed(path: &str) -> Value {
    serde_json::from_str(&std::fs::read_to_string(workspace().join(path)).unwrap()).unwrap()
}

fn robot() -> &'static LoadedRobot {
    static ROBOT: OnceLock<LoadedRobot> = OnceLock::new();
    ROBOT.get_or_init(|| {
        let file = description_file(&workspace().join(ROBOT_DIR)).unwrap();
        load_robot(&file, &LoadOptions::default()).unwrap()
    })
}

fn load(v: &Value) -> Result<LoadedPlan, crate::Error> {
    parse_plan_json(&v.to_string(), Path::new("tampered.plan.json"))
}

fn report_with(v: &Value, sources: &Sources) -> PlanReport {
    validate_plan_with(&load(v).unwrap(), sources, None)
}

/// The paper plan validated against the planner's limits and the HRP-4 model (no IK: the CLI
/// tests run it).
fn report(v: &Value) -> PlanReport {
    report_with(v, &Sources::with_robot(robot(), ROBOT_DIR))
}

fn outcome(r: &PlanReport, state: &str, check: Check) -> CheckOutcome {
    let s = r.states.iter().find(|s| s.name == state).unwrap();
    s.checks.iter().find(|c| c.check == check).unwrap().clone()
}

/// Asserts that `check` of `state` passes on the committed paper plan and fails once `tamper`
/// has changed it; returns the failure.
fn rejected(tamper: impl FnOnce(&mut Value), state: &str, check: Check) -> String {
    let mut v = committed(PAPER);
    let before = outcome(&report(&v), state, check);
    assert_eq!(before.failure, None, "untampered {state} {check:?}");
    tamper(&mut v);
    let after = outcome(&report(&v), state, check);
    after.failure.unwrap_or_else(|| {
        panic!(
            "{state} {check:?} passed the tampered plan: {}",
            after.detail
        )
    })
}

fn states(v: &mut Value) -> &mut Vec<Value> {
    v["states"].as_array_mut().unwrap()
}

fn state<'a>(v: &'a mut Value, name: &str) -> &'a mut Value {
    states(v).iter_mut().find(|s| s["name"] == name).unwrap()
}

fn contact<'a>(state: &'a mut Value, name: &str) -> &'a mut Value {
    state["contacts"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|c| c["name"] == name)
        .unwrap()
}

/// Every contact named `name`, in every state.
fn each_contact(v: &mut Value, name: &str, mut f: impl FnMut(&mut Value)) {
    for s in states(v) {
        for c in s["contacts"].as_array_mut().unwrap() {
            if c["name"] == name {
                f(c);
            }
        }
    }
}

#[test]
fn a_contact_friction_above_its_surface_is_rejected() {
    for mu in [2.0, 0.6] {
        let m = rejected(
            |v| {
                each_contact(v, "LeftFoot", |c| {
                    if c["surface"] == "slope" {
                        c["friction"] = json!(mu);
                    }
                })
            },
            "02_step_up_left_foot_to_slope",
            Check::SurfaceFriction,
        );
        assert!(
            m.contains(&format!("μ = {mu} exceeds")) && m.contains("`slope` (μ = 0.25)"),
            "{m}"
        );
    }
}

#[test]
fn a_mass_that_is_not_the_robots_is_rejected() {
    let m = rejected(|v| v["mass_kg"] = json!(45.0), "00_start", Check::RobotMass);
    assert!(
        m.contains("mass_kg = 45 kg") && m.contains("39.000000 kg"),
        "{m}"
    );
}

#[test]
fn raised_limits_do_not_hide_a_jump() {
    let name = "03_right_hand_to_board_right_hand_to_board";
    let jump = |v: &mut Value| {
        let t = &mut state(v, name)["trajectories"][0];
        let z = t["waypoints"][20]["position_world_m"][2].as_f64().unwrap();
        t["waypoints"][20]["position_world_m"][2] = json!(z + 0.05);
        for field in ["max_velocity_mps", "max_acceleration_mps2", "max_jerk_mps3"] {
            let x = t["limits"][field].as_f64().unwrap();
            t["limits"][field] = json!(x * 1000.0);
        }
    };
    let m = rejected(jump, name, Check::Trajectory);
    assert!(
        m.contains("velocity") && m.contains("exceeds its limit 0.3 m/s"),
        "{m}"
    );
    let m = rejected(jump, name, Check::DeclaredLimits);
    assert!(m.contains("exceeds the planner's swing limit 0.3"), "{m}");
    // The jump was hidden: judged by the declared limits alone, the waypoints pass.
    let mut v = committed(PAPER);
    jump(&mut v);
    let declared = state(&mut v, name)["trajectories"][0]["limits"].clone();
    let declared: MotionLimits = serde_json::from_value(declared).unwrap();
    let trusting = Sources {
        limits: PlannerLimits {
            swing: declared,
            ..PlannerLimits::default()
        },
        robot: None,
    };
    let o = outcome(&report_with(&v, &trusting), name, Check::Trajectory);
    assert_eq!(o.failure, None, "{}", o.detail);
}

#[test]
fn halved_force_targets_do_not_carry_the_weight() {
    for name in ["00_start", "09_shuffle_back_load_left_foot"] {
        let m = rejected(
            |v| {
                for c in state(v, name)["contacts"].as_array_mut().unwrap() {
                    let f: Vec<f64> =
                        serde_json::from_value(c["force_target_local_n"].clone()).unwrap();
                    c["force_target_local_n"] = json!([f[0] / 2.0, f[1] / 2.0, f[2] / 2.0]);
                }
            },
            name,
            Check::Equilibrium,
        );
        assert!(m.contains("do not carry the weight"), "{m}");
    }
    // Half the weight is missing at the start: Σ f + m g = −m g / 2.
    let mut v = committed(PAPER);
    for c in state(&mut v, "00_start")["contacts"]
        .as_array_mut()
        .unwrap()
    {
        c["force_target_local_n"][2] = json!(191.229675 / 2.0);
    }
    let m = outcome(&report(&v), "00_start", Check::Equilibrium)
        .failure
        .unwrap();
    let half_weight = 39.0 * crate::stance::STANDARD_GRAVITY_MPS2 / 2.0;
    assert!(m.contains(&format!("{:.3}] N", -half_weight)), "{m}");
}

#[test]
fn a_sliding_force_reversed_or_zeroed_breaks_the_sliding_law() {
    let cases = [
        (
            "07_co_wiping_slide_right_hand_and_left_hand",
            "RightHandPad",
        ),
        ("11_shuffle_back_slide_left_foot", "LeftFoot"),
    ];
    for (name, hand) in cases {
        for scale in [-1.0, 0.0] {
            let m = rejected(
                |v| {
                    let c = contact(state(v, name), hand);
                    let f: Vec<f64> =
                        serde_json::from_value(c["force_target_local_n"].clone()).unwrap();
                    c["force_target_local_n"] = json!([f[0] * scale, f[1] * scale, f[2]]);
                },
                name,
                Check::SlidingLaw,
            );
            assert!(m.contains(hand) && m.contains("is not −μ f_n v/|v|"), "{m}");
        }
    }
}

#[test]
fn a_swing_pushed_into_the_floor_is_rejected() {
    let name = "22_step_down_left_foot_to_floor";
    let m = rejected(
        |v| {
            let w = state(v, name)["trajectories"][0]["waypoints"]
                .as_array_mut()
                .unwrap();
            let n = w.len();
            for p in &mut w[1..n - 1] {
                let z = p["position_world_m"][2].as_f64().unwrap();
                p["position_world_m"][2] = json!(z - 0.10);
            }
        },
        name,
        Check::SwingClearance,
    );
    // 10 cm down, the foot's first waypoints (lifted 2 cm off the slope) are in the slope's block.
    assert!(
        m.contains("LeftFoot") && m.contains("m into obstacle `slope`"),
        "{m}"
    );
}

#[test]
fn a_ramp_faster_than_the_planners_rate_is_rejected() {
    let name = "09_shuffle_back_load_left_foot";
    let m = rejected(
        |v| contact(state(v, name), "LeftFoot")["normal_force"]["ramp_duration_s"] = json!(0.1),
        name,
        Check::ForceRate,
    );
    // The rate reported is the ramp's own: (from − to) / 0.1 s, from the numbers it names.
    let number = |after: &str, before: &str| -> f64 {
        let start = m.find(after).unwrap() + after.len();
        let end = start + m[start..].find(before).unwrap();
        m[start..end].trim().parse().unwrap()
    };
    let (from, to) = (number("the ramp", "N →"), number("N →", "N in"));
    let rate = number("0.1 s is", "N/s");
    assert!(
        ((from - to) / 0.1 - rate).abs() < 0.1 && m.contains("= 60 N/s"),
        "{m}"
    );
}

#[test]
fn a_patch_larger_than_the_robots_surface_is_rejected() {
    let m = rejected(
        |v| {
            each_contact(v, "RightFoot", |c| {
                c["half_extents_m"] = json!([0.15, 0.08])
            })
        },
        "00_start",
        Check::PatchSize,
    );
    assert!(
        m.contains("along x 0.15 m exceeds the robot surface's 0.12 m"),
        "{m}"
    );
}

#[test]
fn absurd_durations_and_margins_are_bad_input_naming_the_field() {
    let mut v = committed(PAPER);
    states(&mut v)[0]["duration_s"] = json!(1e308);
    let m = load(&v).unwrap_err().to_string();
    assert!(
        m.contains("states[0].duration_s") && m.contains("out of range"),
        "{m}"
    );
    for margin in [-1.0, 1.0] {
        let mut v = committed(PAPER);
        v["margin"] = json!(margin);
        let m = load(&v).unwrap_err().to_string();
        assert!(m.contains("margin") && m.contains("out of range"), "{m}");
    }
    let mut v = committed(PAPER);
    contact(&mut states(&mut v)[9], "LeftFoot")["normal_force"]["ramp_duration_s"] = json!(1e9);
    let m = load(&v).unwrap_err().to_string();
    assert!(
        m.contains("states[9].contacts[1].normal_force.ramp_duration_s"),
        "{m}"
    );
}

/// The CoM of the paper plan's start moved by `offset_m` (world), its forces kept.
fn start_with_com_offset(offset_m: [f64; 3]) -> Option<String> {
    let mut v = committed(PAPER);
    let s = state(&mut v, "00_start");
    let com: Vec<f64> = serde_json::from_value(s["com_target_world_m"].clone()).unwrap();
    s["com_target_world_m"] = json!([
        com[0] + offset_m[0],
        com[1] + offset_m[1],
        com[2] + offset_m[2]
    ]);
    outcome(&report(&v), "00_start", Check::Equilibrium).failure
}

#[test]
fn the_stored_forces_balance_a_com_only_within_the_soles() {
    // Two feet 0.24 m × 0.13 m at x = 0, y = ±0.09, each carrying half the weight: the forces
    // fixed, a CoM moved by d needs each sole's centre of pressure moved by d, which it can only
    // within its half-extents (X = 0.12 m forward, Y = 0.065 m sideways; the yaw rows allow
    // more): the analytic thresholds of the torque QP.
    for (axis, half) in [(0, 0.12), (1, 0.065)] {
        for (factor, passes) in [(0.95, true), (1.05, false)] {
            let mut offset = [0.0; 3];
            offset[axis] = factor * half;
            let failure = start_with_com_offset(offset);
            assert_eq!(
                failure.is_none(),
                passes,
                "axis {axis} × {factor}: {failure:?}"
            );
            if let Some(m) = failure {
                assert!(m.contains("no admissible contact torques"), "{m}");
            }
        }
    }
}

/// The failing (state, check, message) of a report.
fn failures(r: &PlanReport) -> Vec<(String, Check, String)> {
    r.states
        .iter()
        .flat_map(|s| {
            s.checks.iter().filter_map(|c| {
                c.failure
                    .as_ref()
                    .map(|f| (s.name.clone(), c.check, f.clone()))
            })
        })
        .collect()
}

#[test]
fn the_committed_plans_pass_every_check() {
    for path in [
        PAPER,
        "plans/narrow-corridor.plan.json",
        "plans/steep-slope.plan.json",
    ] {
        let f = failures(&report(&committed(path)));
        assert!(f.is_empty(), "{path}: {f:#?}");
    }
}

/// The paper plan cut after its first hand swing, and that state's name: the path checks
/// below need only the states up to it.
fn paper_up_to_hand_swing() -> (Value, String) {
    let mut v = committed(PAPER);
    let k = v["states"]
        .as_array()
        .unwrap()
        .iter()
        .position(|s| {
            s["kind"] == "add_contact"
                && s["trajectories"][0]["contact"]
                    .as_str()
                    .is_some_and(|c| c.contains("Hand"))
        })
        .expect("the paper plan swings a hand");
    states(&mut v).truncate(k + 1);
    let name = v["states"][k]["name"].as_str().unwrap().to_owned();
    (v, name)
}

/// The report of `v` with the whole-body IK (reachability, joint limits, torque, path).
fn report_ik(v: &Value) -> PlanReport {
    let plan = load(v).unwrap();
    let mut ik = IkReachability::new(robot(), &plan).unwrap();
    validate_plan_with(
        &plan,
        &Sources::with_robot(robot(), ROBOT_DIR),
        Some(&mut ik),
    )
}

/// Moves the middle waypoint of `state`'s swing by `offset_world_m`; returns its contact and
/// the times of that waypoint and the one before.
fn move_mid_waypoint(v: &mut Value, name: &str, offset_world_m: [f64; 3]) -> (String, f64, f64) {
    let t = &mut state(v, name)["trajectories"][0];
    let contact = t["contact"].as_str().unwrap().to_owned();
    let w = t["waypoints"].as_array_mut().unwrap();
    let mid = w.len() / 2;
    let before = w[mid - 1]["time_s"].as_f64().unwrap();
    for (k, d) in offset_world_m.iter().enumerate() {
        let x = w[mid]["position_world_m"][k].as_f64().unwrap();
        w[mid]["position_world_m"][k] = json!(x + d);
    }
    (contact, before, w[mid]["time_s"].as_f64().unwrap())
}

/// The time `t = … s` a path failure names.
fn named_time_s(failure: &str) -> f64 {
    let at = failure.find("at t = ").expect("a sample time") + "at t = ".len();
    let end = at + failure[at..].find(' ').unwrap();
    failure[at..end].parse().unwrap()
}

/// Asserts that the path check of the paper's first hand swing passes as committed and fails
/// once its middle waypoint is moved by `offset_world_m`, naming the contact and a sample time
/// between the moved waypoint and the one before (the samples next to it); returns the failure.
fn path_rejected(offset_world_m: [f64; 3]) -> String {
    let (mut v, name) = paper_up_to_hand_swing();
    let before = outcome(&report_ik(&v), &name, Check::Path);
    assert_eq!(before.failure, None, "untampered: {}", before.detail);
    assert!(before.detail.contains("midpoints"), "{}", before.detail);
    let (contact, t_before, t_moved) = move_mid_waypoint(&mut v, &name, offset_world_m);
    let report = report_ik(&v);
    let failure = outcome(&report, &name, Check::Path)
        .failure
        .expect("the moved waypoint passed the path check");
    assert!(failure.starts_with(&contact), "{failure}");
    let t = named_time_s(&failure);
    assert!(
        t >= t_before - 1e-3 && t <= t_moved + 1e-3,
        "{t} outside [{t_before}, {t_moved}]: {failure}"
    );
    // The end pose was not touched: only the path fails.
    let end = outcome(&report, &name, Check::Reachability);
    assert_eq!(end.failure, None);
    failure
}

#[test]
fn a_swing_waypoint_moved_out_of_reach_fails_the_path_check() {
    // 0.8 m to the side of the robot: farther than HRP-4's arm (about 0.5 m, shoulder to palm)
    // plus what the legs can lean.
    let failure = path_rejected([0.0, 0.8, 0.0]);
    assert!(failure.contains("unreachable"), "{failure}");
}

#[test]
fn a_swing_waypoint_moved_into_the_wall_fails_the_path_check() {
    // The paper's wall stands at x = 0.45 m (its face 0.4 m): 0.3 m forward puts the middle of
    // the left hand's swing inside it.
    let (mut v, name) = paper_up_to_hand_swing();
    let x = {
        let t = &state(&mut v, &name)["trajectories"][0]["waypoints"];
        let w = t.as_array().unwrap();
        w[w.len() / 2]["position_world_m"][0].as_f64().unwrap()
    };
    let wall = committed(PAPER)["obstacles"]
        .as_array()
        .unwrap()
        .iter()
        .find(|o| o["name"] == "wall")
        .unwrap()
        .clone();
    let face_x =
        wall["position_world_m"][0].as_f64().unwrap() - wall["half_extents_m"][0].as_f64().unwrap();
    let offset = face_x + 0.05 - x;
    assert!(offset > 0.0, "the swing's middle is behind the wall's face");
    path_rejected([offset, 0.0, 0.0]);
}

#[test]
fn a_margin_the_posture_cannot_keep_fails_the_joint_limit_check_naming_the_joint() {
    // At 0.3 rad the margin closes HRP-4's narrower ranges (an ankle roll's, a hip roll's) to
    // their middle: the IK's first pass cannot reach the stance, the second uses the margin,
    // and the check must name a joint the posture puts within 0.3 rad of its URDF limit.
    let (mut v, name) = paper_up_to_hand_swing();
    let committed = load(&v).unwrap();
    let state = committed
        .plan
        .states
        .iter()
        .find(|s| s.name == name)
        .unwrap();
    let mut ik = IkReachability::new(robot(), &committed).unwrap();
    let untouched = ik
        .check(&committed, state)
        .and_then(|_| ik.joint_limits(&committed, state));
    assert!(untouched.is_ok(), "{untouched:?}");
    let margin = 0.3;
    v["joint_limit_margin_rad"] = json!(margin);
    let plan = load(&v).unwrap();
    let state = plan.plan.states.iter().find(|s| s.name == name).unwrap();
    let mut ik = IkReachability::new(robot(), &plan).unwrap();
    let reached = ik.check(&plan, state);
    assert!(reached.is_ok(), "{reached:?}");
    let failure = ik.joint_limits(&plan, state).unwrap_err();
    let q = ik.configuration(state).unwrap().q;
    let joint = robot()
        .model
        .bodies()
        .iter()
        .map(|b| &b.joint)
        .find(|j| j.nq == 1 && failure.starts_with(&format!("{} at", j.name)))
        .unwrap_or_else(|| panic!("the failure names no joint: {failure}"));
    let x = q[joint.idx_q];
    let (to_lower, to_upper) = (x - joint.limits.lower, joint.limits.upper - x);
    let (limit, to_limit) = if to_lower <= to_upper {
        (joint.limits.lower, to_lower)
    } else {
        (joint.limits.upper, to_upper)
    };
    assert!(to_limit < margin && to_limit >= -1e-9, "{failure}: {x}");
    assert!(
        failure.contains(&format!("{x:.4}")) && failure.contains(&format!("{limit:.4}")),
        "{failure}"
    );
}

#[test]
fn the_joint_limit_check_names_a_joint_set_inside_its_margin() {
    let model = &robot().model;
    // Every joint at the middle of its range.
    let mut q = robot().description.half_sitting(model);
    for j in model
        .bodies()
        .iter()
        .map(|b| &b.joint)
        .filter(|j| j.nq == 1)
    {
        if j.limits.lower.is_finite() && j.limits.upper.is_finite() {
            q[j.idx_q] = 0.5 * (j.limits.lower + j.limits.upper);
        }
    }
    let margin = 0.03;
    assert!(super::joint_margin::check_joint_margins(model, &q, margin).is_ok());
    let knee = model
        .bodies()
        .iter()
        .map(|b| &b.joint)
        .find(|j| j.name.contains("KNEE"))
        .unwrap();
    q[knee.idx_q] = knee.limits.lower + 0.01;
    let failure = super::joint_margin::check_joint_margins(model, &q, margin).unwrap_err();
    assert!(
        failure.starts_with(&format!("{} at", knee.name)) && failure.contains("lower limit"),
        "{failure}"
    );
    q[knee.idx_q] = knee.limits.lower + 0.04;
    assert!(super::joint_margin::check_joint_margins(model, &q, margin).is_ok());
}
