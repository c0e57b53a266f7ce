//! Layout of the configuration `q` and velocity `v`, the neutral configuration and integration.
//!
//! With a floating base (the default):
//! - `q = [p (3), quat (4), joints]`: `p` the position of the root body's origin in the world (m),
//!   `quat = (x, y, z, w)` the unit quaternion of the root's orientation in the world (nalgebra's storage
//!   order), then one angle (rad) or displacement (m) per actuated joint, in body order (depth first,
//!   children in the order of the URDF's joints). Mimic joints have no coordinate.
//! - `v = [v_lin (3), ω (3), joints]`: `v_lin` the velocity of the root's origin and `ω` the root's angular
//!   velocity, **both expressed in the root (base) frame** (Pinocchio's convention, and the root joint's
//!   motion subspace is the identity), then the joint rates.
//!   The world-frame velocity of the root origin is `R_world_base · v_lin`.
//!
//! With a fixed base, `q` and `v` hold the joint coordinates only.

use nalgebra::{DVector, Isometry3, Quaternion, Translation3, UnitQuaternion, Vector3};

use super::model::{JointType, RobotModel};

/// The zero posture: base at the world origin with identity orientation, every joint at 0.
pub fn neutral(model: &RobotModel) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq());
    if model.has_floating_base() {
        q[6] = 1.0;
    }
    q
}

/// Pose of the root body in the world read from `q` (floating base; identity for a fixed base).
/// The quaternion is normalised, so a slightly denormalised `q` is accepted.
pub fn base_pose(model: &RobotModel, q: &DVector<f64>) -> Isometry3<f64> {
    if !model.has_floating_base() {
        return Isometry3::identity();
    }
    Isometry3::from_parts(
        Translation3::new(q[0], q[1], q[2]),
        UnitQuaternion::from_quaternion(Quaternion::new(q[6], q[3], q[4], q[5])),
    )
}

/// Writes the root pose into `q` (no-op for a fixed base).
pub fn set_base_pose(model: &RobotModel, q: &mut DVector<f64>, pose_world_base: &Isometry3<f64>) {
    if !model.has_floating_base() {
        return;
    }
    let t = pose_world_base.translation.vector;
    let c = pose_world_base.rotation.coords;
    q.fixed_rows_mut::<3>(0).copy_from(&t);
    q.fixed_rows_mut::<4>(3).copy_from(&c);
}

/// `q_out = q ⊕ v·dt`: joints move by `v·dt`; the base integrates on R³ × SO(3):
/// `p ← p + R·v_lin·dt`, `R ← R·exp(ω·dt)` (body-frame rates, see the module doc).
/// Exact for a constant `v` when `ω = 0`; first-order otherwise. Does not allocate.
///
/// # Panics
/// If a vector length does not match the model.
pub fn integrate_into(
    model: &RobotModel,
    q: &DVector<f64>,
    v: &DVector<f64>,
    dt_s: f64,
    q_out: &mut DVector<f64>,
) {
    assert_eq!(q.len(), model.nq(), "q has the wrong length");
    assert_eq!(v.len(), model.nv(), "v has the wrong length");
    assert_eq!(q_out.len(), model.nq(), "q_out has the wrong length");
    for body in model.bodies() {
        let j = &body.joint;
        match j.joint_type {
            JointType::Floating => {
                let pose = base_pose(model, q);
                let v_lin = Vector3::new(v[j.idx_v], v[j.idx_v + 1], v[j.idx_v + 2]);
                let omega = Vector3::new(v[j.idx_v + 3], v[j.idx_v + 4], v[j.idx_v + 5]);
                let translation = pose.translation.vector + pose.rotation * v_lin * dt_s;
                let rotation = pose.rotation * UnitQuaternion::from_scaled_axis(omega * dt_s);
                let next = Isometry3::from_parts(Translation3::from(translation), rotation);
                set_base_pose(model, q_out, &next);
            }
            JointType::Fixed => {}
            _ if j.nq == 1 => q_out[j.idx_q] = q[j.idx_q] + v[j.idx_v] * dt_s,
            _ => {}
        }
    }
}

/// Allocating form of [`integrate_into`].
pub fn integrate(
    model: &RobotModel,
    q: &DVector<f64>,
    v: &DVector<f64>,
    dt_s: f64,
) -> DVector<f64> {
    let mut out = q.clone();
    integrate_into(model, q, v, dt_s, &mut out);
    out
}

/// Index in `q` of the joint named `name` (`None` for unknown, fixed or mimic joints).
pub fn q_index(model: &RobotModel, name: &str) -> Option<usize> {
    model
        .joint(name)
        .filter(|(_, j)| j.nq == 1)
        .map(|(_, j)| j.idx_q)
}

/// Index in `v` of the joint named `name` (`None` for unknown, fixed or mimic joints).
pub fn v_index(model: &RobotModel, name: &str) -> Option<usize> {
    model
        .joint(name)
        .filter(|(_, j)| j.nv == 1)
        .map(|(_, j)| j.idx_v)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::test_util::{hrp4, random_configuration, random_vector, Rng};

    #[test]
    fn integrate_zero_velocity_is_identity() {
        let model = hrp4().model;
        let mut rng = Rng::new(3);
        let q = random_configuration(&model, &mut rng);
        let q2 = integrate(&model, &q, &DVector::zeros(model.nv()), 0.1);
        assert!((q2 - q).norm() < 1e-15);
    }

    #[test]
    fn integrate_keeps_unit_quaternion_and_moves_along_base_frame() {
        let model = hrp4().model;
        let mut rng = Rng::new(4);
        let q = random_configuration(&model, &mut rng);
        let mut v = random_vector(model.nv(), &mut rng);
        let q2 = integrate(&model, &q, &v, 0.3);
        assert!((q2.fixed_rows::<4>(3).norm() - 1.0).abs() < 1e-12);
        // Pure base-frame linear velocity: displacement is R · v_lin · dt.
        v.fill(0.0);
        v[0] = 1.0;
        let q3 = integrate(&model, &q, &v, 0.5);
        let expected = base_pose(&model, &q).rotation * Vector3::new(0.5, 0.0, 0.0);
        let moved = q3.fixed_rows::<3>(0) - q.fixed_rows::<3>(0);
        assert!((moved - expected).norm() < 1e-14);
        // Joint coordinates move by v dt.
        let k = v_index(&model, "R_KNEE_P").expect("knee");
        let kq = q_index(&model, "R_KNEE_P").expect("knee");
        v.fill(0.0);
        v[k] = 2.0;
        let q4 = integrate(&model, &q, &v, 0.25);
        assert!((q4[kq] - q[kq] - 0.5).abs() < 1e-15);
    }
}
