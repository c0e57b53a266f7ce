//! Joint position limits as a velocity damper and velocity limits, on the commanded targets:
//! `(q_lo + m − q_ref) K ≤ v ≤ (q_hi − m − q_ref) K`, within `± v_max`. From the *targets*,
//! not the encoders: a position-controlled joint lags its target by what its servo needs to
//! carry the load.

use crate::control::settings::ControllerSettings;
use crate::control::wbc::WholeBodyQp;

/// One actuated joint's indices and limits.
#[derive(Clone, Copy, Debug)]
pub struct JointSlot {
    pub q: usize,
    pub v: usize,
    pub lower: f64,
    pub upper: f64,
    /// The velocity limit the controller uses (a fraction of the URDF's), rad/s.
    pub max_velocity: f64,
}

/// The joints' bounds in the whole-body QP.
#[derive(Clone, Debug)]
pub struct JointLimits {
    pub joints: Vec<JointSlot>,
}

impl JointLimits {
    /// Bounds every joint's velocity given the current targets `q_ref` (backend order).
    pub fn apply(&self, s: &ControllerSettings, q_ref: &[f64], qp: &mut WholeBodyQp) {
        for (slot, &q_ref) in self.joints.iter().zip(q_ref) {
            let m = s.position_limit_margin_rad;
            let k_lim = s.joint_limit_gain_per_s;
            let mut lo = ((slot.lower + m - q_ref) * k_lim).max(-slot.max_velocity);
            let mut hi = ((slot.upper - m - q_ref) * k_lim).min(slot.max_velocity);
            if lo > hi {
                if q_ref < slot.lower + m {
                    lo = hi;
                } else {
                    hi = lo;
                }
            }
            qp.set_bounds(slot.v, lo, hi);
        }
    }

    /// Integrates `v` over `dt` into the targets, clamped to the limits.
    pub fn integrate(&self, v: &nalgebra::DVector<f64>, dt: f64, targets: &mut [f64]) {
        for (slot, target) in self.joints.iter().zip(targets.iter_mut()) {
            *target = (*target + v[slot.v] * dt).clamp(slot.lower, slot.upper);
        }
    }
}
