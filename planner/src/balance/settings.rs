//! The documented settings of the Chebyshev QP, with their defaults and validation.

use crate::error::InvalidValue;

/// Weights and scaling of the Chebyshev QP (Samadi 2021, eq. 35–37).
///
/// **Scaling.** The QP's wrench variables are dimensionless: forces are divided by the robot's
/// weight `W = m‖g‖` and torques by `W ℓ`, with `ℓ = torque_length_m`. Every inequality row is
/// written in these units before its norm `ξ_j` (eq. 30) is taken, so the radius `r` is a
/// fraction of the robot's weight, comparable between stances and robots: `r = 0.05` means every
/// contact wrench can move by 5 % of the weight (and torques by 5 % of `W ℓ`) in any direction
/// without leaving its cone. `r·W` is reported in newtons.
#[derive(Clone, Debug, PartialEq)]
pub struct ChebyshevSettings {
    /// Reference length ℓ that turns torques into force units, m. The default, 0.1 m, is the
    /// order of a sole's half-length, so the centre-of-pressure rows `|τ_x| ≤ Y f_z` keep
    /// coefficients of order one.
    pub torque_length_m: f64,
    /// Weight of `‖c − c_target‖²` (per m²), the CoM attractor of eq. 35.
    pub com_weight: f64,
    /// Weight of the squared scaled wrench components: the load-sharing term of eq. 35
    /// ("minimising the wrench distribution"), with a zero target.
    pub wrench_weight: f64,
    /// Weight of the linear `−r` term of eq. 35 (the radius is maximised).
    pub radius_weight: f64,
    /// A small `½ ε r²` that keeps the Hessian positive definite (eq. 37's `P = 2Q` with a low
    /// weight on `r`, as the paper asks); it must stay below `radius_weight`. It weakens the
    /// radius term by the factor `1 − ε r / w_r` (0.2 % at r = 0.02 with the defaults), and it
    /// puts the unconstrained start of the dual active-set method at `r = w_r / ε = 10` instead
    /// of 1000, which saves iterations.
    pub radius_regularization: f64,
    /// `|r|` below this is reported [`crate::balance::BalanceStatus::Marginal`].
    pub radius_tolerance: f64,
    /// When the first solve gives `r ≤ radius_tolerance`, the stance is solved again with the
    /// CoM and wrench weights multiplied by this factor, so that the verdict rests on the
    /// largest radius rather than on its trade-off with the targets.
    pub verdict_weight_scale: f64,
}

impl Default for ChebyshevSettings {
    fn default() -> Self {
        Self {
            torque_length_m: 0.1,
            com_weight: 1.0,
            wrench_weight: 1e-2,
            radius_weight: 1.0,
            radius_regularization: 1e-1,
            radius_tolerance: 1e-7,
            verdict_weight_scale: 1e-4,
        }
    }
}

impl ChebyshevSettings {
    pub fn validate(&self) -> Result<(), InvalidValue> {
        let positive = [
            ("torque_length_m", self.torque_length_m),
            ("com_weight", self.com_weight),
            ("wrench_weight", self.wrench_weight),
            ("radius_weight", self.radius_weight),
            ("radius_regularization", self.radius_regularization),
            ("radius_tolerance", self.radius_tolerance),
            ("verdict_weight_scale", self.verdict_weight_scale),
        ];
        for (field, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return Err(InvalidValue::new(
                    field,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        if self.verdict_weight_scale > 1.0 {
            return Err(InvalidValue::new(
                "verdict_weight_scale",
                format!("must be ≤ 1, got {}", self.verdict_weight_scale),
            ));
        }
        if self.radius_regularization >= self.radius_weight {
            return Err(InvalidValue::new(
                "radius_regularization",
                format!(
                    "must be much smaller than radius_weight ({}), got {}: it would cap the radius",
                    self.radius_weight, self.radius_regularization
                ),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert_eq!(ChebyshevSettings::default().validate(), Ok(()));
        let bad = ChebyshevSettings {
            wrench_weight: -1.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "wrench_weight");
        let bad = ChebyshevSettings {
            radius_regularization: 2.0,
            ..Default::default()
        };
        assert_eq!(bad.validate().unwrap_err().field, "radius_regularization");
    }
}
