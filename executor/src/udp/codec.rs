//! The mc_udp byte codec: little-endian, `u64` ids, counts and lengths, `f64` numbers; a vector is
//! `u64 n` then n values, a string `u64 n` then n bytes.
//!
//! Encoding writes into a caller's `Vec<u8>`, cleared first: once it has grown to the largest datagram,
//! encoding allocates nothing. Decoding reads a `&[u8]` and never panics: every malformed input is a
//! [`DecodeError`]. A count read from the wire is checked against the bytes that remain before anything
//! is allocated for it, so a hostile count cannot make the decoder allocate more than the datagram's size.
//! The `*_into` decoders reuse the vectors and strings of a previous datagram.

use super::error::{DecodeError, EncodeError, Field, FieldPath, Part};
use super::message::{
    ControlDatagram, ControlMessage, ForceSensorReading, RobotMessage, SensorsDatagram,
    SensorsMessage,
};

const U64_BYTES: usize = 8;
const F64_BYTES: usize = 8;
/// The 30 `f64` of IMU and floating-base data that close a sensors message.
const SENSORS_TAIL_BYTES: usize = 30 * F64_BYTES;
/// Smallest force-sensor entry: empty name (its length) and the 6 wrench values.
const MIN_FORCE_SENSOR_BYTES: usize = U64_BYTES + 6 * F64_BYTES;
/// Smallest robot entry of a sensors datagram: name length, id, three vector lengths, sensor count, tail.
const MIN_SENSORS_ROBOT_BYTES: usize = 6 * U64_BYTES + SENSORS_TAIL_BYTES;
/// Smallest robot entry of a control datagram: name length, id, two vector lengths.
const MIN_CONTROL_ROBOT_BYTES: usize = 4 * U64_BYTES;

/// The shortest sensors datagram with one robot (empty name and vectors, no force sensor): 296 bytes.
pub const MIN_SENSORS_DATAGRAM_BYTES: usize = U64_BYTES + MIN_SENSORS_ROBOT_BYTES;
/// The shortest control datagram [`encode_control`] produces (one robot, empty name and vectors): 40
/// bytes, longer than a hello (4) or an init (8), so a control message can never be taken for either.
/// The only shorter well-formed control datagram is the one without robots (8 bytes, an init's length),
/// which [`encode_control`] refuses ([`EncodeError::NoRobots`]).
pub const MIN_CONTROL_DATAGRAM_BYTES: usize = U64_BYTES + MIN_CONTROL_ROBOT_BYTES;

// ---------------------------------------------------------------------------------------------------
// Encoding

struct Writer<'a> {
    out: &'a mut Vec<u8>,
    robot_index: Option<usize>,
}

impl Writer<'_> {
    fn path(&self, field: Field, part: Part) -> FieldPath {
        FieldPath {
            robot_index: self.robot_index,
            field,
            part,
        }
    }

    fn u64(&mut self, value: u64) {
        self.out.extend_from_slice(&value.to_le_bytes());
    }

    fn len(&mut self, len: usize) {
        // usize is at most 64 bits on every supported target.
        self.u64(len as u64);
    }

    fn string(&mut self, value: &str) {
        self.len(value.len());
        self.out.extend_from_slice(value.as_bytes());
    }

    fn values(&mut self, field: Field, values: &[f64]) -> Result<(), EncodeError> {
        for (index, &value) in values.iter().enumerate() {
            if !value.is_finite() {
                return Err(EncodeError::NonFinite {
                    field: self.path(field, Part::Value(index)),
                    value,
                });
            }
            self.out.extend_from_slice(&value.to_le_bytes());
        }
        Ok(())
    }

    fn vector(&mut self, field: Field, values: &[f64]) -> Result<(), EncodeError> {
        self.len(values.len());
        self.values(field, values)
    }
}

fn encode_sensors_message(w: &mut Writer<'_>, m: &SensorsMessage) -> Result<(), EncodeError> {
    w.u64(m.id);
    w.vector(Field::Encoders, &m.encoders)?;
    w.vector(Field::EncoderVelocities, &m.encoder_velocities)?;
    w.vector(Field::Torques, &m.torques)?;
    w.len(m.force_sensors.len());
    for (sensor_index, sensor) in m.force_sensors.iter().enumerate() {
        w.string(&sensor.name);
        w.values(Field::ForceSensorWrench { sensor_index }, &sensor.wrench)?;
    }
    w.values(Field::OrientationRpy, &m.orientation_rpy)?;
    w.values(Field::AngularVelocity, &m.angular_velocity)?;
    w.values(Field::LinearAcceleration, &m.linear_acceleration)?;
    w.values(Field::Position, &m.position)?;
    w.values(Field::FloatingBasePosition, &m.floating_base_position)?;
    w.values(Field::FloatingBaseRpy, &m.floating_base_rpy)?;
    w.values(Field::FloatingBaseVelocity, &m.floating_base_velocity)?;
    w.values(
        Field::FloatingBaseAcceleration,
        &m.floating_base_acceleration,
    )
}

fn encode_control_message(w: &mut Writer<'_>, m: &ControlMessage) -> Result<(), EncodeError> {
    w.u64(m.id);
    w.vector(Field::JointPositions, &m.joint_positions)?;
    w.vector(Field::JointVelocities, &m.joint_velocities)
}

fn encode_datagram<M>(
    robots: &[RobotMessage<M>],
    out: &mut Vec<u8>,
    encode_message: fn(&mut Writer<'_>, &M) -> Result<(), EncodeError>,
) -> Result<(), EncodeError> {
    out.clear();
    let mut w = Writer {
        out,
        robot_index: None,
    };
    w.len(robots.len());
    for (robot_index, robot) in robots.iter().enumerate() {
        w.robot_index = Some(robot_index);
        w.string(&robot.robot_name);
        if let Err(e) = encode_message(&mut w, &robot.message) {
            w.out.clear();
            return Err(e);
        }
    }
    Ok(())
}

/// Encodes a sensors datagram into `out` (cleared first). On error `out` is left empty.
pub fn encode_sensors(datagram: &SensorsDatagram, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    encode_datagram(&datagram.robots, out, encode_sensors_message)
}

/// Encodes a control datagram into `out` (cleared first); it is at least
/// [`MIN_CONTROL_DATAGRAM_BYTES`] long. On error `out` is left empty.
pub fn encode_control(datagram: &ControlDatagram, out: &mut Vec<u8>) -> Result<(), EncodeError> {
    if datagram.robots.is_empty() {
        out.clear();
        return Err(EncodeError::NoRobots);
    }
    encode_datagram(&datagram.robots, out, encode_control_message)
}

// ---------------------------------------------------------------------------------------------------
// Decoding

struct Reader<'a> {
    bytes: &'a [u8],
    offset_bytes: usize,
    robot_index: Option<usize>,
}

impl<'a> Reader<'a> {
    fn path(&self, field: Field, part: Part) -> FieldPath {
        FieldPath {
            robot_index: self.robot_index,
            field,
            part,
        }
    }

    fn remaining_bytes(&self) -> usize {
        self.bytes.len().saturating_sub(self.offset_bytes)
    }

    fn take(&mut self, needed_bytes: usize, field: FieldPath) -> Result<&'a [u8], DecodeError> {
        let start = self.offset_bytes;
        let taken = start
            .checked_add(needed_bytes)
            .and_then(|end| self.bytes.get(start..end));
        match taken {
            Some(slice) => {
                self.offset_bytes += needed_bytes;
                Ok(slice)
            }
            None => Err(DecodeError::Truncated {
                field,
                offset_bytes: start,
                needed_bytes,
                available_bytes: self.remaining_bytes(),
            }),
        }
    }

    fn take_8(&mut self, field: FieldPath) -> Result<[u8; 8], DecodeError> {
        let slice = self.take(8, field)?;
        let mut word = [0u8; 8];
        word.copy_from_slice(slice);
        Ok(word)
    }

    fn u64(&mut self, field: Field, part: Part) -> Result<u64, DecodeError> {
        let path = self.path(field, part);
        self.take_8(path).map(u64::from_le_bytes)
    }

    fn f64(&mut self, field: Field, index: usize) -> Result<f64, DecodeError> {
        let path = self.path(field, Part::Value(index));
        let offset_bytes = self.offset_bytes;
        let value = f64::from_le_bytes(self.take_8(path)?);
        if value.is_finite() {
            Ok(value)
        } else {
            Err(DecodeError::NonFinite {
                field: path,
                offset_bytes,
                value,
            })
        }
    }

    /// Reads a `u64` count of elements of at least `min_element_bytes` each, and checks that they fit
    /// in the rest of the datagram, so that the count can size an allocation.
    fn count(&mut self, field: Field, min_element_bytes: usize) -> Result<usize, DecodeError> {
        let count_offset = self.offset_bytes;
        let count = self.u64(field, Part::Length)?;
        let needed_bytes = u128::from(count) * min_element_bytes as u128;
        let available_bytes = self.remaining_bytes();
        let too_large = || DecodeError::CountTooLarge {
            field: self.path(field, Part::Length),
            count,
            needed_bytes,
            offset_bytes: count_offset,
            available_bytes,
        };
        if needed_bytes > available_bytes as u128 {
            return Err(too_large());
        }
        usize::try_from(count).map_err(|_| too_large())
    }

    fn string_into(&mut self, field: Field, out: &mut String) -> Result<(), DecodeError> {
        let len = self.count(field, 1)?;
        let offset_bytes = self.offset_bytes;
        let path = self.path(field, Part::Whole);
        let bytes = self.take(len, path)?;
        let text = std::str::from_utf8(bytes).map_err(|e| DecodeError::InvalidUtf8 {
            field: path,
            offset_bytes,
            valid_up_to: e.valid_up_to(),
        })?;
        out.clear();
        out.push_str(text);
        Ok(())
    }

    fn vector_into(&mut self, field: Field, out: &mut Vec<f64>) -> Result<(), DecodeError> {
        let len = self.count(field, F64_BYTES)?;
        out.clear();
        out.reserve(len);
        for index in 0..len {
            out.push(self.f64(field, index)?);
        }
        Ok(())
    }

    fn array_into(&mut self, field: Field, out: &mut [f64]) -> Result<(), DecodeError> {
        for (index, value) in out.iter_mut().enumerate() {
            *value = self.f64(field, index)?;
        }
        Ok(())
    }

    fn finish(&self) -> Result<(), DecodeError> {
        match self.remaining_bytes() {
            0 => Ok(()),
            trailing_bytes => Err(DecodeError::TrailingBytes {
                trailing_bytes,
                length_bytes: self.bytes.len(),
            }),
        }
    }
}

fn decode_sensors_message(r: &mut Reader<'_>, m: &mut SensorsMessage) -> Result<(), DecodeError> {
    m.id = r.u64(Field::Id, Part::Whole)?;
    r.vector_into(Field::Encoders, &mut m.encoders)?;
    r.vector_into(Field::EncoderVelocities, &mut m.encoder_velocities)?;
    r.vector_into(Field::Torques, &mut m.torques)?;
    let sensor_count = r.count(Field::ForceSensorCount, MIN_FORCE_SENSOR_BYTES)?;
    m.force_sensors.truncate(sensor_count);
    for sensor_index in 0..sensor_count {
        if sensor_index == m.force_sensors.len() {
            m.force_sensors.push(ForceSensorReading::default());
        }
        let Some(sensor) = m.force_sensors.get_mut(sensor_index) else {
            break; // unreachable: pushed above
        };
        r.string_into(Field::ForceSensorName { sensor_index }, &mut sensor.name)?;
        r.array_into(
            Field::ForceSensorWrench { sensor_index },
            &mut sensor.wrench,
        )?;
    }
    r.array_into(Field::OrientationRpy, &mut m.orientation_rpy)?;
    r.array_into(Field::AngularVelocity, &mut m.angular_velocity)?;
    r.array_into(Field::LinearAcceleration, &mut m.linear_acceleration)?;
    r.array_into(Field::Position, &mut m.position)?;
    r.array_into(Field::FloatingBasePosition, &mut m.floating_base_position)?;
    r.array_into(Field::FloatingBaseRpy, &mut m.floating_base_rpy)?;
    r.array_into(Field::FloatingBaseVelocity, &mut m.floating_base_velocity)?;
    r.array_into(
        Field::FloatingBaseAcceleration,
        &mut m.floating_base_acceleration,
    )
}

fn decode_control_message(r: &mut Reader<'_>, m: &mut ControlMessage) -> Result<(), DecodeError> {
    m.id = r.u64(Field::Id, Part::Whole)?;
    r.vector_into(Field::JointPositions, &mut m.joint_positions)?;
    r.vector_into(Field::JointVelocities, &mut m.joint_velocities)
}

fn decode_datagram_into<M: Default>(
    bytes: &[u8],
    robots: &mut Vec<RobotMessage<M>>,
    min_robot_bytes: usize,
    decode_message: fn(&mut Reader<'_>, &mut M) -> Result<(), DecodeError>,
) -> Result<(), DecodeError> {
    let mut r = Reader {
        bytes,
        offset_bytes: 0,
        robot_index: None,
    };
    let robot_count = r.count(Field::RobotCount, min_robot_bytes)?;
    robots.truncate(robot_count);
    for robot_index in 0..robot_count {
        r.robot_index = Some(robot_index);
        if robot_index == robots.len() {
            robots.push(RobotMessage::default());
        }
        let Some(robot) = robots.get_mut(robot_index) else {
            break; // unreachable: pushed above
        };
        r.string_into(Field::RobotName, &mut robot.robot_name)?;
        decode_message(&mut r, &mut robot.message)?;
    }
    r.finish()
}

/// Decodes a sensors datagram into `out`, reusing its vectors and strings. On error `out` holds a
/// partly decoded datagram: do not use it.
pub fn decode_sensors_into(bytes: &[u8], out: &mut SensorsDatagram) -> Result<(), DecodeError> {
    decode_datagram_into(
        bytes,
        &mut out.robots,
        MIN_SENSORS_ROBOT_BYTES,
        decode_sensors_message,
    )
}

/// Decodes a sensors datagram.
pub fn decode_sensors(bytes: &[u8]) -> Result<SensorsDatagram, DecodeError> {
    let mut out = SensorsDatagram::default();
    decode_sensors_into(bytes, &mut out)?;
    Ok(out)
}

/// Decodes a control datagram into `out`, reusing its vectors and strings. A datagram of 4 or 8 bytes
/// is a hello or an init, never a control message ([`DecodeError::HandshakeLength`]). On error `out`
/// holds a partly decoded datagram: do not use it.
pub fn decode_control_into(bytes: &[u8], out: &mut ControlDatagram) -> Result<(), DecodeError> {
    if bytes.len() == 4 || bytes.len() == 8 {
        return Err(DecodeError::HandshakeLength {
            length_bytes: bytes.len(),
        });
    }
    decode_datagram_into(
        bytes,
        &mut out.robots,
        MIN_CONTROL_ROBOT_BYTES,
        decode_control_message,
    )
}

/// Decodes a control datagram (see [`decode_control_into`]).
pub fn decode_control(bytes: &[u8]) -> Result<ControlDatagram, DecodeError> {
    let mut out = ControlDatagram::default();
    decode_control_into(bytes, &mut out)?;
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn hrp4_like_sensors(id: u64) -> SensorsMessage {
        SensorsMessage {
            id,
            encoders: (0..11).map(|i| 0.1 * i as f64).collect(),
            encoder_velocities: Vec::new(),
            torques: (0..11).map(|i| -0.5 * i as f64).collect(),
            force_sensors: ["rfsensor", "lfsensor", "rhsensor", "lhsensor"]
                .iter()
                .enumerate()
                .map(|(k, name)| ForceSensorReading {
                    name: (*name).to_owned(),
                    wrench: [1.0, 2.0, 190.0 + k as f64, 0.1, 0.2, 0.3],
                })
                .collect(),
            orientation_rpy: [0.01, -0.02, 0.03],
            angular_velocity: [0.1, 0.2, 0.3],
            linear_acceleration: [0.0, 0.0, 9.81],
            position: [0.0, 0.0, 0.78],
            floating_base_position: [0.01, 0.0, 0.78],
            floating_base_rpy: [0.0, 0.05, 0.0],
            floating_base_velocity: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6],
            floating_base_acceleration: [-0.1, -0.2, -0.3, -0.4, -0.5, -0.6],
        }
    }

    fn worked_control() -> ControlDatagram {
        ControlDatagram::single(
            "dummy",
            ControlMessage {
                id: 7,
                joint_positions: vec![1.0, 2.0],
                joint_velocities: Vec::new(),
            },
        )
    }

    fn encoded_sensors(datagram: &SensorsDatagram) -> Vec<u8> {
        let mut out = Vec::new();
        encode_sensors(datagram, &mut out).expect("finite message");
        out
    }

    fn encoded_control(datagram: &ControlDatagram) -> Vec<u8> {
        let mut out = Vec::new();
        encode_control(datagram, &mut out).expect("finite message with robots");
        out
    }

    fn u64_le(value: u64) -> [u8; 8] {
        value.to_le_bytes()
    }

    #[test]
    fn worked_size_sensors_dummy_is_733_bytes() {
        let datagram = SensorsDatagram::single("dummy", hrp4_like_sensors(3));
        let bytes = encoded_sensors(&datagram);
        assert_eq!(bytes.len(), 733);
        // Spot-check the layout: nRobots, name, id, then the 11 encoders.
        assert_eq!(bytes[0..8], u64_le(1));
        assert_eq!(bytes[8..16], u64_le(5));
        assert_eq!(&bytes[16..21], b"dummy");
        assert_eq!(bytes[21..29], u64_le(3));
        assert_eq!(bytes[29..37], u64_le(11));
        // Velocities (empty) after the 11 encoders, then 11 torques.
        assert_eq!(bytes[125..133], u64_le(0));
        assert_eq!(bytes[133..141], u64_le(11));
        // nForceSensors, then "rfsensor" and its Fx.
        assert_eq!(bytes[229..237], u64_le(4));
        assert_eq!(bytes[237..245], u64_le(8));
        assert_eq!(&bytes[245..253], b"rfsensor");
        assert_eq!(bytes[253..261], 1.0f64.to_le_bytes());
        // The 30 closing numbers start after the 4 sensors (4 × 64 bytes); the last is acceleration az.
        assert_eq!(bytes[493..501], 0.01f64.to_le_bytes());
        assert_eq!(bytes[725..733], (-0.6f64).to_le_bytes());
        assert_eq!(decode_sensors(&bytes), Ok(datagram));
    }

    #[test]
    fn worked_size_control_dummy_is_61_exact_bytes() {
        let mut expected = Vec::new();
        expected.extend_from_slice(&[1, 0, 0, 0, 0, 0, 0, 0]); // nRobots = 1
        expected.extend_from_slice(&[5, 0, 0, 0, 0, 0, 0, 0]); // name length 5
        expected.extend_from_slice(b"dummy");
        expected.extend_from_slice(&[7, 0, 0, 0, 0, 0, 0, 0]); // id 7
        expected.extend_from_slice(&[2, 0, 0, 0, 0, 0, 0, 0]); // 2 joint positions
        expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xF0, 0x3F]); // 1.0
        expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0x00, 0x40]); // 2.0
        expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0, 0]); // no joint velocities
        let bytes = encoded_control(&worked_control());
        assert_eq!(bytes.len(), 61);
        assert_eq!(bytes, expected);
        assert_eq!(decode_control(&expected), Ok(worked_control()));
    }

    #[test]
    fn minimum_datagram_sizes() {
        let sensors = SensorsDatagram::single("", SensorsMessage::default());
        assert_eq!(encoded_sensors(&sensors).len(), MIN_SENSORS_DATAGRAM_BYTES);
        assert_eq!(MIN_SENSORS_DATAGRAM_BYTES, 296);
        let control = ControlDatagram::single("", ControlMessage::default());
        assert_eq!(encoded_control(&control).len(), MIN_CONTROL_DATAGRAM_BYTES);
        assert_eq!(MIN_CONTROL_DATAGRAM_BYTES, 40);
    }

    #[test]
    fn control_without_robots_is_refused_as_it_would_look_like_an_init() {
        let mut out = vec![1, 2, 3];
        assert_eq!(
            encode_control(&ControlDatagram::default(), &mut out),
            Err(EncodeError::NoRobots)
        );
        assert!(out.is_empty());
        assert_eq!(
            decode_control(&[0; 8]),
            Err(DecodeError::HandshakeLength { length_bytes: 8 })
        );
        assert_eq!(
            decode_control(&[0xFF; 4]),
            Err(DecodeError::HandshakeLength { length_bytes: 4 })
        );
    }

    #[test]
    fn round_trip_several_robots() {
        let mut second = hrp4_like_sensors(9);
        second.encoder_velocities = vec![0.5; 11];
        second.force_sensors.clear();
        let sensors = SensorsDatagram {
            robots: vec![
                RobotMessage {
                    robot_name: "hrp4".to_owned(),
                    message: hrp4_like_sensors(9),
                },
                RobotMessage {
                    robot_name: "box".to_owned(),
                    message: SensorsMessage::default(),
                },
                RobotMessage {
                    robot_name: "hrp4_bis_é".to_owned(),
                    message: second,
                },
            ],
        };
        assert_eq!(decode_sensors(&encoded_sensors(&sensors)), Ok(sensors));
        let control = ControlDatagram {
            robots: vec![
                RobotMessage {
                    robot_name: "hrp4".to_owned(),
                    message: ControlMessage {
                        id: 9,
                        joint_positions: vec![0.25; 34],
                        joint_velocities: vec![-0.5; 34],
                    },
                },
                RobotMessage {
                    robot_name: String::new(),
                    message: ControlMessage::default(),
                },
            ],
        };
        assert_eq!(decode_control(&encoded_control(&control)), Ok(control));
        assert_eq!(decode_sensors(&u64_le(0)), Ok(SensorsDatagram::default()));
    }

    #[test]
    fn decoding_into_a_previous_datagram_reuses_it_and_forgets_extra_entries() {
        let big = SensorsDatagram {
            robots: vec![
                RobotMessage {
                    robot_name: "a".to_owned(),
                    message: hrp4_like_sensors(1),
                },
                RobotMessage {
                    robot_name: "b".to_owned(),
                    message: hrp4_like_sensors(1),
                },
            ],
        };
        let mut small = SensorsDatagram::single("a", hrp4_like_sensors(2));
        small.robots[0].message.force_sensors.truncate(1);
        let mut out = SensorsDatagram::default();
        decode_sensors_into(&encoded_sensors(&big), &mut out).expect("valid");
        decode_sensors_into(&encoded_sensors(&small), &mut out).expect("valid");
        assert_eq!(out, small);
    }

    #[test]
    fn encoding_into_a_grown_buffer_does_not_reallocate() {
        let datagram = SensorsDatagram::single("dummy", hrp4_like_sensors(0));
        let mut out = Vec::new();
        encode_sensors(&datagram, &mut out).expect("finite");
        let (pointer, capacity) = (out.as_ptr(), out.capacity());
        for _ in 0..10 {
            encode_sensors(&datagram, &mut out).expect("finite");
            assert_eq!((out.as_ptr(), out.capacity()), (pointer, capacity));
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        let sensors = encoded_sensors(&SensorsDatagram::single("dummy", hrp4_like_sensors(5)));
        for len in 0..sensors.len() {
            assert!(decode_sensors(&sensors[..len]).is_err(), "prefix of {len}");
        }
        let mut second = hrp4_like_sensors(5);
        second.encoder_velocities = vec![0.5; 3];
        let two_robots = encoded_sensors(&SensorsDatagram {
            robots: vec![
                RobotMessage {
                    robot_name: "a".to_owned(),
                    message: hrp4_like_sensors(5),
                },
                RobotMessage {
                    robot_name: "b".to_owned(),
                    message: second,
                },
            ],
        });
        for len in 0..two_robots.len() {
            assert!(
                decode_sensors(&two_robots[..len]).is_err(),
                "prefix of {len}"
            );
        }
        let control = encoded_control(&worked_control());
        for len in 0..control.len() {
            assert!(decode_control(&control[..len]).is_err(), "prefix of {len}");
        }
    }

    #[test]
    fn truncation_names_the_field_and_the_bytes() {
        let control = encoded_control(&worked_control());
        // Cut inside the second joint position: the count of 2 values (16 bytes) no longer fits the
        // 12 bytes after it, which is found before reading any value.
        let error = decode_control(&control[..49]).unwrap_err();
        assert_eq!(
            error.to_string(),
            "robots[0].joint_positions (length): 2 elements need at least 16 bytes at offset 29, \
             only 12 remain"
        );
        // Cut inside the length of the (empty) joint velocities.
        let error = decode_control(&control[..53 + 4]).unwrap_err();
        assert_eq!(
            error,
            DecodeError::Truncated {
                field: FieldPath {
                    robot_index: Some(0),
                    field: Field::JointVelocities,
                    part: Part::Length,
                },
                offset_bytes: 53,
                needed_bytes: 8,
                available_bytes: 4,
            }
        );
        assert_eq!(
            error.to_string(),
            "truncated datagram: robots[0].joint_velocities (length) needs 8 bytes at offset 53, \
             4 available"
        );
    }

    #[test]
    fn trailing_bytes_are_an_error() {
        let mut control = encoded_control(&worked_control());
        control.push(0);
        assert_eq!(
            decode_control(&control),
            Err(DecodeError::TrailingBytes {
                trailing_bytes: 1,
                length_bytes: 62
            })
        );
    }

    #[test]
    fn huge_counts_are_refused_before_allocating() {
        assert!(matches!(
            decode_sensors(&u64_le(u64::MAX)),
            Err(DecodeError::CountTooLarge {
                count: u64::MAX,
                ..
            })
        ));
        // A valid control datagram whose joint-position count claims 2^40 values.
        let mut control = encoded_control(&worked_control());
        control[29..37].copy_from_slice(&u64_le(1 << 40));
        assert_eq!(
            decode_control(&control),
            Err(DecodeError::CountTooLarge {
                field: FieldPath {
                    robot_index: Some(0),
                    field: Field::JointPositions,
                    part: Part::Length,
                },
                count: 1 << 40,
                needed_bytes: 8 << 40,
                offset_bytes: 29,
                available_bytes: 24,
            })
        );
        // A name length of u64::MAX.
        control[8..16].copy_from_slice(&u64_le(u64::MAX));
        assert!(matches!(
            decode_control(&control),
            Err(DecodeError::CountTooLarge { .. })
        ));
    }

    #[test]
    fn invalid_utf8_names_are_an_error() {
        let mut control = encoded_control(&worked_control());
        control[17] = 0xFF; // "dummy" → "d\xFFmmy"
        assert_eq!(
            decode_control(&control),
            Err(DecodeError::InvalidUtf8 {
                field: FieldPath {
                    robot_index: Some(0),
                    field: Field::RobotName,
                    part: Part::Whole,
                },
                offset_bytes: 16,
                valid_up_to: 1,
            })
        );
        let mut sensors = encoded_sensors(&SensorsDatagram::single("dummy", hrp4_like_sensors(0)));
        sensors[245] = 0xC3; // 'r' of "rfsensor" → a lone lead byte
        let error = decode_sensors(&sensors).unwrap_err();
        assert!(
            matches!(
                error,
                DecodeError::InvalidUtf8 {
                    field: FieldPath {
                        field: Field::ForceSensorName { sensor_index: 0 },
                        ..
                    },
                    ..
                }
            ),
            "{error}"
        );
    }

    #[test]
    fn non_finite_numbers_are_refused_on_decode_and_encode() {
        for value in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut control = encoded_control(&worked_control());
            control[45..53].copy_from_slice(&value.to_le_bytes());
            let error = decode_control(&control).unwrap_err();
            let DecodeError::NonFinite {
                field,
                offset_bytes,
                ..
            } = error
            else {
                panic!("{error}");
            };
            assert_eq!(field.to_string(), "robots[0].joint_positions[1]");
            assert_eq!(offset_bytes, 45);

            let mut datagram = SensorsDatagram::single("dummy", hrp4_like_sensors(0));
            datagram.robots[0].message.force_sensors[2].wrench[5] = value;
            let mut out = Vec::new();
            let error = encode_sensors(&datagram, &mut out).unwrap_err();
            assert!(out.is_empty());
            assert_eq!(
                error.to_string(),
                format!("robots[0].force_sensors[2].wrench[5] is {value}: numbers must be finite")
            );
        }
        // A NaN in the floating-base acceleration, the last field of a sensors message.
        let mut sensors = encoded_sensors(&SensorsDatagram::single("dummy", hrp4_like_sensors(0)));
        sensors[725..733].copy_from_slice(&f64::NAN.to_le_bytes());
        let error = decode_sensors(&sensors).unwrap_err();
        assert!(error
            .to_string()
            .starts_with("robots[0].floating_base_acceleration[5] at offset 725 is NaN"));
    }

    fn finite() -> impl Strategy<Value = f64> {
        prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL | prop::num::f64::ZERO
    }

    fn array<const N: usize>() -> impl Strategy<Value = [f64; N]> {
        prop::collection::vec(finite(), N).prop_map(|v| {
            let mut a = [0.0; N];
            a.copy_from_slice(&v);
            a
        })
    }

    fn sensors_message() -> impl Strategy<Value = SensorsMessage> {
        let vector = || prop::collection::vec(finite(), 0..40);
        let sensor = ("\\PC{0,10}", array::<6>())
            .prop_map(|(name, wrench)| ForceSensorReading { name, wrench });
        (
            (any::<u64>(), vector(), vector(), vector()),
            prop::collection::vec(sensor, 0..5),
            (array::<3>(), array::<3>(), array::<3>(), array::<3>()),
            (array::<3>(), array::<3>(), array::<6>(), array::<6>()),
        )
            .prop_map(
                |((id, q, dq, tau), force_sensors, (a, b, c, d), (e, f, g, h))| SensorsMessage {
                    id,
                    encoders: q,
                    encoder_velocities: dq,
                    torques: tau,
                    force_sensors,
                    orientation_rpy: a,
                    angular_velocity: b,
                    linear_acceleration: c,
                    position: d,
                    floating_base_position: e,
                    floating_base_rpy: f,
                    floating_base_velocity: g,
                    floating_base_acceleration: h,
                },
            )
    }

    fn control_message() -> impl Strategy<Value = ControlMessage> {
        (
            any::<u64>(),
            prop::collection::vec(finite(), 0..40),
            prop::collection::vec(finite(), 0..40),
        )
            .prop_map(|(id, joint_positions, joint_velocities)| ControlMessage {
                id,
                joint_positions,
                joint_velocities,
            })
    }

    fn datagram<M: std::fmt::Debug>(
        message: impl Strategy<Value = M>,
        robots: std::ops::Range<usize>,
    ) -> impl Strategy<Value = crate::udp::Datagram<M>> {
        prop::collection::vec(
            ("\\PC{0,10}", message).prop_map(|(robot_name, message)| RobotMessage {
                robot_name,
                message,
            }),
            robots,
        )
        .prop_map(|robots| crate::udp::Datagram { robots })
    }

    /// Overwrites, inserts or deletes bytes, or truncates.
    #[derive(Clone, Debug)]
    enum Mutation {
        Set(usize, u8),
        Insert(usize, u8),
        Remove(usize),
        Truncate(usize),
        /// Overwrites 8 bytes with a `u64`, to reach counts and lengths.
        Word(usize, u64),
    }

    fn mutation() -> impl Strategy<Value = Mutation> {
        prop_oneof![
            (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Set(i, b)),
            (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
            any::<usize>().prop_map(Mutation::Remove),
            any::<usize>().prop_map(Mutation::Truncate),
            (
                any::<usize>(),
                prop_oneof![any::<u64>(), 0..64u64, Just(u64::MAX)]
            )
                .prop_map(|(i, w)| Mutation::Word(i, w)),
        ]
    }

    fn mutate(bytes: &mut Vec<u8>, mutations: &[Mutation]) {
        for m in mutations {
            let len = bytes.len();
            match *m {
                Mutation::Set(i, b) if len > 0 => bytes[i % len] = b,
                Mutation::Insert(i, b) => bytes.insert(i % (len + 1), b),
                Mutation::Remove(i) if len > 0 => {
                    bytes.remove(i % len);
                }
                Mutation::Truncate(i) => bytes.truncate(i % (len + 1)),
                Mutation::Word(i, w) if len >= 8 => {
                    let at = i % (len - 7);
                    bytes[at..at + 8].copy_from_slice(&w.to_le_bytes());
                }
                _ => {}
            }
        }
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        #[test]
        fn random_bytes_never_panic(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
            let _ = decode_sensors(&bytes);
            let _ = decode_control(&bytes);
        }

        #[test]
        fn sensors_round_trip(d in datagram(sensors_message(), 0..4)) {
            let mut out = Vec::new();
            encode_sensors(&d, &mut out).expect("finite");
            prop_assert_eq!(decode_sensors(&out), Ok(d));
        }

        #[test]
        fn control_round_trip_never_has_a_handshake_length(d in datagram(control_message(), 1..4)) {
            let mut out = Vec::new();
            encode_control(&d, &mut out).expect("finite, with robots");
            prop_assert!(out.len() >= MIN_CONTROL_DATAGRAM_BYTES);
            prop_assert_eq!(decode_control(&out), Ok(d));
        }

        #[test]
        fn mutated_datagrams_never_panic(
            s in datagram(sensors_message(), 1..3),
            c in datagram(control_message(), 1..3),
            mutations in prop::collection::vec(mutation(), 1..6),
        ) {
            let mut bytes = Vec::new();
            encode_sensors(&s, &mut bytes).expect("finite");
            mutate(&mut bytes, &mutations);
            let _ = decode_sensors(&bytes);
            let _ = decode_control(&bytes);
            encode_control(&c, &mut bytes).expect("finite");
            mutate(&mut bytes, &mutations);
            let _ = decode_sensors(&bytes);
            let _ = decode_control(&bytes);
        }
    }
}
