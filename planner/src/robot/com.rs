//! Centre of mass and its Jacobian (3 × nv) from subtree masses, as in Pinocchio's `jacobianCenterOfMass`.

use nalgebra::{Matrix3xX, Vector3};

use super::data::RobotData;
use super::model::{JointType, RobotModel};

/// Fills `data.subtree_mass_kg`, `data.subtree_moment_world` and `data.com_world` from the body poses of
/// the last forward kinematics, and returns the centre of mass in the world (m). For a massless robot
/// the root origin is returned. Does not allocate.
pub fn center_of_mass(model: &RobotModel, data: &mut RobotData) -> Vector3<f64> {
    let bodies = model.bodies();
    for (i, body) in bodies.iter().enumerate() {
        let pose = &data.pose_world_body[i];
        data.subtree_mass_kg[i] = body.inertia.mass_kg;
        // m · c_world = R h + m p.
        data.subtree_moment_world[i] = data.rot_world_body[i] * body.inertia.first_moment
            + pose.translation.vector * body.inertia.mass_kg;
    }
    for i in (1..bodies.len()).rev() {
        if let Some(p) = bodies[i].parent {
            data.subtree_mass_kg[p] += data.subtree_mass_kg[i];
            let m = data.subtree_moment_world[i];
            data.subtree_moment_world[p] += m;
        }
    }
    data.com_world = match data.subtree_mass_kg.first() {
        Some(&m) if m > 0.0 => data.subtree_moment_world[0] / m,
        _ => data
            .pose_world_body
            .first()
            .map(|p| p.translation.vector)
            .unwrap_or_default(),
    };
    data.com_world
}

/// Jacobian of the centre of mass, `ċ = J v` (m/s), world axes, into `jac` (3 × nv). Runs
/// [`center_of_mass`] first (forward kinematics must be up to date). The column of joint `j` with world
/// axis `a` through `p` is `a × (c_j − p) · m_j / m`, with `m_j`, `c_j` the mass and CoM of the subtree
/// the joint carries. Does not allocate.
///
/// # Panics
/// If `jac` is not 3 × nv.
pub fn com_jacobian(model: &RobotModel, data: &mut RobotData, jac: &mut Matrix3xX<f64>) {
    assert_eq!(jac.ncols(), model.nv(), "CoM jacobian must be 3 x nv");
    center_of_mass(model, data);
    jac.fill(0.0);
    let total = data.subtree_mass_kg.first().copied().unwrap_or(0.0);
    if total <= 0.0 {
        return;
    }
    for (i, body) in model.bodies().iter().enumerate() {
        let joint = &body.joint;
        let rot = &data.rot_world_body[i];
        let origin = data.pose_world_body[i].translation.vector;
        let m_sub = data.subtree_mass_kg[i];
        // Σ m (c − p) over the subtree.
        let moment_rel = data.subtree_moment_world[i] - origin * m_sub;
        match joint.joint_type {
            JointType::Floating => {
                for k in 0..3 {
                    let e = rot.column(k).into_owned();
                    let mut lin = jac.column_mut(joint.idx_v + k);
                    lin.copy_from(&(e * (m_sub / total)));
                    let mut ang = jac.column_mut(joint.idx_v + 3 + k);
                    ang.copy_from(&(e.cross(&moment_rel) / total));
                }
            }
            JointType::Fixed => {}
            JointType::Revolute | JointType::Continuous => {
                let a = rot * joint.axis * joint.scale;
                let mut col = jac.column_mut(joint.idx_v);
                col += a.cross(&moment_rel) / total;
            }
            JointType::Prismatic => {
                let a = rot * joint.axis * joint.scale;
                let mut col = jac.column_mut(joint.idx_v);
                col += a * (m_sub / total);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::configuration::integrate;
    use crate::robot::fk::forward_kinematics;
    use crate::robot::test_util::{hrp4, random_configuration, Rng};
    use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion};

    /// CoM from the raw URDF inertials placed with the world pose of their own link frame:
    /// independent of the fixed-link merging and of the subtree recursion.
    fn com_from_urdf(
        robot: &crate::robot::LoadedRobot,
        data: &RobotData,
        urdf: &urdf_rs::Robot,
    ) -> Vector3<f64> {
        let model = &robot.model;
        let (mut m, mut mc) = (0.0, Vector3::zeros());
        for link in &urdf.links {
            let id = model.frame_id(&link.name).expect("every link is a frame");
            let o = &link.inertial.origin;
            let pose_link_com = Isometry3::from_parts(
                Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
                UnitQuaternion::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
            );
            let c = (data.pose_world_frame(id) * pose_link_com)
                .translation
                .vector;
            m += link.inertial.mass.value;
            mc += c * link.inertial.mass.value;
        }
        mc / m
    }

    #[test]
    fn com_matches_mass_weighted_link_frames() {
        let robot = hrp4();
        let model = &robot.model;
        let urdf = urdf_rs::read_file(model.source()).expect("shipped URDF parses");
        let mut data = RobotData::new(model);
        let mut rng = Rng::new(21);
        for _ in 0..5 {
            let q = random_configuration(model, &mut rng);
            forward_kinematics(model, &mut data, &q);
            let c = center_of_mass(model, &mut data);
            let reference = com_from_urdf(&robot, &data, &urdf);
            assert!((c - reference).norm() < 1e-12, "{c:?} vs {reference:?}");
        }
    }

    #[test]
    fn com_jacobian_matches_finite_differences() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let mut rng = Rng::new(22);
        let mut jac = Matrix3xX::zeros(model.nv());
        let h = 1e-6;
        for _ in 0..3 {
            let q = random_configuration(model, &mut rng);
            forward_kinematics(model, &mut data, &q);
            com_jacobian(model, &mut data, &mut jac);
            for k in 0..model.nv() {
                let mut dv = DVector::zeros(model.nv());
                dv[k] = 1.0;
                forward_kinematics(model, &mut data, &integrate(model, &q, &dv, h));
                let plus = center_of_mass(model, &mut data);
                forward_kinematics(model, &mut data, &integrate(model, &q, &dv, -h));
                let minus = center_of_mass(model, &mut data);
                let fd = (plus - minus) / (2.0 * h);
                let err = (jac.column(k) - fd).amax();
                assert!(err < 1e-6, "column {k}: error {err:e}");
            }
        }
    }
}
