//! Inverse dynamics by the recursive Newton–Euler algorithm (Featherstone 2008, §5.3, Table 5.1).
//!
//! Gravity enters as a fictitious upward acceleration of the world, `a_0 = −g` (Featherstone 2008,
//! §5.3, "the gravity trick"). Mimic joints: a mimic joint's rate is `s · v[k]`, and its generalised force
//! `s · S_iᵀ f_i` is added to coordinate `k` (the transpose of the rate map, see `crba`).

use nalgebra::{DVector, Vector3};

use super::data::RobotData;
use super::fk::forward_kinematics;
use super::model::{Joint, JointType, RobotModel};
use super::spatial::{force_to_parent, motion_to_child, Motion};

/// Joint motion `S_i q̇_i` in the body frame for generalised rates `x` (velocities or accelerations).
#[inline]
fn joint_motion(joint: &Joint, x: &DVector<f64>) -> Motion {
    match joint.joint_type {
        JointType::Floating => {
            let k = joint.idx_v;
            Motion::new(
                Vector3::new(x[k + 3], x[k + 4], x[k + 5]),
                Vector3::new(x[k], x[k + 1], x[k + 2]),
            )
        }
        JointType::Fixed => Motion::ZERO,
        _ => joint
            .motion_subspace(0)
            .scaled(joint.scale * x[joint.idx_v]),
    }
}

/// Generalised forces `τ = M(q) a + C(q, v) v + g(q)` into `data.tau` (nv) and returns them, for the
/// gravity acceleration `gravity_world` (m/s², e.g. [`RobotModel::gravity_world`], or zero). The first
/// six entries of a floating base are the base wrench in the base frame (force, then moment).
/// Runs forward kinematics for `q`. Does not allocate.
///
/// # Panics
/// If a vector length does not match the model.
pub fn rnea<'d>(
    model: &RobotModel,
    data: &'d mut RobotData,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
    gravity_world: &Vector3<f64>,
) -> &'d DVector<f64> {
    assert_eq!(v.len(), model.nv(), "v has the wrong length");
    assert_eq!(a.len(), model.nv(), "a has the wrong length");
    forward_kinematics(model, data, q);
    let bodies = model.bodies();
    let accel_world = Motion::new(Vector3::zeros(), -gravity_world);
    // Forward pass: velocities, accelerations and the net force each body needs.
    for (i, body) in bodies.iter().enumerate() {
        let rot = &data.rot_parent_body[i];
        let pos = &data.pose_parent_body[i].translation.vector;
        let (v_parent, a_parent) = match body.parent {
            Some(p) => (data.velocity_body[p], data.accel_body[p]),
            None => (Motion::ZERO, accel_world),
        };
        let vj = joint_motion(&body.joint, v);
        let vi = motion_to_child(rot, pos, &v_parent).add(&vj);
        let ai = motion_to_child(rot, pos, &a_parent)
            .add(&joint_motion(&body.joint, a))
            .add(&vi.cross_motion(&vj));
        let inertia = &body.inertia;
        data.force_body[i] = inertia
            .mul_motion(&ai)
            .add(&vi.cross_force(&inertia.mul_motion(&vi)));
        data.velocity_body[i] = vi;
        data.accel_body[i] = ai;
    }
    // Backward pass: project on the joint axes, pass the rest to the parent.
    data.tau.fill(0.0);
    for i in (0..bodies.len()).rev() {
        let joint = &bodies[i].joint;
        let f = data.force_body[i];
        for c in 0..joint.motion_dim() {
            data.tau[joint.idx_v + c] += joint.scale * joint.motion_subspace(c).dot_force(&f);
        }
        if let Some(p) = bodies[i].parent {
            let moved = force_to_parent(
                &data.rot_parent_body[i],
                &data.pose_parent_body[i].translation.vector,
                &f,
            );
            data.force_body[p] = data.force_body[p].add(&moved);
        }
    }
    &data.tau
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::com::center_of_mass;
    use crate::robot::crba::crba;
    use crate::robot::test_util::{hrp4, random_configuration, random_vector, Rng};

    #[test]
    fn unit_accelerations_give_the_mass_matrix_columns() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let q = random_configuration(model, &mut Rng::new(41));
        let m = crba(model, &mut data, &q).clone();
        let zero = DVector::zeros(model.nv());
        let mut worst: f64 = 0.0;
        for i in 0..model.nv() {
            let mut e = DVector::zeros(model.nv());
            e[i] = 1.0;
            let tau = rnea(model, &mut data, &q, &zero, &e, &Vector3::zeros());
            worst = worst.max((tau - m.column(i)).amax());
        }
        assert!(worst < 1e-10, "max |RNEA(e_i) - M e_i| = {worst:e}");
    }

    #[test]
    fn acceleration_term_is_m_times_a() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let mut rng = Rng::new(42);
        let g = model.gravity_world();
        for _ in 0..3 {
            let q = random_configuration(model, &mut rng);
            let v = random_vector(model.nv(), &mut rng);
            let a = random_vector(model.nv(), &mut rng);
            let with_a = rnea(model, &mut data, &q, &v, &a, &g).clone();
            let without_a = rnea(model, &mut data, &q, &v, &DVector::zeros(model.nv()), &g).clone();
            let ma = crba(model, &mut data, &q) * &a;
            let err = (with_a - without_a - &ma).amax();
            assert!(err < 1e-9 * ma.amax().max(1.0), "error {err:e}");
        }
    }

    #[test]
    fn static_base_wrench_carries_the_weight_at_the_com() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let q = random_configuration(model, &mut Rng::new(43));
        let zero = DVector::zeros(model.nv());
        let g = model.gravity_world();
        let tau = rnea(model, &mut data, &q, &zero, &zero, &g).clone();
        // Wrench needed at the base to hold the robot still: −m g, through the CoM (base frame).
        center_of_mass(model, &mut data);
        let rot = data.rot_world_body[0];
        let m = model.total_mass_kg();
        let force_world = rot * tau.fixed_rows::<3>(0);
        assert!((force_world + g * m).norm() < 1e-9);
        let com_rel = data.com_world - data.pose_world_body[0].translation.vector;
        let moment_world = rot * tau.fixed_rows::<3>(3);
        assert!((moment_world - com_rel.cross(&(-g * m))).norm() < 1e-9);
    }
}
