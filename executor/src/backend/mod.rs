//! The robot a controller drives, as the controller sees it: one cycle's sensors in, one cycle's
//! joint targets out.
//!
//! Everything the controller knows about the robot arrives through [`Robot::read_sensors`]: joint
//! encoders, force/torque sensors and the IMU. Ground truth (the simulator's base pose, its contact
//! forces, its friction) never passes through this interface; a simulation backend offers it to
//! the logger separately, for comparison only.
//!
//! A cycle is `read_sensors` then `write_targets`. The backend owns time: the simulator advances
//! its physics by one control period when it receives the targets; the HRP-4 link blocks in
//! `read_sensors` until the robot's next sensors datagram.

use nalgebra::{UnitQuaternion, Vector3};

mod error;

pub use error::BackendError;

/// One force/torque sensor's reading, in the sensor's own frame (the robot description's
/// `frame` of the sensor, e.g. `rfsensor`): the wrench the environment applies to the robot
/// through the sensor, reduced at the sensor frame's origin.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceSensorReading {
    /// The sensor's name in the robot description, e.g. `RightFootForceSensor`.
    pub name: String,
    /// Force, sensor frame, N.
    pub force_sensor_n: Vector3<f64>,
    /// Moment about the sensor frame's origin, sensor frame, N·m.
    pub torque_sensor_nm: Vector3<f64>,
}

/// The IMU, mounted on the robot's root link (`body` on our HRP-4 model) with the link's axes.
#[derive(Clone, Debug, PartialEq)]
pub struct ImuReading {
    /// Orientation of the IMU frame in the world frame (gravity-aligned; on hardware its yaw
    /// drifts).
    pub orientation_world_imu: UnitQuaternion<f64>,
    /// Gyrometer: angular velocity of the IMU frame, expressed in the IMU frame, rad/s.
    pub angular_velocity_imu_radps: Vector3<f64>,
    /// Accelerometer: specific force `a − g` of the IMU frame's origin, IMU frame, m/s² (standing
    /// still it reads `+9.81` along the world's up axis).
    pub linear_acceleration_imu_mps2: Vector3<f64>,
}

/// Everything the robot measures at one control cycle.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    /// Cycle counter, from 0 at the first cycle, one per control period.
    pub cycle: u64,
    /// Time of the measurement since the start of the run, s.
    pub time_s: f64,
    /// Joint angles, rad, in the order of [`Robot::joint_names`].
    pub joint_positions_rad: Vec<f64>,
    /// Joint velocities, rad/s, same order; empty when the robot does not measure them (HRP-4
    /// often does not: differentiate the encoders).
    pub joint_velocities_radps: Vec<f64>,
    /// One reading per force sensor of the robot description, in its order.
    pub force_sensors: Vec<ForceSensorReading>,
    pub imu: ImuReading,
}

impl Sensors {
    /// Sensors with nothing measured yet (cycle 0, empty vectors, IMU at rest), to be filled in.
    pub fn empty() -> Self {
        Self {
            cycle: 0,
            time_s: 0.0,
            joint_positions_rad: Vec::new(),
            joint_velocities_radps: Vec::new(),
            force_sensors: Vec::new(),
            imu: ImuReading {
                orientation_world_imu: UnitQuaternion::identity(),
                angular_velocity_imu_radps: Vector3::zeros(),
                linear_acceleration_imu_mps2: Vector3::zeros(),
            },
        }
    }

    /// The reading of the force sensor named `name`, if the robot has it.
    pub fn force_sensor(&self, name: &str) -> Option<&ForceSensorReading> {
        self.force_sensors.iter().find(|s| s.name == name)
    }
}

/// The controller's output for one cycle: position targets of the position-controlled joints.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTargets {
    /// Joint angles, rad, in the order of [`Robot::joint_names`].
    pub positions_rad: Vec<f64>,
}

/// A robot the controller can drive: the rapier simulation or the real HRP-4 over UDP.
pub trait Robot {
    /// Names of the controlled joints (the robot model's actuated joints), in the order of
    /// [`Sensors::joint_positions_rad`] and [`JointTargets::positions_rad`].
    fn joint_names(&self) -> &[String];

    /// Period of one control cycle, s (5 ms on HRP-4).
    fn control_period_s(&self) -> f64;

    /// The sensors of the current cycle (blocks until they are available).
    fn read_sensors(&mut self) -> Result<&Sensors, BackendError>;

    /// The joint targets answering the current cycle's sensors; the robot moves towards them
    /// during the next control period.
    fn write_targets(&mut self, targets: &JointTargets) -> Result<(), BackendError>;
}
