//! A circle on a contact surface, travelled by a patch that keeps its orientation (the paper's
//! wiping: Samadi 2021, §V, one circle of 0.10 m / 0.08 m radius in 12 s).

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Point3, UnitQuaternion, Vector3};

use super::error::{finite, finite_pose, positive, TimingError};
use super::path::{ArcLengthPath, CurvatureBounds, PathPoint};

/// The sense of travel about the surface normal (the `+z` axis of the circle's frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Rotation {
    CounterClockwise,
    Clockwise,
}

impl Rotation {
    /// +1 counter-clockwise, −1 clockwise (right-hand rule about the normal).
    pub fn sign(self) -> f64 {
        match self {
            Rotation::CounterClockwise => 1.0,
            Rotation::Clockwise => -1.0,
        }
    }
}

/// `p(s) = c + R·(cos θ(s)·x̂ + sin θ(s)·ŷ)`, `θ(s) = θ₀ ± s/R`, in the plane `(x̂, ŷ)` of the
/// circle's frame (its `z` is the surface normal). Length `2πR·turns`.
#[derive(Clone, Debug, PartialEq)]
pub struct CirclePath {
    centre_world: Isometry3<f64>,
    radius_m: f64,
    start_angle_rad: f64,
    turns: f64,
    rotation: Rotation,
    /// The patch orientation, constant along the circle.
    patch_orientation_world: UnitQuaternion<f64>,
}

impl CirclePath {
    /// A circle about `centre_world` (origin: the centre; `z`: the surface normal) of
    /// `radius_m`, starting at angle `start_angle_rad` from the frame's `x` axis, for `turns`
    /// turns. The patch keeps the centre frame's orientation (see
    /// [`with_patch_orientation`](Self::with_patch_orientation)).
    pub fn new(
        centre_world: &Isometry3<f64>,
        radius_m: f64,
        start_angle_rad: f64,
        turns: f64,
        rotation: Rotation,
    ) -> Result<Self, TimingError> {
        finite_pose("circle centre pose", centre_world)?;
        positive("circle radius_m", radius_m)?;
        finite("circle start_angle_rad", start_angle_rad)?;
        positive("circle turns", turns)?;
        Ok(Self {
            centre_world: *centre_world,
            radius_m,
            start_angle_rad,
            turns,
            rotation,
            patch_orientation_world: centre_world.rotation,
        })
    }

    /// The circle through the patch's current pose about `centre_world_m`, in the patch's own
    /// plane (its `z` is the surface normal; the centre is projected onto that plane). The patch
    /// keeps its orientation.
    pub fn around(
        patch_world: &Isometry3<f64>,
        centre_world_m: &Point3<f64>,
        turns: f64,
        rotation: Rotation,
    ) -> Result<Self, TimingError> {
        finite_pose("circle patch pose", patch_world)?;
        for &c in centre_world_m.coords.iter() {
            finite("circle centre_world_m", c)?;
        }
        // The centre in the patch frame, projected onto the patch plane z = 0.
        let mut centre_local = patch_world.inverse_transform_point(centre_world_m).coords;
        centre_local.z = 0.0;
        let radius_m = centre_local.norm();
        // The patch seen from the centre is at −centre_local.
        let start_angle_rad = (-centre_local.y).atan2(-centre_local.x);
        let mut centre_world = *patch_world;
        centre_world.translation.vector = patch_world
            .transform_point(&Point3::from(centre_local))
            .coords;
        Self::new(&centre_world, radius_m, start_angle_rad, turns, rotation)
    }

    /// The same circle with another (constant) patch orientation.
    pub fn with_patch_orientation(mut self, patch_orientation_world: UnitQuaternion<f64>) -> Self {
        self.patch_orientation_world = patch_orientation_world;
        self
    }

    pub fn radius_m(&self) -> f64 {
        self.radius_m
    }

    /// The circle's frame: origin the centre, `z` the surface normal (world).
    pub fn centre_world(&self) -> &Isometry3<f64> {
        &self.centre_world
    }

    pub fn rotation(&self) -> Rotation {
        self.rotation
    }

    /// The angle θ(s) of the patch centre about the centre (rad, from the frame's `x` axis).
    pub fn angle_at(&self, s_m: f64) -> f64 {
        let s = s_m.clamp(0.0, self.length_m());
        self.start_angle_rad + self.rotation.sign() * s / self.radius_m
    }
}

impl ArcLengthPath for CirclePath {
    fn length_m(&self) -> f64 {
        TAU * self.radius_m * self.turns
    }

    fn point_at(&self, s_m: f64) -> PathPoint {
        let theta = self.angle_at(s_m);
        let (sin, cos) = theta.sin_cos();
        let r = self.radius_m;
        let sign = self.rotation.sign();
        let rot = &self.centre_world.rotation;
        let radial = rot * Vector3::new(cos, sin, 0.0);
        let tangent = rot * Vector3::new(-sin, cos, 0.0) * sign;
        PathPoint {
            position_world_m: self.centre_world.translation.vector + radial * r,
            tangent_world: tangent,
            // p″ = −x̂_r / R (towards the centre), p‴ = −p′ / R².
            curvature_world_per_m: -radial / r,
            third_derivative_world_per_m2: -tangent / (r * r),
        }
    }

    fn orientation_at(&self, _s_m: f64) -> UnitQuaternion<f64> {
        self.patch_orientation_world
    }

    fn curvature_bounds(&self, _from_m: f64, _to_m: f64) -> CurvatureBounds {
        CurvatureBounds {
            max_curvature_per_m: 1.0 / self.radius_m,
            max_third_derivative_per_m2: 1.0 / (self.radius_m * self.radius_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    fn tilted() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.3, -0.35, 0.95),
            UnitQuaternion::from_euler_angles(0.0, -0.873, -0.4),
        )
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let c = CirclePath::new(&tilted(), 0.1, 0.3, 1.0, Rotation::Clockwise).unwrap();
        let h = 1e-5;
        for s in [0.05, 0.2, 0.5] {
            let p = |s| c.point_at(s);
            let d1 = (p(s + h).position_world_m - p(s - h).position_world_m) / (2.0 * h);
            let d2 = (p(s + h).tangent_world - p(s - h).tangent_world) / (2.0 * h);
            let d3 = (p(s + h).curvature_world_per_m - p(s - h).curvature_world_per_m) / (2.0 * h);
            assert!((d1 - p(s).tangent_world).norm() < 1e-8);
            assert!((d2 - p(s).curvature_world_per_m).norm() < 1e-6);
            assert!((d3 - p(s).third_derivative_world_per_m2).norm() < 1e-4);
            assert!((p(s).curvature_world_per_m.norm() - 10.0).abs() < 1e-12);
        }
    }

    #[test]
    fn counter_clockwise_turns_positively_about_the_normal() {
        let frame = tilted();
        let normal = frame.rotation * Vector3::z();
        for (rotation, sign) in [
            (Rotation::CounterClockwise, 1.0),
            (Rotation::Clockwise, -1.0),
        ] {
            let c = CirclePath::new(&frame, 0.08, 0.0, 1.0, rotation).unwrap();
            let centre = frame.translation.vector;
            let r0 = c.point_at(0.0).position_world_m - centre;
            let r1 = c.point_at(0.01).position_world_m - centre;
            assert!(sign * r0.cross(&r1).dot(&normal) > 0.0, "{rotation:?}");
        }
    }

    #[test]
    fn around_starts_at_the_patch_with_the_projected_radius() {
        let patch = tilted();
        let normal = patch.rotation * Vector3::z();
        // A centre 0.1 m away in the plane, plus an out-of-plane offset that must be ignored.
        let in_plane = patch.rotation * Vector3::new(0.06, 0.08, 0.0);
        let centre = Point3::from(patch.translation.vector + in_plane + 0.02 * normal);
        let c = CirclePath::around(&patch, &centre, 1.0, Rotation::CounterClockwise).unwrap();
        assert!((c.radius_m() - 0.1).abs() < 1e-12);
        assert!((c.point_at(0.0).position_world_m - patch.translation.vector).norm() < 1e-12);
        assert!(c.orientation_at(0.3).angle_to(&patch.rotation) < 1e-12);
    }

    #[test]
    fn bad_parameters_are_errors_naming_them() {
        let e = CirclePath::new(&tilted(), 0.0, 0.0, 1.0, Rotation::Clockwise).unwrap_err();
        assert!(e.to_string().contains("radius_m"), "{e}");
        let e = CirclePath::new(&tilted(), 0.1, f64::NAN, 1.0, Rotation::Clockwise).unwrap_err();
        assert!(e.to_string().contains("start_angle_rad"), "{e}");
        let e = CirclePath::new(&tilted(), 0.1, 0.0, -1.0, Rotation::Clockwise).unwrap_err();
        assert!(e.to_string().contains("turns"), "{e}");
    }
}
