//! `planner pose` end to end: the paper's stance is reached and drawn, a broken URDF and a hand
//! beyond reach get their exit codes and name the culprit, an obstacle turns a target into a
//! collision.

use std::path::{Path, PathBuf};

use scenario_tests::{planner, stderr, stdout, workspace_root};

/// A scratch directory of this test under the target directory.
fn scratch(name: &str) -> PathBuf {
    scenario_tests::scratch_dir("pose-cli-tests", name)
}

fn paper() -> serde_json::Value {
    let text = std::fs::read_to_string(
        workspace_root().join("environments/stances/paper-four-fixed.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

fn write_stance(dir: &Path, name: &str, stance: &serde_json::Value) -> String {
    let path = dir.join(format!("{name}.json"));
    std::fs::write(&path, serde_json::to_string_pretty(stance).unwrap()).unwrap();
    path.display().to_string()
}

fn contact<'a>(stance: &'a mut serde_json::Value, name: &str) -> &'a mut serde_json::Value {
    stance["contacts"]
        .as_array_mut()
        .unwrap()
        .iter_mut()
        .find(|c| c["name"] == name)
        .unwrap()
}

#[test]
fn the_paper_stance_is_reached_and_drawn() {
    let dir = scratch("paper");
    let svg = dir.join("paper.svg");
    let out = planner(&[
        "pose",
        "environments/stances/paper-four-fixed.json",
        "--svg",
        svg.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    for needle in [
        "REACHED",
        "RightHandPad",
        "LeftHandBlock",
        "min self distance",
        "R_KNEE_P",
    ] {
        assert!(text.contains(needle), "missing {needle} in\n{text}");
    }
    let drawing = std::fs::read_to_string(&svg).unwrap();
    assert!(
        drawing.starts_with("<svg") && drawing.contains("<polygon") && drawing.contains("legend")
    );
    assert!(drawing.len() > 10_000, "{} bytes", drawing.len());
    // JSON too.
    let out = planner(&[
        "pose",
        "environments/stances/paper-four-fixed.json",
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).expect("JSON");
    assert_eq!(v["status"], "reached");
    assert_eq!(v["contacts"].as_array().unwrap().len(), 4);
    assert!(v["com_error_m"].as_f64().unwrap() <= 1e-3);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_malformed_urdf_exits_2_naming_the_file() {
    let dir = scratch("broken-urdf");
    let robot = workspace_root().join("environments/robots/hrp4");
    std::fs::copy(robot.join("hrp4.robot.json"), dir.join("hrp4.robot.json")).unwrap();
    let urdf = std::fs::read_to_string(robot.join("hrp4.urdf")).unwrap();
    // Cut the XML in the middle of an element.
    std::fs::write(dir.join("hrp4.urdf"), &urdf[..urdf.len() / 2]).unwrap();
    let out = planner(&[
        "pose",
        "environments/stances/paper-four-fixed.json",
        "--robot",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(
        out.status.code(),
        Some(2),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let message = stderr(&out);
    assert!(
        message.contains("hrp4.urdf") && message.contains("malformed URDF"),
        "{message}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_hand_beyond_reach_exits_1_naming_the_hand() {
    let dir = scratch("beyond-reach");
    let mut stance = paper();
    // 1.2 m from the right shoulder (about (0, −0.2, 1.1) m), the arm reaches 0.68 m.
    contact(&mut stance, "RightHandPad")["position_world_m"] = serde_json::json!([1.0, -0.85, 1.1]);
    let path = write_stance(&dir, "beyond-reach", &stance);
    let out = planner(&["pose", &path]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    assert!(
        text.contains("UNREACHABLE: RightHandPad: ") && text.contains("short of its target"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_hand_target_inside_a_wall_is_reported_as_a_collision() {
    let dir = scratch("wall");
    let mut stance = paper();
    stance["obstacles"] = serde_json::json!([{
        "name": "wall",
        "position_world_m": [0.55, 0.35, 1.0],
        "rpy_world_rad": [0.0, 0.0, 0.0],
        "half_extents_m": [0.1, 0.5, 0.6]
    }]);
    let on_wall = write_stance(&dir, "on-wall", &stance);
    let out = planner(&["pose", &on_wall]);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    contact(&mut stance, "LeftHandBlock")["position_world_m"] =
        serde_json::json!([0.48, 0.35, 1.0]);
    let inside = write_stance(&dir, "inside-wall", &stance);
    let out = planner(&["pose", &inside]);
    assert_eq!(
        out.status.code(),
        Some(1),
        "{}{}",
        stdout(&out),
        stderr(&out)
    );
    let text = stdout(&out);
    assert!(
        text.contains("COLLIDING") && text.contains("wall"),
        "{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_obstacle_exits_2_naming_the_field() {
    let dir = scratch("bad-obstacle");
    let mut stance = paper();
    stance["obstacles"] = serde_json::json!([{
        "name": "wall",
        "position_world_m": [0.55, 0.35, 1.0],
        "rpy_world_rad": [0.0, 0.0, 0.0],
        "half_extents_m": [0.1, -0.5, 0.6]
    }]);
    let path = write_stance(&dir, "bad-obstacle", &stance);
    let out = planner(&["pose", &path]);
    assert_eq!(out.status.code(), Some(2));
    assert!(
        stderr(&out).contains("obstacles[0].half_extents_m[1]"),
        "{}",
        stderr(&out)
    );
    let _ = std::fs::remove_dir_all(&dir);
}
