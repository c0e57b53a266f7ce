//! From the Cartesian limits of the patch centre to limits on the arc-length parameter.
//!
//! With `s(t)` and the path derivatives `p′, p″, p‴` (see [`PathPoint`](super::PathPoint)):
//!
//! * velocity `v = ṡ·p′`, `|p′| = 1`, so `|v| = |ṡ|`;
//! * acceleration `a = s̈·p′ + ṡ²·p″` with `p″ ⟂ p′` and `|p″| = κ`, so
//!   `|a|² = s̈² + ṡ⁴·κ²` (on a circle of radius R, `ṡ²/R` is the centripetal acceleration);
//! * jerk `j = s⃛·p′ + 3·ṡ·s̈·p″ + ṡ³·p‴`, so `|j| ≤ |s⃛| + 3·|ṡ|·|s̈|·κ + |ṡ|³·|p‴|`
//!   (on a circle `|p‴| = 1/R²`).
//!
//! Ruckig bounds `|ṡ| ≤ v_s`, `|s̈| ≤ a_s`, `|s⃛| ≤ j_s`. Given the Cartesian limits `V, A, J` and
//! the bounds κ, τ = max|p‴| of the stretch being timed, we take
//!
//! 1. `v_s = min(V, cap, √(A/(2κ)), v_J)`: the centripetal part `v_s²κ` uses at most half of
//!    `A`, and `v_J` solves `3·v·A·κ + v³·τ = J/2` (the curvature's share of the jerk at most
//!    half of `J`); `cap` is an approach speed;
//! 2. `a_s = √(A² − v_s⁴κ²)` (≥ √3/2·A), so that `|a| ≤ A`;
//! 3. `j_s = J − 3·v_s·a_s·κ − v_s³·τ` (≥ J/2), so that `|j| ≤ J`.
//!
//! On a straight stretch (κ = τ = 0) these are the Cartesian limits themselves. The halves are a
//! choice: they keep the reduction bounded (at most 1/2 on jerk, 13 % on acceleration) while
//! leaving most of the speed on the curves of a wiping circle or a swing.

use super::error::{positive, TimingError};
use super::path::CurvatureBounds;
use crate::plan::MotionLimits;

/// Limits on the arc-length parameter `s` for ruckig.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcLengthLimits {
    pub velocity_mps: f64,
    pub acceleration_mps2: f64,
    pub jerk_mps3: f64,
}

/// Every limit finite and > 0, else an error naming it.
pub fn check_motion_limits(limits: &MotionLimits) -> Result<(), TimingError> {
    positive("max_velocity_mps", limits.max_velocity_mps)?;
    positive("max_acceleration_mps2", limits.max_acceleration_mps2)?;
    positive("max_jerk_mps3", limits.max_jerk_mps3)?;
    Ok(())
}

/// The arc-length limits that keep the Cartesian motion within `limits` on a stretch with the
/// curvature `bounds`, with the speed also capped by `speed_cap_mps` (use `f64::INFINITY` for
/// none). `limits` must have passed [`check_motion_limits`].
pub fn arc_length_limits(
    limits: &MotionLimits,
    bounds: &CurvatureBounds,
    speed_cap_mps: f64,
) -> ArcLengthLimits {
    let (v_max, a_max, j_max) = (
        limits.max_velocity_mps,
        limits.max_acceleration_mps2,
        limits.max_jerk_mps3,
    );
    let kappa = bounds.max_curvature_per_m;
    let tau = bounds.max_third_derivative_per_m2;
    let mut v = v_max.min(speed_cap_mps);
    if kappa > 0.0 {
        v = v.min((0.5 * a_max / kappa).sqrt());
    }
    let curvature_jerk = |v: f64| 3.0 * v * a_max * kappa + v.powi(3) * tau;
    if curvature_jerk(v) > 0.5 * j_max {
        // Monotone in v: bisection (deterministic, 60 halvings of [0, v]).
        let (mut lo, mut hi) = (0.0, v);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if curvature_jerk(mid) > 0.5 * j_max {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        v = lo;
    }
    let a = (a_max * a_max - v.powi(4) * kappa * kappa).max(0.0).sqrt();
    let j = j_max - 3.0 * v * a * kappa - v.powi(3) * tau;
    ArcLengthLimits {
        velocity_mps: v,
        acceleration_mps2: a,
        jerk_mps3: j,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const LIMITS: MotionLimits = MotionLimits {
        max_velocity_mps: 0.1,
        max_acceleration_mps2: 0.2,
        max_jerk_mps3: 1.0,
    };

    #[test]
    fn straight_stretches_keep_the_cartesian_limits() {
        let l = arc_length_limits(&LIMITS, &CurvatureBounds::STRAIGHT, f64::INFINITY);
        assert_eq!((l.velocity_mps, l.acceleration_mps2, l.jerk_mps3), (0.1, 0.2, 1.0));
        let capped = arc_length_limits(&LIMITS, &CurvatureBounds::STRAIGHT, 0.03);
        assert_eq!(capped.velocity_mps, 0.03);
    }

    #[test]
    fn worst_case_cartesian_motion_on_a_circle_stays_within_the_limits() {
        for radius in [0.02, 0.08, 0.1, 1.0] {
            let bounds = CurvatureBounds {
                max_curvature_per_m: 1.0 / radius,
                max_third_derivative_per_m2: 1.0 / (radius * radius),
            };
            let l = arc_length_limits(&LIMITS, &bounds, f64::INFINITY);
            let (v, a, j) = (l.velocity_mps, l.acceleration_mps2, l.jerk_mps3);
            assert!(v > 0.0 && a > 0.0 && j >= 0.5 - 1e-12, "R = {radius}: {l:?}");
            // Exact Cartesian magnitudes on a circle at the worst corner (ṡ, s̈, s⃛) = (v, a, ±j):
            // a = s̈ t + ṡ²/R n; j = (s⃛ − ṡ³/R²) t + 3 ṡ s̈ / R n.
            let acc = (a * a + (v * v / radius).powi(2)).sqrt();
            assert!(acc <= 0.2 * (1.0 + 1e-12), "R = {radius}: |a| = {acc}");
            for js in [j, -j] {
                let jerk = ((js - v.powi(3) / radius.powi(2)).powi(2)
                    + (3.0 * v * a / radius).powi(2))
                .sqrt();
                assert!(jerk <= 1.0 * (1.0 + 1e-12), "R = {radius}: |j| = {jerk}");
            }
        }
    }

    #[test]
    fn bad_limits_are_errors_naming_the_field() {
        for (field, value) in [
            ("max_velocity_mps", 0.0),
            ("max_acceleration_mps2", -1.0),
            ("max_jerk_mps3", f64::NAN),
            ("max_velocity_mps", f64::INFINITY),
        ] {
            let mut l = LIMITS;
            match field {
                "max_velocity_mps" => l.max_velocity_mps = value,
                "max_acceleration_mps2" => l.max_acceleration_mps2 = value,
                _ => l.max_jerk_mps3 = value,
            }
            let e = check_motion_limits(&l).unwrap_err();
            assert!(e.to_string().starts_with(field), "{e}");
        }
    }
}
