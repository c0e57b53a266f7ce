//! The cycle's report: the initial output, and each contact's report from its command.

use nalgebra::{Isometry3, Vector3};

use planner::balance::BalanceStatus;
use planner::plan::PlanContactMode;

use super::Controller;
use crate::backend::JointTargets;
use crate::control::fsm::PlanRunner;
use crate::control::output::{
    BalanceReport, ContactReport, ContactRole, CycleOutput, CycleStatus, StageTimings,
};

/// The output before the first cycle.
pub(super) fn initial_output(fsm: &PlanRunner, n_joints: usize) -> CycleOutput {
    let first = fsm.current();
    CycleOutput {
        cycle: 0,
        time_s: 0.0,
        state_index: 0,
        state_name: first.name.clone(),
        state_kind: first.kind,
        time_in_state_s: 0.0,
        state_progress: 0.0,
        status: CycleStatus::Running,
        com_measured_world_m: Vector3::zeros(),
        com_target_world_m: Vector3::from(first.com_target_world_m),
        balance: BalanceReport {
            status: BalanceStatus::Marginal,
            radius: f64::NAN,
            radius_at_measured_com: f64::NAN,
            iterations: 0,
        },
        contacts: Vec::new(),
        base_pose_world: Isometry3::identity(),
        base_anchor_residual_m: 0.0,
        base_tilt_rad: 0.0,
        whole_body_status: "optimal",
        timings: StageTimings::default(),
        targets: JointTargets {
            positions_rad: vec![0.0; n_joints],
        },
    }
}

impl Controller {
    /// Every contact's report (the state's, then the departing ones), written in place: their
    /// names reuse their buffers.
    pub(super) fn contact_reports(&mut self) {
        let state = self.fsm.current();
        let data = self.estimator.data();
        let mut n = 0;
        for cmd in &self.tasks.contacts.commands {
            let c = &state.contacts[cmd.contact];
            let friction = self.friction[cmd.slot]
                .as_ref()
                .filter(|_| c.mode == PlanContactMode::Sliding);
            let report = ContactReport {
                name: String::new(),
                role: cmd.role,
                in_balance: cmd.in_balance,
                desired_force_local_n: cmd.desired_force_local_n,
                desired_torque_local_nm: cmd.desired_torque_local_nm,
                measured_force_local_n: cmd.measured.map(|w| w.force_local_n),
                measured_torque_local_nm: cmd.measured.map(|w| w.torque_local_nm),
                normal_force_target_n: (cmd.role != ContactRole::Held)
                    .then_some(cmd.normal_force_target_n),
                friction_estimate: friction.map(|e| e.estimate()),
                friction_plan: c.friction,
                patch_position_desired_world_m: cmd.goal_world.translation.vector,
                patch_position_actual_world_m: data.pose_world_frame[cmd.frame.0]
                    .translation
                    .vector,
            };
            put_report(&mut self.output.contacts, &mut n, &c.name, report);
        }
        let removed = self.fsm.removed();
        for cmd in &self.tasks.release.commands {
            let c = &removed[cmd.removed];
            let report = ContactReport {
                name: String::new(),
                role: ContactRole::Released,
                in_balance: false,
                desired_force_local_n: Vector3::zeros(),
                desired_torque_local_nm: Vector3::zeros(),
                measured_force_local_n: cmd.measured.map(|w| w.force_local_n),
                measured_torque_local_nm: cmd.measured.map(|w| w.torque_local_nm),
                normal_force_target_n: None,
                friction_estimate: None,
                friction_plan: c.friction,
                patch_position_desired_world_m: cmd.goal_world.translation.vector,
                patch_position_actual_world_m: data.pose_world_frame[cmd.frame.0]
                    .translation
                    .vector,
            };
            put_report(&mut self.output.contacts, &mut n, &c.name, report);
        }
        self.output.contacts.truncate(n);
    }
}

/// Writes `report` (named `name`) at index `*n` of `list`, reusing the name buffer there.
fn put_report(list: &mut Vec<ContactReport>, n: &mut usize, name: &str, mut report: ContactReport) {
    if let Some(slot) = list.get_mut(*n) {
        report.name = std::mem::take(&mut slot.name);
        report.name.clear();
        report.name.push_str(name);
        *slot = report;
    } else {
        report.name = name.to_owned();
        list.push(report);
    }
    *n += 1;
}
