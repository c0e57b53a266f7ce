//! A patch pose as a function of the arc length `s` of the patch centre's path, with the
//! derivatives the timing needs.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

/// The patch centre and its first three derivatives with respect to the arc length `s` at one
/// point of a path (world frame).
///
/// With `s(t)` timed, the centre's Cartesian motion is (chain rule):
/// `v = ṡ·p′`, `a = s̈·p′ + ṡ²·p″`, `j = s⃛·p′ + 3·ṡ·s̈·p″ + ṡ³·p‴`.
/// Since `|p′| = 1`, `p″ ⟂ p′` and `|p″|` is the curvature κ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PathPoint {
    pub position_world_m: Vector3<f64>,
    /// `dp/ds`, a unit vector (zero on a zero-length path).
    pub tangent_world: Vector3<f64>,
    /// `d²p/ds²` (1/m): the curvature vector, normal to the tangent.
    pub curvature_world_per_m: Vector3<f64>,
    /// `d³p/ds³` (1/m²).
    pub third_derivative_world_per_m2: Vector3<f64>,
}

impl PathPoint {
    /// A point of a straight segment (no curvature).
    pub fn straight(position_world_m: Vector3<f64>, tangent_world: Vector3<f64>) -> Self {
        Self {
            position_world_m,
            tangent_world,
            curvature_world_per_m: Vector3::zeros(),
            third_derivative_world_per_m2: Vector3::zeros(),
        }
    }
}

/// Upper bounds of `|p″|` (the curvature κ) and `|p‴|` over a stretch of a path: what the
/// Cartesian limits cost on a curve (see [`super::limits`]).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct CurvatureBounds {
    /// max κ = max |d²p/ds²| (1/m).
    pub max_curvature_per_m: f64,
    /// max |d³p/ds³| (1/m²).
    pub max_third_derivative_per_m2: f64,
}

impl CurvatureBounds {
    /// The bounds of a straight segment.
    pub const STRAIGHT: Self = Self {
        max_curvature_per_m: 0.0,
        max_third_derivative_per_m2: 0.0,
    };

    /// The bounds over the union of two stretches.
    pub fn max(self, other: Self) -> Self {
        Self {
            max_curvature_per_m: self.max_curvature_per_m.max(other.max_curvature_per_m),
            max_third_derivative_per_m2: self
                .max_third_derivative_per_m2
                .max(other.max_third_derivative_per_m2),
        }
    }
}

/// A geometric path of a contact patch's pose, parametrised by the arc length `s ∈ [0, L]` of
/// its centre. Evaluation clamps `s` into `[0, L]`; everything is deterministic.
pub trait ArcLengthPath {
    /// `L` (m).
    fn length_m(&self) -> f64;
    /// The centre and its derivatives at `s_m`.
    fn point_at(&self, s_m: f64) -> PathPoint;
    /// The patch orientation (world) at `s_m`.
    fn orientation_at(&self, s_m: f64) -> UnitQuaternion<f64>;
    /// Bounds of the curvature and of `|p‴|` over `[from_m, to_m]`.
    fn curvature_bounds(&self, from_m: f64, to_m: f64) -> CurvatureBounds;
    /// The length of the path's final approach part (timed on its own at the approach speed,
    /// see [`super::TimingOptions::approach_speed_mps`]); 0 when there is none.
    fn approach_length_m(&self) -> f64 {
        0.0
    }
    /// Interior arc lengths where the motion must come to rest (corners: the tangent turns
    /// there, so crossing at speed would need an infinite acceleration), increasing, m.
    fn rest_points_m(&self) -> Vec<f64> {
        Vec::new()
    }
    /// The patch pose (world) at `s_m`.
    fn pose_at(&self, s_m: f64) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::from(self.point_at(s_m).position_world_m),
            self.orientation_at(s_m),
        )
    }
}

/// Geodesic interpolation between two orientations: `q(λ) = q₀·exp(λ·log(q₀⁻¹·q₁))`, λ ∈ [0, 1].
/// Deterministic also for opposite orientations (the axis nalgebra picks for a half turn).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OrientationBlend {
    start: UnitQuaternion<f64>,
    /// The rotation from start to end, as axis × angle in the start frame (rad).
    delta_scaled_axis_local: Vector3<f64>,
}

impl OrientationBlend {
    pub fn new(start: UnitQuaternion<f64>, end: UnitQuaternion<f64>) -> Self {
        Self {
            start,
            delta_scaled_axis_local: (start.inverse() * end).scaled_axis(),
        }
    }

    /// A constant orientation.
    pub fn constant(q: UnitQuaternion<f64>) -> Self {
        Self {
            start: q,
            delta_scaled_axis_local: Vector3::zeros(),
        }
    }

    /// The orientation at fraction `lambda` (clamped into [0, 1]).
    pub fn at(&self, lambda: f64) -> UnitQuaternion<f64> {
        let lambda = lambda.clamp(0.0, 1.0);
        self.start * UnitQuaternion::from_scaled_axis(self.delta_scaled_axis_local * lambda)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn orientation_blend_ends_and_middle() {
        let a = UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3);
        let b = UnitQuaternion::from_euler_angles(-0.4, 0.5, 1.2);
        let blend = OrientationBlend::new(a, b);
        assert!(blend.at(0.0).angle_to(&a) < 1e-12);
        assert!(blend.at(1.0).angle_to(&b) < 1e-12);
        // Geodesic: the middle is half-way in angle from both ends.
        let m = blend.at(0.5);
        let total = a.angle_to(&b);
        assert!((m.angle_to(&a) - 0.5 * total).abs() < 1e-12);
        assert!((m.angle_to(&b) - 0.5 * total).abs() < 1e-12);
        // And it agrees with nalgebra's slerp.
        assert!(m.angle_to(&a.slerp(&b, 0.5)) < 1e-12);
    }
}
