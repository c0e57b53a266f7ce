//! The documented settings of the stance search, with their defaults and validation.

use crate::error::InvalidValue;
use crate::plan::MotionLimits;
use crate::scenario::PlanningFile;

/// Settings of [`super::plan_scenario`]. Defaults in one place ([`Default`]); a scenario's
/// optional `planning` block overrides some of them ([`SearchSettings::with_file`]).
#[derive(Clone, Debug, PartialEq)]
pub struct SearchSettings {
    /// Smallest Chebyshev radius (fraction of the weight) of every sample of every state. A
    /// regulated normal force held within ± `force_tolerance_n` caps the radius near
    /// `force_tolerance_n / weight` (0.0026 for 1 N on 39 kg), hence the small default.
    pub margin: f64,
    /// Fraction of every joint's effort limit the static torques of each state's posture must
    /// leave free (`|τ| ≤ (1 − torque_margin) effort`, see `docs/torque.md`).
    pub torque_margin: f64,
    /// Smallest distance of every joint of each state's IK posture to its limits, rad: the
    /// IK's limit avoidance and `planner validate`'s `joint_limits` check.
    pub joint_limit_margin_rad: f64,
    /// Largest number of stances expanded before the search gives up.
    pub max_nodes: usize,
    /// Wall-clock budget, s: the only time-dependent branch of the search (the cut-off).
    pub max_time_s: f64,
    /// Longest displacement of a limb in one step or auxiliary slide, m.
    pub max_step_m: f64,
    /// Lift of a swing above the straight line from lift-off to landing, m (at mid-swing).
    pub swing_height_m: f64,
    /// Cartesian limits of a swinging patch centre (the timing's jerk-limited profile).
    pub swing_limits: MotionLimits,
    /// Cartesian limits of a sliding patch centre.
    pub slide_limits: MotionLimits,
    /// Period of the trajectories' waypoints, s.
    pub sample_period_s: f64,
    /// Duration of a normal-force ramp, s (the paper's 2–3 s), at least.
    pub ramp_duration_s: f64,
    /// Largest rate of a normal-force ramp, N/s: a ramp that changes a force by more than
    /// `ramp_duration_s` times this lasts longer. The executor's admittance trails a ramp by
    /// an error proportional to its rate: a foot unloaded from 283 N to 38 N in 2 s trailed its
    /// target by 20–35 N, past the executor's safety band.
    pub max_force_rate_n_per_s: f64,
    /// Largest mean CoM speed of a state without trajectories (a hold, a ramp, a mode switch;
    /// not a removal, whose clock the executor holds until the CoM has moved), m/s: such a state
    /// lasts at least its CoM shift over this. The executor moves its CoM
    /// reference at 0.05 m/s at most; a 0.5 s switch whose CoM moves 9 cm (from over one foot
    /// back to the middle, after a foot slide) ended with the CoM 6 cm behind its target.
    pub max_com_speed_mps: f64,
    /// Band within which a regulated normal force counts as reached, N (the paper's 1 N).
    pub force_tolerance_n: f64,
    /// Band of a landing's regulated force, N: the ramp starts at this value (first touch,
    /// the band reaching down to 0 N) and ends at the landing force ± this.
    pub landing_tolerance_n: f64,
    /// Normal force a contact is unloaded to before it is released, N (the paper's 1 N; held
    /// within ± `landing_tolerance_n`, so 2 N keeps the band above 0 N).
    pub release_force_n: f64,
    /// Lift-off of a released limb along its surface's normal, m: the removal's IK holds the
    /// limb there, and a swing right after the removal starts there. The executor lifts a
    /// removed contact further, by its own `release_lift_m` (0.05 m), and blends into the swing
    /// from there.
    pub release_lift_m: f64,
    /// Normal force a fixed contact presses with while it slides in an auxiliary slide, as a
    /// fraction of the weight.
    pub auxiliary_slide_force_fraction: f64,
    /// Duration of a hold or mode switch, s.
    pub switch_duration_s: f64,
    /// Weight ε of the heuristic (weighted A*: f = moves + ε h; a plan at most ε times longer
    /// than the shortest one in moves, when h is admissible).
    pub heuristic_weight: f64,
    /// Placements of a limb tried per surface and transition (around the target and along the way).
    pub candidates_per_surface: usize,
    /// A `com_region` task: the CoM must stay in its box this long before the state completes, s
    /// (reach the region, and hold it there).
    pub com_region_hold_s: f64,
    /// A `com_region` task: the planner balances the CoM in the box shrunk by this much on every
    /// side, m (never past its centre), so that the executor's CoM tracking error keeps the
    /// measured CoM inside the user's box.
    pub com_region_inset_m: f64,
    /// A `com_region` task fails when the measured CoM has not held its box after this long, s.
    pub com_region_timeout_s: f64,
}

impl Default for SearchSettings {
    fn default() -> Self {
        Self {
            margin: 0.001,
            torque_margin: crate::plan::DEFAULT_TORQUE_MARGIN,
            joint_limit_margin_rad: crate::ik::DEFAULT_JOINT_LIMIT_MARGIN_RAD,
            max_nodes: 400,
            max_time_s: 120.0,
            max_step_m: 0.25,
            swing_height_m: 0.06,
            swing_limits: MotionLimits {
                max_velocity_mps: 0.3,
                max_acceleration_mps2: 0.6,
                max_jerk_mps3: 3.0,
            },
            slide_limits: MotionLimits {
                max_velocity_mps: 0.1,
                max_acceleration_mps2: 0.2,
                max_jerk_mps3: 1.0,
            },
            sample_period_s: 0.1,
            ramp_duration_s: 2.0,
            max_force_rate_n_per_s: 60.0,
            max_com_speed_mps: 0.04,
            force_tolerance_n: 1.0,
            landing_tolerance_n: 2.0,
            release_force_n: 2.0,
            release_lift_m: 0.02,
            auxiliary_slide_force_fraction: 0.1,
            switch_duration_s: 0.5,
            heuristic_weight: 2.0,
            candidates_per_surface: 3,
            com_region_hold_s: 1.0,
            com_region_inset_m: 0.01,
            com_region_timeout_s: 20.0,
        }
    }
}

impl SearchSettings {
    /// The defaults overridden by a scenario's `planning` block.
    pub fn with_file(file: Option<&PlanningFile>) -> Self {
        let mut s = Self::default();
        if let Some(f) = file {
            s.margin = f.margin.unwrap_or(s.margin);
            s.torque_margin = f.torque_margin.unwrap_or(s.torque_margin);
            s.joint_limit_margin_rad = f.joint_limit_margin_rad.unwrap_or(s.joint_limit_margin_rad);
            s.max_nodes = f.max_nodes.unwrap_or(s.max_nodes);
            s.max_time_s = f.max_time_s.unwrap_or(s.max_time_s);
            s.max_step_m = f.max_step_m.unwrap_or(s.max_step_m);
            s.swing_height_m = f.swing_height_m.unwrap_or(s.swing_height_m);
        }
        s
    }

    pub fn validate(&self) -> Result<(), InvalidValue> {
        let positive = [
            ("max_time_s", self.max_time_s),
            ("max_step_m", self.max_step_m),
            ("swing_height_m", self.swing_height_m),
            ("sample_period_s", self.sample_period_s),
            ("ramp_duration_s", self.ramp_duration_s),
            ("max_force_rate_n_per_s", self.max_force_rate_n_per_s),
            ("force_tolerance_n", self.force_tolerance_n),
            ("release_force_n", self.release_force_n),
            ("release_lift_m", self.release_lift_m),
            ("landing_tolerance_n", self.landing_tolerance_n),
            (
                "auxiliary_slide_force_fraction",
                self.auxiliary_slide_force_fraction,
            ),
            ("switch_duration_s", self.switch_duration_s),
            ("max_com_speed_mps", self.max_com_speed_mps),
            ("heuristic_weight", self.heuristic_weight),
            ("com_region_hold_s", self.com_region_hold_s),
            ("com_region_inset_m", self.com_region_inset_m),
            ("com_region_timeout_s", self.com_region_timeout_s),
            (
                "swing_limits.max_velocity_mps",
                self.swing_limits.max_velocity_mps,
            ),
            (
                "swing_limits.max_acceleration_mps2",
                self.swing_limits.max_acceleration_mps2,
            ),
            (
                "swing_limits.max_jerk_mps3",
                self.swing_limits.max_jerk_mps3,
            ),
            (
                "slide_limits.max_velocity_mps",
                self.slide_limits.max_velocity_mps,
            ),
            (
                "slide_limits.max_acceleration_mps2",
                self.slide_limits.max_acceleration_mps2,
            ),
            (
                "slide_limits.max_jerk_mps3",
                self.slide_limits.max_jerk_mps3,
            ),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new(name, format!("must be > 0, got {v}")));
            }
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(InvalidValue::new("margin", "must be ≥ 0"));
        }
        if !(self.torque_margin.is_finite() && (0.0..1.0).contains(&self.torque_margin)) {
            return Err(InvalidValue::new("torque_margin", "must be in [0, 1)"));
        }
        let max = crate::plan::MAX_JOINT_LIMIT_MARGIN_RAD;
        if !(self.joint_limit_margin_rad.is_finite()
            && (0.0..=max).contains(&self.joint_limit_margin_rad))
        {
            return Err(InvalidValue::new(
                "joint_limit_margin_rad",
                format!("must be in [0, {max}] rad"),
            ));
        }
        if self.max_nodes == 0 || self.candidates_per_surface == 0 {
            return Err(InvalidValue::new(
                "max_nodes",
                "max_nodes and candidates_per_surface must be ≥ 1",
            ));
        }
        Ok(())
    }
}
