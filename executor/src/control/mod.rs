//! The whole-body admittance controller (Samadi 2021, §III–IV): every 5 ms, from the sensors
//! only, estimate the base, run the plan's state machine, balance the current contact set with
//! the Chebyshev QP, turn its CoM and wrenches into tasks (CoM, admittance, trajectories,
//! posture) of a velocity-level whole-body QP, and send joint position targets.
//!
//! - [`estimator`]: base pose from the IMU tilt and the kinematics anchored on fixed contacts;
//!   contact wrenches at the patches.
//! - [`fsm`]: the plan runner (states, completion, trajectories, force ramps).
//! - [`balance`]: the online Chebyshev QP (estimated friction, warm start).
//! - [`wbc`]: the whole-body QP.
//! - [`friction`]: online friction estimation (eq. 40–42).
//! - [`safety`]: stop and hold, with a reason.
//! - [`Controller`] ties them together; [`run`] drives a [`crate::backend::Robot`].

pub mod balance;
mod controller;
mod error;
pub mod estimator;
pub mod friction;
pub mod fsm;
mod output;
mod run;
pub mod safety;
mod settings;
pub mod wbc;

#[cfg(test)]
pub(crate) mod test_robot;
#[cfg(test)]
pub(crate) mod test_support;
#[cfg(test)]
mod tests;

pub use controller::Controller;
pub use error::ControlError;
pub use output::{
    BalanceReport, ContactReport, ContactRole, CycleOutput, CycleStatus, StageTimings,
};
pub use run::{run, RunOptions, RunSummary};
pub use safety::StopReason;
pub use settings::ControllerSettings;
