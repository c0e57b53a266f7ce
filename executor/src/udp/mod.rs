//! The HRP-4 link (mc_udp): typed messages, a byte codec, the controller's handshake, and on sockets the
//! controller's end ([`UdpRobot`], a [`crate::backend::Robot`]) and the robot's end ([`RobotServer`],
//! any `Robot` behind the protocol).
//!
//! The codec and the handshake are pure code, no sockets: bytes in, bytes out, so every datagram and
//! every step of the handshake can be tested without a network. The robot streams sensors datagrams
//! (port 4444 on HRP-4) and takes control datagrams (port 4445); one message per datagram, no header,
//! no checksum. Written from the project's description of the protocol (its layout, handshake and
//! worked sizes), not from mc_udp's code.

mod address;
mod codec;
mod convert;
mod error;
mod handshake;
mod limiter;
mod link_model;
mod message;
mod robot;
mod server;
mod stats;
pub mod test_robot;
mod watchdog;

#[cfg(test)]
mod loopback_tests;

pub use address::{AddressError, RobotAddress, HRP4_CONTROL_PORT, HRP4_SENSORS_PORT};
pub use codec::{
    decode_control, decode_control_into, decode_sensors, decode_sensors_into, encode_control,
    encode_sensors, MIN_CONTROL_DATAGRAM_BYTES, MIN_SENSORS_DATAGRAM_BYTES,
};
pub use convert::{empty_sensors, quaternion_from_rpy, rpy_from_quaternion, MismatchError};
pub use error::{DecodeError, EncodeError, Field, FieldPath, Part};
pub use handshake::{
    classify, ControllerLink, Event, IdContinuity, Incoming, LinkError, LinkState, HELLO, INIT,
    ROBOT_FIRST_DATAGRAM_LIMIT_BYTES,
};
pub use limiter::{ClampCounts, TargetLimiter};
pub use link_model::{JointMap, LinkForceSensor, LinkJoint, LinkModel, LinkModelError};
pub use message::{
    ControlDatagram, ControlMessage, Datagram, ForceSensorReading, RobotMessage, SensorsDatagram,
    SensorsMessage,
};
pub use robot::{UdpError, UdpRobot, UdpRobotOptions};
pub use server::{Garbage, RobotServer, ServerError, ServerFaults, ServerOptions, ServerStats};
pub use stats::{DropReason, DropRecord, LinkStats};
pub use watchdog::Watchdog;
