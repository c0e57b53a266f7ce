//! The contacts a state removes. While the CoM moves over the remaining contacts (the state's
//! settling, [`crate::control::lifecycle`]) a departing patch stays held in place and is
//! unloaded under admittance, its normal force regulated from its load at the state's start
//! down to 0 N in step with the CoM (the paper's release: unload, then remove); then it lifts
//! off along its normal over the first half of the state (`release_lift_m`).
//!
//! Held rigidly instead, two position-controlled feet keep whatever split the closed chain gives
//! them (the slope foot still carried 180–300 N with the CoM over the other foot, and the robot
//! tipped towards it at lift-off); lifting a loaded foot at once drops the robot onto the other.

use nalgebra::{Isometry3, Vector3};

use planner::robot::{frame_jacobian, FrameId};

use super::{regulated_admittance_gain, rotate_rows_into, Task, TaskContext};
use crate::control::admittance;
use crate::control::estimator::PatchWrench;
use crate::control::wbc::WholeBodyQp;

/// One departing contact this cycle.
#[derive(Clone, Copy, Debug)]
pub struct ReleaseCommand {
    /// Index of the contact among the state's removed ones.
    pub removed: usize,
    pub slot: usize,
    pub frame: FrameId,
    /// Where the plan had the contact (the previous state's pose), world.
    pub start_world: Isometry3<f64>,
    pub measured: Option<PatchWrench>,
    /// Where the patch is asked to be: written by [`Task::add_rows`], for the report.
    pub goal_world: Isometry3<f64>,
}

/// Where the removal stands, set by the controller each cycle.
#[derive(Clone, Copy, Debug, Default)]
pub struct ReleasePhase {
    /// The CoM is still moving over the remaining contacts: unload, do not lift.
    pub settling: bool,
    /// How far the unload has got, 0 → 1.
    pub progress: f64,
    /// Time in the state (its clock, held while settling) and the state's duration, s.
    pub time_in_state_s: f64,
    pub state_duration_s: f64,
}

/// The departing contacts of the current state.
#[derive(Clone, Debug)]
pub struct ReleaseTask {
    pub commands: Vec<ReleaseCommand>,
    pub phase: ReleasePhase,
    /// Per surface slot: the measured normal force the unload starts from (N), taken at the
    /// first cycle of the removal state.
    unload_from_n: Vec<Option<f64>>,
}

impl ReleaseTask {
    pub fn new(n_surfaces: usize) -> Self {
        Self {
            commands: Vec::with_capacity(n_surfaces),
            phase: ReleasePhase::default(),
            unload_from_n: vec![None; n_surfaces],
        }
    }
}

impl Task for ReleaseTask {
    fn name(&self) -> &'static str {
        "release"
    }

    fn on_state_entry(&mut self) {
        self.unload_from_n.iter_mut().for_each(|o| *o = None);
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        let phase = self.phase;
        for c in &mut self.commands {
            frame_jacobian(cx.model, cx.data, c.frame, &mut cx.scratch.frame);
            let pose = cx.data.pose_world_frame[c.frame.0];
            c.goal_world = if phase.settling {
                let from = &mut self.unload_from_n[c.slot];
                unload_rows(cx, qp, c, &pose, from, phase.progress);
                c.start_world
            } else {
                lift_rows(cx, qp, c, &pose, &phase)
            };
        }
    }
}

/// Held like a fixed contact (equality rows, in the patch frame), except along the normal,
/// which moves at the admittance velocity towards `f0 (1 − progress)`: the patch cannot move
/// into the surface, so that integrates into the joint targets and the load shifts. Its tilt
/// stays pinned: its CoP is wherever the closed chain puts it. Driven to the patch centre
/// (CoP admittance, as it was), a foot carrying the robot alone while the other barely touches
/// holds the CoM over its own centre: the ankle turns the robot about it, away from the other
/// foot (the platform step-up's floor foot lifted the platform foot off in 0.2 s, and the CoM
/// never left it).
fn unload_rows(
    cx: &mut TaskContext<'_>,
    qp: &mut WholeBodyQp,
    c: &ReleaseCommand,
    pose: &Isometry3<f64>,
    unload_from_n: &mut Option<f64>,
    progress: f64,
) {
    let s = cx.settings;
    let f_n = c.measured.map_or(0.0, |w| w.force_local_n.z);
    let f0 = *unload_from_n.get_or_insert(f_n.max(0.0));
    let f_target = f0 * (1.0 - progress);
    let v_adm = admittance::normal_velocity_mps(
        regulated_admittance_gain(s, f_target),
        f_target,
        f_n,
        s.max_admittance_speed_mps,
    );
    let g = s.fixed_contact_gain_per_s;
    let start = c.start_world;
    let r_inv = pose.rotation.inverse();
    let e_local = r_inv * (start.translation.vector - pose.translation.vector);
    let e_rot_local = r_inv * (start.rotation * pose.rotation.inverse()).scaled_axis();
    let rhs = [
        g * e_local.x,
        g * e_local.y,
        v_adm,
        g * e_rot_local.x,
        g * e_rot_local.y,
        g * e_rot_local.z,
    ];
    rotate_rows_into(&cx.scratch.frame, &r_inv, &mut cx.scratch.local);
    qp.add_equality_rows(&cx.scratch.local, &rhs);
}

/// Lifted off along the normal over the first half of the state; returns the goal.
fn lift_rows(
    cx: &mut TaskContext<'_>,
    qp: &mut WholeBodyQp,
    c: &ReleaseCommand,
    pose: &Isometry3<f64>,
    phase: &ReleasePhase,
) -> Isometry3<f64> {
    let s = cx.settings;
    let start = c.start_world;
    let normal = start.rotation * Vector3::z();
    let half = 0.5 * phase.state_duration_s;
    let t = phase.time_in_state_s;
    let s_lift = (t / half).min(1.0);
    let mut goal = start;
    goal.translation.vector += normal * s.release_lift_m * s_lift;
    let v_ff = if t < half {
        normal * s.release_lift_m / half
    } else {
        Vector3::zeros()
    };
    let v_world =
        v_ff + (goal.translation.vector - pose.translation.vector) * s.trajectory_gain_per_s;
    let w_world = (goal.rotation * pose.rotation.inverse()).scaled_axis() * s.trajectory_gain_per_s;
    let target = [
        v_world.x, v_world.y, v_world.z, w_world.x, w_world.y, w_world.z,
    ];
    qp.add_task_rows(&cx.scratch.frame, &target, &[s.trajectory_weight; 6]);
    goal
}
