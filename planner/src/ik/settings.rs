//! Settings of the whole-body IK: weights, tolerances, step bounds, collision margins.

use crate::error::InvalidValue;

/// Settings of [`super::WholeBodyIk`], with defaults in one place and a [`IkSettings::validate`].
#[derive(Clone, Debug, PartialEq)]
pub struct IkSettings {
    /// Cap on the QP iterations (one QP and one `integrate` each). Default 100.
    pub max_iterations: usize,
    /// Damping `λ` of `½ λ ‖Δv‖²` on every velocity coordinate. Default 1e-3.
    pub damping: f64,
    /// Weight of the pull of the joints towards the posture given to `solve` (usually
    /// half-sitting): `½ μ ‖Δq − (q_posture − q)‖²`, diagonal. Default 1e-6 (it biases the
    /// tasks by about `μ / w` of the posture gap).
    pub posture_weight: f64,
    /// Slack weight `w` of a contact's task rows. Default 1.
    pub contact_weight: f64,
    /// Factor on `contact_weight` for support contacts (normal within 45° of vertical): the
    /// posture gives up a hand before a foot. Default 100.
    pub support_weight_factor: f64,
    /// Slack weight of the CoM rows. Default 10.
    pub com_weight: f64,
    /// A contact is reached when its position error is below this, m. Default 1e-3.
    pub position_tolerance_m: f64,
    /// ... and its orientation error below this, rad. Default 0.01.
    pub angle_tolerance_rad: f64,
    /// The CoM is reached within this, m. Default 1e-3.
    pub com_tolerance_m: f64,
    /// Largest change of a joint (and of the base orientation) per iteration, rad. Default 0.2.
    pub max_step_rad: f64,
    /// Largest change of the base position per iteration, m. Default 0.05.
    pub max_step_m: f64,
    /// Minimum distance kept between robot shapes, and to obstacles, m. Default 0.005.
    pub collision_margin_m: f64,
    /// Pairs closer than this get a linearised distance constraint, m. Default 0.05.
    pub collision_activation_m: f64,
    /// The links carrying a contact surface are meant to touch the environment: they get no
    /// avoidance constraint, and count as colliding only beyond this depth, m. Default 0.005.
    pub contact_penetration_tolerance_m: f64,
    /// Limit avoidance: the IK first solves with every joint's limits tightened by this much
    /// on each side (rad, or m for a prismatic joint); only when that does not reach does it go
    /// on from there with the full range. Default [`DEFAULT_JOINT_LIMIT_MARGIN_RAD`].
    pub joint_limit_margin_rad: f64,
}

/// Default of [`IkSettings::joint_limit_margin_rad`] and of the joint-limit check of
/// `planner validate` (0.03 rad ≈ 1.7°).
pub const DEFAULT_JOINT_LIMIT_MARGIN_RAD: f64 = 0.03;

impl Default for IkSettings {
    fn default() -> Self {
        Self {
            max_iterations: 100,
            damping: 1e-3,
            posture_weight: 1e-6,
            contact_weight: 1.0,
            support_weight_factor: 100.0,
            com_weight: 10.0,
            position_tolerance_m: 1e-3,
            angle_tolerance_rad: 0.01,
            com_tolerance_m: 1e-3,
            max_step_rad: 0.2,
            max_step_m: 0.05,
            collision_margin_m: 0.005,
            collision_activation_m: 0.05,
            contact_penetration_tolerance_m: 0.005,
            joint_limit_margin_rad: DEFAULT_JOINT_LIMIT_MARGIN_RAD,
        }
    }
}

impl IkSettings {
    /// Checks every field, naming the first bad one.
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.max_iterations == 0 {
            return Err(InvalidValue::new("max_iterations", "must be at least 1"));
        }
        let positive = [
            ("damping", self.damping),
            ("contact_weight", self.contact_weight),
            ("support_weight_factor", self.support_weight_factor),
            ("com_weight", self.com_weight),
            ("position_tolerance_m", self.position_tolerance_m),
            ("angle_tolerance_rad", self.angle_tolerance_rad),
            ("com_tolerance_m", self.com_tolerance_m),
            ("max_step_rad", self.max_step_rad),
            ("max_step_m", self.max_step_m),
            ("collision_activation_m", self.collision_activation_m),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new(name, format!("must be > 0, got {v}")));
            }
        }
        let non_negative = [
            ("posture_weight", self.posture_weight),
            ("collision_margin_m", self.collision_margin_m),
            (
                "contact_penetration_tolerance_m",
                self.contact_penetration_tolerance_m,
            ),
            ("joint_limit_margin_rad", self.joint_limit_margin_rad),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(InvalidValue::new(name, format!("must be ≥ 0, got {v}")));
            }
        }
        if self.collision_margin_m >= self.collision_activation_m {
            return Err(InvalidValue::new(
                "collision_margin_m",
                "must be below collision_activation_m",
            ));
        }
        Ok(())
    }
}
