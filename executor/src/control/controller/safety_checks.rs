//! The safety checks on the measurements, every running cycle: force bounds and regulated-force
//! errors per contact, friction estimated below the plan's, and the falling checks (base tilt,
//! a fixed contact off its pose, the CoM off the Chebyshev CoM, the base's acceleration).

use nalgebra::Vector3;

use planner::plan::PlanContactMode;

use super::Controller;
use crate::control::safety::{ForceBand, StopReason};

impl Controller {
    /// Force bounds, regulated-force errors, friction below the plan's, falling.
    pub(super) fn check_safety(&mut self, time: f64, state_index: usize, t_state: f64) {
        let com_target = self.tasks.com.target_world_m();
        let s = &self.settings;
        let state = &self.plan.plan.states[state_index];
        for (k, c) in state.contacts.iter().enumerate() {
            let slot = self.slots[state_index][k];
            let Some(w) = self.measured[slot] else {
                // A force-controlled contact without a (finite) reading cannot be controlled.
                if c.normal_force.is_some() || c.mode == PlanContactMode::Sliding {
                    let sensor = self.surfaces[slot]
                        .sensor
                        .as_ref()
                        .map_or("none", |(n, _)| n.as_str());
                    self.safety.trip(
                        time,
                        StopReason::ForceOutOfBounds {
                            contact: c.name.clone(),
                            detail: format!("no finite reading from force sensor `{sensor}`"),
                        },
                    );
                }
                continue;
            };
            let f_n = w.force_local_n.z;
            if let Some(max) = c.normal_force_bounds_n.and_then(|b| b.max) {
                if f_n > max + s.force_bound_tolerance_n {
                    self.safety.trip(
                        time,
                        StopReason::ForceOutOfBounds {
                            contact: c.name.clone(),
                            detail: format!("normal force {f_n:.1} N above the plan's {max} N"),
                        },
                    );
                }
            }
            if self.fsm.is_added(k) {
                continue;
            }
            let target = self.lifecycle.ramp_target_n(c, slot, t_state);
            if let (Some(target), Some(nf)) = (target, c.normal_force) {
                self.safety.check_force_error(
                    time,
                    slot,
                    &c.name,
                    f_n,
                    target,
                    ForceBand {
                        band_n: nf.tolerance_n
                            + s.force_error_margin_n
                                .max(s.force_error_fraction * target.abs()),
                        duration_s: s.force_error_duration_s,
                    },
                );
            }
            if c.mode == PlanContactMode::Sliding {
                if let Some(e) = &self.friction[slot] {
                    if e.samples() >= s.friction_min_samples
                        && e.estimate() < c.friction * (1.0 - s.friction_safety_fraction)
                    {
                        self.safety.trip(
                            time,
                            StopReason::FrictionBelowPlan {
                                contact: c.name.clone(),
                                estimated: e.estimate(),
                                planned: c.friction,
                            },
                        );
                    }
                }
            }
        }
        let base = *self.estimator.base();
        let z_now = base.pose_world_base.rotation * Vector3::z();
        let tilt_change = self
            .initial_base_z
            .map_or(0.0, |z0| z0.dot(&z_now).clamp(-1.0, 1.0).acos());
        if tilt_change > s.max_base_tilt_rad {
            self.safety.trip(
                time,
                StopReason::Falling {
                    detail: format!(
                        "base tilted {tilt_change:.3} rad from its start (limit {} rad)",
                        s.max_base_tilt_rad
                    ),
                },
            );
        }
        if base.anchor_residual_m > s.max_fixed_contact_residual_m {
            self.safety.trip(
                time,
                StopReason::Falling {
                    detail: format!(
                        "a fixed contact is {:.3} m from its planned pose (slipped or tipped)",
                        base.anchor_residual_m
                    ),
                },
            );
        }
        let com_error = (self.estimator.com_world_m() - com_target).norm();
        if com_error > s.max_com_error_m {
            self.safety.trip(
                time,
                StopReason::Falling {
                    detail: format!("CoM {com_error:.3} m from the Chebyshev CoM"),
                },
            );
        }
        self.safety.check_acceleration(
            time,
            base.acceleration_deviation_mps2,
            s.max_base_acceleration_mps2,
            s.fall_duration_s,
        );
    }
}
