//! Robot model from URDF plus description file, and the rigid-body algorithms on it (Model/Data split).
//!
//! Read [`model`] for the tree and frame conventions, [`configuration`] for the layout of `q` and `v`,
//! [`jacobian`] for the Jacobian layout and [`description`] for the contact-surface convention.

pub mod check;
pub mod check_gaps;
pub mod check_pairs;
pub mod check_sole;
pub mod check_support;
pub mod collision;
pub mod com;
pub mod configuration;
pub mod crba;
pub mod data;
pub mod description;
pub mod error;
pub mod fk;
pub mod jacobian;
pub mod loader;
pub mod mesh;
pub mod model;
pub mod rnea;
pub mod spatial;
pub mod statics;

#[cfg(test)]
pub(crate) mod test_util;

pub use collision::{ClosestPair, Environment, Obstacle, Proximity, RobotCollision, Separation};
pub use com::{center_of_mass, com_jacobian};
pub use configuration::{integrate, integrate_into, neutral};
pub use crba::crba;
pub use data::RobotData;
pub use description::{description_file, load_robot, LoadedRobot, RobotDescription};
pub use error::RobotError;
pub use fk::forward_kinematics;
pub use jacobian::{frame_jacobian, point_jacobian};
pub use loader::{load_urdf_file, load_urdf_str, BaseType, LoadOptions, LoadWarning, LoadedModel};
pub use model::{FrameId, JointType, RobotModel};
pub use rnea::rnea;
pub use statics::{PointWrench, Statics};
