//! The scenario file: robot, surfaces, obstacles, start stance and goal, loaded with errors that
//! name the file, line, column and field.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

use super::goal::{GoalStepFile, TaskFile};
use super::surface::{surfaces_from_files, Surface, SurfaceFile};
use crate::contact::check_limb;
use crate::error::{finite, Error, InvalidValue};
use crate::input_bounds::{
    components_at_most, in_range, position_m, positive_at_most, MAX_ANGLE_RAD, MAX_COORDINATE_M,
    MAX_FORCE_N, MAX_SLIDING_SPEED_MPS,
};
use crate::json_file::{invalid_in, parse_json, read_text};
use crate::robot::collision::Obstacle;
use crate::stance::{ComFile, ContactFile, ObstacleFile, Stance, StanceFile};

/// Value of the `format` field of scenario files.
pub const SCENARIO_FORMAT: &str = "multicontact.scenario/1";

/// The scenario file as written on disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioFile {
    /// Always [`SCENARIO_FORMAT`].
    pub format: String,
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// Robot directory (holding one `*.robot.json`), relative to the scenario file's folder.
    pub robot: String,
    pub mass_kg: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_world_mps2: Option<[f64; 3]>,
    pub surfaces: Vec<SurfaceFile>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleFile>,
    pub start: StartFile,
    pub goal: Vec<GoalStepFile>,
    /// The robot's contact surface of each limb that may be placed (e.g. `"right_hand":
    /// "RightHandPad"`); the start contacts' limbs map to their names without being listed.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub limb_surfaces: BTreeMap<String, String>,
    /// The largest normal force a limb the search places may carry, N (e.g. `"right_hand":
    /// 150.0`): the bound of its contacts in the Chebyshev QP. A stand-in for the joint-torque
    /// check the planner does not make: statics alone let the steep slope's hand carry 263 N.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub limb_max_normal_force_n: BTreeMap<String, f64>,
    /// Settings of `planner plan`'s search (all optional, defaults in `planner::search`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planning: Option<PlanningFile>,
    /// What the scenario's author expects of it: `feasible` (the default) or `infeasible` (a
    /// scenario written to show that the planner finds no plan; `executor batch` counts it as
    /// passed when `planner plan` exits 1).
    #[serde(default, skip_serializing_if = "Expectation::is_default")]
    pub expect: Expectation,
}

/// A scenario's expected outcome ([`ScenarioFile::expect`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Expectation {
    /// A plan exists, and it executes.
    #[default]
    Feasible,
    /// No plan exists.
    Infeasible,
}

impl Expectation {
    fn is_default(&self) -> bool {
        *self == Expectation::Feasible
    }
}

/// Optional settings of the search, as written in a scenario.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanningFile {
    /// Smallest Chebyshev radius every state must keep (fraction of the weight).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub margin: Option<f64>,
    /// Largest number of stances the search expands.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_nodes: Option<usize>,
    /// Wall-clock budget of the search, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_time_s: Option<f64>,
    /// Longest step or slide of a limb in one transition, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub max_step_m: Option<f64>,
    /// Height a swinging limb is lifted above the line between lift-off and landing, m.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub swing_height_m: Option<f64>,
    /// Fraction of every joint's effort limit the static torques leave free, in `[0, 1)`
    /// (default 0.1: `|τ| ≤ 0.9 effort`; see `docs/torque.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_margin: Option<f64>,
    /// Smallest distance of every joint of each state's IK posture to its limits, rad, in
    /// `[0, 0.5]` (default 0.03; see `docs/validate.md`, check `joint_limits`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limit_margin_rad: Option<f64>,
}

/// The start stance: the stance file's CoM and contacts, each contact on a named surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartFile {
    pub com: ComFile,
    pub contacts: Vec<StartContactFile>,
}

/// A start contact: the surface it lies on, and the contact as in a stance file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StartContactFile {
    pub surface: String,
    pub contact: ContactFile,
}

/// A loaded, validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    pub file: ScenarioFile,
    /// The robot directory, resolved against the scenario file's folder.
    pub robot_dir: PathBuf,
    pub surfaces: Vec<Surface>,
    pub obstacles: Vec<Obstacle>,
    pub start: Stance,
}

impl ScenarioFile {
    fn stance_file(&self) -> StanceFile {
        StanceFile {
            description: None,
            mass_kg: self.mass_kg,
            gravity_world_mps2: self.gravity_world_mps2.unwrap_or([
                0.0,
                0.0,
                -crate::stance::STANDARD_GRAVITY_MPS2,
            ]),
            com: self.start.com.clone(),
            contacts: self
                .start
                .contacts
                .iter()
                .map(|c| c.contact.clone())
                .collect(),
            obstacles: self.obstacles.clone(),
        }
    }

    /// Validates everything that ties the fields together; `dir` resolves the robot path.
    pub fn validate(self, dir: &Path) -> Result<Scenario, InvalidValue> {
        if self.format != SCENARIO_FORMAT {
            return Err(InvalidValue::new(
                "format",
                format!("expected \"{SCENARIO_FORMAT}\", got \"{}\"", self.format),
            ));
        }
        if self.robot.trim().is_empty() {
            return Err(InvalidValue::new("robot", "must name a robot directory"));
        }
        let surfaces = surfaces_from_files(&self.surfaces)?;
        let stance_file = self.stance_file();
        let obstacles = stance_file.obstacles()?;
        let start = stance_file.to_stance().map_err(|e| {
            // The stance's `contacts[i]` is the scenario's `start.contacts[i].contact`.
            match e.field.strip_prefix("contacts[") {
                Some(rest) => match rest.split_once(']') {
                    Some((i, tail)) => {
                        InvalidValue::new(format!("start.contacts[{i}].contact{tail}"), e.problem)
                    }
                    None => e,
                },
                None if e.field.starts_with("com") => e.within("start"),
                None => e,
            }
        })?;
        let surface = |field: &str, name: &str| -> Result<&Surface, InvalidValue> {
            surfaces
                .iter()
                .find(|s| s.name == name)
                .ok_or_else(|| InvalidValue::new(field, format!("no surface is named `{name}`")))
        };
        for (i, (c, contact)) in self.start.contacts.iter().zip(start.contacts()).enumerate() {
            let field = format!("start.contacts[{i}]");
            let s = surface(&format!("{field}.surface"), &c.surface)?;
            if !s.allows(&contact.limb) {
                return Err(InvalidValue::new(
                    format!("{field}.contact.limb"),
                    format!("`{}` may not touch surface `{}`", contact.limb, s.name),
                ));
            }
            let he = [contact.half_extents.x_m(), contact.half_extents.y_m()];
            s.check_patch(&contact.pose_world_surface, he)
                .map_err(|off| {
                    InvalidValue::new(
                        format!("{field}.contact.position_world_m"),
                        format!("not on surface `{}`: {off}", s.name),
                    )
                })?;
        }
        if let Some(p) = &self.planning {
            for (name, v) in [
                ("margin", p.margin),
                ("max_time_s", p.max_time_s),
                ("max_step_m", p.max_step_m),
                ("swing_height_m", p.swing_height_m),
            ] {
                if let Some(v) = v {
                    let field = format!("planning.{name}");
                    if finite(&field, v)? < 0.0 || (name != "margin" && v == 0.0) {
                        return Err(InvalidValue::new(
                            field,
                            format!(
                                "must be {}, got {v}",
                                if name == "margin" { "≥ 0" } else { "> 0" }
                            ),
                        ));
                    }
                }
            }
            if let Some(m) = p.torque_margin {
                if !(finite("planning.torque_margin", m)? >= 0.0 && m < 1.0) {
                    return Err(InvalidValue::new(
                        "planning.torque_margin",
                        format!("must be in [0, 1), got {m}"),
                    ));
                }
            }
            if let Some(m) = p.joint_limit_margin_rad {
                let max = crate::plan::MAX_JOINT_LIMIT_MARGIN_RAD;
                if !(finite("planning.joint_limit_margin_rad", m)? >= 0.0 && m <= max) {
                    return Err(InvalidValue::new(
                        "planning.joint_limit_margin_rad",
                        format!("must be in [0, {max}] rad, got {m}"),
                    ));
                }
            }
            if p.max_nodes == Some(0) {
                return Err(InvalidValue::new("planning.max_nodes", "must be ≥ 1"));
            }
        }
        for (limb, surface) in &self.limb_surfaces {
            check_limb(&format!("limb_surfaces.{limb}"), limb)?;
            if surface.trim().is_empty() {
                return Err(InvalidValue::new(
                    format!("limb_surfaces.{limb}"),
                    "must name a contact surface of the robot",
                ));
            }
        }
        for (limb, max_n) in &self.limb_max_normal_force_n {
            let field = format!("limb_max_normal_force_n.{limb}");
            check_limb(&field, limb)?;
            positive_at_most(&field, *max_n, MAX_FORCE_N, "N")?;
            let known = self.limb_surfaces.contains_key(limb)
                || self.start.contacts.iter().any(|c| &c.contact.limb == limb);
            if !known {
                return Err(InvalidValue::new(
                    format!("limb_max_normal_force_n.{limb}"),
                    "not a limb of limb_surfaces or of the start contacts",
                ));
            }
        }
        if self.goal.is_empty() {
            return Err(InvalidValue::new("goal", "must hold at least one step"));
        }
        for (i, step) in self.goal.iter().enumerate() {
            let field = format!("goal[{i}]");
            if step.tasks.is_empty() {
                return Err(InvalidValue::new(
                    format!("{field}.tasks"),
                    "must hold at least one task",
                ));
            }
            for (j, task) in step.tasks.iter().enumerate() {
                validate_task(task, &surfaces)
                    .map_err(|e| e.within(&format!("{field}.tasks[{j}]")))?;
            }
        }
        Ok(Scenario {
            robot_dir: dir.join(&self.robot),
            file: self,
            surfaces,
            obstacles,
            start,
        })
    }
}

fn positive(field: &str, v: f64) -> Result<(), InvalidValue> {
    if finite(field, v)? <= 0.0 {
        return Err(InvalidValue::new(field, format!("must be > 0, got {v}")));
    }
    Ok(())
}

/// A force the task presses with, in (0, [`MAX_FORCE_N`]] N.
fn force_n(field: &str, v: f64) -> Result<(), InvalidValue> {
    positive_at_most(field, v, MAX_FORCE_N, "N").map(|_| ())
}

fn validate_task(task: &TaskFile, surfaces: &[Surface]) -> Result<(), InvalidValue> {
    let on = |variant: &str, name: &str, limb: &str| -> Result<(), InvalidValue> {
        let s = surfaces.iter().find(|s| s.name == name).ok_or_else(|| {
            InvalidValue::new(
                format!("{variant}.surface"),
                format!("no surface is named `{name}`"),
            )
        })?;
        if !s.allows(limb) {
            return Err(InvalidValue::new(
                format!("{variant}.limb"),
                format!("`{limb}` may not touch surface `{name}`"),
            ));
        }
        Ok(())
    };
    match task {
        TaskFile::Stance { com, contacts } => {
            let stance = StanceFile {
                description: None,
                mass_kg: 1.0,
                gravity_world_mps2: [0.0, 0.0, -1.0],
                com: com.clone(),
                contacts: contacts.clone(),
                obstacles: Vec::new(),
            };
            stance
                .to_stance()
                .map(|_| ())
                .map_err(|e| e.within("stance"))
        }
        TaskFile::Place(p) => {
            check_limb("place.limb", &p.limb)?;
            on("place", &p.surface, &p.limb)?;
            let s = surfaces
                .iter()
                .find(|s| s.name == p.surface)
                .ok_or_else(|| InvalidValue::new("place.surface", "unknown surface"))?;
            position_m("place.position_world_m", p.position_world_m)?;
            in_range(
                "place.yaw_surface_rad",
                p.yaw_surface_rad,
                -MAX_ANGLE_RAD,
                MAX_ANGLE_RAD,
                "rad",
            )?;
            let pose = Isometry3::from_parts(
                Translation3::from(Vector3::from(p.position_world_m)),
                s.pose_world_surface.rotation
                    * UnitQuaternion::from_euler_angles(0.0, 0.0, p.yaw_surface_rad),
            );
            // A point patch: the placement's centre must be on the surface.
            s.check_patch(&pose, [1e-9, 1e-9]).map_err(|off| {
                InvalidValue::new(
                    "place.position_world_m",
                    format!("not on surface `{}`: {off}", s.name),
                )
            })?;
            force_n("place.normal_force_n", p.normal_force_n)?;
            if let Some(v) = p.approach_speed_mps {
                positive_at_most("place.approach_speed_mps", v, MAX_SLIDING_SPEED_MPS, "m/s")?;
            }
            if let Some(d) = p.duration_s {
                positive("place.duration_s", d)?;
            }
            in_range(
                "place.tolerance_m",
                p.tolerance_m,
                0.0,
                MAX_COORDINATE_M,
                "m",
            )?;
            Ok(())
        }
        TaskFile::Release { limb } => check_limb("release.limb", limb).map(|_| ()),
        TaskFile::WipeCircle(w) => {
            check_limb("wipe_circle.limb", &w.limb)?;
            on("wipe_circle", &w.surface, &w.limb)?;
            positive_at_most("wipe_circle.radius_m", w.radius_m, MAX_COORDINATE_M, "m")?;
            force_n("wipe_circle.normal_force_n", w.normal_force_n)?;
            positive("wipe_circle.period_s", w.period_s)?;
            if w.turns == 0 {
                return Err(InvalidValue::new("wipe_circle.turns", "must be ≥ 1"));
            }
            Ok(())
        }
        TaskFile::Slide(s) => {
            check_limb("slide.limb", &s.limb)?;
            components_at_most(
                "slide.displacement_local_m",
                &s.displacement_local_m,
                MAX_COORDINATE_M,
                "m",
            )?;
            force_n("slide.normal_force_n", s.normal_force_n)?;
            positive("slide.duration_s", s.duration_s)
        }
        TaskFile::ComRegion {
            min_world_m,
            max_world_m,
        } => {
            position_m("com_region.min_world_m", *min_world_m)?;
            position_m("com_region.max_world_m", *max_world_m)?;
            for axis in 0..3 {
                if min_world_m[axis] > max_world_m[axis] {
                    return Err(InvalidValue::new(
                        format!("com_region.max_world_m[{axis}]"),
                        "the region is empty: max < min",
                    ));
                }
            }
            Ok(())
        }
    }
}

/// Parses and validates a scenario from JSON text; `file` names it in messages and its folder
/// resolves the robot path.
pub fn parse_scenario_json(text: &str, file: &Path) -> Result<Scenario, Error> {
    let parsed: ScenarioFile = parse_json(text, file)?;
    let dir = file.parent().unwrap_or(Path::new("."));
    parsed
        .validate(dir)
        .map_err(|source| invalid_in(text, file, source))
}

/// Reads, parses and validates a scenario file.
pub fn load_scenario_file(path: &Path) -> Result<Scenario, Error> {
    parse_scenario_json(&read_text(path)?, path)
}
