//! Forward kinematics: the world pose of every body and frame (Featherstone 2008, ch. 4: parents first).

use nalgebra::{DVector, Isometry3, Translation3, Unit, UnitQuaternion};

use super::configuration::base_pose;
use super::data::RobotData;
use super::model::{Joint, JointType, RobotModel};
use super::spatial::rotation;

/// Pose of a joint's child frame relative to its zero position (Featherstone's `X_J`), for coordinates `q`.
#[inline]
pub fn joint_transform(model: &RobotModel, joint: &Joint, q: &DVector<f64>) -> Isometry3<f64> {
    match joint.joint_type {
        JointType::Floating => base_pose(model, q),
        JointType::Fixed => Isometry3::identity(),
        JointType::Revolute | JointType::Continuous => {
            let angle = joint.scale * q[joint.idx_q] + joint.offset;
            Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_axis_angle(&Unit::new_unchecked(joint.axis), angle),
            )
        }
        JointType::Prismatic => {
            let d = joint.scale * q[joint.idx_q] + joint.offset;
            Isometry3::from_parts(
                Translation3::from(joint.axis * d),
                UnitQuaternion::identity(),
            )
        }
    }
}

/// Computes `data.pose_parent_body`, `data.pose_world_body` (and their rotation matrices) and
/// `data.pose_world_frame` for configuration `q`. Does not allocate.
///
/// # Panics
/// If `q.len() != model.nq()`.
pub fn forward_kinematics(model: &RobotModel, data: &mut RobotData, q: &DVector<f64>) {
    assert_eq!(q.len(), model.nq(), "q has the wrong length");
    for (i, body) in model.bodies().iter().enumerate() {
        let pose_parent_body = body.pose_parent_joint * joint_transform(model, &body.joint, q);
        let pose_world_body = match body.parent {
            Some(p) => data.pose_world_body[p] * pose_parent_body,
            None => pose_parent_body,
        };
        data.rot_parent_body[i] = rotation(&pose_parent_body);
        data.rot_world_body[i] = rotation(&pose_world_body);
        data.pose_parent_body[i] = pose_parent_body;
        data.pose_world_body[i] = pose_world_body;
    }
    update_frame_placements(model, data);
}

/// Recomputes `data.pose_world_frame` from the body poses already in `data`.
pub fn update_frame_placements(model: &RobotModel, data: &mut RobotData) {
    for (k, frame) in model.frames().iter().enumerate() {
        data.pose_world_frame[k] = data.pose_world_body[frame.body] * frame.pose_body_frame;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::configuration::{neutral, q_index};
    use crate::robot::test_util::hrp4;
    use nalgebra::Vector3;

    #[test]
    fn zero_posture_places_soles_and_sensors_as_designed() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        forward_kinematics(model, &mut data, &neutral(model));
        let pos = |name: &str| {
            let id = model.frame_id(name).expect(name);
            data.pose_world_frame(id).translation.vector
        };
        // Pelvis frame 0.87 m above the soles: hip joints 0.07 below it, leg 0.80.
        assert!((pos("r_sole") - Vector3::new(0.0, -0.09, -0.87)).norm() < 1e-12);
        assert!((pos("l_sole") - Vector3::new(0.0, 0.09, -0.87)).norm() < 1e-12);
        assert!((pos("rfsensor").z - pos("r_sole").z - 0.093).abs() < 1e-12);
        let wrist = pos("R_WRIST_R_LINK");
        assert!((wrist.z - pos("rhsensor").z - 0.044).abs() < 1e-12);
    }

    #[test]
    fn knee_rotation_moves_the_ankle_backwards() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let mut q = neutral(model);
        let k = q_index(model, "R_KNEE_P").expect("knee");
        q[k] = std::f64::consts::FRAC_PI_2;
        forward_kinematics(model, &mut data, &q);
        let knee = data.pose_world_body[model.body_index("R_KNEE_P_LINK").expect("knee")];
        let ankle = data.pose_world_body[model.body_index("R_ANKLE_P_LINK").expect("ankle")];
        let d = ankle.translation.vector - knee.translation.vector;
        // Positive knee pitch about +y folds the shank backwards (−x), horizontal at 90°.
        assert!(d.x < -0.3 && d.z.abs() < 1e-12, "{d:?}");
    }
}
