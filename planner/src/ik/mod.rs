//! Whole-body inverse kinematics for multi-contact stances: contact-surface and CoM targets,
//! joint limits and collision avoidance, by iterated QPs on [`crate::qp`].

mod result;
mod seed;
mod settings;
mod solver;
mod target;

pub use result::{describe_shortfalls, ContactResidual, IkResult, IkStatus, Shortfall};
pub use seed::{seed_configuration, solve_from_half_sitting};
pub use settings::{IkSettings, DEFAULT_JOINT_LIMIT_MARGIN_RAD};
pub use solver::{joint_limit_margins, JointMargin, WholeBodyIk};
pub use target::{ContactTarget, IkTargets, TargetMode};

#[cfg(test)]
mod tests;
