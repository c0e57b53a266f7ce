//! The simulator backend: the robot and its environment in rapier3d, simulated sensors, and
//! the [`Robot`](crate::backend::Robot) backend on them.
//!
//! - [`SimEnvironment`]: a plan's or scenario's surfaces (with their friction) and obstacles.
//! - [`SimWorld`]: rapier's world with the environment, one physics step, the contact impulses
//!   per tracked body.
//! - [`SimRobot`]: the planner's `RobotModel` as a free-floating rapier multibody with PD
//!   position motors; it implements `Robot` (encoders, F/T sensors, IMU in; joint targets out)
//!   and offers the [`GroundTruth`] for logging only.
//!
//! Not modelled: joint friction and backlash, motor dynamics beyond the PD law and its torque
//! clamp, sensor noise, bias and delay, the inertial load of the mass between an F/T sensor and
//! the contact (the sensors read the contact wrench only, as a gravity-compensated sensor), IMU
//! yaw drift, self-collisions, compliant contacts (rapier's contacts are rigid with a soft
//! stabilisation).

mod convert;
mod environment;
mod ground_truth;
mod options;
mod robot;
mod tag;
mod world;

pub use environment::{SimEnvironment, ON_PATCH_TOLERANCE_M, SURFACE_THICKNESS_M};
pub use ground_truth::{FallReason, GroundTruth, SurfaceContactTruth};
pub use options::{SimError, SimOptions};
pub use robot::{half_sitting_on_floor, JointServo, SimRobot};
pub use tag::ColliderTag;
pub use world::{ContactImpulse, SimWorld};

#[cfg(test)]
mod tests;
