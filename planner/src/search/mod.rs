//! The stance planner: a best-first search over stances (contact sets with modes and the CoM)
//! whose transitions add, remove, switch and slide contacts, every one checked with the
//! Chebyshev QP, the whole-body IK and collision; its path becomes a timed FSM plan.
//!
//! Entry point: [`plan_scenario`].

mod astar;
mod checks;
mod goal;
mod lazy;
mod moves;
mod node;
mod settings;
#[cfg(test)]
mod tests;

use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};

pub use astar::{NoPlan, SearchStats};
pub use checks::Blocked;
pub use goal::{expand_stance, FIXED_COM_TOLERANCE_M, STANCE_LANDING_FORCE_N};
pub use settings::SearchSettings;

use crate::plan::{Plan, DEFAULT_TORQUE_MARGIN, PLAN_FORMAT};
use crate::robot::collision::Environment;
use crate::robot::LoadedRobot;
use crate::scenario::{Scenario, TaskFile};
use crate::InvalidValue;
use astar::{Search, SearchResult};
use checks::Checker;
use moves::MoveRunner;
use node::NodeContact;

/// What `planner plan` found.
pub enum PlanOutcome {
    Planned(Box<Plan>),
    NoPlan(NoPlan),
}

/// `a/b/../c` → `a/c` (lexically), so that plans name the robot directory plainly.
fn normalize(path: &Path) -> PathBuf {
    let mut out = PathBuf::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir if out.file_name().is_some() => {
                out.pop();
            }
            other => out.push(other),
        }
    }
    out
}

/// Plans `scenario` for `robot`. Bad input (a limb without a robot surface, an unsupported
/// task) is an `Err` naming the scenario field; no plan is [`PlanOutcome::NoPlan`] with the
/// deepest stance reached and what blocked it.
pub fn plan_scenario(
    scenario: &Scenario,
    scenario_path: &Path,
    robot: &LoadedRobot,
    settings: &SearchSettings,
    progress_every: usize,
) -> Result<(PlanOutcome, SearchStats), crate::Error> {
    plan_scenario_with(
        scenario,
        scenario_path,
        robot,
        settings,
        progress_every,
        true,
    )
}

/// [`plan_scenario`], its path checks `lazy` (before a node's expansion) or not (at its
/// generation, every check at once).
fn plan_scenario_with(
    scenario: &Scenario,
    scenario_path: &Path,
    robot: &LoadedRobot,
    settings: &SearchSettings,
    progress_every: usize,
    lazy: bool,
) -> Result<(PlanOutcome, SearchStats), crate::Error> {
    let invalid = |source: InvalidValue| crate::Error::Invalid {
        file: scenario_path.to_owned(),
        source,
    };
    settings
        .validate()
        .map_err(|e| invalid(e.within("planning")))?;
    // The robot surface of every limb: the start contacts' names, then `limb_surfaces`.
    let mut limb_surfaces: BTreeMap<String, (String, [f64; 2])> = BTreeMap::new();
    let surface_half = |name: &str| {
        robot
            .description
            .surfaces
            .iter()
            .find(|s| s.name == name)
            .map(|s| s.half_extents_m)
    };
    for c in scenario.start.contacts() {
        limb_surfaces.insert(
            c.limb.clone(),
            (c.name.clone(), [c.half_extents.x_m(), c.half_extents.y_m()]),
        );
    }
    for (limb, name) in &scenario.file.limb_surfaces {
        let half = surface_half(name).ok_or_else(|| {
            invalid(InvalidValue::new(
                format!("limb_surfaces.{limb}"),
                format!("the robot has no contact surface `{name}`"),
            ))
        })?;
        limb_surfaces.insert(limb.clone(), (name.clone(), half));
    }
    // Whole-stance tasks become placements, releases and a CoM region (`goal`).
    let limbs: Vec<String> = limb_surfaces.keys().cloned().collect();
    let mut expanded = scenario.clone();
    for (i, step) in expanded.file.goal.iter_mut().enumerate() {
        let mut tasks = Vec::with_capacity(step.tasks.len());
        for (j, t) in step.tasks.drain(..).enumerate() {
            match t {
                TaskFile::Stance { com, contacts } => tasks.extend(
                    goal::expand_stance(&com, &contacts, &scenario.surfaces, &limbs)
                        .map_err(|e| invalid(e.within(&format!("goal[{i}].tasks[{j}].stance"))))?,
                ),
                t => tasks.push(t),
            }
        }
        step.tasks = tasks;
    }
    let scenario = &expanded;
    for (i, step) in scenario.file.goal.iter().enumerate() {
        for (j, t) in step.tasks.iter().enumerate() {
            let field = format!("goal[{i}].tasks[{j}]");
            if let Some(limb) = t.limb() {
                if !limb_surfaces.contains_key(limb) {
                    return Err(invalid(InvalidValue::new(
                        field.clone(),
                        format!(
                            "limb `{limb}` has no robot contact surface: add it to `limb_surfaces`"
                        ),
                    )));
                }
            }
        }
        if step.tasks.len() > 63 {
            return Err(invalid(InvalidValue::new(
                format!("goal[{i}].tasks"),
                "at most 63 tasks per step",
            )));
        }
    }
    // `planner validate`'s surface_friction: no contact's μ above its surface's (a plan made
    // from such a start failed its own validation, exit 3; found by tests/plan_random.rs).
    for (i, (f, c)) in scenario
        .file
        .start
        .contacts
        .iter()
        .zip(scenario.start.contacts())
        .enumerate()
    {
        if let Some(surface) = scenario.surfaces.iter().find(|s| s.name == f.surface) {
            if c.friction.get() > surface.friction {
                return Err(invalid(InvalidValue::new(
                    format!("start.contacts[{i}].contact.friction"),
                    format!(
                        "μ = {} exceeds that of its surface `{}` (μ = {})",
                        c.friction.get(),
                        surface.name,
                        surface.friction
                    ),
                )));
            }
        }
    }
    let start_contacts: Vec<NodeContact> = scenario
        .file
        .start
        .contacts
        .iter()
        .zip(scenario.start.contacts())
        .map(|(f, c)| NodeContact {
            name: c.name.clone(),
            limb: c.limb.clone(),
            surface: scenario
                .surfaces
                .iter()
                .position(|s| s.name == f.surface)
                .unwrap_or(0),
            pose_world_patch: NodeContact::canonical_pose(&c.pose_world_surface),
            half_extents_m: [c.half_extents.x_m(), c.half_extents.y_m()],
            friction: c.friction.get(),
            bounds_n: f.contact.normal_force_n,
            sliding: false,
            regulated: None,
            force_local_n: [0.0; 3],
            auxiliary: false,
        })
        .collect();
    let mut checker = Checker::new(
        robot,
        &scenario.surfaces,
        Environment::new(scenario.obstacles.clone()),
        settings,
        scenario.start.mass_kg(),
        scenario.start.gravity_world_mps2(),
    )?;
    let runner = MoveRunner {
        checker: &mut checker,
        limb_surfaces: &limb_surfaces,
        limb_max_normal_force_n: &scenario.file.limb_max_normal_force_n,
    };
    let mut search = Search {
        scenario,
        settings,
        runner,
        stats: SearchStats::default(),
        progress_every,
        lazy,
    };
    let start = match search.start(start_contacts) {
        Ok(n) => n,
        Err(b) => {
            return Ok((
                PlanOutcome::NoPlan(NoPlan {
                    reason: "the start stance fails its checks".to_owned(),
                    step: 0,
                    step_name: "start".to_owned(),
                    path: vec!["start".to_owned()],
                    contacts: Vec::new(),
                    blocked: vec![("start".to_owned(), b)],
                }),
                search.stats,
            ))
        }
    };
    let result = search.run(start);
    let stats = search.stats;
    let states = match result {
        SearchResult::NoPlan(n) => return Ok((PlanOutcome::NoPlan(n), stats)),
        SearchResult::Found(states) => states,
    };
    let states = states
        .into_iter()
        .enumerate()
        .map(|(i, mut s)| {
            s.name = format!("{i:02}_{}", s.name);
            s
        })
        .collect();
    let plan = Plan {
        format: PLAN_FORMAT.to_owned(),
        name: scenario.file.name.clone(),
        description: scenario.file.description.clone(),
        scenario: Some(normalize(scenario_path).display().to_string()),
        robot: Some(normalize(&scenario.robot_dir).display().to_string()),
        mass_kg: scenario.file.mass_kg,
        gravity_world_mps2: scenario.file.gravity_world_mps2,
        margin: settings.margin,
        torque_margin: (settings.torque_margin != DEFAULT_TORQUE_MARGIN)
            .then_some(settings.torque_margin),
        joint_limit_margin_rad: (settings.joint_limit_margin_rad
            != crate::ik::DEFAULT_JOINT_LIMIT_MARGIN_RAD)
            .then_some(settings.joint_limit_margin_rad),
        surfaces: scenario.file.surfaces.clone(),
        obstacles: scenario.file.obstacles.clone(),
        states,
    };
    Ok((PlanOutcome::Planned(Box::new(plan)), stats))
}
