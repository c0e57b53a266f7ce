//! The CoM task: `ċ* = ċ_ref + K_c (c* − c) − D (ċ − ċ_ref)` (Samadi 2021, §IV-A's CoM task; the
//! damping `D` off by default), with `c_ref` the
//! Chebyshev CoM approached at a bounded speed and `c*` that reference moved by the
//! force-to-CoM loop ([`crate::control::com_force`]).

use nalgebra::Vector3;

use planner::robot::com_jacobian;

use super::{Task, TaskContext};
use crate::control::settings::ControllerSettings;
use crate::control::wbc::WholeBodyQp;

/// The CoM reference, its feed-forward and the CoM task's rows.
#[derive(Clone, Debug, Default)]
pub struct ComTask {
    /// The rate-limited Chebyshev CoM, world, m.
    reference: Option<Vector3<f64>>,
    /// The reference's velocity over the last cycle, m/s.
    reference_velocity_mps: Vector3<f64>,
    /// The reference's velocity low-passed, the feed-forward, m/s.
    feedforward_mps: Vector3<f64>,
    /// What the task tracks this cycle: the reference plus the force-to-CoM offset, m.
    target_world_m: Vector3<f64>,
    /// The measured CoM of the last cycle, world, m, and its velocity low-passed, m/s.
    last_com_world_m: Option<Vector3<f64>>,
    com_velocity_mps: Vector3<f64>,
}

impl ComTask {
    /// Moves the reference towards `chebyshev_com` by at most `com_reference_speed_mps` over a
    /// cycle (the first cycle starts on it); returns the new reference.
    pub fn approach(
        &mut self,
        s: &ControllerSettings,
        chebyshev_com: Vector3<f64>,
    ) -> Vector3<f64> {
        let max_step = s.com_reference_speed_mps * s.control_period_s;
        let reference = match self.reference {
            None => chebyshev_com,
            Some(r) => {
                let step = chebyshev_com - r;
                let n = step.norm();
                if n > max_step {
                    r + step * (max_step / n)
                } else {
                    chebyshev_com
                }
            }
        };
        self.reference_velocity_mps = self
            .reference
            .map_or(Vector3::zeros(), |r| (reference - r) / s.control_period_s);
        self.reference = Some(reference);
        reference
    }

    /// The CoM the task tracks this cycle (the reference plus an offset), world, m.
    pub fn set_target(&mut self, target_world_m: Vector3<f64>) {
        self.target_world_m = target_world_m;
    }

    pub fn target_world_m(&self) -> Vector3<f64> {
        self.target_world_m
    }
}

impl Task for ComTask {
    fn name(&self) -> &'static str {
        "com"
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        let s = cx.settings;
        com_jacobian(cx.model, cx.data, &mut cx.scratch.com);
        let com = cx.data.com_world;
        // The reference's own velocity, low-passed, as feed-forward: without it the CoM trailed a
        // reference moving at 3 cm/s by v / K_c and more (4.1 cm in the corridor's unloads, 1.5
        // cm with it); raw, the cycle-to-cycle wander of the co-wiping Chebyshev CoM reached the
        // hands (2.0 N RMS against 0.55 N low-passed at 0.5 s).
        let a = s.control_period_s / (s.com_feedforward_time_constant_s + s.control_period_s);
        let feedforward = self.feedforward_mps * (1.0 - a) + self.reference_velocity_mps * a;
        self.feedforward_mps = feedforward;
        // Optional damping of the measured CoM velocity's deviation from the reference's
        // (`com_velocity_damping`, 0 by default): on a robot that tracks its targets it lowers
        // the loop's gain to K_c / (1 + D); on compliant ankles it damps the sway the position
        // loop cannot see (JVRC-1 on one foot swayed ±4 cm at about 1 Hz until it fell, ±5 mm
        // at D = 1; HRP-4's foot slides then lost their force: docs/limitations.md).
        let a_v = s.control_period_s / (s.com_velocity_time_constant_s + s.control_period_s);
        if let Some(last) = self.last_com_world_m {
            let raw = (com - last) / s.control_period_s;
            self.com_velocity_mps = self.com_velocity_mps * (1.0 - a_v) + raw * a_v;
        }
        self.last_com_world_m = Some(com);
        let damping = (self.com_velocity_mps - feedforward) * s.com_velocity_damping;
        let v = feedforward + (self.target_world_m - com) * s.com_gain_per_s - damping;
        qp.add_task_rows(&cx.scratch.com, &[v.x, v.y, v.z], &[s.com_weight; 3]);
    }
}
