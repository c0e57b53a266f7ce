//! The contacts of the current state, each by its role ([`ContactRole`]):
//! - *held* (fixed, no regulated force): hard equality rows pinning the patch to its planned
//!   pose, plus a normal-force admittance push once it touches (`held_force_admittance_mps_per_n`);
//! - *regulated*, *sliding*, *approaching*: tracking rows in the patch frame, the local z row
//!   replaced by normal-force admittance through an integrating reference height, the tilt rows
//!   by CoP admittance once touching (Samadi 2021, §IV-B; [`crate::control::admittance`]);
//! - *swinging*: tracking rows only.

use nalgebra::{Isometry3, Vector3};

use planner::robot::{frame_jacobian, FrameId};

use super::{rotate_rows_into, Task, TaskContext, TOUCH_FORCE_N};
use crate::control::admittance;
use crate::control::estimator::PatchWrench;
use crate::control::output::ContactRole;
use crate::control::wbc::WholeBodyQp;

/// How far the admittance's reference height may run ahead of the patch, m.
const ADMITTANCE_WINDOW_M: f64 = 0.01;

/// What the controller asks of one contact this cycle.
#[derive(Clone, Copy, Debug)]
pub struct ContactCommand {
    /// Index of the contact in the state's `contacts`.
    pub contact: usize,
    /// The robot surface (index of the controller's surface slots) and its frame.
    pub slot: usize,
    pub frame: FrameId,
    pub role: ContactRole,
    /// The plan's contact pose: the contact plane, world.
    pub plane_world: Isometry3<f64>,
    /// Where the patch should be, and its feed-forward velocity, world.
    pub goal_world: Isometry3<f64>,
    pub velocity_ff_world_mps: Vector3<f64>,
    pub angular_velocity_ff_world_radps: Vector3<f64>,
    /// The Chebyshev QP's wrench (patch frame) and whether the contact is in its balance set.
    pub desired_force_local_n: Vector3<f64>,
    pub desired_torque_local_nm: Vector3<f64>,
    pub in_balance: bool,
    /// The normal force to regulate, N.
    pub normal_force_target_n: f64,
    /// The normal admittance gain, m/s per N (the regulated gain at this target, or softened).
    pub normal_admittance_gain_mps_per_n: f64,
    pub measured: Option<PatchWrench>,
    /// A held contact whose normal force is regulated (admittance rows instead of hard ones).
    pub regulate_held: bool,
}

/// The current state's contacts.
#[derive(Clone, Debug)]
pub struct ContactTasks {
    /// This cycle's commands, set by the controller before [`Task::add_rows`].
    pub commands: Vec<ContactCommand>,
    /// Per surface slot: the admittance's reference height along the plane's normal, m.
    normal_ref_m: Vec<Option<f64>>,
}

impl ContactTasks {
    pub fn new(n_surfaces: usize) -> Self {
        Self {
            commands: Vec::with_capacity(n_surfaces),
            normal_ref_m: vec![None; n_surfaces],
        }
    }
}

impl Task for ContactTasks {
    fn name(&self) -> &'static str {
        "contacts"
    }

    fn on_state_entry(&mut self) {
        self.normal_ref_m.iter_mut().for_each(|o| *o = None);
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        for c in &self.commands {
            frame_jacobian(cx.model, cx.data, c.frame, &mut cx.scratch.frame);
            let pose = cx.data.pose_world_frame[c.frame.0];
            if c.role == ContactRole::Held && !c.regulate_held {
                held_rows(cx, qp, c, &pose);
            } else {
                let height_ref = &mut self.normal_ref_m[c.slot];
                tracked_rows(cx, qp, c, &pose, height_ref);
            }
        }
    }
}

/// A held contact: `J v = K e + push n` as hard rows. The push is the normal-force admittance
/// once the patch touches (gain `held_force_admittance_mps_per_n`, 0 by default: a held foot
/// keeps what the closed chain gives it): it cannot move into the surface, so the push
/// integrates into the joint targets and the servos press harder, until the measured normal
/// force is the Chebyshev QP's. (A held contact planned near its force bound is regulated
/// instead, [`ContactCommand::regulate_held`]: pinned by these rows, a push can only move it
/// away by `push / K`, 5 mm.)
fn held_rows(
    cx: &mut TaskContext<'_>,
    qp: &mut WholeBodyQp,
    c: &ContactCommand,
    pose: &Isometry3<f64>,
) {
    let s = cx.settings;
    let g = s.fixed_contact_gain_per_s;
    let e_pos = c.goal_world.translation.vector - pose.translation.vector;
    let e_rot = (c.goal_world.rotation * pose.rotation.inverse()).scaled_axis();
    let push = match c
        .measured
        .filter(|w| c.in_balance && w.force_local_n.z > TOUCH_FORCE_N)
    {
        Some(w) => {
            let normal = c.plane_world.rotation * Vector3::z();
            normal
                * admittance::normal_velocity_mps(
                    cx.settings.held_force_admittance_mps_per_n,
                    c.desired_force_local_n.z,
                    w.force_local_n.z,
                    s.max_held_admittance_speed_mps,
                )
        }
        None => Vector3::zeros(),
    };
    let rhs = [
        g * e_pos.x + push.x,
        g * e_pos.y + push.y,
        g * e_pos.z + push.z,
        g * e_rot.x,
        g * e_rot.y,
        g * e_rot.z,
    ];
    qp.add_equality_rows(&cx.scratch.frame, &rhs);
}

/// A tracked contact: feed-forward plus capped proportional tracking in the patch frame; for
/// every role but a swing, normal-force admittance on the local z row and CoP admittance on the
/// tilt rows once touching.
fn tracked_rows(
    cx: &mut TaskContext<'_>,
    qp: &mut WholeBodyQp,
    c: &ContactCommand,
    pose: &Isometry3<f64>,
    height_ref_m: &mut Option<f64>,
) {
    let s = cx.settings;
    let e_pos = c.goal_world.translation.vector - pose.translation.vector;
    let e_rot = (c.goal_world.rotation * pose.rotation.inverse()).scaled_axis();
    let v_world = c.velocity_ff_world_mps
        + (e_pos * s.trajectory_gain_per_s).cap_magnitude(s.max_tracking_speed_mps);
    let w_world = c.angular_velocity_ff_world_radps
        + (e_rot * s.trajectory_gain_per_s).cap_magnitude(s.max_tracking_angular_speed_radps);
    let r_inv = pose.rotation.inverse();
    let v_local = r_inv * v_world;
    let w_local = r_inv * w_world;
    let mut target = [
        v_local.x, v_local.y, v_local.z, w_local.x, w_local.y, w_local.z,
    ];
    let mut weight = [s.trajectory_weight; 6];
    if c.role != ContactRole::Swing {
        let f_n = c.measured.map_or(0.0, |w| w.force_local_n.z);
        let v_adm = admittance::normal_velocity_mps(
            c.normal_admittance_gain_mps_per_n,
            c.normal_force_target_n,
            f_n,
            s.max_admittance_speed_mps,
        );
        // The height is measured from the plan's contact plane, not from the (moving) goal: the
        // reference integrates the admittance in a fixed frame, so the fading state-entry offset
        // of a sliding contact, which holds the estimation error along the normal, does not pull
        // the patch off.
        let normal = c.plane_world.rotation * Vector3::z();
        let height = normal.dot(&(pose.translation.vector - c.plane_world.translation.vector));
        // The local z row: the patch normal is the goal's to within the tilt.
        target[2] = admittance::track_reference_height(
            height_ref_m,
            height,
            v_adm,
            s.control_period_s,
            s.trajectory_gain_per_s,
            ADMITTANCE_WINDOW_M,
        );
        weight[2] = s.admittance_weight;
        if let Some(w) = c.measured.filter(|w| w.force_local_n.z > TOUCH_FORCE_N) {
            let omega = admittance::cop_angular_velocity_radps(
                s.torque_admittance_radps_per_nm,
                &c.desired_torque_local_nm,
                &w.torque_local_nm,
                s.max_admittance_angular_speed_radps,
            );
            target[3] = omega[0];
            target[4] = omega[1];
            weight[3] = s.admittance_weight;
            weight[4] = s.admittance_weight;
        }
    }
    rotate_rows_into(&cx.scratch.frame, &r_inv, &mut cx.scratch.local);
    qp.add_task_rows(&cx.scratch.local, &target, &weight);
}
