//! The whole-body admittance controller (Samadi 2021, §III–IV): every 5 ms, from the sensors
//! only, estimate the base, run the plan's state machine, balance the current contact set with
//! the Chebyshev QP, turn its CoM and wrenches into tasks (CoM, admittance, trajectories,
//! posture) of a velocity-level whole-body QP, and send joint position targets.
//!
//! - [`estimator`]: base pose from the IMU tilt and the kinematics anchored on fixed contacts;
//!   contact wrenches at the patches.
//! - [`fsm`]: the plan runner (states, completion, each contact's role).
//! - [`lifecycle`]: a state's entry (entry offsets, pre-moves, ramp starts), a removal's
//!   settling and release.
//! - [`tasks`]: the whole-body QP's tasks, one file each behind one interface
//!   ([`tasks::Task`]), and the joint limits.
//! - [`balance`]: the online Chebyshev QP (estimated friction, warm start).
//! - [`admittance`]: wrench errors to contact-surface velocities (normal force, CoP).
//! - [`com_force`]: regulated support forces to an offset of the CoM reference.
//! - [`wbc`]: the whole-body QP.
//! - [`friction`]: online friction estimation (eq. 40–42).
//! - [`safety`]: stop and hold, with a reason.
//! - [`clock`]: the injected clock the stages are timed with.
//! - [`Controller`] sequences them (estimator → plan runner → friction → balance → tasks → QP →
//!   safety → output); [`run`] drives a [`crate::backend::Robot`].
//!
//! Use:
//!
//! ```text
//! let robot = planner::robot::load_robot(description_path, &LoadOptions::default())?;
//! let plan = planner::plan::load_plan_file(plan_path)?;
//! let mut controller = Controller::new(&robot.model, &robot.description, plan,
//!                                      ControllerSettings::default())?;
//! // The backend's joint_names() must equal controller.joint_names() (the model's actuated
//! // joints in model order) and its control_period_s() the settings' (5 ms).
//! let summary = run(&mut backend, &mut controller, &RunOptions::default(), |out, _encoders, _robot| { log(out); true })?;
//! // or, cycle by cycle: let out: &CycleOutput = controller.cycle(&sensors);
//! //                     backend.write_targets(&out.targets)?;
//! ```
//!
//! Every cycle reads only the [`crate::backend::Sensors`] (encoders, F/T in their own frames,
//! IMU), the plan and the robot model. Per contact the roles are ([`ContactRole`]): fixed
//! contacts without a regulated force are *held* (hard equality rows; the base estimate is
//! anchored on them); fixed contacts with a regulated force and sliding contacts get normal and
//! CoP admittance plus tangential tracking; an added contact swings on its trajectory and then
//! approaches under admittance until its completion force; a removed one lifts off
//! ([`ControllerSettings::release_lift_m`]); limbs without contact hold their pose.
//!
//! Allocation: every buffer is kept between cycles (the stance is rebuilt in place, the active
//! sets have their room reserved); a cycle allocates only when a state begins with a contact
//! set the controller has not held before. `tests.rs` asserts that no other cycle of the example
//! plan allocates, with a counting allocator, and that a replay of the recorded sensors with a
//! [`clock::FrozenClock`] reproduces every output bit for bit.

pub mod admittance;
pub mod balance;
pub mod clock;
pub mod com_force;
mod controller;
mod error;
pub mod estimator;
pub mod friction;
pub mod fsm;
pub mod lifecycle;
mod output;
mod run;
pub mod safety;
mod settings;
pub mod tasks;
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
pub use settings::{ControllerSettings, RobotScale};
