//! What the contact tasks are asked this cycle: per contact of the state its role, goal and
//! feed-forward, the Chebyshev QP's wrench, the normal force to regulate and the admittance
//! gain; per departing contact its start pose and the removal's phase.

use nalgebra::Vector3;

use planner::plan::Completion;

use super::Controller;
use crate::control::com_force::MIN_NORMAL_Z;
use crate::control::output::ContactRole;
use crate::control::tasks::contact::ContactCommand;
use crate::control::tasks::regulated_admittance_gain;
use crate::control::tasks::release::{ReleaseCommand, ReleasePhase};

/// A held contact planned at this fraction of its upper normal-force bound or more has its
/// load regulated to the Chebyshev QP's.
const NEAR_BOUND_FRACTION: f64 = 0.75;

impl Controller {
    /// The state's contacts' commands ([`ContactCommand`]).
    pub(super) fn contact_commands(&mut self, time: f64, t_state: f64) {
        let s = &self.settings;
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        // While the force-to-CoM loop acts (enabled, and this cycle found regulated supports),
        // a fixed support's load is the CoM's to move: its own admittance runs at the gain of a
        // support carrying half the weight (a foot unloaded to 38 N at the regulated gain
        // oscillated ±12 N at 4 Hz at 38 N). Not while it slides: a moving foot needs its own
        // loop (softened, one dropped from 38 to 16 N).
        let com_force_active = s.com_force_time_constant_s > 0.0 && !self.supports.is_empty();
        let commands = &mut self.tasks.contacts.commands;
        commands.clear();
        for (k, c) in state.contacts.iter().enumerate() {
            let role = self.fsm.role(k, t_state);
            let slot = self.slots[state_index][k];
            let sample = self.fsm.trajectory(&c.name).map(|tr| tr.sample_at(t_state));
            let (goal, v_ff, w_ff) = self.lifecycle.goal(c, role, slot, sample, time, t_state);
            let (f_des, tau_des, in_balance) = self.desired[k];
            // The force to regulate: a landing contact aims at its completion's force (the
            // guarded approach, "lower until 10 N"), then the regulated target, the Chebyshev
            // QP's normal force, the plan's.
            let completion_target = state.completion.iter().find_map(|x| match x {
                Completion::NormalForceReached {
                    contact, target_n, ..
                } if role == ContactRole::Approach && contact == &c.name => Some(*target_n),
                _ => None,
            });
            let f_target = completion_target
                .or_else(|| self.lifecycle.ramp_target_n(c, slot, t_state))
                .unwrap_or(if in_balance {
                    f_des.z
                } else {
                    c.force_target_local_n[2]
                });
            let plane = c.pose_world_surface();
            let soft = com_force_active
                && role == ContactRole::Regulated
                && (plane.rotation * Vector3::z()).z >= MIN_NORMAL_Z;
            // A held contact planned near its upper force bound has its load regulated to the
            // Chebyshev QP's (admittance rows, as a regulated contact): left to the closed chain,
            // an error of a few tens of newtons reaches the bound (the steep slope's rail hand,
            // planned at 131 N of 150 N, carried 171 N). Only a contact planned to carry less
            // than half the weight: the others can take what it sheds. Feet planned far below
            // their bound (HRP-4: ≤ 48 % of 800 N) keep what the chain gives them, and so does a
            // foot carrying the robot alone (JVRC-1 on one foot: 612 N, 77 % of 800 N; regulated,
            // it fell in its first weight shift).
            let planned_n = c.force_target_local_n[2];
            let near_bound = planned_n < 0.5 * self.weight_n
                && c.normal_force_bounds_n
                    .and_then(|b| b.max)
                    .is_some_and(|max| planned_n >= NEAR_BOUND_FRACTION * max);
            let gain = if soft {
                regulated_admittance_gain(s, f_target.abs().max(0.5 * self.weight_n))
            } else {
                regulated_admittance_gain(s, f_target)
            };
            commands.push(ContactCommand {
                contact: k,
                slot,
                frame: self.surfaces[slot].frame,
                role,
                plane_world: plane,
                goal_world: goal,
                velocity_ff_world_mps: v_ff,
                angular_velocity_ff_world_radps: w_ff,
                desired_force_local_n: f_des,
                desired_torque_local_nm: tau_des,
                in_balance,
                normal_force_target_n: f_target,
                normal_admittance_gain_mps_per_n: gain,
                measured: self.measured[slot],
                regulate_held: role == ContactRole::Held && near_bound && in_balance,
            });
        }
    }

    /// The departing contacts' commands and the removal's phase ([`ReleaseCommand`]).
    pub(super) fn release_commands(&mut self, t_state: f64) {
        let release = &mut self.tasks.release;
        release.commands.clear();
        for (i, c) in self.fsm.removed().iter().enumerate() {
            let Some(slot) = self.surfaces.iter().position(|s| s.name == c.name) else {
                continue;
            };
            let start = c.pose_world_surface();
            release.commands.push(ReleaseCommand {
                removed: i,
                slot,
                frame: self.surfaces[slot].frame,
                start_world: start,
                measured: self.measured[slot],
                goal_world: start,
            });
        }
        release.phase = ReleasePhase {
            settling: self.lifecycle.is_settling(),
            progress: self.lifecycle.release_progress(),
            time_in_state_s: t_state,
            state_duration_s: self.fsm.current().duration_s,
        };
    }
}
