//! The whole-body QP's tasks and constraints, one file each, one interface ([`Task`]), as
//! mc_rtc's tasks are: a behaviour is a small type that resets at a plan state's entry and adds
//! its rows (with their weights or as hard rows) every cycle. The [`super::Controller`] sets
//! each task's inputs (its targets, this cycle's contact commands) and calls them in a fixed
//! order; the order matters only for floating-point summation in the QP's Hessian.
//!
//! - [`posture::PostureTask`]: joints towards half-sitting.
//! - [`com::ComTask`]: the CoM towards the Chebyshev CoM, at a bounded reference speed.
//! - [`orientation::OrientationTask`]: the base's orientation, the torso's tilt.
//! - [`contact::ContactTasks`]: each contact of the state by its role (held, regulated,
//!   sliding, swinging, approaching), with normal-force and CoP admittance.
//! - [`release::ReleaseTask`]: departing contacts unloaded, then lifted off.
//! - [`free_limb::FreeLimbTask`]: limbs without contact hold their pose.
//! - [`joint_limits::JointLimits`]: joint position (velocity damper) and velocity bounds.

pub mod com;
pub mod contact;
pub mod free_limb;
pub mod joint_limits;
pub mod orientation;
pub mod posture;
pub mod release;

use nalgebra::{DVector, Isometry3, Matrix3xX, Matrix6xX, UnitQuaternion, Vector3};

use planner::robot::{RobotData, RobotModel};

use super::settings::ControllerSettings;
use super::wbc::WholeBodyQp;

/// What every task reads in a cycle: the model, the kinematics at the estimated configuration,
/// the settings, and shared Jacobian buffers (no allocation per cycle).
pub struct TaskContext<'a> {
    pub model: &'a RobotModel,
    /// The estimated configuration `q`.
    pub q: &'a DVector<f64>,
    /// Kinematics at `q` (mutable: the CoM Jacobian refreshes its subtree masses).
    pub data: &'a mut RobotData,
    pub settings: &'a ControllerSettings,
    /// The estimated floating-base pose.
    pub base_pose_world: Isometry3<f64>,
    pub scratch: &'a mut Jacobians,
}

/// Jacobian buffers shared by the tasks, sized for the model once.
#[derive(Clone, Debug)]
pub struct Jacobians {
    pub frame: Matrix6xX<f64>,
    pub local: Matrix6xX<f64>,
    pub com: Matrix3xX<f64>,
}

impl Jacobians {
    pub fn new(nv: usize) -> Self {
        Self {
            frame: Matrix6xX::zeros(nv),
            local: Matrix6xX::zeros(nv),
            com: Matrix3xX::zeros(nv),
        }
    }
}

/// One behaviour of the whole-body QP.
pub trait Task {
    /// The task's name in reports.
    fn name(&self) -> &'static str;
    /// A plan state begins: forget what was taken from the previous one.
    fn on_state_entry(&mut self) {}
    /// Adds this cycle's rows to `qp`.
    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp);
}

/// The world angular velocity that turns `actual` towards `goal`, `K log(R_goal R_actualᵀ)`,
/// capped at the tracking speed limit, rad/s.
pub fn tracking_angular_velocity(
    s: &ControllerSettings,
    goal: &UnitQuaternion<f64>,
    actual: &UnitQuaternion<f64>,
) -> Vector3<f64> {
    ((goal * actual.inverse()).scaled_axis() * s.trajectory_gain_per_s)
        .cap_magnitude(s.max_tracking_angular_speed_radps)
}

/// `out = [Rᵀ J_lin; Rᵀ J_ang]`: a world-aligned 6 × nv Jacobian in the patch frame
/// (`r_inv = Rᵀ`), so that each local axis is one task row.
pub fn rotate_rows_into(
    jac: &Matrix6xX<f64>,
    r_inv: &UnitQuaternion<f64>,
    out: &mut Matrix6xX<f64>,
) {
    let r = r_inv.to_rotation_matrix();
    for col in 0..jac.ncols() {
        let lin = r * Vector3::new(jac[(0, col)], jac[(1, col)], jac[(2, col)]);
        let ang = r * Vector3::new(jac[(3, col)], jac[(4, col)], jac[(5, col)]);
        for a in 0..3 {
            out[(a, col)] = lin[a];
            out[(3 + a, col)] = ang[a];
        }
    }
}

/// The normal admittance gain of a contact regulated to `f_target` N: `force_admittance_mps_per_n`
/// scaled by `admittance_force_scale_n / |f_target|` above the scale (see the setting).
pub fn regulated_admittance_gain(s: &ControllerSettings, f_target: f64) -> f64 {
    s.force_admittance_mps_per_n * (s.admittance_force_scale_n / f_target.abs()).min(1.0)
}

/// Below this measured normal force a patch is treated as not touching: its tilt is tracked
/// by pose, not by CoP admittance, N.
pub const TOUCH_FORCE_N: f64 = 1.0;
