//! Where a run starts: the whole-body posture of the plan's first state.

use nalgebra::DVector;

use planner::plan::{IkReachability, LoadedPlan};
use planner::robot::LoadedRobot;

/// The configuration (planner layout: base pose, then joints) that puts the robot on the first
/// state's contacts with its CoM on the state's target: the same whole-body IK as
/// `planner validate`'s reachability check (seeded at half-sitting, with the plan's obstacles).
/// `Err` says why the state cannot be reached.
pub fn first_state_configuration(
    robot: &LoadedRobot,
    plan: &LoadedPlan,
) -> Result<DVector<f64>, String> {
    let state = plan
        .plan
        .states
        .first()
        .ok_or_else(|| "states: the plan has no state".to_string())?;
    let mut ik = IkReachability::new(robot, plan).map_err(|e| e.to_string())?;
    ik.configuration(state)
        .map(|result| result.q)
        .map_err(|e| format!("states[0] ({}): {e}", state.name))
}
