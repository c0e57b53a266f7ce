//! Where a run starts: the whole-body posture of the plan's first state.

use nalgebra::{DVector, Point3};

use planner::ik::{
    seed_configuration, ContactTarget, IkSettings, IkStatus, IkTargets, TargetMode, WholeBodyIk,
};
use planner::plan::{LoadedPlan, PlanContactMode};
use planner::robot::collision::{Environment, RobotCollision};
use planner::robot::{LoadedRobot, RobotData};

/// The configuration (planner layout: base pose, then joints) that puts the robot on the first
/// state's contacts with its CoM on the state's target: the planner's whole-body IK, seeded at
/// half-sitting, with the plan's obstacles. `Err` says why the state cannot be reached.
pub fn first_state_configuration(
    robot: &LoadedRobot,
    plan: &LoadedPlan,
) -> Result<DVector<f64>, String> {
    let model = &robot.model;
    let state = plan
        .plan
        .states
        .first()
        .ok_or_else(|| "states: the plan has no state".to_string())?;
    let targets = IkTargets {
        contacts: state
            .contacts
            .iter()
            .map(|c| ContactTarget {
                surface: c.name.clone(),
                pose_world_surface: c.pose_world_surface(),
                mode: match c.mode {
                    PlanContactMode::Fixed => TargetMode::Fixed,
                    PlanContactMode::Sliding => TargetMode::Sliding,
                },
            })
            .collect(),
        com_world: Some(Point3::from(state.com_target_world_m)),
    };
    let (collision, _warnings) = RobotCollision::new(model, &robot.description.collision_ignore);
    let environment = Environment::new(plan.obstacles.clone());
    let mut ik = WholeBodyIk::new(model, IkSettings::default()).map_err(|e| e.to_string())?;
    let mut data = RobotData::new(model);
    let posture = robot.description.half_sitting(model);
    let seed = seed_configuration(model, &mut data, &posture, &targets);
    let result = ik
        .solve(model, &collision, &environment, &targets, &seed, &posture)
        .map_err(|e| {
            format!(
                "states[0] ({}): the IK cannot use this stance: {e}",
                state.name
            )
        })?;
    match result.status {
        IkStatus::Reached => Ok(result.q),
        IkStatus::Unreachable(short) => Err(format!(
            "states[0] ({}): unreachable: {}",
            state.name,
            short
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join("; ")
        )),
        IkStatus::Colliding(pair) => Err(format!("states[0] ({}): colliding: {pair}", state.name)),
        IkStatus::SolverFailed(s) => Err(format!(
            "states[0] ({}): the IK's QP solver failed ({s:?})",
            state.name
        )),
    }
}
