//! `planner validate` end to end: the example plan passes (with IK reachability), tampered
//! copies fail each for its reason and name the state and check, a malformed plan exits 2
//! naming the field, and the JUnit report has one testcase per state × check.

use std::path::{Path, PathBuf};

use scenario_tests::{planner, stderr, stdout, workspace_root};

const EXAMPLE: &str = "planner/src/plan/testdata/example.plan.json";
/// Checks per state (`planner::plan::Check::ALL`).
const CHECKS: usize = 18;

/// A scratch directory of this test under the target directory.
fn scratch(name: &str) -> PathBuf {
    scenario_tests::scratch_dir("validate-cli-tests", name)
}

fn example() -> serde_json::Value {
    let text = std::fs::read_to_string(workspace_root().join(EXAMPLE)).unwrap();
    serde_json::from_str(&text).unwrap()
}

fn write_plan(dir: &Path, name: &str, plan: &serde_json::Value) -> String {
    let path = dir.join(format!("{name}.plan.json"));
    std::fs::write(&path, serde_json::to_string_pretty(plan).unwrap()).unwrap();
    path.display().to_string()
}

fn states(plan: &mut serde_json::Value) -> &mut Vec<serde_json::Value> {
    plan["states"].as_array_mut().unwrap()
}

fn index(plan: &serde_json::Value, state: &str) -> usize {
    plan["states"]
        .as_array()
        .unwrap()
        .iter()
        .position(|s| s["name"] == state)
        .unwrap()
}

/// Runs validate on one tampered copy and returns the verdict line, asserting exit code 1.
fn infeasible(name: &str, plan: &serde_json::Value) -> String {
    let dir = scratch(name);
    let path = write_plan(&dir, name, plan);
    let out = planner(&["validate", &path]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    stdout(&out)
        .lines()
        .find(|l| l.starts_with("INFEASIBLE"))
        .unwrap_or_default()
        .to_owned()
}

#[test]
fn the_example_plan_validates() {
    let out = planner(&["validate", EXAMPLE]);
    let text = stdout(&out);
    assert_eq!(out.status.code(), Some(0), "{text}{}", stderr(&out));
    assert!(
        text.contains("FEASIBLE: 8 states × 18 checks passed"),
        "{text}"
    );
    assert!(
        text.contains("wipe_circle") && text.contains("slide"),
        "{text}"
    );
}

#[test]
fn a_contact_moved_off_its_surface_fails() {
    let mut plan = example();
    for s in states(&mut plan) {
        s["contacts"][1]["position_world_m"][1] = serde_json::json!(1.2);
    }
    let v = infeasible("off-surface", &plan);
    assert!(
        v.contains("`stand` (1 of 8, hold), check on_surface")
            && v.contains("LeftFoot is off surface `floor`")
            && v.contains("outside the surface"),
        "{v}"
    );
}

#[test]
fn a_normal_force_target_beyond_friction_fails() {
    let mut plan = example();
    let i = index(&plan, "wipe_circle");
    // The sliding pad's normal force target lowered to 5 N: its 15 N of friction is beyond μ f_n.
    states(&mut plan)[i]["contacts"][2]["force_target_local_n"][2] = serde_json::json!(5.0);
    let v = infeasible("friction", &plan);
    assert!(
        v.contains("`wipe_circle`")
            && v.contains("check friction")
            && v.contains("μ f_n = 1 × 5.000"),
        "{v}"
    );
}

#[test]
fn a_com_moved_out_of_balance_fails() {
    let mut plan = example();
    let i = index(&plan, "press_right_hand");
    states(&mut plan)[i]["com_target_world_m"] = serde_json::json!([0.0, 0.4, 0.78]);
    // The stored forces do not balance at that CoM (check `equilibrium`, reported first), and
    // the balance re-solved there fails.
    let v = infeasible("com", &plan);
    assert!(
        v.contains("`press_right_hand` (3 of 8, force_ramp), check equilibrium"),
        "{v}"
    );
    let path = write_plan(&scratch("com"), "com", &plan);
    let text = stdout(&planner(&["validate", &path]));
    let balance = text
        .lines()
        .find(|l| l.contains("FAIL balance:"))
        .unwrap_or_default();
    assert!(
        balance.contains("< margin 0.001") && balance.contains("[0.0000, 0.4000, 0.7800]"),
        "{text}"
    );
}

#[test]
fn a_removed_state_makes_contacts_jump() {
    let mut plan = example();
    let i = index(&plan, "right_hand_to_fixed");
    states(&mut plan).remove(i);
    let v = infeasible("removed-state", &plan);
    assert!(
        v.contains("`unload_right_hand`")
            && v.contains("check continuity")
            && v.contains("RightHandPad switches from Sliding to Fixed in a `force_ramp` state"),
        "{v}"
    );
}

#[test]
fn a_hand_beyond_reach_fails_reachability() {
    let mut plan = example();
    plan["surfaces"][1]["position_world_m"][0] = serde_json::json!(1.3);
    for s in states(&mut plan) {
        for c in s["contacts"].as_array_mut().unwrap() {
            if c["name"] == "RightHandPad" {
                let x = c["position_world_m"][0].as_f64().unwrap();
                c["position_world_m"][0] = serde_json::json!(x + 1.0);
            }
        }
        let trajectories = s.get_mut("trajectories").and_then(|t| t.as_array_mut());
        for t in trajectories.into_iter().flatten() {
            for w in t["waypoints"].as_array_mut().unwrap() {
                let x = w["position_world_m"][0].as_f64().unwrap();
                w["position_world_m"][0] = serde_json::json!(x + 1.0);
            }
        }
    }
    let v = infeasible("reach", &plan);
    assert!(
        v.contains("`right_hand_to_board`")
            && v.contains("check reachability")
            && v.contains("RightHandPad"),
        "{v}"
    );
}

#[test]
fn a_malformed_plan_exits_2_naming_the_field() {
    let dir = scratch("malformed");
    let mut plan = example();
    states(&mut plan)[3]["duration_s"] = serde_json::json!("long");
    let path = write_plan(&dir, "malformed", &plan);
    let out = planner(&["validate", EXAMPLE, &path]);
    assert_eq!(out.status.code(), Some(2), "{}", stdout(&out));
    let e = stderr(&out);
    assert!(
        e.contains("malformed.plan.json:")
            && e.contains("states[3].duration_s")
            && e.contains("invalid type"),
        "{e}"
    );
    let mut plan = example();
    states(&mut plan)[2]["contacts"][0]["half_extents_m"] = serde_json::json!([0.12, -0.1]);
    let path = write_plan(&dir, "negative", &plan);
    let out = planner(&["validate", &path]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("states[2].contacts[0].half_extents_m[1]"),
        "{}",
        stderr(&out)
    );
    let out = planner(&["validate", "no/such.plan.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no/such.plan.json: cannot read"));
}

/// Counts `<tag` openings (followed by a space or `>`) and checks every element is closed.
fn count_tag(xml: &str, tag: &str) -> usize {
    let open = format!("<{tag}");
    xml.match_indices(&open)
        .filter(|(i, _)| matches!(xml[i + open.len()..].chars().next(), Some(' ') | Some('>')))
        .count()
}

#[test]
fn the_junit_report_has_a_testcase_per_state_and_check() {
    let dir = scratch("junit");
    let mut bad = example();
    let i = index(&bad, "press_right_hand");
    states(&mut bad)[i]["com_target_world_m"] = serde_json::json!([0.0, 0.4, 0.78]);
    let bad = write_plan(&dir, "bad-com", &bad);
    let report = dir.join("report.xml");
    let out = planner(&[
        "validate",
        EXAMPLE,
        &bad,
        "--format",
        "junit",
        "-o",
        report.to_str().unwrap(),
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stderr(&out));
    let xml = std::fs::read_to_string(&report).unwrap();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<testsuites "));
    assert_eq!(count_tag(&xml, "testsuites"), 1);
    assert_eq!(count_tag(&xml, "testsuite"), 2);
    assert_eq!(count_tag(&xml, "testcase"), 2 * 8 * CHECKS);
    // The moved CoM breaks the stored forces' equilibrium and the balance, the IK cannot
    // reach it either, and so the joint-limit and torque checks have no posture.
    assert_eq!(count_tag(&xml, "failure"), 5, "{xml}");
    for check in ["joint_limits", "torque"] {
        assert!(
            xml.contains(&format!(
                "type=\"{check}\">no posture to check: unreachable"
            )),
            "{xml}"
        );
    }
    assert!(xml.contains("type=\"equilibrium\">"), "{xml}");
    assert!(xml.contains("type=\"reachability\">unreachable: "), "{xml}");
    // Every opened element is closed (self-closing tags are not used).
    for tag in [
        "testsuites",
        "testsuite",
        "testcase",
        "failure",
        "system-out",
    ] {
        assert_eq!(
            count_tag(&xml, tag),
            xml.matches(&format!("</{tag}>")).count(),
            "{tag}"
        );
    }
    assert!(xml.contains(&format!("tests=\"{}\" failures=\"5\"", 2 * 8 * CHECKS)));
    assert!(
        xml.contains("name=\"balance\">\n      <failure message=\"t = 0.000 s: Chebyshev radius")
    );
    assert!(
        !xml.contains("& ") && !xml.contains(" < "),
        "unescaped text"
    );
    assert!(stdout(&out).contains("INFEASIBLE: first failing state `press_right_hand`"));
}
