//! The one boundary between our nalgebra `f64` types and parry3d's glam `f32` types.
//!
//! parry3d 0.31 (with its default `f32` precision) takes `glam` vectors and `Pose`s. Everything
//! else in the crate works in nalgebra `f64`; values cross here and nowhere else. `f32` keeps
//! about 1e-7 m at the metre scale of a humanoid, far below the millimetre tolerances we use.

use nalgebra::{Isometry3, Point3, Vector3};
use parry3d::math::{Pose, Rotation, Vector};

/// nalgebra pose → parry pose.
pub(crate) fn to_pose(pose: &Isometry3<f64>) -> Pose {
    let t = pose.translation.vector;
    let c = pose.rotation.coords; // (x, y, z, w)
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(c.x as f32, c.y as f32, c.z as f32, c.w as f32).normalize(),
    )
}

/// nalgebra vector → parry vector.
pub(crate) fn to_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// parry vector → nalgebra vector.
pub(crate) fn from_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

/// parry vector (a point) → nalgebra point.
pub(crate) fn from_point(v: Vector) -> Point3<f64> {
    Point3::from(from_vector(v))
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn poses_transform_points_alike() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 1.1),
            UnitQuaternion::from_euler_angles(0.4, -0.7, 2.0),
        );
        let p = Point3::new(0.05, 0.5, -0.25);
        let expected = pose * p;
        let got = from_point(to_pose(&pose).transform_point(to_vector(&p.coords)));
        assert!((expected - got).norm() < 1e-6, "{expected} vs {got}");
    }
}
