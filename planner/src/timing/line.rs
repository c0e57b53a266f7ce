//! A straight segment between two patch poses; the orientation follows the geodesic (slerp).

use nalgebra::{Isometry3, UnitQuaternion, Vector3};

use super::error::{finite_pose, TimingError};
use super::path::{ArcLengthPath, CurvatureBounds, OrientationBlend, PathPoint};

/// The patch centre moves on the straight segment from `start` to `end`; the orientation is
/// slerped with the fraction of the length travelled.
#[derive(Clone, Debug, PartialEq)]
pub struct LinePath {
    start_world_m: Vector3<f64>,
    /// Unit direction (zero when the segment has no length).
    direction_world: Vector3<f64>,
    length_m: f64,
    orientation: OrientationBlend,
}

impl LinePath {
    /// The segment between two poses (world). A zero-length segment is allowed here; timing it
    /// is an error ([`TimingError::ZeroLengthPath`]).
    pub fn new(
        start_world: &Isometry3<f64>,
        end_world: &Isometry3<f64>,
    ) -> Result<Self, TimingError> {
        finite_pose("line start pose", start_world)?;
        finite_pose("line end pose", end_world)?;
        let start = start_world.translation.vector;
        let delta = end_world.translation.vector - start;
        let length_m = delta.norm();
        let direction_world = if length_m > 0.0 {
            delta / length_m
        } else {
            Vector3::zeros()
        };
        Ok(Self {
            start_world_m: start,
            direction_world,
            length_m,
            orientation: OrientationBlend::new(start_world.rotation, end_world.rotation),
        })
    }

    /// The segment from `start_world` along `direction_world` (normalised here) over `length_m`,
    /// keeping the start orientation.
    pub fn along(
        start_world: &Isometry3<f64>,
        direction_world: &Vector3<f64>,
        length_m: f64,
    ) -> Result<Self, TimingError> {
        let n = direction_world.norm();
        if !(n.is_finite() && n > 0.0) {
            return Err(TimingError::Degenerate {
                what: "line direction",
                problem: format!("{direction_world:?} has no direction"),
            });
        }
        let mut end = *start_world;
        end.translation.vector += direction_world / n * length_m;
        Self::new(start_world, &end)
    }

    /// The unit direction of the segment (world).
    pub fn direction_world(&self) -> Vector3<f64> {
        self.direction_world
    }
}

impl ArcLengthPath for LinePath {
    fn length_m(&self) -> f64 {
        self.length_m
    }

    fn point_at(&self, s_m: f64) -> PathPoint {
        let s = s_m.clamp(0.0, self.length_m);
        PathPoint::straight(
            self.start_world_m + self.direction_world * s,
            self.direction_world,
        )
    }

    fn orientation_at(&self, s_m: f64) -> UnitQuaternion<f64> {
        let lambda = if self.length_m > 0.0 {
            s_m / self.length_m
        } else {
            1.0
        };
        self.orientation.at(lambda)
    }

    fn curvature_bounds(&self, _from_m: f64, _to_m: f64) -> CurvatureBounds {
        CurvatureBounds::STRAIGHT
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Translation3;

    #[test]
    fn a_line_goes_from_start_to_end_at_unit_speed() {
        let a = Isometry3::from_parts(
            Translation3::new(0.1, 0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.5),
        );
        let b = Isometry3::from_parts(
            Translation3::new(0.4, -0.2, 0.3),
            UnitQuaternion::from_euler_angles(0.0, 0.3, 0.5),
        );
        let line = LinePath::new(&a, &b).unwrap();
        assert!((line.length_m() - 0.5).abs() < 1e-15);
        assert!((line.pose_at(0.0).translation.vector - a.translation.vector).norm() < 1e-15);
        assert!((line.pose_at(0.5).translation.vector - b.translation.vector).norm() < 1e-15);
        assert!(line.orientation_at(0.5).angle_to(&b.rotation) < 1e-12);
        // Finite difference of the position is the tangent.
        let h = 1e-6;
        let fd = (line.point_at(0.2 + h).position_world_m
            - line.point_at(0.2 - h).position_world_m)
            / (2.0 * h);
        assert!((fd - line.point_at(0.2).tangent_world).norm() < 1e-9);
        // Clamped beyond the ends.
        assert_eq!(
            line.point_at(2.0).position_world_m,
            line.point_at(0.5).position_world_m
        );
    }

    #[test]
    fn non_finite_poses_are_errors() {
        let mut bad = Isometry3::identity();
        bad.translation.vector.x = f64::NAN;
        let e = LinePath::new(&Isometry3::identity(), &bad).unwrap_err();
        assert!(e.to_string().contains("line end pose"), "{e}");
        let e = LinePath::along(&Isometry3::identity(), &Vector3::zeros(), 1.0).unwrap_err();
        assert!(e.to_string().contains("no direction"), "{e}");
    }
}
