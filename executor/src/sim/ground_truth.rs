//! What the simulator knows and the controller must not: for logging and comparison only.

use nalgebra::{DVector, Isometry3, Vector3};

/// Why the robot counts as fallen.
#[derive(Clone, Debug, PartialEq)]
pub enum FallReason {
    /// A link that carries no contact surface touched the environment.
    LinkTouched { link: String, element: String },
    /// The root link's origin went below [`super::SimOptions::fall_root_height_m`].
    RootTooLow { height_m: f64 },
}

impl std::fmt::Display for FallReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FallReason::LinkTouched { link, element } => {
                write!(f, "link `{link}` touched `{element}`")
            }
            FallReason::RootTooLow { height_m } => {
                write!(f, "root link at {height_m:.3} m height")
            }
        }
    }
}

/// The true contact wrench on one robot contact surface (the description's `surfaces`), mean
/// over the last control period: every environment contact on the surface's link and the links
/// it carries, reduced at the surface frame's origin.
#[derive(Clone, Debug, PartialEq)]
pub struct SurfaceContactTruth {
    /// The robot surface's name, e.g. `RightFoot`.
    pub name: String,
    /// Pose of the surface frame (z into the robot) at the end of the period.
    pub pose_world_surface: Isometry3<f64>,
    /// Force on the robot, world frame, N.
    pub force_world_n: Vector3<f64>,
    /// Moment about the surface frame's origin, world frame, N·m.
    pub torque_world_nm: Vector3<f64>,
    /// The same force in the surface frame (z: the normal force pushing into the robot), N.
    pub force_local_n: Vector3<f64>,
    /// The same moment in the surface frame, N·m.
    pub torque_local_nm: Vector3<f64>,
    /// Environment elements it touched during the period: surface names, or `obstacle:NAME`
    /// where it touched an obstacle off every surface patch.
    pub touching: Vec<String>,
}

/// The simulator's state at the end of the last control period.
#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    /// Simulated time, s.
    pub time_s: f64,
    /// The true configuration in the planner's layout (`planner::robot::configuration`).
    pub q: DVector<f64>,
    /// Pose of the root link in the world.
    pub pose_world_base: Isometry3<f64>,
    /// Velocity of the root link's origin, world frame, m/s.
    pub base_linear_velocity_world_mps: Vector3<f64>,
    /// Angular velocity of the root link, world frame, rad/s.
    pub base_angular_velocity_world_radps: Vector3<f64>,
    /// Centre of mass of the whole robot, world, m (from rapier's bodies).
    pub com_world_m: Vector3<f64>,
    /// One entry per robot contact surface, in the description's order.
    pub contacts: Vec<SurfaceContactTruth>,
    /// (environment surface, μ as simulated) for every surface.
    pub surface_friction: Vec<(String, f64)>,
    /// Set at the first fall and kept.
    pub fall: Option<FallReason>,
}

impl GroundTruth {
    /// The truth of the robot surface named `name`.
    pub fn contact(&self, name: &str) -> Option<&SurfaceContactTruth> {
        self.contacts.iter().find(|c| c.name == name)
    }

    /// The simulated friction of the environment surface named `name`.
    pub fn friction(&self, surface: &str) -> Option<f64> {
        self.surface_friction
            .iter()
            .find(|(n, _)| n == surface)
            .map(|(_, mu)| *mu)
    }
}
