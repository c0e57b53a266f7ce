//! Frame and point Jacobians, 6 × nv, linear rows first, in the world-aligned frame at the point.
//!
//! `J` maps `v` (see [`crate::robot::configuration`]) to `[ẋ; ω]`: rows 0..3 the velocity of the point
//! (m/s) and rows 3..6 the angular velocity of the body (rad/s), both expressed in world axes
//! (Pinocchio's `LOCAL_WORLD_ALIGNED`). Column of a revolute joint with world axis `a` through `p`:
//! `[a × (x − p); a]`; of a prismatic joint, `[a; 0]`.

use nalgebra::{Matrix6xX, Vector3};

use super::data::RobotData;
use super::model::{FrameId, JointType, RobotModel};

/// Jacobian of the origin of `frame`, as of the last forward kinematics. Does not allocate.
///
/// # Panics
/// If `jac` is not 6 × nv.
pub fn frame_jacobian(
    model: &RobotModel,
    data: &RobotData,
    frame: FrameId,
    jac: &mut Matrix6xX<f64>,
) {
    let f = model.frame(frame);
    let point_world = data.pose_world_frame[frame.0].translation.vector;
    point_jacobian(model, data, f.body, &point_world, jac);
}

/// Jacobian of the point `point_world` (world coordinates) rigidly attached to body `body`.
///
/// # Panics
/// If `jac` is not 6 × nv or `body` is out of range.
pub fn point_jacobian(
    model: &RobotModel,
    data: &RobotData,
    body: usize,
    point_world: &Vector3<f64>,
    jac: &mut Matrix6xX<f64>,
) {
    assert_eq!(jac.ncols(), model.nv(), "jacobian must be 6 x nv");
    jac.fill(0.0);
    let bodies = model.bodies();
    let mut b = Some(body);
    while let Some(i) = b {
        let joint = &bodies[i].joint;
        let rot = &data.rot_world_body[i];
        let origin = data.pose_world_body[i].translation.vector;
        let r = point_world - origin;
        match joint.joint_type {
            JointType::Floating => {
                for k in 0..3 {
                    let e = rot.column(k).into_owned();
                    // Base-frame linear velocity: the point moves with R e_k.
                    jac.fixed_view_mut::<3, 1>(0, joint.idx_v + k).copy_from(&e);
                    // Base-frame angular velocity: ω_world = R e_k, point moves with ω × r.
                    jac.fixed_view_mut::<3, 1>(0, joint.idx_v + 3 + k)
                        .copy_from(&e.cross(&r));
                    jac.fixed_view_mut::<3, 1>(3, joint.idx_v + 3 + k)
                        .copy_from(&e);
                }
            }
            JointType::Fixed => {}
            JointType::Revolute | JointType::Continuous => {
                let a = rot * joint.axis * joint.scale;
                let mut col = jac.column_mut(joint.idx_v);
                let lin = a.cross(&r);
                for k in 0..3 {
                    col[k] += lin[k];
                    col[3 + k] += a[k];
                }
            }
            JointType::Prismatic => {
                let a = rot * joint.axis * joint.scale;
                let mut col = jac.column_mut(joint.idx_v);
                for k in 0..3 {
                    col[k] += a[k];
                }
            }
        }
        b = bodies[i].parent;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::configuration::integrate;
    use crate::robot::fk::forward_kinematics;
    use crate::robot::test_util::{hrp4, random_configuration, Rng};
    use nalgebra::DVector;

    /// Central finite differences of the frame pose through `integrate`, column by column.
    fn finite_difference_jacobian(
        model: &RobotModel,
        q: &DVector<f64>,
        frame: FrameId,
    ) -> Matrix6xX<f64> {
        let h = 1e-6;
        let mut data = RobotData::new(model);
        let mut jac = Matrix6xX::zeros(model.nv());
        for k in 0..model.nv() {
            let mut dv = DVector::zeros(model.nv());
            dv[k] = 1.0;
            forward_kinematics(model, &mut data, &integrate(model, q, &dv, h));
            let plus = *data.pose_world_frame(frame);
            forward_kinematics(model, &mut data, &integrate(model, q, &dv, -h));
            let minus = *data.pose_world_frame(frame);
            let lin = (plus.translation.vector - minus.translation.vector) / (2.0 * h);
            let ang = (plus.rotation * minus.rotation.inverse()).scaled_axis() / (2.0 * h);
            jac.fixed_view_mut::<3, 1>(0, k).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, k).copy_from(&ang);
        }
        jac
    }

    #[test]
    fn surface_jacobians_match_finite_differences() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let mut rng = Rng::new(11);
        let mut jac = Matrix6xX::zeros(model.nv());
        let mut frames: Vec<&str> = robot
            .description
            .surfaces
            .iter()
            .map(|s| s.name.as_str())
            .collect();
        // The mimic finger and a sensor frame too.
        frames.extend(["R_HAND_J1_DIST_LINK", "lhsensor", "head"]);
        for trial in 0..3 {
            let q = random_configuration(model, &mut rng);
            forward_kinematics(model, &mut data, &q);
            for name in &frames {
                let id = model.frame_id(name).expect(name);
                frame_jacobian(model, &data, id, &mut jac);
                let fd = finite_difference_jacobian(model, &q, id);
                let err = (&jac - &fd).amax();
                assert!(
                    err < 1e-6,
                    "trial {trial}, frame {name}: |J - FD| = {err:e}"
                );
            }
        }
    }

    #[test]
    fn mimic_joint_adds_to_its_master_column() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let q = random_configuration(model, &mut Rng::new(5));
        forward_kinematics(model, &mut data, &q);
        let mut jac = Matrix6xX::zeros(model.nv());
        let id = model.frame_id("R_HAND_J1_DIST_LINK").expect("distal");
        frame_jacobian(model, &data, id, &mut jac);
        let (_, master) = model.joint("R_HAND_J1").expect("master");
        // Angular velocity about the finger axis: 1 (master) + 0.8 (mimic), both axes parallel.
        let w = jac.fixed_view::<3, 1>(3, master.idx_v).norm();
        assert!((w - 1.8).abs() < 1e-12, "{w}");
    }
}
