//! The floating-base state estimator: base pose from the IMU tilt and the leg kinematics anchored
//! on the fixed contacts' planned poses, its velocity by differentiation, and every contact's
//! wrench from its force sensor expressed at the patch, in the patch frame.

use nalgebra::{DVector, Isometry3, Rotation3, Translation3, UnitQuaternion, Vector3};

use planner::robot::configuration::set_base_pose;
use planner::robot::{center_of_mass, forward_kinematics, FrameId, RobotData, RobotModel};

use crate::backend::{ForceSensorReading, Sensors};

/// A fixed contact the base is anchored on: the robot's patch frame and where the plan puts it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Anchor {
    pub patch_frame: FrameId,
    pub pose_world_patch: Isometry3<f64>,
}

/// The estimated floating base.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseEstimate {
    pub pose_world_base: Isometry3<f64>,
    /// Velocity of the base origin, world frame, m/s (finite difference of the pose).
    pub linear_velocity_world_mps: Vector3<f64>,
    /// Angular velocity of the base, world frame, rad/s (the gyrometer, rotated).
    pub angular_velocity_world_radps: Vector3<f64>,
    /// Largest distance of an anchor's patch from its planned pose after the fit, m.
    pub anchor_residual_m: f64,
    /// Angle between the base's z axis and the world's up axis, rad (IMU).
    pub tilt_rad: f64,
    /// `‖accelerometer‖ − ‖g‖`-style deviation: `‖a_specific − (−g)‖`, m/s² (0 at rest).
    pub acceleration_deviation_mps2: f64,
    /// Number of anchors used (0: dead reckoning on the last position).
    pub anchors: usize,
}

/// A wrench measured at a contact patch, in the patch frame, about the patch centre: what the
/// environment applies to the robot.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PatchWrench {
    pub force_local_n: Vector3<f64>,
    pub torque_local_nm: Vector3<f64>,
}

/// The sensor-frame reading `(f_S, τ_S)` (about the sensor origin) moved to the patch frame P
/// of the same body: `f_P = R_PS f_S`, `τ_P = R_PS τ_S + p_PS × f_P` (the moment about the patch
/// centre; `p_PS` the sensor origin in the patch frame).
pub fn sensor_to_patch(
    pose_patch_sensor: &Isometry3<f64>,
    reading: &ForceSensorReading,
) -> PatchWrench {
    let r = pose_patch_sensor.rotation;
    let force_local_n = r * reading.force_sensor_n;
    let torque_local_nm =
        r * reading.torque_sensor_nm + pose_patch_sensor.translation.vector.cross(&force_local_n);
    PatchWrench {
        force_local_n,
        torque_local_nm,
    }
}

/// The estimator's workspace.
#[derive(Debug)]
pub struct StateEstimator {
    /// `q_index[j]`: index in `q` of the robot's j-th joint (the backend's order).
    q_index: Vec<usize>,
    data: RobotData,
    q: DVector<f64>,
    previous: Option<(f64, Isometry3<f64>)>,
    base: BaseEstimate,
    gravity_world_mps2: Vector3<f64>,
}

impl StateEstimator {
    /// `q_index[j]` is the index in the model's `q` of the backend's j-th joint.
    pub fn new(model: &RobotModel, q_index: Vec<usize>, gravity_world_mps2: Vector3<f64>) -> Self {
        let q = planner::robot::neutral(model);
        Self {
            q_index,
            data: RobotData::new(model),
            q,
            previous: None,
            base: BaseEstimate {
                pose_world_base: Isometry3::identity(),
                linear_velocity_world_mps: Vector3::zeros(),
                angular_velocity_world_radps: Vector3::zeros(),
                anchor_residual_m: 0.0,
                tilt_rad: 0.0,
                acceleration_deviation_mps2: 0.0,
                anchors: 0,
            },
            gravity_world_mps2,
        }
    }

    /// The estimated configuration `q` (base and joints).
    pub fn q(&self) -> &DVector<f64> {
        &self.q
    }

    /// Kinematics at the estimated configuration (FK, frames and CoM up to date).
    pub fn data(&self) -> &RobotData {
        &self.data
    }

    pub fn data_mut(&mut self) -> &mut RobotData {
        &mut self.data
    }

    /// The estimated configuration and its kinematics, the latter mutable (the tasks' CoM
    /// Jacobian refreshes its subtree masses).
    pub fn kinematics_mut(&mut self) -> (&DVector<f64>, &mut RobotData) {
        (&self.q, &mut self.data)
    }

    pub fn base(&self) -> &BaseEstimate {
        &self.base
    }

    /// The estimated CoM, world frame, m.
    pub fn com_world_m(&self) -> Vector3<f64> {
        self.data.com_world
    }

    /// One cycle: encoders into `q`, the base pose that best fits the `anchors` given the IMU
    /// tilt, forward kinematics and the CoM at the estimate. Does not allocate.
    ///
    /// Fit: the IMU gives the orientation `R_imu = Rz(ψ_imu) T` (T its roll and pitch, which it
    /// measures against gravity; its yaw drifts on hardware). Each anchor `c` proposes a base
    /// orientation `R_wc R_bcᵀ`; the yaw ψ is the circular mean of their yaws about T, and
    /// `R = Rz(ψ) T`. Given `R`, the position minimising `Σ ‖p + R p_bc − p_c‖²` is the mean of
    /// `p_c − R p_bc`. Without anchors the IMU orientation is used and the position is kept.
    pub fn update(&mut self, model: &RobotModel, sensors: &Sensors, anchors: &[Anchor]) {
        for (j, &k) in self.q_index.iter().enumerate() {
            if let Some(&angle) = sensors.joint_positions_rad.get(j) {
                if angle.is_finite() {
                    self.q[k] = angle;
                }
            }
        }
        let imu = sensors.imu.orientation_world_imu;
        let (roll, pitch, yaw_imu) = imu.euler_angles();
        let tilt = UnitQuaternion::from_euler_angles(roll, pitch, 0.0);
        let previous_position = self
            .previous
            .map(|(_, p)| p.translation.vector)
            .unwrap_or_default();
        // Kinematics with the base at the identity: pose_base_patch for every anchor.
        set_base_pose(model, &mut self.q, &Isometry3::identity());
        forward_kinematics(model, &mut self.data, &self.q);
        let (mut s, mut c) = (0.0, 0.0);
        for a in anchors {
            let base_patch = self.data.pose_world_frame[a.patch_frame.0];
            let candidate = a.pose_world_patch.rotation * base_patch.rotation.inverse();
            let m: Rotation3<f64> = (candidate * tilt.inverse()).to_rotation_matrix();
            let psi = m[(1, 0)].atan2(m[(0, 0)]);
            s += psi.sin();
            c += psi.cos();
        }
        let yaw = if anchors.is_empty() {
            yaw_imu
        } else {
            s.atan2(c)
        };
        let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * tilt;
        let position = if anchors.is_empty() {
            previous_position
        } else {
            let mut sum = Vector3::zeros();
            for a in anchors {
                let p_bc = self.data.pose_world_frame[a.patch_frame.0]
                    .translation
                    .vector;
                sum += a.pose_world_patch.translation.vector - rotation * p_bc;
            }
            sum / anchors.len() as f64
        };
        let mut residual: f64 = 0.0;
        for a in anchors {
            let p_bc = self.data.pose_world_frame[a.patch_frame.0]
                .translation
                .vector;
            residual = residual
                .max((position + rotation * p_bc - a.pose_world_patch.translation.vector).norm());
        }
        let pose = Isometry3::from_parts(Translation3::from(position), rotation);
        set_base_pose(model, &mut self.q, &pose);
        forward_kinematics(model, &mut self.data, &self.q);
        center_of_mass(model, &mut self.data);

        let linear_velocity = match self.previous {
            Some((t, p)) if sensors.time_s > t => {
                (position - p.translation.vector) / (sensors.time_s - t)
            }
            _ => Vector3::zeros(),
        };
        self.previous = Some((sensors.time_s, pose));
        let up = -self.gravity_world_mps2.normalize();
        let z_base: Vector3<f64> = rotation * Vector3::z();
        let specific_world = imu * sensors.imu.linear_acceleration_imu_mps2;
        self.base = BaseEstimate {
            pose_world_base: pose,
            linear_velocity_world_mps: linear_velocity,
            angular_velocity_world_radps: imu * sensors.imu.angular_velocity_imu_radps,
            anchor_residual_m: residual,
            tilt_rad: z_base.dot(&up).clamp(-1.0, 1.0).acos(),
            acceleration_deviation_mps2: (specific_world + self.gravity_world_mps2).norm(),
            anchors: anchors.len(),
        };
    }

    /// The wrench of a contact measured by the sensor in frame `sensor_frame` (same body as
    /// `patch_frame`), at the patch, from the last [`Self::update`]'s kinematics.
    pub fn patch_wrench(
        &self,
        patch_frame: FrameId,
        sensor_frame: FrameId,
        reading: &ForceSensorReading,
    ) -> PatchWrench {
        let patch = &self.data.pose_world_frame[patch_frame.0];
        let sensor = &self.data.pose_world_frame[sensor_frame.0];
        sensor_to_patch(&(patch.inverse() * sensor), reading)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::backend::ImuReading;
    use crate::control::test_support::hrp4;

    #[test]
    fn sensor_wrench_moves_to_the_patch_like_a_rigid_lever() {
        // Sensor 0.1 m above the patch, rotated 90° about z; a pure 10 N push along the sensor's
        // x and no torque at the sensor: at the patch, force along the patch's y, and a moment
        // r × f with r = (0, 0, 0.1).
        let pose = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 0.1),
            UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::FRAC_PI_2),
        );
        let reading = ForceSensorReading {
            name: "s".into(),
            force_sensor_n: Vector3::new(10.0, 0.0, 0.0),
            torque_sensor_nm: Vector3::new(0.0, 0.0, 0.5),
        };
        let w = sensor_to_patch(&pose, &reading);
        assert!((w.force_local_n - Vector3::new(0.0, 10.0, 0.0)).norm() < 1e-12);
        assert!((w.torque_local_nm - Vector3::new(-1.0, 0.0, 0.5)).norm() < 1e-12);
    }

    #[test]
    fn the_base_is_found_from_the_feet_and_the_imu_tilt() {
        let robot = hrp4();
        let model = &robot.model;
        let mut q_true = robot.description.half_sitting(model);
        // Move a few joints and put the base somewhere, tilted and yawed.
        for (name, v) in [("R_KNEE_P", 0.9), ("L_HIP_Y", 0.1), ("CHEST_Y", 0.2)] {
            q_true[planner::robot::configuration::q_index(model, name).unwrap()] = v;
        }
        let base_true = Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.75),
            UnitQuaternion::from_euler_angles(0.05, -0.08, 0.7),
        );
        set_base_pose(model, &mut q_true, &base_true);
        let mut data = RobotData::new(model);
        forward_kinematics(model, &mut data, &q_true);
        let frames = ["RightFoot", "LeftFoot"].map(|n| model.frame_id(n).unwrap());
        let anchors: Vec<Anchor> = frames
            .iter()
            .map(|&f| Anchor {
                patch_frame: f,
                pose_world_patch: data.pose_world_frame[f.0],
            })
            .collect();
        let q_index: Vec<usize> = model.actuated_joints().map(|j| j.idx_q).collect();
        let sensors = Sensors {
            cycle: 0,
            time_s: 0.0,
            joint_positions_rad: q_index.iter().map(|&k| q_true[k]).collect(),
            joint_velocities_radps: vec![],
            force_sensors: vec![],
            imu: ImuReading {
                // The IMU's yaw is off by 0.3 rad (drift): only its tilt may be used.
                orientation_world_imu: UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3)
                    * base_true.rotation,
                angular_velocity_imu_radps: Vector3::zeros(),
                linear_acceleration_imu_mps2: base_true.rotation.inverse()
                    * Vector3::new(0.0, 0.0, 9.80665),
            },
        };
        let mut est = StateEstimator::new(model, q_index, Vector3::new(0.0, 0.0, -9.80665));
        est.update(model, &sensors, &anchors);
        let b = est.base();
        let d = b.pose_world_base.inverse() * base_true;
        assert!(d.translation.vector.norm() < 1e-9, "{d}");
        assert!(d.rotation.angle() < 1e-9);
        assert!(b.anchor_residual_m < 1e-9);
        assert!(b.acceleration_deviation_mps2 < 1e-9);
        // The CoM at the estimate is the true one.
        let com_true = center_of_mass(model, &mut data);
        assert!((est.com_world_m() - com_true).norm() < 1e-9);
        // A foot 5 cm off its planned pose shows as a residual of half of it (the fit splits it).
        let mut moved = anchors.clone();
        moved[1].pose_world_patch.translation.vector.x += 0.05;
        est.update(model, &sensors, &moved);
        assert!(
            (est.base().anchor_residual_m - 0.025).abs() < 1e-6,
            "{}",
            est.base().anchor_residual_m
        );
    }
}
