//! The transfer curve of a swing: a quintic Hermite curve between two points with given exit and
//! entry directions and zero second derivative at both ends, so that it joins straight segments
//! with continuous curvature (κ = 0 at the joints) and the Cartesian jerk stays finite.
//!
//! The curve is parametrised by `u ∈ [0, 1]`; the arc length `s(u)` is tabulated by Gauss–Legendre
//! quadrature and inverted by Newton's method, so that it is evaluated by arc length like every
//! [`ArcLengthPath`].

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::error::{finite_pose, positive, TimingError};
use super::path::{ArcLengthPath, CurvatureBounds, OrientationBlend, PathPoint};

/// Intervals of the arc-length table (uniform in `u`).
const INTERVALS: usize = 64;
/// Samples of the curvature bounds (uniform in `u`), and their safety factor. The timing checks
/// its result against the Cartesian limits afterwards, so a bound a little low is caught there.
const BOUND_SAMPLES: usize = 2048;
/// Samples of the curvature while choosing the tangent scale, and the scales tried.
const SELECTION_SAMPLES: usize = 256;
const TANGENT_SCALES: [f64; 6] = [0.75, 1.0, 1.25, 1.5, 2.0, 2.5];
const BOUND_SAFETY: f64 = 1.02;

/// 8-point Gauss–Legendre nodes on [−1, 1] (exact for polynomials of degree ≤ 15).
const GL_NODES: [f64; 8] = [
    -0.960_289_856_497_536_2,
    -0.796_666_477_413_626_7,
    -0.525_532_409_916_329,
    -0.183_434_642_495_649_8,
    0.183_434_642_495_649_8,
    0.525_532_409_916_329,
    0.796_666_477_413_626_7,
    0.960_289_856_497_536_2,
];
const GL_WEIGHTS: [f64; 8] = [
    0.101_228_536_290_376_26,
    0.222_381_034_453_374_47,
    0.313_706_645_877_887_3,
    0.362_683_783_378_362,
    0.362_683_783_378_362,
    0.313_706_645_877_887_3,
    0.222_381_034_453_374_47,
    0.101_228_536_290_376_26,
];

/// `p(u) = Σ c_k u^k`, k = 0..5, with `p(0) = P₀`, `p′(0) = m·d₀`, `p″(0) = 0`, `p(1) = P₁`,
/// `p′(1) = m·d₁`, `p″(1) = 0` and `m = scale·|P₁ − P₀|` (a multiple of the chord, the usual
/// tangent scale of Hermite curves; [`TransferCurve::new`] picks the scale).
#[derive(Clone, Debug, PartialEq)]
pub struct TransferCurve {
    coefficients: [Vector3<f64>; 6],
    /// Arc length at `u = k / INTERVALS`, k = 0..=INTERVALS (m).
    cumulative_m: Vec<f64>,
    orientation: OrientationBlend,
    bounds: CurvatureBounds,
}

impl TransferCurve {
    /// The curve from `start_world` leaving along `start_direction_world` to `end_world`
    /// arriving along `end_direction_world` (directions normalised here); the orientation is
    /// slerped from the start pose's to the end pose's with the fraction of length travelled.
    pub fn new(
        start_world: &Isometry3<f64>,
        start_direction_world: &Vector3<f64>,
        end_world: &Isometry3<f64>,
        end_direction_world: &Vector3<f64>,
    ) -> Result<Self, TimingError> {
        // The tangent scale: of a few, the one with the smallest L·√κ_max, a proxy of the time a
        // curvature-limited timing needs (the speed allowed by the centripetal acceleration is
        // ∝ 1/√κ). Deterministic; on the paper's step-up the scale 1.5 wins (5.1 s instead of
        // 5.4 s at scale 1 with 0.1 m/s, 0.2 m/s², 1 m/s³).
        let mut best: Option<(f64, f64)> = None;
        for scale in TANGENT_SCALES {
            let Ok(curve) = Self::build(
                start_world,
                start_direction_world,
                end_world,
                end_direction_world,
                scale,
                SELECTION_SAMPLES,
            ) else {
                continue;
            };
            let cost = curve.length_m() * curve.bounds.max_curvature_per_m.sqrt();
            if best.is_none_or(|(_, c)| cost < c) {
                best = Some((scale, cost));
            }
        }
        let scale = best.map_or(1.0, |(s, _)| s);
        Self::build(
            start_world,
            start_direction_world,
            end_world,
            end_direction_world,
            scale,
            BOUND_SAMPLES,
        )
    }

    /// As [`new`](Self::new) with end tangents `scale` × the chord.
    pub fn with_tangent_scale(
        start_world: &Isometry3<f64>,
        start_direction_world: &Vector3<f64>,
        end_world: &Isometry3<f64>,
        end_direction_world: &Vector3<f64>,
        scale: f64,
    ) -> Result<Self, TimingError> {
        positive("transfer tangent scale", scale)?;
        Self::build(
            start_world,
            start_direction_world,
            end_world,
            end_direction_world,
            scale,
            BOUND_SAMPLES,
        )
    }

    fn build(
        start_world: &Isometry3<f64>,
        start_direction_world: &Vector3<f64>,
        end_world: &Isometry3<f64>,
        end_direction_world: &Vector3<f64>,
        scale: f64,
        bound_samples: usize,
    ) -> Result<Self, TimingError> {
        finite_pose("transfer start pose", start_world)?;
        finite_pose("transfer end pose", end_world)?;
        let unit = |d: &Vector3<f64>, what: &'static str| {
            let n = d.norm();
            if n.is_finite() && n > 0.0 {
                Ok(d / n)
            } else {
                Err(TimingError::Degenerate {
                    what,
                    problem: format!("{d:?} has no direction"),
                })
            }
        };
        let d0 = unit(start_direction_world, "transfer start direction")?;
        let d1 = unit(end_direction_world, "transfer end direction")?;
        let p0 = start_world.translation.vector;
        let p1 = end_world.translation.vector;
        let chord = (p1 - p0).norm();
        if chord < 1e-9 {
            return Err(TimingError::Degenerate {
                what: "transfer curve",
                problem: format!("its ends coincide ({chord} m apart)"),
            });
        }
        let (v0, v1, delta) = (d0 * chord * scale, d1 * chord * scale, p1 - p0);
        // Quintic Hermite with zero end accelerations, in the monomial basis.
        let coefficients = [
            p0,
            v0,
            Vector3::zeros(),
            delta * 10.0 - v0 * 6.0 - v1 * 4.0,
            delta * -15.0 + v0 * 8.0 + v1 * 7.0,
            delta * 6.0 - v0 * 3.0 - v1 * 3.0,
        ];
        let mut curve = Self {
            coefficients,
            cumulative_m: Vec::with_capacity(INTERVALS + 1),
            orientation: OrientationBlend::new(start_world.rotation, end_world.rotation),
            bounds: CurvatureBounds::STRAIGHT,
        };
        let mut s = 0.0;
        curve.cumulative_m.push(0.0);
        for k in 0..INTERVALS {
            s += curve.length_between(
                k as f64 / INTERVALS as f64,
                (k + 1) as f64 / INTERVALS as f64,
            );
            curve.cumulative_m.push(s);
        }
        let mut min_speed = f64::INFINITY;
        let mut bounds = CurvatureBounds::STRAIGHT;
        for i in 0..=bound_samples {
            let u = i as f64 / bound_samples as f64;
            min_speed = min_speed.min(curve.derivatives_u(u)[1].norm());
            let p = curve.point_at_u(u);
            bounds = bounds.max(CurvatureBounds {
                max_curvature_per_m: p.curvature_world_per_m.norm(),
                max_third_derivative_per_m2: p.third_derivative_world_per_m2.norm(),
            });
        }
        if min_speed < 1e-3 * chord {
            return Err(TimingError::Degenerate {
                what: "transfer curve",
                problem: format!(
                    "it has a cusp (|dp/du| falls to {min_speed:.3e} m): the end lies back along the exit direction (from a free pose use `reach`, which does not lift)"
                ),
            });
        }
        curve.bounds = CurvatureBounds {
            max_curvature_per_m: bounds.max_curvature_per_m * BOUND_SAFETY,
            max_third_derivative_per_m2: bounds.max_third_derivative_per_m2 * BOUND_SAFETY,
        };
        Ok(curve)
    }

    /// `[p, p_u, p_uu, p_uuu]` at `u` (Horner).
    fn derivatives_u(&self, u: f64) -> [Vector3<f64>; 4] {
        let c = &self.coefficients;
        let p = ((((c[5] * u + c[4]) * u + c[3]) * u + c[2]) * u + c[1]) * u + c[0];
        let pu = (((c[5] * (5.0 * u) + c[4] * 4.0) * u + c[3] * 3.0) * u + c[2] * 2.0) * u + c[1];
        let puu = ((c[5] * (20.0 * u) + c[4] * 12.0) * u + c[3] * 6.0) * u + c[2] * 2.0;
        let puuu = (c[5] * (60.0 * u) + c[4] * 24.0) * u + c[3] * 6.0;
        [p, pu, puu, puuu]
    }

    /// ∫ |p_u| du over [a, b] by 8-point Gauss–Legendre.
    fn length_between(&self, a: f64, b: f64) -> f64 {
        let (mid, half) = (0.5 * (a + b), 0.5 * (b - a));
        GL_NODES
            .iter()
            .zip(GL_WEIGHTS.iter())
            .map(|(x, w)| w * self.derivatives_u(mid + half * x)[1].norm())
            .sum::<f64>()
            * half
    }

    /// The arc-length derivatives at `u` by the chain rule, with `σ = |p_u|`, `t = p_u/σ`:
    /// `p′ = t`, `p″ = q/σ²` with `q = p_uu − (t·p_uu)·t`, and
    /// `p‴ = (q_u/σ² − 2·q·(t·p_uu)/σ³)/σ` with `t_u = q/σ`,
    /// `q_u = p_uuu − (t_u·p_uu + t·p_uuu)·t − (t·p_uu)·t_u`.
    fn point_at_u(&self, u: f64) -> PathPoint {
        let [p, pu, puu, puuu] = self.derivatives_u(u);
        let sigma = pu.norm();
        let t = pu / sigma;
        let t_puu = t.dot(&puu);
        let q = puu - t * t_puu;
        let t_u = q / sigma;
        let q_u = puuu - t * (t_u.dot(&puu) + t.dot(&puuu)) - t_u * t_puu;
        let pss_u = q_u / (sigma * sigma) - q * (2.0 * t_puu / sigma.powi(3));
        PathPoint {
            position_world_m: p,
            tangent_world: t,
            curvature_world_per_m: q / (sigma * sigma),
            third_derivative_world_per_m2: pss_u / sigma,
        }
    }

    /// The parameter `u` at arc length `s_m` (clamped), by Newton's method inside its table
    /// interval.
    fn u_at(&self, s_m: f64) -> f64 {
        let length = self.length_m();
        let s = s_m.clamp(0.0, length);
        let k = self
            .cumulative_m
            .partition_point(|&c| c <= s)
            .saturating_sub(1)
            .min(INTERVALS - 1);
        let (u_lo, u_hi) = (
            k as f64 / INTERVALS as f64,
            (k + 1) as f64 / INTERVALS as f64,
        );
        let (s_lo, s_hi) = (self.cumulative_m[k], self.cumulative_m[k + 1]);
        let mut u = u_lo + (u_hi - u_lo) * ((s - s_lo) / (s_hi - s_lo)).clamp(0.0, 1.0);
        for _ in 0..30 {
            let f = s_lo + self.length_between(u_lo, u) - s;
            if f.abs() <= 1e-14 * length.max(1.0) {
                break;
            }
            u = (u - f / self.derivatives_u(u)[1].norm()).clamp(u_lo, u_hi);
        }
        u
    }
}

impl ArcLengthPath for TransferCurve {
    fn length_m(&self) -> f64 {
        self.cumulative_m[INTERVALS]
    }

    fn point_at(&self, s_m: f64) -> PathPoint {
        self.point_at_u(self.u_at(s_m))
    }

    fn orientation_at(&self, s_m: f64) -> UnitQuaternion<f64> {
        self.orientation.at(s_m / self.length_m())
    }

    fn curvature_bounds(&self, _from_m: f64, _to_m: f64) -> CurvatureBounds {
        self.bounds
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    fn curve() -> TransferCurve {
        let a = Isometry3::from_parts(
            Translation3::new(0.0, 0.25, 0.05),
            UnitQuaternion::identity(),
        );
        let b = Isometry3::from_parts(
            Translation3::new(0.02, 0.27, 0.19),
            UnitQuaternion::from_euler_angles(0.226, 0.0, 0.0),
        );
        let n1 = b.rotation * Vector3::z();
        TransferCurve::new(&a, &Vector3::z(), &b, &-n1).unwrap()
    }

    #[test]
    fn arc_length_is_consistent_with_positions() {
        let c = curve();
        // A fine polyline's length agrees with the tabulated length.
        let n = 20_000;
        let poly: f64 = (0..n)
            .map(|i| {
                (c.derivatives_u((i + 1) as f64 / n as f64)[0]
                    - c.derivatives_u(i as f64 / n as f64)[0])
                    .norm()
            })
            .sum();
        assert!(
            (poly - c.length_m()).abs() < 1e-8,
            "{poly} vs {}",
            c.length_m()
        );
        // Distances along the curve: the chord of a short step is the step in s.
        for s in [0.01, 0.05, 0.1, c.length_m() - 0.01] {
            let h = 1e-4;
            let chord =
                (c.point_at(s + h).position_world_m - c.point_at(s).position_world_m).norm();
            assert!((chord - h).abs() < 1e-8, "s = {s}: {chord}");
        }
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let c = curve();
        let h = 1e-5;
        for s in [0.0 + 2.0 * h, 0.03, 0.08, c.length_m() - 2.0 * h] {
            let p = |s| c.point_at(s);
            let d1 = (p(s + h).position_world_m - p(s - h).position_world_m) / (2.0 * h);
            let d2 = (p(s + h).tangent_world - p(s - h).tangent_world) / (2.0 * h);
            let d3 = (p(s + h).curvature_world_per_m - p(s - h).curvature_world_per_m) / (2.0 * h);
            assert!((d1 - p(s).tangent_world).norm() < 1e-7, "s = {s}");
            assert!((d2 - p(s).curvature_world_per_m).norm() < 1e-5, "s = {s}");
            let scale = p(s).third_derivative_world_per_m2.norm().max(1.0);
            assert!(
                (d3 - p(s).third_derivative_world_per_m2).norm() < 1e-4 * scale,
                "s = {s}"
            );
        }
    }

    #[test]
    fn ends_are_straight_and_in_the_given_directions() {
        let c = curve();
        let start = c.point_at(0.0);
        let end = c.point_at(c.length_m());
        assert!((start.tangent_world - Vector3::z()).norm() < 1e-12);
        assert!(start.curvature_world_per_m.norm() < 1e-9);
        assert!(end.curvature_world_per_m.norm() < 1e-9);
        let n1 = UnitQuaternion::from_euler_angles(0.226, 0.0, 0.0) * Vector3::z();
        assert!((end.tangent_world + n1).norm() < 1e-12);
        assert!((end.position_world_m - Vector3::new(0.02, 0.27, 0.19)).norm() < 1e-12);
    }

    #[test]
    fn coincident_ends_are_an_error() {
        let a = Isometry3::identity();
        let e = TransferCurve::new(&a, &Vector3::z(), &a, &-Vector3::z()).unwrap_err();
        assert!(e.to_string().contains("coincide"), "{e}");
    }
}
