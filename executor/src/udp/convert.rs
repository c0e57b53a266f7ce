//! Between the wire's [`SensorsMessage`] and the controller's [`Sensors`]: joint order, force-sensor
//! names, IMU orientation as roll-pitch-yaw (wire) or quaternion (controller).
//!
//! Roll-pitch-yaw: `R = Rz(yaw) · Ry(pitch) · Rx(roll)` (fixed axes x, then y, then z), the convention of
//! the robot's onboard IMU components and of our description files.

use nalgebra::{UnitQuaternion, Vector3};

use super::link_model::{JointMap, LinkForceSensor};
use super::message::{ForceSensorReading as WireForceSensor, SensorsMessage};
use crate::backend::{ForceSensorReading, ImuReading, Sensors};

/// `R = Rz(yaw) · Ry(pitch) · Rx(roll)` as a unit quaternion.
pub fn quaternion_from_rpy(rpy_rad: [f64; 3]) -> UnitQuaternion<f64> {
    // nalgebra applies roll about x, then pitch about y, then yaw about z (fixed axes): the same R.
    UnitQuaternion::from_euler_angles(rpy_rad[0], rpy_rad[1], rpy_rad[2])
}

/// The inverse of [`quaternion_from_rpy`], pitch in `[-π/2, π/2]`.
pub fn rpy_from_quaternion(q: &UnitQuaternion<f64>) -> [f64; 3] {
    let (roll, pitch, yaw) = q.euler_angles();
    [roll, pitch, yaw]
}

/// Why a well-formed sensors message does not fit the robot.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MismatchError {
    #[error("{got} encoders, the reference joint order has {expected}")]
    EncoderCount { expected: usize, got: usize },
    #[error("{got} encoder velocities, expected none or {expected}")]
    VelocityCount { expected: usize, got: usize },
    #[error("no force sensor `{wire_name}` (the robot description's `{name}`)")]
    MissingForceSensor { name: String, wire_name: String },
}

/// A wire sensors message (one robot's) into `out`, the controller's sensors, reusing its buffers.
/// `cycle` and `time_s` are the message's id and `id × control_period_s`.
pub fn sensors_from_wire(
    wire: &SensorsMessage,
    joints: &JointMap,
    force_sensors: &[LinkForceSensor],
    control_period_s: f64,
    out: &mut Sensors,
) -> Result<(), MismatchError> {
    check_shape(wire, joints, force_sensors)?;
    out.cycle = wire.id;
    out.time_s = wire.id as f64 * control_period_s;
    joints.gather(&wire.encoders, &mut out.joint_positions_rad);
    if wire.encoder_velocities.is_empty() {
        out.joint_velocities_radps.clear();
    } else {
        joints.gather(&wire.encoder_velocities, &mut out.joint_velocities_radps);
    }
    out.force_sensors.truncate(force_sensors.len());
    for (k, sensor) in force_sensors.iter().enumerate() {
        let Some(reading) = wire
            .force_sensors
            .iter()
            .find(|s| s.name == sensor.wire_name)
        else {
            continue; // unreachable: check_shape found it
        };
        let w = &reading.wrench;
        let converted = ForceSensorReading {
            name: String::new(),
            force_sensor_n: Vector3::new(w[0], w[1], w[2]),
            torque_sensor_nm: Vector3::new(w[3], w[4], w[5]),
        };
        match out.force_sensors.get_mut(k) {
            Some(slot) => {
                if slot.name != sensor.name {
                    slot.name.clone_from(&sensor.name);
                }
                slot.force_sensor_n = converted.force_sensor_n;
                slot.torque_sensor_nm = converted.torque_sensor_nm;
            }
            None => out.force_sensors.push(ForceSensorReading {
                name: sensor.name.clone(),
                ..converted
            }),
        }
    }
    out.imu = ImuReading {
        orientation_world_imu: quaternion_from_rpy(wire.orientation_rpy),
        angular_velocity_imu_radps: Vector3::from(wire.angular_velocity),
        linear_acceleration_imu_mps2: Vector3::from(wire.linear_acceleration),
    };
    Ok(())
}

/// Whether a wire message has the robot's encoders and force sensors.
pub fn check_shape(
    wire: &SensorsMessage,
    joints: &JointMap,
    force_sensors: &[LinkForceSensor],
) -> Result<(), MismatchError> {
    if wire.encoders.len() != joints.wire_len() {
        return Err(MismatchError::EncoderCount {
            expected: joints.wire_len(),
            got: wire.encoders.len(),
        });
    }
    let velocities = wire.encoder_velocities.len();
    if velocities != 0 && velocities != joints.wire_len() {
        return Err(MismatchError::VelocityCount {
            expected: joints.wire_len(),
            got: velocities,
        });
    }
    for sensor in force_sensors {
        if !wire
            .force_sensors
            .iter()
            .any(|s| s.name == sensor.wire_name)
        {
            return Err(MismatchError::MissingForceSensor {
                name: sensor.name.clone(),
                wire_name: sensor.wire_name.clone(),
            });
        }
    }
    Ok(())
}

/// The controller's sensors into a wire message (the robot side of the link), reusing `out`'s
/// buffers: encoders in the wire order of `joints` (the joints `sensors` lacks at their held value),
/// force sensors renamed by `force_sensor_wire_names` (description name → wire name; an unlisted
/// sensor keeps its name), the IMU orientation as roll-pitch-yaw.
pub fn wire_from_sensors(
    sensors: &Sensors,
    id: u64,
    joints: &JointMap,
    force_sensor_wire_names: &[LinkForceSensor],
    out: &mut SensorsMessage,
) {
    out.id = id;
    joints.scatter(&sensors.joint_positions_rad, &mut out.encoders);
    if sensors.joint_velocities_radps.len() == joints.controlled_len() {
        out.encoder_velocities.clear();
        out.encoder_velocities.resize(joints.wire_len(), 0.0);
        for (&k, &v) in joints
            .wire_index()
            .iter()
            .zip(&sensors.joint_velocities_radps)
        {
            out.encoder_velocities[k] = v;
        }
    } else {
        out.encoder_velocities.clear();
    }
    out.torques.clear();
    out.force_sensors.truncate(sensors.force_sensors.len());
    for (k, reading) in sensors.force_sensors.iter().enumerate() {
        let wire_name = force_sensor_wire_names
            .iter()
            .find(|s| s.name == reading.name)
            .map_or(reading.name.as_str(), |s| s.wire_name.as_str());
        let f = &reading.force_sensor_n;
        let t = &reading.torque_sensor_nm;
        let wrench = [f.x, f.y, f.z, t.x, t.y, t.z];
        match out.force_sensors.get_mut(k) {
            Some(slot) => {
                if slot.name != wire_name {
                    slot.name.clear();
                    slot.name.push_str(wire_name);
                }
                slot.wrench = wrench;
            }
            None => out.force_sensors.push(WireForceSensor {
                name: wire_name.to_owned(),
                wrench,
            }),
        }
    }
    out.orientation_rpy = rpy_from_quaternion(&sensors.imu.orientation_world_imu);
    out.angular_velocity = sensors.imu.angular_velocity_imu_radps.into();
    out.linear_acceleration = sensors.imu.linear_acceleration_imu_mps2.into();
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::udp::link_model::{LinkJoint, LinkModel};
    use nalgebra::{Rotation3, Unit};

    fn axis_angle(axis: Vector3<f64>, angle: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle)
    }

    #[test]
    fn rpy_is_rz_ry_rx_and_round_trips() {
        for rpy in [
            [0.3, -0.2, 1.1],
            [-1.0, 0.7, -2.9],
            [0.0, 0.0, 0.0],
            [3.0, 1.2, 0.1],
        ] {
            // An independent product of elementary rotations.
            let expected = axis_angle(Vector3::z(), rpy[2])
                * axis_angle(Vector3::y(), rpy[1])
                * axis_angle(Vector3::x(), rpy[0]);
            let q = quaternion_from_rpy(rpy);
            let difference = (q.to_rotation_matrix().matrix() - expected.matrix()).norm();
            assert!(difference < 1e-12, "{rpy:?}: {difference}");
            let back = rpy_from_quaternion(&q);
            let again = quaternion_from_rpy(back);
            assert!(q.angle_to(&again) < 1e-12, "{rpy:?} → {back:?}");
        }
        // A 90° yaw turns the IMU's x axis onto the world's y axis.
        let q = quaternion_from_rpy([0.0, 0.0, std::f64::consts::FRAC_PI_2]);
        assert!((q * Vector3::x() - Vector3::y()).norm() < 1e-12);
    }

    fn link() -> LinkModel {
        let joint = |name: &str| LinkJoint {
            name: name.into(),
            lower_rad: -3.0,
            upper_rad: 3.0,
            velocity_radps: 1.0,
        };
        LinkModel {
            joints: vec![joint("a"), joint("b")],
            reference_joint_order: vec!["b".into(), "gripper".into(), "a".into()],
            half_sitting_rad: [("gripper".to_owned(), 0.4)].into(),
            force_sensors: vec![
                LinkForceSensor {
                    name: "RightFootForceSensor".into(),
                    wire_name: "rfsensor".into(),
                },
                LinkForceSensor {
                    name: "LeftFootForceSensor".into(),
                    wire_name: "lfsensor".into(),
                },
            ],
        }
    }

    fn wire() -> SensorsMessage {
        SensorsMessage {
            id: 200,
            encoders: vec![0.2, 0.9, 0.1],
            force_sensors: vec![
                WireForceSensor {
                    name: "lfsensor".into(),
                    wrench: [1.0, 2.0, 3.0, 4.0, 5.0, 6.0],
                },
                WireForceSensor {
                    name: "rfsensor".into(),
                    wrench: [-1.0, -2.0, 190.0, -4.0, -5.0, -6.0],
                },
                WireForceSensor {
                    name: "rhsensor".into(),
                    wrench: [0.0; 6],
                },
            ],
            orientation_rpy: [0.01, -0.02, 0.5],
            angular_velocity: [0.1, 0.2, 0.3],
            linear_acceleration: [0.0, 0.0, 9.81],
            ..SensorsMessage::default()
        }
    }

    #[test]
    fn wire_to_sensors_maps_joints_sensors_by_frame_and_the_imu() {
        let link = link();
        let map = link.joint_map().expect("valid");
        let mut sensors = Sensors::empty();
        sensors_from_wire(&wire(), &map, &link.force_sensors, 0.005, &mut sensors).expect("fits");
        assert_eq!(sensors.cycle, 200);
        assert!((sensors.time_s - 1.0).abs() < 1e-12);
        assert_eq!(sensors.joint_positions_rad, vec![0.1, 0.2]);
        assert!(sensors.joint_velocities_radps.is_empty());
        let right = sensors
            .force_sensor("RightFootForceSensor")
            .expect("mapped");
        assert_eq!(right.force_sensor_n, Vector3::new(-1.0, -2.0, 190.0));
        assert_eq!(right.torque_sensor_nm, Vector3::new(-4.0, -5.0, -6.0));
        assert_eq!(sensors.force_sensors[1].name, "LeftFootForceSensor");
        assert_eq!(sensors.force_sensors.len(), 2, "rhsensor is not ours");
        assert_eq!(
            rpy_from_quaternion(&sensors.imu.orientation_world_imu).map(|a| (a * 1e9).round()),
            [0.01, -0.02, 0.5].map(|a: f64| (a * 1e9).round())
        );
        assert_eq!(sensors.imu.angular_velocity_imu_radps.z, 0.3);

        // And back, as the robot side writes it: the same wire message (ignored joint held).
        let mut back = SensorsMessage::default();
        wire_from_sensors(&sensors, 200, &map, &link.force_sensors, &mut back);
        assert_eq!(back.encoders, vec![0.2, 0.4, 0.1]);
        assert_eq!(back.force_sensors[0].name, "rfsensor");
        assert_eq!(back.force_sensors[0].wrench, wire().force_sensors[1].wrench);
        for (a, b) in back.orientation_rpy.iter().zip(wire().orientation_rpy) {
            assert!((a - b).abs() < 1e-12);
        }
    }

    #[test]
    fn mismatches_are_named() {
        let link = link();
        let map = link.joint_map().expect("valid");
        let mut sensors = Sensors::empty();
        let mut short = wire();
        short.encoders.pop();
        assert_eq!(
            sensors_from_wire(&short, &map, &link.force_sensors, 0.005, &mut sensors),
            Err(MismatchError::EncoderCount {
                expected: 3,
                got: 2
            })
        );
        let mut no_left = wire();
        no_left.force_sensors.remove(0);
        assert_eq!(
            sensors_from_wire(&no_left, &map, &link.force_sensors, 0.005, &mut sensors)
                .map_err(|e| e.to_string()),
            Err(
                "no force sensor `lfsensor` (the robot description's `LeftFootForceSensor`)".into()
            )
        );
    }
}
