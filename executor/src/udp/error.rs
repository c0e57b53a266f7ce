//! Errors of the mc_udp codec: every way a datagram can be wrong, naming the field and the bytes.
//!
//! Non-finite numbers: NaN and ±∞ are rejected everywhere, on decode and on encode. The protocol has no
//! "missing value" convention (absent data is an empty vector), and a NaN joint target sent to the robot
//! is never what a controller means.

use std::fmt;

/// A field of a datagram, in wire order.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    RobotCount,
    RobotName,
    Id,
    Encoders,
    EncoderVelocities,
    Torques,
    ForceSensorCount,
    /// The name of force sensor `sensor_index`.
    ForceSensorName {
        sensor_index: usize,
    },
    /// The wrench of force sensor `sensor_index`.
    ForceSensorWrench {
        sensor_index: usize,
    },
    OrientationRpy,
    AngularVelocity,
    LinearAcceleration,
    Position,
    FloatingBasePosition,
    FloatingBaseRpy,
    FloatingBaseVelocity,
    FloatingBaseAcceleration,
    JointPositions,
    JointVelocities,
}

/// Which part of a field: the `u64` length prefix of a vector, string or list, its body, or one value.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part {
    /// The field as a whole (a fixed-size field, or the body of a vector or string).
    Whole,
    /// The `u64` length or count that precedes a vector, a string or a list.
    Length,
    /// One number of a vector or an array.
    Value(usize),
}

/// Where in a datagram: which robot (none for `nRobots`), which field, which part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FieldPath {
    pub robot_index: Option<usize>,
    pub field: Field,
    pub part: Part,
}

impl fmt::Display for Field {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Field::RobotCount => f.write_str("nRobots"),
            Field::RobotName => f.write_str("name"),
            Field::Id => f.write_str("id"),
            Field::Encoders => f.write_str("encoders"),
            Field::EncoderVelocities => f.write_str("encoder_velocities"),
            Field::Torques => f.write_str("torques"),
            Field::ForceSensorCount => f.write_str("nForceSensors"),
            Field::ForceSensorName { sensor_index } => {
                write!(f, "force_sensors[{sensor_index}].name")
            }
            Field::ForceSensorWrench { sensor_index } => {
                write!(f, "force_sensors[{sensor_index}].wrench")
            }
            Field::OrientationRpy => f.write_str("orientation_rpy"),
            Field::AngularVelocity => f.write_str("angular_velocity"),
            Field::LinearAcceleration => f.write_str("linear_acceleration"),
            Field::Position => f.write_str("position"),
            Field::FloatingBasePosition => f.write_str("floating_base_position"),
            Field::FloatingBaseRpy => f.write_str("floating_base_rpy"),
            Field::FloatingBaseVelocity => f.write_str("floating_base_velocity"),
            Field::FloatingBaseAcceleration => f.write_str("floating_base_acceleration"),
            Field::JointPositions => f.write_str("joint_positions"),
            Field::JointVelocities => f.write_str("joint_velocities"),
        }
    }
}

impl fmt::Display for FieldPath {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if let Some(robot_index) = self.robot_index {
            write!(f, "robots[{robot_index}].")?;
        }
        match self.part {
            Part::Whole => write!(f, "{}", self.field),
            Part::Length => write!(f, "{} (length)", self.field),
            Part::Value(index) => write!(f, "{}[{index}]", self.field),
        }
    }
}

/// A datagram that is not a valid mc_udp message.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// The datagram ends inside a fixed-size field.
    #[error(
        "truncated datagram: {field} needs {needed_bytes} bytes at offset {offset_bytes}, \
         {available_bytes} available"
    )]
    Truncated {
        field: FieldPath,
        offset_bytes: usize,
        needed_bytes: usize,
        available_bytes: usize,
    },
    /// A length or count whose elements cannot fit in what remains of the datagram. Checked before
    /// anything is allocated for them.
    #[error(
        "{field}: {count} elements need at least {needed_bytes} bytes at offset {offset_bytes}, \
         only {available_bytes} remain"
    )]
    CountTooLarge {
        field: FieldPath,
        count: u64,
        /// At least this many bytes (saturated at `u128::MAX`, never wraps).
        needed_bytes: u128,
        offset_bytes: usize,
        available_bytes: usize,
    },
    /// Bytes left after the last robot's message.
    #[error(
        "{trailing_bytes} trailing bytes after the last robot (datagram of {length_bytes} bytes)"
    )]
    TrailingBytes {
        trailing_bytes: usize,
        length_bytes: usize,
    },
    /// A name that is not UTF-8.
    #[error(
        "{field} at offset {offset_bytes} is not valid UTF-8 (valid up to byte {valid_up_to})"
    )]
    InvalidUtf8 {
        field: FieldPath,
        offset_bytes: usize,
        valid_up_to: usize,
    },
    /// NaN or ±∞ (see the module documentation: rejected, never passed on).
    #[error("{field} at offset {offset_bytes} is {value}: numbers must be finite")]
    NonFinite {
        field: FieldPath,
        offset_bytes: usize,
        value: f64,
    },
    /// A datagram of 4 or 8 bytes is a hello or an init by the protocol, never a control message.
    #[error(
        "a datagram of {length_bytes} bytes is a handshake (hello: 4, init: 8), not a control message"
    )]
    HandshakeLength { length_bytes: usize },
}

/// A message that must not be sent.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum EncodeError {
    /// NaN or ±∞ in a message (see the module documentation).
    #[error("{field} is {value}: numbers must be finite")]
    NonFinite { field: FieldPath, value: f64 },
    /// A control datagram without robots is 8 bytes long, which the robot takes for an init.
    #[error("a control datagram without robots would be 8 bytes long: the robot would take it for an init")]
    NoRobots,
}
