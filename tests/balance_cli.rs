//! `planner balance` end to end: the shipped stances, both solvers, JSON output, exit codes and
//! the messages of bad stance files.

use std::path::PathBuf;

use scenario_tests::{planner, stderr, stdout};

#[test]
fn paper_stances_are_feasible_with_both_solvers() {
    for stance in ["paper-cowiping", "paper-four-fixed"] {
        let path = format!("environments/stances/{stance}.json");
        let mut radii = Vec::new();
        for solver in ["active-set", "clarabel"] {
            let out = planner(&["balance", &path, "--json", "--solver", solver]);
            assert_eq!(
                out.status.code(),
                Some(0),
                "{stance} {solver}: {}{}",
                stdout(&out),
                stderr(&out)
            );
            let v: serde_json::Value =
                serde_json::from_str(&stdout(&out)).expect("--json prints JSON");
            assert_eq!(v["status"], "feasible");
            assert_eq!(v["solver"], solver);
            let r = v["solution"]["radius"].as_f64().unwrap();
            assert!(r > 0.0);
            assert_eq!(v["solution"]["contacts"].as_array().unwrap().len(), 4);
            let rw = v["solution"]["whole_body_radius"].as_f64().unwrap();
            assert!((rw - 4.0 * r).abs() < 1e-12, "eq. 39: r_w = l r");
            radii.push(r);
        }
        assert!((radii[0] - radii[1]).abs() < 1e-6, "{stance}: {radii:?}");
    }
}

#[test]
fn the_table_shows_status_radius_and_every_contact() {
    let out = planner(&["balance", "environments/stances/paper-cowiping.json"]);
    assert_eq!(out.status.code(), Some(0));
    let text = stdout(&out);
    for needle in [
        "FEASIBLE",
        "radius",
        "CoM",
        "RightFoot",
        "LeftFoot",
        "RightHandPad",
        "LeftHandBlock",
        "sliding",
        "limited by",
    ] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
}

#[test]
fn an_infeasible_stance_exits_1_and_says_why() {
    let out = planner(&[
        "balance",
        "environments/stances/slope-30deg-low-friction.json",
    ]);
    assert_eq!(out.status.code(), Some(1), "{}", stdout(&out));
    let text = stdout(&out);
    assert!(
        text.contains("INFEASIBLE") && text.contains("blocked by") && text.contains("friction"),
        "{text}"
    );
}

fn bad_file(name: &str, edit: impl Fn(&str) -> String) -> PathBuf {
    let root = scenario_tests::workspace_root();
    let text =
        std::fs::read_to_string(root.join("environments/stances/paper-cowiping.json")).unwrap();
    let dir = std::env::temp_dir().join(format!("planner-balance-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{name}.json"));
    let edited = edit(&text);
    assert_ne!(edited, text, "{name}: the edit changed nothing");
    std::fs::write(&path, edited).unwrap();
    path
}

/// A named edit of the paper-cowiping file.
type Edit = Box<dyn Fn(&str) -> String>;

#[test]
fn bad_stance_files_exit_2_naming_file_field_and_problem() {
    let cases: Vec<(&str, Edit, &[&str])> = vec![
        (
            "missing-field",
            Box::new(|t: &str| t.replacen("\"friction\": 0.5,", "", 1)),
            &["contacts[0]", "missing field `friction`"],
        ),
        (
            "nan",
            Box::new(|t: &str| t.replacen("\"mass_kg\": 39.0", "\"mass_kg\": NaN", 1)),
            &["mass_kg"],
        ),
        (
            "negative-friction",
            Box::new(|t: &str| t.replacen("\"friction\": 0.5", "\"friction\": -0.5", 1)),
            &["contacts[0].friction", "≥ 0"],
        ),
        (
            "zero-extent",
            Box::new(|t: &str| t.replacen("0.065", "0.0", 1)),
            &["contacts[0].half_extents_m[1]", "> 0"],
        ),
        (
            "negative-extent",
            Box::new(|t: &str| t.replacen("0.12,", "-0.12,", 1)),
            &["contacts[0].half_extents_m[0]"],
        ),
        (
            "unknown-mode",
            Box::new(|t: &str| t.replacen("\"mode\": \"fixed\"", "\"mode\": \"glued\"", 1)),
            &["contacts[0].mode", "unknown variant `glued`"],
        ),
        (
            "zero-velocity",
            Box::new(|t: &str| {
                t.replacen(
                    "[\n            0.0,\n            0.052\n          ]",
                    "[0.0, 0.0]",
                    1,
                )
            }),
            &["contacts[2].mode.sliding.velocity_local_mps"],
        ),
        (
            "truncated",
            Box::new(|t: &str| t[..t.len() / 3].to_owned()),
            &["EOF"],
        ),
    ];
    for (name, edit, needles) in cases {
        let path = bad_file(name, edit);
        let out = planner(&["balance", path.to_str().unwrap()]);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(path.to_str().unwrap()),
            "{name}: the file is not named: {err}"
        );
        for needle in needles {
            assert!(
                err.contains(needle),
                "{name}: `{needle}` missing from: {err}"
            );
        }
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
    let out = planner(&["balance", "no/such/file.json"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no/such/file.json"));
    let out = planner(&[
        "balance",
        "environments/stances/paper-cowiping.json",
        "--solver",
        "simplex",
    ]);
    assert_eq!(out.status.code(), Some(2), "clap's usage errors exit 2");
}
