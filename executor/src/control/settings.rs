//! The controller's documented settings: gains, weights, thresholds, with defaults and validation.

use planner::robot::{RobotDescription, RobotModel};

use super::error::ControlError;

/// Standard gravity, m/s² (the weight the defaults scale with is the robot's at it).
const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// What the controller's defaults scale with, read off the robot model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotScale {
    /// The robot's weight `m g₀`, N.
    pub weight_n: f64,
    /// Half the length of its sole (the larger half-extent of its largest contact surface), m.
    pub sole_half_length_m: f64,
}

impl RobotScale {
    /// The robot the defaults were tuned on: our HRP-4 model, 39 kg, 0.24 m long soles
    /// (docs/sources.md).
    pub const REFERENCE: RobotScale = RobotScale {
        weight_n: 39.0 * STANDARD_GRAVITY_MPS2,
        sole_half_length_m: 0.12,
    };

    /// The scale of `model` (its total mass) with `description`'s surfaces.
    pub fn of(model: &RobotModel, description: &RobotDescription) -> Self {
        let sole = description
            .surfaces
            .iter()
            .map(|s| s.half_extents_m)
            .max_by(|a, b| (a[0] * a[1]).total_cmp(&(b[0] * b[1])))
            .map_or(Self::REFERENCE.sole_half_length_m, |h| h[0].max(h[1]));
        Self {
            weight_n: model.total_mass_kg() * STANDARD_GRAVITY_MPS2,
            sole_half_length_m: sole,
        }
    }
}

/// Every gain, weight and threshold of the controller (SI units, in the names).
///
/// The paper (Samadi 2021, §IV) gives no gains for its admittance and whole-body tasks (it
/// cites Caron et al. 2019, its ref. \[25\]); the defaults here are ours, chosen for a 5 ms
/// cycle. The admittance loop `v = K (f_d − f_m)` against a contact of stiffness `k` is a
/// discrete integrator with pole `1 − K k dt`: it is stable for `K k dt < 2` and critically
/// fast at `K k dt = 1`, so `K` must be matched to the contact's stiffness as seen through the
/// joint servos: with the default `K_f = 0.002 m/(s·N)` at 5 ms the loop is critically fast at
/// `k = 10⁵ N/m` and unstable beyond `2·10⁵ N/m`.
///
/// Readable from JSON (`serde`): every field optional (the defaults below), unknown fields
/// rejected.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSettings {
    /// The control period `dt`, s (5 ms on HRP-4); [`run`](super::run) checks it against the
    /// backend's.
    pub control_period_s: f64,
    /// Normal-force admittance `K_f`: contact-surface velocity along the normal per newton of
    /// force error, m/(s·N).
    pub force_admittance_mps_per_n: f64,
    /// CoP admittance `K_τ`: patch angular velocity about its tangent axes per N·m of torque
    /// error, rad/(s·N·m).
    pub torque_admittance_radps_per_nm: f64,
    /// Largest admittance velocity along the normal (the guarded approach speed), m/s.
    pub max_admittance_speed_mps: f64,
    /// Largest admittance angular velocity, rad/s.
    pub max_admittance_angular_speed_radps: f64,
    /// CoM task gain `K_c` of `ċ* = K_c (c_Chebyshev − c)`, 1/s.
    pub com_gain_per_s: f64,
    /// The CoM task's damping of the measured CoM velocity (low-passed over
    /// `com_velocity_time_constant_s`) against the reference's: `ċ* −= D (ċ − ċ_ref)`. Off (0)
    /// by default: at 1 it steadies JVRC-1's single support but halves the loop's gain, and
    /// HRP-4's foot slides then lose their regulated force (docs/limitations.md).
    pub com_velocity_damping: f64,
    /// The low-pass of that measured CoM velocity (a finite difference of the estimate), s.
    pub com_velocity_time_constant_s: f64,
    /// Position and orientation feedback gain of trajectory and hold tasks, 1/s.
    pub trajectory_gain_per_s: f64,
    /// Largest feedback velocity of a trajectory or hold task (the feed-forward comes on top),
    /// m/s and rad/s.
    pub max_tracking_speed_mps: f64,
    pub max_tracking_angular_speed_radps: f64,
    /// Feedback gain that keeps fixed contacts on their planned poses (equality rows), 1/s.
    pub fixed_contact_gain_per_s: f64,
    /// Time constant of the low-pass on the CoM reference's velocity, the CoM task's
    /// feed-forward, s.
    pub com_feedforward_time_constant_s: f64,
    /// Posture task gain towards half-sitting, 1/s.
    pub posture_gain_per_s: f64,
    /// Task weights (dimensionless; residuals in m/s and rad/s).
    pub com_weight: f64,
    pub trajectory_weight: f64,
    pub admittance_weight: f64,
    pub posture_weight: f64,
    /// Weight of the base-orientation task (keep the pelvis at its orientation of the first
    /// cycle: a reach bends the joints, not the whole body).
    pub base_orientation_weight: f64,
    /// Weight of the torso task: the roll and pitch of the description's `torso_link` held at
    /// their values of the first cycle, its yaw free (0 disables it). Without it the chest
    /// pitch is the CoM task's cheapest joint: in simulation the paper plan's CHEST_P swung
    /// between its −0.17 rad limit and 0.85 rad, the corridor's to 0.98 rad; at weight 1 they
    /// stay within −0.08…0.14 and 0.10…0.16 rad (at 10 the paper's co-wiping hand lost its force).
    pub torso_tilt_weight: f64,
    /// Weight of the pose hold of limbs without a contact in the state.
    pub free_limb_weight: f64,
    /// Regularisation `λ ‖v‖²` of every velocity (keeps the QP strictly convex).
    pub velocity_regularization: f64,
    /// Fraction of each joint's URDF velocity limit the controller may use.
    pub velocity_limit_fraction: f64,
    /// Velocity damper of the joint position limits: `v ≤ K (q_max − m − q)` (and the mirror at
    /// the lower limit), 1/s: a joint slows down exponentially as it nears a limit instead of
    /// stopping in one cycle. Must be ≤ 1/dt.
    pub joint_limit_gain_per_s: f64,
    /// Distance kept from the joint position limits, rad.
    pub position_limit_margin_rad: f64,
    /// Friction estimation (Samadi 2021, eq. 40–41) runs above this normal force, N (0.5 N in
    /// the reference controller).
    pub friction_min_normal_force_n: f64,
    /// ... and while the contact slides faster than this (planned speed), m/s.
    pub friction_min_speed_mps: f64,
    /// Time constant of the friction low-pass, s: `γ = exp(−dt / τ)` (γ = 0.999 at 5 ms is the
    /// reference controller's τ ≈ 5 s).
    pub friction_time_constant_s: f64,
    /// Start the friction filter from its first valid measurement instead of the plan's μ.
    /// Off by default: the first measurements of a slide come while the patch still partly
    /// sticks (its tangential force short of μ f_n), and a seed from them sat 25 % below the
    /// board's μ = 1 on the simulated HRP-4, tripping the friction safety.
    pub friction_seed_with_first_measurement: bool,
    /// Safety: a sliding contact's friction estimate more than this fraction below the plan's μ
    /// (after `friction_min_samples` valid measurements) stops the motion.
    pub friction_safety_fraction: f64,
    pub friction_min_samples: usize,
    /// Safety: a regulated normal force further than this from its target, N, for longer than
    /// `force_error_duration_s`, stops the motion (the plan's tolerance is added to it).
    pub force_error_margin_n: f64,
    /// ... or further than this fraction of the target, when larger (default 0.1): a foot
    /// carrying 260 N while its CoM shift lags a ramp by a few millimetres is 10–20 N off, which
    /// is no fault; a 10 N hand off by 10 N is.
    pub force_error_fraction: f64,
    pub force_error_duration_s: f64,
    /// Safety: a normal force above its plan bound by more than this, N.
    pub force_bound_tolerance_n: f64,
    /// Safety: the base tilted further than this from its initial tilt, rad.
    pub max_base_tilt_rad: f64,
    /// Safety: the accelerometer's specific force further than this from gravity, m/s², for
    /// longer than `fall_duration_s` (free fall reads zero).
    pub max_base_acceleration_mps2: f64,
    pub fall_duration_s: f64,
    /// Safety: a fixed contact further than this from its planned pose after the base fit, m
    /// (the contact slipped or tipped).
    pub max_fixed_contact_residual_m: f64,
    /// Safety: the measured CoM further than this from the Chebyshev CoM, m.
    pub max_com_error_m: f64,
    /// Lift-off of a removed contact's limb along its surface normal, m. At 0.02 m a released
    /// hand, held there while the body shifted for the step-down, came back onto the board
    /// with 54 N and pushed the robot back on its heels.
    pub release_lift_m: f64,
    /// The CoM reference the CoM task tracks moves towards the Chebyshev CoM at most this fast,
    /// m/s: a new contact set's Chebyshev CoM can be centimetres away from the last one's.
    pub com_reference_speed_mps: f64,
    /// A state that removes a contact waits, its clock held at 0 and the limb still down,
    /// until the CoM reference is within this of the Chebyshev CoM of the remaining contacts
    /// and the measured CoM within twice this of the reference, m.
    pub com_settle_tolerance_m: f64,
    /// Safety: longest such wait beyond the time the CoM reference needs to travel its shift at
    /// `com_reference_speed_mps` (a wide sidestep shifts the CoM 0.29 m, 5.8 s), s.
    pub com_settle_timeout_s: f64,
    /// While a removal waits, each departing contact's normal force is regulated (normal and
    /// CoP admittance, as a regulated contact) from its load at the state's start down to 0 N,
    /// in step with the CoM reference's progress towards the remaining contacts and over at
    /// least this, s; the lift waits for the end of that ramp.
    pub release_unload_duration_s: f64,
    /// ... and the wait also lasts until every departing contact's measured normal force is
    /// at most this, N.
    pub release_max_normal_force_n: f64,
    /// ... and the unload runs at most this far ahead of the measured CoM's progress towards
    /// the remaining contacts (the CoM task's residual at the end of a shift: 1.8 cm on the
    /// steep slope's first release, the departing foot then carrying nothing), m.
    pub release_com_lead_m: f64,
    /// A swinging contact whose measured normal force passes this within
    /// `landing_window_m` of its planned pose has landed: it leaves its trajectory and
    /// approaches under normal-force admittance (a guarded landing). Followed to its end, the
    /// trajectory pressed a foot that touched a 10 cm platform 2 mm early (the estimate's
    /// error) 2 mm into it: a 96 N impact with 40 N sideways (49 N, guarded), N.
    pub landing_touch_force_n: f64,
    /// How far from its planned pose a swinging contact's touch counts as its landing (nearer
    /// than the swing's start, which may still be touching), m.
    pub landing_window_m: f64,
    /// Normal-force admittance of the *held* (fixed, unregulated) contacts, m/s per N: their
    /// patch is pushed along its normal at `K (e_i − ē)` on top of the hold, `e_i` its normal
    /// force error (measured − Chebyshev), `ē` the mean over the held contacts touching, so the normal forces follow the Chebyshev QP's distribution (Kajita's foot force
    /// difference control, generalised to every fixed contact). Without it the split between
    /// the held contacts is whatever the position-controlled chain makes it: HRP-4's left foot
    /// on the μ = 0.25 slope carried 60–100 N instead of ~125 N and slid at the cone's edge.
    /// 0 turns it off, and is the default: that slip was mostly the simulator's creep (see
    /// `SimOptions::pgs_iterations`); with it fixed the paper plan runs as far without this
    /// term, while on the kinematic spring robot it tilts the body (wipe normal-force RMS
    /// 0.10 → 0.55 N at 2e-4 m/s/N).
    pub held_force_admittance_mps_per_n: f64,
    /// Its speed bound, m/s.
    pub max_held_admittance_speed_mps: f64,
    /// Force scale of the regulated normal admittance, N (default 30): a contact regulated to a target
    /// `f_d` larger than this uses the gain `force_admittance_mps_per_n · scale / f_d`, i.e.
    /// it acts on the relative force error. The loop gain is the admittance times the contact's
    /// stiffness, and a foot loaded through the legs with ~120 N is far stiffer than an arm
    /// pressing 10–15 N: at the hands' gain the loaded slope foot oscillated ±30 N; at a 20 N
    /// scale its unloading to 32 N converged too slowly for the plan's ±1 N in 1 s, at 30 N it
    /// makes it (paper plan, shuffle forward).
    pub admittance_force_scale_n: f64,
    /// Force-to-CoM admittance ([`super::com_force`]): time constant of a regulated support's
    /// force error, s (default 1.5, slower than the CoM task's 0.5 s; 0 disables it).
    pub com_force_time_constant_s: f64,
    /// Its largest offset of the CoM reference, m (default 0.03: a fifth of a foot's length).
    pub com_force_max_offset_m: f64,
    /// Its largest offset speed, m/s (default 0.02, below the CoM reference speed).
    pub com_force_max_speed_mps: f64,
}

impl Default for ControllerSettings {
    fn default() -> Self {
        Self {
            control_period_s: 0.005,
            force_admittance_mps_per_n: 0.002,
            torque_admittance_radps_per_nm: 0.05,
            max_admittance_speed_mps: 0.05,
            max_admittance_angular_speed_radps: 0.3,
            com_gain_per_s: 2.0,
            com_velocity_damping: 0.0,
            com_velocity_time_constant_s: 0.02,
            trajectory_gain_per_s: 10.0,
            max_tracking_speed_mps: 0.2,
            max_tracking_angular_speed_radps: 1.0,
            fixed_contact_gain_per_s: 2.0,
            posture_gain_per_s: 1.0,
            com_feedforward_time_constant_s: 0.5,
            com_weight: 1000.0,
            trajectory_weight: 100.0,
            admittance_weight: 100.0,
            posture_weight: 0.1,
            free_limb_weight: 10.0,
            base_orientation_weight: 10.0,
            torso_tilt_weight: 1.0,
            velocity_regularization: 1e-3,
            velocity_limit_fraction: 0.8,
            joint_limit_gain_per_s: 5.0,
            position_limit_margin_rad: 0.01,
            friction_min_normal_force_n: 0.5,
            friction_min_speed_mps: 0.005,
            friction_time_constant_s: 1.0,
            friction_seed_with_first_measurement: false,
            friction_safety_fraction: 0.15,
            friction_min_samples: 100,
            force_error_margin_n: 10.0,
            force_error_fraction: 0.1,
            force_error_duration_s: 0.25,
            force_bound_tolerance_n: 20.0,
            max_base_tilt_rad: 0.35,
            max_base_acceleration_mps2: 6.0,
            fall_duration_s: 0.05,
            max_fixed_contact_residual_m: 0.03,
            max_com_error_m: 0.08,
            release_lift_m: 0.05,
            com_reference_speed_mps: 0.05,
            com_settle_tolerance_m: 0.005,
            com_settle_timeout_s: 5.0,
            release_unload_duration_s: 2.0,
            release_max_normal_force_n: 10.0,
            release_com_lead_m: 0.03,
            landing_touch_force_n: 5.0,
            landing_window_m: 0.03,
            held_force_admittance_mps_per_n: 0.0,
            max_held_admittance_speed_mps: 0.01,
            admittance_force_scale_n: 30.0,
            com_force_time_constant_s: 1.5,
            com_force_max_offset_m: 0.03,
            com_force_max_speed_mps: 0.02,
        }
    }
}

impl ControllerSettings {
    /// The defaults for a robot of `scale`: the reference robot's ([`RobotScale::REFERENCE`],
    /// [`Default`]) with every force threshold scaled by the weight ratio `k_w`, the force
    /// admittances by `1 / k_w` (the same speed for the same error relative to the weight;
    /// the servos' stiffness, and so the contact stiffness they present, grows with the
    /// joints' efforts), the torque admittance by `1 / (k_w k_l)` (`k_l` the sole-length
    /// ratio: the CoP torque a sole carries is its weight times its half-length) and the
    /// contact-pose tolerance by `k_l`. Gains per second, speeds, weights, angles and the CoM
    /// tolerances are left as they are. For the reference robot this is [`Default`] exactly.
    pub fn for_robot(scale: &RobotScale) -> Self {
        let d = Self::default();
        let kw = scale.weight_n / RobotScale::REFERENCE.weight_n;
        let kl = scale.sole_half_length_m / RobotScale::REFERENCE.sole_half_length_m;
        Self {
            force_admittance_mps_per_n: d.force_admittance_mps_per_n / kw,
            held_force_admittance_mps_per_n: d.held_force_admittance_mps_per_n / kw,
            torque_admittance_radps_per_nm: d.torque_admittance_radps_per_nm / (kw * kl),
            admittance_force_scale_n: d.admittance_force_scale_n * kw,
            friction_min_normal_force_n: d.friction_min_normal_force_n * kw,
            force_error_margin_n: d.force_error_margin_n * kw,
            force_bound_tolerance_n: d.force_bound_tolerance_n * kw,
            release_max_normal_force_n: d.release_max_normal_force_n * kw,
            landing_touch_force_n: d.landing_touch_force_n * kw,
            max_fixed_contact_residual_m: d.max_fixed_contact_residual_m * kl,
            ..d
        }
    }

    /// `self` with the fields `json` gives replaced (every field optional, unknown ones
    /// refused); errors name the field (JSON path) and the problem, then the whole is validated.
    pub fn overridden_by(&self, json: serde_json::Value) -> Result<Self, ControlError> {
        let serde_json::Value::Object(fields) = json else {
            return Err(ControlError::invalid(
                "(settings file)",
                "must be a JSON object of settings",
            ));
        };
        let mut merged = serde_json::to_value(self).map_err(|e| {
            ControlError::invalid("(settings)", format!("cannot be written as JSON: {e}"))
        })?;
        if let serde_json::Value::Object(base) = &mut merged {
            for (k, v) in fields {
                base.insert(k, v);
            }
        }
        let settings: Self = serde_path_to_error::deserialize(merged)
            .map_err(|e| ControlError::invalid(e.path().to_string(), e.inner().to_string()))?;
        settings.validate()?;
        Ok(settings)
    }

    /// Checks every field; the error names it.
    pub fn validate(&self) -> Result<(), ControlError> {
        let positive = [
            ("control_period_s", self.control_period_s),
            ("release_unload_duration_s", self.release_unload_duration_s),
            (
                "force_admittance_mps_per_n",
                self.force_admittance_mps_per_n,
            ),
            (
                "torque_admittance_radps_per_nm",
                self.torque_admittance_radps_per_nm,
            ),
            ("max_admittance_speed_mps", self.max_admittance_speed_mps),
            ("com_reference_speed_mps", self.com_reference_speed_mps),
            ("com_settle_tolerance_m", self.com_settle_tolerance_m),
            ("com_settle_timeout_s", self.com_settle_timeout_s),
            (
                "max_admittance_angular_speed_radps",
                self.max_admittance_angular_speed_radps,
            ),
            ("com_gain_per_s", self.com_gain_per_s),
            (
                "com_velocity_time_constant_s",
                self.com_velocity_time_constant_s,
            ),
            ("trajectory_gain_per_s", self.trajectory_gain_per_s),
            ("max_tracking_speed_mps", self.max_tracking_speed_mps),
            (
                "max_tracking_angular_speed_radps",
                self.max_tracking_angular_speed_radps,
            ),
            ("fixed_contact_gain_per_s", self.fixed_contact_gain_per_s),
            ("posture_gain_per_s", self.posture_gain_per_s),
            (
                "com_feedforward_time_constant_s",
                self.com_feedforward_time_constant_s,
            ),
            ("com_weight", self.com_weight),
            ("trajectory_weight", self.trajectory_weight),
            ("admittance_weight", self.admittance_weight),
            ("posture_weight", self.posture_weight),
            ("free_limb_weight", self.free_limb_weight),
            ("base_orientation_weight", self.base_orientation_weight),
            ("velocity_regularization", self.velocity_regularization),
            ("velocity_limit_fraction", self.velocity_limit_fraction),
            ("joint_limit_gain_per_s", self.joint_limit_gain_per_s),
            ("friction_time_constant_s", self.friction_time_constant_s),
            ("friction_safety_fraction", self.friction_safety_fraction),
            ("force_error_margin_n", self.force_error_margin_n),
            ("force_bound_tolerance_n", self.force_bound_tolerance_n),
            ("max_base_tilt_rad", self.max_base_tilt_rad),
            (
                "max_base_acceleration_mps2",
                self.max_base_acceleration_mps2,
            ),
            (
                "max_fixed_contact_residual_m",
                self.max_fixed_contact_residual_m,
            ),
            ("max_com_error_m", self.max_com_error_m),
            ("landing_touch_force_n", self.landing_touch_force_n),
            ("landing_window_m", self.landing_window_m),
            ("release_com_lead_m", self.release_com_lead_m),
            (
                "max_held_admittance_speed_mps",
                self.max_held_admittance_speed_mps,
            ),
            ("admittance_force_scale_n", self.admittance_force_scale_n),
            ("com_force_max_offset_m", self.com_force_max_offset_m),
            ("com_force_max_speed_mps", self.com_force_max_speed_mps),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(ControlError::invalid(
                    field,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        let non_negative = [
            ("torso_tilt_weight", self.torso_tilt_weight),
            ("com_velocity_damping", self.com_velocity_damping),
            ("position_limit_margin_rad", self.position_limit_margin_rad),
            (
                "friction_min_normal_force_n",
                self.friction_min_normal_force_n,
            ),
            ("friction_min_speed_mps", self.friction_min_speed_mps),
            ("force_error_duration_s", self.force_error_duration_s),
            ("fall_duration_s", self.fall_duration_s),
            ("release_lift_m", self.release_lift_m),
            (
                "held_force_admittance_mps_per_n",
                self.held_force_admittance_mps_per_n,
            ),
            (
                "release_max_normal_force_n",
                self.release_max_normal_force_n,
            ),
            ("com_force_time_constant_s", self.com_force_time_constant_s),
            ("force_error_fraction", self.force_error_fraction),
        ];
        for (field, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(ControlError::invalid(
                    field,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        if self.joint_limit_gain_per_s * self.control_period_s > 1.0 {
            return Err(ControlError::invalid(
                "joint_limit_gain_per_s",
                format!(
                    "must be ≤ 1 / control_period_s = {}, got {}",
                    1.0 / self.control_period_s,
                    self.joint_limit_gain_per_s
                ),
            ));
        }
        if self.velocity_limit_fraction > 1.0 {
            return Err(ControlError::invalid(
                "velocity_limit_fraction",
                format!("must be ≤ 1, got {}", self.velocity_limit_fraction),
            ));
        }
        if self.friction_safety_fraction >= 1.0 {
            return Err(ControlError::invalid(
                "friction_safety_fraction",
                format!("must be < 1, got {}", self.friction_safety_fraction),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_robot_gets_the_defaults_and_a_heavier_one_scaled_forces() {
        assert_eq!(
            ControllerSettings::for_robot(&RobotScale::REFERENCE),
            ControllerSettings::default()
        );
        // A robot twice as heavy with 1.5 × longer soles (e.g. 78 kg, 0.36 m soles).
        let scale = RobotScale {
            weight_n: 2.0 * RobotScale::REFERENCE.weight_n,
            sole_half_length_m: 0.18,
        };
        let d = ControllerSettings::default();
        let s = ControllerSettings::for_robot(&scale);
        assert!((s.force_error_margin_n - 2.0 * d.force_error_margin_n).abs() < 1e-12);
        assert!((s.release_max_normal_force_n - 2.0 * d.release_max_normal_force_n).abs() < 1e-12);
        assert!((s.force_admittance_mps_per_n - d.force_admittance_mps_per_n / 2.0).abs() < 1e-15);
        assert!(
            (s.torque_admittance_radps_per_nm - d.torque_admittance_radps_per_nm / 3.0).abs()
                < 1e-15
        );
        assert!((s.max_fixed_contact_residual_m - 0.045).abs() < 1e-12);
        // The loop's relative response is the same: the velocity for an error of 10 % of the
        // weight.
        let v = |s: &ControllerSettings, w: f64| s.force_admittance_mps_per_n * 0.1 * w;
        assert!((v(&s, scale.weight_n) - v(&d, RobotScale::REFERENCE.weight_n)).abs() < 1e-15);
        assert_eq!(s.com_gain_per_s, d.com_gain_per_s);
        assert!(s.validate().is_ok());
    }

    #[test]
    fn a_settings_file_overrides_named_fields_and_bad_ones_are_named() {
        let base = ControllerSettings::for_robot(&RobotScale {
            weight_n: 600.0,
            sole_half_length_m: 0.11,
        });
        let s = base
            .overridden_by(serde_json::json!({ "com_gain_per_s": 3.0 }))
            .expect("valid");
        assert_eq!(s.com_gain_per_s, 3.0);
        // The other fields keep the robot's defaults, not the reference robot's.
        assert_eq!(s.force_error_margin_n, base.force_error_margin_n);
        let unknown = base.overridden_by(serde_json::json!({ "com_gian_per_s": 3.0 }));
        assert!(
            matches!(&unknown, Err(ControlError::Invalid { problem, .. }) if problem.contains("com_gian_per_s")),
            "{unknown:?}"
        );
        let wrong = base.overridden_by(serde_json::json!({ "com_gain_per_s": "fast" }));
        assert!(
            matches!(&wrong, Err(ControlError::Invalid { field, .. }) if field == "com_gain_per_s"),
            "{wrong:?}"
        );
        let invalid = base.overridden_by(serde_json::json!({ "com_gain_per_s": -1.0 }));
        assert!(
            matches!(&invalid, Err(ControlError::Invalid { field, .. }) if field == "com_gain_per_s"),
            "{invalid:?}"
        );
    }

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(ControllerSettings::default().validate().is_ok());
        let bad = ControllerSettings {
            com_gain_per_s: -1.0,
            ..Default::default()
        };
        match bad.validate() {
            Err(ControlError::Invalid { field, .. }) => assert_eq!(field, "com_gain_per_s"),
            other => panic!("{other:?}"),
        }
        let bad = ControllerSettings {
            release_lift_m: f64::NAN,
            ..Default::default()
        };
        assert!(
            matches!(bad.validate(), Err(ControlError::Invalid { field, .. }) if field == "release_lift_m")
        );
    }
}
