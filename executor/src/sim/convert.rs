//! The one boundary between our nalgebra `f64` types and rapier3d's glam `f32` types.
//!
//! rapier3d 0.36 is built for `f32` (about 1e-7 relative precision): values cross here and
//! nowhere else, so every other file of `sim` works in nalgebra `f64`.

use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};
use rapier3d::math::{Pose, Rotation, Vector};

/// nalgebra pose → rapier pose.
pub(crate) fn to_pose(pose: &Isometry3<f64>) -> Pose {
    let c = pose.rotation.coords; // (x, y, z, w)
    Pose::from_parts(
        to_vector(&pose.translation.vector),
        Rotation::from_xyzw(c.x as f32, c.y as f32, c.z as f32, c.w as f32).normalize(),
    )
}

/// rapier pose → nalgebra pose.
pub(crate) fn from_pose(pose: &Pose) -> Isometry3<f64> {
    let r = pose.rotation;
    Isometry3::from_parts(
        Translation3::from(from_vector(pose.translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// nalgebra vector → rapier vector.
pub(crate) fn to_vector(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

/// rapier vector → nalgebra vector.
pub(crate) fn from_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Point3;

    #[test]
    fn poses_round_trip_and_transform_points_alike() {
        let pose = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 1.1),
            UnitQuaternion::from_euler_angles(0.4, -0.7, 2.0),
        );
        let p = Point3::new(0.05, 0.5, -0.25);
        let expected = pose * p;
        let got = from_vector(to_pose(&pose) * to_vector(&p.coords));
        assert!((expected.coords - got).norm() < 1e-6, "{expected} vs {got}");
        let back = from_pose(&to_pose(&pose));
        assert!((back.translation.vector - pose.translation.vector).norm() < 1e-6);
        assert!(back.rotation.angle_to(&pose.rotation) < 1e-6);
    }
}
