//! The typed messages of mc_udp: sensors (robot → controller), control (controller → robot), datagrams.
//!
//! Units are those the robot's onboard components use: joint angles in rad, joint velocities in rad/s,
//! torques in N·m, forces in N, moments in N·m, angles in rad, positions in m, angular velocities in
//! rad/s, linear accelerations in m/s². The wire carries no units; these types document them.

/// One robot's entry in a datagram: its name, then its message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RobotMessage<M> {
    pub robot_name: String,
    pub message: M,
}

/// A whole datagram: `u64 nRobots`, then per robot `string name` and the message.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Datagram<M> {
    pub robots: Vec<RobotMessage<M>>,
}

/// What the robot sends every 5 ms cycle.
pub type SensorsDatagram = Datagram<SensorsMessage>;
/// What the controller answers each sensors datagram with.
pub type ControlDatagram = Datagram<ControlMessage>;

impl<M> Datagram<M> {
    /// A datagram with a single robot.
    pub fn single(robot_name: impl Into<String>, message: M) -> Self {
        Self {
            robots: vec![RobotMessage {
                robot_name: robot_name.into(),
                message,
            }],
        }
    }

    /// The message of the robot named `robot_name`, if the datagram has one.
    pub fn robot(&self, robot_name: &str) -> Option<&M> {
        self.robots
            .iter()
            .find(|r| r.robot_name == robot_name)
            .map(|r| &r.message)
    }
}

/// A force/torque sensor's reading, in the sensor's frame.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ForceSensorReading {
    /// `rfsensor`, `lfsensor`, `rhsensor`, `lhsensor` on HRP-4.
    pub name: String,
    /// `[Fx, Fy, Fz, Tx, Ty, Tz]`: force first (N), then moment (N·m).
    pub wrench: [f64; 6],
}

/// The robot's sensors at one cycle, in wire order.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SensorsMessage {
    /// Cycle id; the robot resets it to 0 on init and counts up by one per cycle.
    pub id: u64,
    /// Joint angles (rad), in the robot's reference joint order.
    pub encoders: Vec<f64>,
    /// Joint velocities (rad/s); often empty.
    pub encoder_velocities: Vec<f64>,
    /// Joint torques (N·m); often empty (HRP-4 has no usable torque sensing).
    pub torques: Vec<f64>,
    pub force_sensors: Vec<ForceSensorReading>,
    /// IMU roll, pitch, yaw (rad).
    pub orientation_rpy: [f64; 3],
    /// Gyrometer (rad/s).
    pub angular_velocity: [f64; 3],
    /// Accelerometer (m/s²).
    pub linear_acceleration: [f64; 3],
    /// Position (m).
    pub position: [f64; 3],
    /// Floating-base position (m).
    pub floating_base_position: [f64; 3],
    /// Floating-base roll, pitch, yaw (rad).
    pub floating_base_rpy: [f64; 3],
    /// Floating-base velocity, angular first: `[ωx, ωy, ωz, vx, vy, vz]` (rad/s, m/s).
    pub floating_base_velocity: [f64; 6],
    /// Floating-base acceleration, angular first: `[αx, αy, αz, ax, ay, az]` (rad/s², m/s²).
    pub floating_base_acceleration: [f64; 6],
}

/// The controller's joint targets for one cycle.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ControlMessage {
    /// The id of the sensors message this answers (echoed).
    pub id: u64,
    /// Desired joint angles (rad), in the robot's reference joint order.
    pub joint_positions: Vec<f64>,
    /// Desired joint velocities (rad/s); usually empty.
    pub joint_velocities: Vec<f64>,
}
