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
//! the bounds κ, τ = max|p‴| of the stretch being timed, any `(v_s, a_s, j_s)` with
//!
//! * `v_s ≤ min(V, cap)` (`cap`: an approach speed),
//! * `a_s² + v_s⁴·κ² ≤ A²` (so `|a| ≤ A`),
//! * `j_s + 3·v_s·a_s·κ + v_s³·τ ≤ J` (so `|j| ≤ J`)
//!
//! keeps the Cartesian motion within the limits. On a straight stretch (κ = τ = 0) these are
//! the Cartesian limits themselves. On a curve they trade against each other (a high path
//! acceleration on a curve costs jerk through `3·ṡ·s̈·κ`), so [`arc_length_limit_candidates`]
//! gives a small deterministic grid: the path acceleration `a_s` a share of `A`, the path jerk
//! `j_s` a share of `J`, and `v_s` the largest speed that satisfies both inequalities (found by
//! bisection: both left-hand sides grow with `v_s`). The timing keeps the candidate whose
//! time-optimal profile is the shortest.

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

/// Shares of `A` tried for the path acceleration `a_s` on a curve.
pub const ACCELERATION_SHARES: [f64; 10] = [0.95, 0.8, 0.6, 0.45, 0.3, 0.2, 0.14, 0.1, 0.07, 0.05];
/// Shares of `J` tried for the path jerk `j_s` on a curve (the rest is left to the curvature).
pub const JERK_SHARES: [f64; 3] = [0.5, 0.3, 0.15];

/// The arc-length limits with `a_s = acceleration_share·A`, `j_s = jerk_share·J` and the largest
/// `v_s` that keeps the Cartesian motion within `limits` on a stretch with the curvature
/// `bounds`, the speed also capped by `speed_cap_mps` (`f64::INFINITY` for none). `None` when no
/// positive speed fits. `limits` must have passed [`check_motion_limits`]; shares in (0, 1].
pub fn arc_length_limits(
    limits: &MotionLimits,
    bounds: &CurvatureBounds,
    speed_cap_mps: f64,
    acceleration_share: f64,
    jerk_share: f64,
) -> Option<ArcLengthLimits> {
    let (v_max, a_max, j_max) = (
        limits.max_velocity_mps,
        limits.max_acceleration_mps2,
        limits.max_jerk_mps3,
    );
    let kappa = bounds.max_curvature_per_m;
    let tau = bounds.max_third_derivative_per_m2;
    let a = acceleration_share * a_max;
    let j = jerk_share * j_max;
    let mut v = v_max.min(speed_cap_mps);
    if kappa > 0.0 {
        // a_s² + v⁴κ² ≤ A².
        v = v.min(((a_max * a_max - a * a).max(0.0).sqrt() / kappa).sqrt());
    }
    // j_s + 3·v·a_s·κ + v³·τ ≤ J: monotone in v, bisection (60 halvings of [0, v]).
    let jerk_left = j_max - j;
    let curvature_jerk = |v: f64| 3.0 * v * a * kappa + v.powi(3) * tau;
    if curvature_jerk(v) > jerk_left {
        let (mut lo, mut hi) = (0.0, v);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if curvature_jerk(mid) > jerk_left {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        v = lo;
    }
    (v > 0.0 && a > 0.0 && j > 0.0).then_some(ArcLengthLimits {
        velocity_mps: v,
        acceleration_mps2: a,
        jerk_mps3: j,
    })
}

/// The candidate arc-length limits of a stretch (see the module docs): the Cartesian limits
/// themselves on a straight stretch, else the grid of [`ACCELERATION_SHARES`] ×
/// [`JERK_SHARES`].
pub fn arc_length_limit_candidates(
    limits: &MotionLimits,
    bounds: &CurvatureBounds,
    speed_cap_mps: f64,
) -> impl Iterator<Item = ArcLengthLimits> {
    let limits = *limits;
    let straight = bounds.max_curvature_per_m <= 0.0 && bounds.max_third_derivative_per_m2 <= 0.0;
    let bounds = *bounds;
    let grid = (!straight).then(|| {
        ACCELERATION_SHARES.iter().flat_map(move |&a| {
            JERK_SHARES
                .iter()
                .filter_map(move |&j| arc_length_limits(&limits, &bounds, speed_cap_mps, a, j))
        })
    });
    let line = straight.then(|| arc_length_limits(&limits, &bounds, speed_cap_mps, 1.0, 1.0));
    line.flatten().into_iter().chain(grid.into_iter().flatten())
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
        let all: Vec<_> =
            arc_length_limit_candidates(&LIMITS, &CurvatureBounds::STRAIGHT, f64::INFINITY)
                .collect();
        assert_eq!(all.len(), 1);
        let l = all[0];
        assert_eq!(
            (l.velocity_mps, l.acceleration_mps2, l.jerk_mps3),
            (0.1, 0.2, 1.0)
        );
        let capped: Vec<_> =
            arc_length_limit_candidates(&LIMITS, &CurvatureBounds::STRAIGHT, 0.03).collect();
        assert_eq!(capped[0].velocity_mps, 0.03);
    }

    #[test]
    fn worst_case_cartesian_motion_on_a_circle_stays_within_the_limits() {
        for radius in [0.02, 0.08, 0.1, 1.0] {
            let bounds = CurvatureBounds {
                max_curvature_per_m: 1.0 / radius,
                max_third_derivative_per_m2: 1.0 / (radius * radius),
            };
            let candidates: Vec<_> =
                arc_length_limit_candidates(&LIMITS, &bounds, f64::INFINITY).collect();
            assert_eq!(
                candidates.len(),
                ACCELERATION_SHARES.len() * JERK_SHARES.len()
            );
            let mut tight = 0;
            for l in candidates {
                let (v, a, j) = (l.velocity_mps, l.acceleration_mps2, l.jerk_mps3);
                assert!(v > 0.0 && a > 0.0 && j > 0.0, "R = {radius}: {l:?}");
                // Exact Cartesian magnitudes on a circle at the worst corner (ṡ, s̈, s⃛) =
                // (v, a, ±j): a = s̈ t + ṡ²/R n; j = (s⃛ − ṡ³/R²) t + 3 ṡ s̈ / R n.
                let acc = (a * a + (v * v / radius).powi(2)).sqrt();
                assert!(acc <= 0.2 * (1.0 + 1e-12), "R = {radius}: |a| = {acc}");
                for js in [j, -j] {
                    let jerk = ((js - v.powi(3) / radius.powi(2)).powi(2)
                        + (3.0 * v * a / radius).powi(2))
                    .sqrt();
                    assert!(jerk <= 1.0 * (1.0 + 1e-12), "R = {radius}: |j| = {jerk}");
                }
                // The speed is the largest the bounds allow: one of them is tight (or v = V).
                let acc_bound = a * a + v.powi(4) / radius.powi(2) - 0.04;
                let jerk_bound = j + 3.0 * v * a / radius + v.powi(3) / radius.powi(2) - 1.0;
                if acc_bound.abs() < 1e-9 || jerk_bound.abs() < 1e-9 || v == 0.1 {
                    tight += 1;
                }
            }
            assert_eq!(
                tight,
                ACCELERATION_SHARES.len() * JERK_SHARES.len(),
                "R = {radius}"
            );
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
