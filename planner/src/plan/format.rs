//! The plan file's top level: format version, robot, environment, margin and the ordered states.

use serde::{Deserialize, Serialize};

use super::state::PlanState;
use crate::scenario::SurfaceFile;
use crate::stance::ObstacleFile;

/// Value of the `format` field of every plan of this version.
pub const PLAN_FORMAT: &str = "multicontact.plan/1";

/// A timed finite-state-machine plan: the contract between the planner and the executor.
///
/// The states run in order; each starts when the previous one's completion conditions hold.
/// World frame: x forward, y left, z up. Orientations are `rpy_world_rad = [roll, pitch, yaw]`
/// with `R = Rz(yaw)·Ry(pitch)·Rx(roll)`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Plan {
    /// Always `"multicontact.plan/1"` for this version of the format.
    #[schemars(extend("const" = "multicontact.plan/1"))]
    pub format: String,
    /// Name of the plan (usually the scenario's).
    pub name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub description: Option<String>,
    /// The scenario file the plan was made for, if any (informative).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub scenario: Option<String>,
    /// Robot directory holding one `*.robot.json`, relative to the working directory of
    /// `planner validate`. When given, every state's stance is checked for reachability and
    /// collision with the whole-body IK.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub robot: Option<String>,
    /// Mass of the robot, kg.
    pub mass_kg: f64,
    /// Gravity, world frame, m/s² (default `[0, 0, −9.80665]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity_world_mps2: Option<[f64; 3]>,
    /// Smallest Chebyshev radius every state must keep, as a fraction of the robot's weight.
    pub margin: f64,
    /// Fraction of every joint's effort limit the static torques must leave free,
    /// `|τ_j| ≤ (1 − torque_margin) effort_j`, in `[0, 1)` (default 0.1, see `docs/torque.md`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub torque_margin: Option<f64>,
    /// Smallest distance of every joint of each state's IK posture to its limits, rad (m for a
    /// prismatic joint), ≥ 0 (default 0.03; see `docs/validate.md`, check `joint_limits`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub joint_limit_margin_rad: Option<f64>,
    /// Surfaces the contacts lie on (every contact names one).
    pub surfaces: Vec<SurfaceFile>,
    /// Obstacles for the collision checks.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub obstacles: Vec<ObstacleFile>,
    /// The states, in execution order.
    pub states: Vec<PlanState>,
}
