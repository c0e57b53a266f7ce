//! `planner robot check` end to end: the tiny test robot's known overlapping pair, its adjacent
//! pairs through a fixed and a massless link, its mass, height and support margin computed by
//! hand; the suggested `collision_ignore` makes it pass; the shipped HRP-4 checks clean; bad
//! input exits 2.

use std::path::PathBuf;

use scenario_tests::{planner, stderr, stdout, workspace_root};

const TINY: &str = "tests/testdata/tiny_robot";

fn scratch(name: &str) -> PathBuf {
    scenario_tests::scratch_dir("robot-check-tests", name)
}

fn json_report(dir: &str) -> (Option<i32>, serde_json::Value) {
    let out = planner(&["robot", "check", dir, "--json", "--samples", "200"]);
    let report = serde_json::from_str(&stdout(&out))
        .unwrap_or_else(|e| panic!("{e}: {}{}", stdout(&out), stderr(&out)));
    (out.status.code(), report)
}

fn pair(v: &serde_json::Value) -> (String, String) {
    let a = v[0].as_str().unwrap().to_owned();
    let b = v[1].as_str().unwrap().to_owned();
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

#[test]
fn the_tiny_robot_has_its_known_pairs_mass_height_and_margin() {
    let (code, r) = json_report(TINY);
    assert_eq!(code, Some(1), "{r:#}");
    // 5 + 0.5 + 0.5 + 0.2 + 0.2 kg; lowest point the base's bottom (−0.05 m), highest the arm's
    // top (0.05 + 0.01 + 0.15 + 0.10 m).
    assert!((r["mass_kg"].as_f64().unwrap() - 6.4).abs() < 1e-9);
    assert!(
        (r["height_zero_m"].as_f64().unwrap() - 0.36).abs() < 1e-6,
        "{}",
        r["height_zero_m"]
    );
    assert_eq!(r["dof"], 5);
    // CoM y = −0.5 kg · 0.4 m / 6.4 kg (the leg), x = (0.2 · 0.3 + 0.2 · 0.35) / 6.4 (the
    // blades): the nearest edge of the 0.2 × 0.2 m sole is the side one.
    let com_y: f64 = -0.5 * 0.4 / 6.4;
    let margin = r["support_margin_m"].as_f64().unwrap();
    assert!((margin - (0.1 - com_y.abs())).abs() < 1e-9, "{margin}");
    // The overlapping pair, checked: a problem. The boxes overlap 50 mm along x but are 20 mm
    // thick, so the shortest way apart (the penetration depth) is 20 mm along z.
    let contacts = r["pairs"]["colliding_at_half_sitting"].as_array().unwrap();
    assert_eq!(contacts.len(), 1, "{contacts:?}");
    assert_eq!(
        pair(&contacts[0]["links"]),
        ("blade_a".into(), "blade_b".into())
    );
    let depth = -contacts[0]["distance_m"].as_f64().unwrap();
    assert!((depth - 0.02).abs() < 1e-4, "{depth}");
    assert_eq!(
        r["problems"].as_array().unwrap().len(),
        1,
        "{}",
        r["problems"]
    );
    // Adjacent through the fixed link `mount` (parent–child bodies: the planner skips it) and
    // through the massless moving link `hinge` (not parent–child: suggested).
    let adjacent = r["pairs"]["adjacent"].as_array().unwrap();
    let find = |a: &str, b: &str| {
        adjacent
            .iter()
            .find(|x| pair(&x["links"]) == (a.to_owned(), b.to_owned()))
            .unwrap_or_else(|| panic!("no adjacency {a}–{b}: {adjacent:?}"))
    };
    let arm = find("arm", "base");
    assert_eq!(arm["through"], serde_json::json!(["mount"]));
    assert_eq!(arm["skipped_by_planner"], true);
    let leg = find("base", "leg");
    assert_eq!(leg["through"], serde_json::json!(["hinge"]));
    assert_eq!(leg["skipped_by_planner"], false);
    let suggested: Vec<(String, String)> = r["pairs"]["suggestions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| pair(&s["links"]))
        .collect();
    assert_eq!(
        suggested,
        vec![
            ("base".into(), "leg".into()),
            ("blade_a".into(), "blade_b".into())
        ]
    );
    // The sole found from the base's box: its bottom face, 0.2 × 0.2 m, on the surface.
    let face = &r["surfaces"][0]["hull_face"];
    for k in 0..3 {
        assert!(
            face["centre_surface_m"][k].as_f64().unwrap().abs() < 1e-9,
            "{face}"
        );
    }
    for k in 0..2 {
        assert!(
            (face["half_extents_m"][k].as_f64().unwrap() - 0.1).abs() < 1e-9,
            "{face}"
        );
    }
}

#[test]
fn the_written_collision_ignore_makes_the_tiny_robot_pass() {
    let dir = scratch("ignore");
    for f in ["tiny.urdf", "tiny.robot.json"] {
        std::fs::copy(workspace_root().join(TINY).join(f), dir.join(f)).unwrap();
    }
    let ignore = dir.join("ignore.json");
    let out = planner(&[
        "robot",
        "check",
        dir.to_str().unwrap(),
        "--samples",
        "100",
        "--write-ignore",
        ignore.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    for needle in [
        "PROBLEM",
        "blade_a",
        "through mount",
        "through hinge",
        "SOLE",
    ] {
        assert!(text.contains(needle), "no `{needle}` in\n{text}");
    }
    let pairs: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&ignore).unwrap()).unwrap();
    let description = dir.join("tiny.robot.json");
    let mut d: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&description).unwrap()).unwrap();
    d["collision_ignore"] = pairs;
    std::fs::write(&description, serde_json::to_string_pretty(&d).unwrap()).unwrap();
    let out = planner(&["robot", "check", dir.to_str().unwrap(), "--samples", "100"]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    assert!(
        stdout(&out).contains("(ignored by the description)"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn the_shipped_hrp4_checks_clean() {
    let out = planner(&[
        "robot",
        "check",
        "environments/robots/hrp4",
        "--samples",
        "300",
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    assert!(
        stdout(&out).contains("OK: no problem found"),
        "{}",
        stdout(&out)
    );
}

#[test]
fn bad_input_exits_2_naming_the_file() {
    let dir = scratch("bad");
    std::fs::copy(
        workspace_root().join(TINY).join("tiny.urdf"),
        dir.join("tiny.urdf"),
    )
    .unwrap();
    let description = dir.join("tiny.robot.json");
    let text = std::fs::read_to_string(workspace_root().join(TINY).join("tiny.robot.json"))
        .unwrap()
        .replace("\"link\": \"base\"", "\"link\": \"no_such_link\"");
    std::fs::write(&description, text).unwrap();
    let out = planner(&["robot", "check", dir.to_str().unwrap()]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let err = stderr(&out);
    assert!(
        err.contains("tiny.robot.json") && err.contains("no_such_link"),
        "{err}"
    );
    let out = planner(&["robot", "check", "no/such/dir"]);
    assert_eq!(out.status.code(), Some(2));
    assert!(stderr(&out).contains("no/such/dir"), "{}", stderr(&out));
}

/// The tiny robot with its base's box replaced by a COLLADA mesh that does not exist.
fn tiny_with_lost_base_mesh(dir: &std::path::Path) {
    let urdf = std::fs::read_to_string(workspace_root().join(TINY).join("tiny.urdf"))
        .unwrap()
        .replacen(
            r#"<geometry><box size="0.2 0.2 0.1"/></geometry>"#,
            r#"<geometry><mesh filename="meshes/gone.dae"/></geometry>"#,
            1,
        );
    std::fs::write(dir.join("tiny.urdf"), urdf).unwrap();
    std::fs::copy(
        workspace_root().join(TINY).join("tiny.robot.json"),
        dir.join("tiny.robot.json"),
    )
    .unwrap();
}

#[test]
fn a_lost_mesh_on_a_body_with_mass_and_a_sole_is_refused_by_the_simulator_and_the_check() {
    let dir = scratch("lost");
    tiny_with_lost_base_mesh(&dir);
    let robot = planner::robot::load_robot(
        &dir.join("tiny.robot.json"),
        &planner::robot::LoadOptions::default(),
    )
    .expect("loads, with a warning");
    assert_eq!(
        robot
            .warnings
            .iter()
            .filter(|w| w.mesh_error.is_some())
            .count(),
        1
    );
    let q = robot.description.half_sitting(&robot.model);
    let e = executor::sim::SimRobot::new(
        &robot,
        &executor::sim::SimEnvironment::flat_floor(0.5, 1.0),
        &q,
        executor::sim::SimOptions::default(),
    )
    .err()
    .expect("refused");
    let text = e.to_string();
    assert!(
        text.contains("body `base`") && text.contains("no collider") && text.contains("Sole"),
        "{text}"
    );
    let out = planner(&["robot", "check", dir.to_str().unwrap(), "--samples", "20"]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    assert!(
        text.contains("gone.dae") && text.contains("has no collision shape"),
        "{text}"
    );
}
