//! The HRP-4 link's wire protocol (mc_udp): typed messages, a byte codec and the controller's handshake.
//!
//! Pure code, no sockets: bytes in, bytes out, so every datagram and every step of the handshake can be
//! tested without a network. The robot streams sensors datagrams (port 4444 on HRP-4) and takes control
//! datagrams (port 4445); one message per datagram, no header, no checksum. Written from the project's
//! description of the protocol (its layout, handshake and worked sizes), not from mc_udp's code.

mod codec;
mod error;
mod handshake;
mod message;

pub use codec::{
    decode_control, decode_control_into, decode_sensors, decode_sensors_into, encode_control,
    encode_sensors, MIN_CONTROL_DATAGRAM_BYTES, MIN_SENSORS_DATAGRAM_BYTES,
};
pub use error::{DecodeError, EncodeError, Field, FieldPath, Part};
pub use handshake::{
    classify, ControllerLink, Event, IdContinuity, Incoming, LinkError, LinkState, HELLO, INIT,
    ROBOT_FIRST_DATAGRAM_LIMIT_BYTES,
};
pub use message::{
    ControlDatagram, ControlMessage, Datagram, ForceSensorReading, RobotMessage, SensorsDatagram,
    SensorsMessage,
};
