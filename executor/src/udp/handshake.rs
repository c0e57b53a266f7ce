//! The controller side of the mc_udp handshake and stream, as a state machine over bytes (no sockets).
//!
//! The sequence: the controller sends [`HELLO`] (exactly 4 bytes `FF`); the robot answers with exactly
//! one sensors datagram and waits; the controller sends [`INIT`] (exactly 8 bytes `FF`); the robot resets
//! its ids to 0 and streams one sensors datagram per 5 ms cycle; the controller answers each one with one
//! control datagram echoing its id ([`ControllerLink::reply`]).
//!
//! What the robot side does, which this side only documents and cannot observe:
//! - A datagram of exactly 4 or 8 bytes is always taken as a hello or an init, whatever its bytes. A
//!   control datagram is never that long: with one robot or more it is at least
//!   [`MIN_CONTROL_DATAGRAM_BYTES`] (40) long, and one without robots (8 bytes) is refused by
//!   [`encode_control`] (no padding is needed, none is added).
//! - A missed control message (lost, late, or never sent) makes the robot hold its last targets for that
//!   cycle. [`Event::Sensors`] says when the previous message went unanswered.
//! - The robot drops a first datagram of [`ROBOT_FIRST_DATAGRAM_LIMIT_BYTES`] (1024) bytes or more (as we
//!   read it: its receive buffer starts at that size and grows after the first datagram that does not
//!   fit, which is lost). For a control datagram that is one missed message, so one held cycle. HRP-4's
//!   control datagram (34 joints, no velocities) is about 320 bytes, far below.
//!
//! Ids: the id of the first robot of a sensors datagram is the cycle id. After init it should start at 0
//! and grow by one per cycle; [`IdContinuity`] reports starts, jumps (missed sensors messages) and resets
//! (the robot restarted, or a datagram repeated or out of order). These are outcomes, not errors: what to
//! do about them (carry on, re-run the handshake with [`ControllerLink::hello`], stop) is the caller's
//! decision, as are the timeouts and retries, since the link reads no clock.

use super::codec::{decode_sensors_into, encode_control, MIN_CONTROL_DATAGRAM_BYTES};
use super::error::{DecodeError, EncodeError};
use super::message::{ControlDatagram, SensorsDatagram};

/// The controller's hello: exactly 4 bytes `FF`.
pub const HELLO: [u8; 4] = [0xFF; 4];
/// The controller's init: exactly 8 bytes `FF`.
pub const INIT: [u8; 8] = [0xFF; 8];
/// The robot side drops a first datagram this long or longer.
pub const ROBOT_FIRST_DATAGRAM_LIMIT_BYTES: usize = 1024;

/// A datagram as the robot side reads it: by its length alone.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Incoming {
    /// Exactly 4 bytes.
    Hello,
    /// Exactly 8 bytes.
    Init,
    /// Any other length: a control message.
    Message,
}

/// How the robot side classifies a datagram it receives.
pub fn classify(bytes: &[u8]) -> Incoming {
    match bytes.len() {
        4 => Incoming::Hello,
        8 => Incoming::Init,
        _ => Incoming::Message,
    }
}

/// Where the controller is in the handshake.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum LinkState {
    /// Nothing sent yet.
    Idle,
    /// Hello sent, waiting for the robot's one sensors datagram.
    HelloSent,
    /// Init sent, waiting for the first streamed sensors datagram (id 0).
    InitSent,
    /// Answering one control datagram per sensors datagram.
    Streaming,
}

/// The id of a streamed sensors datagram against the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum IdContinuity {
    /// The first after init, with id 0 as the robot resets its ids on init.
    Start,
    /// The first after init, with an id other than 0: the robot did not reset (init lost, or this is a
    /// late answer to a repeated hello).
    StartNotZero,
    /// The previous id plus one.
    Next,
    /// Ids skipped: `missed` sensors datagrams were lost (or never sent).
    Jump { missed: u64 },
    /// An id not above the previous one: the robot restarted, or a datagram came twice or out of order.
    Reset { previous_id: u64 },
}

/// What a received datagram means for the controller.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Event {
    /// The robot answered the hello (its sensors are in [`ControllerLink::sensors`]): send [`INIT`] now.
    SendInit,
    /// A streamed sensors datagram (in [`ControllerLink::sensors`]): answer it with
    /// [`ControllerLink::reply`].
    Sensors {
        /// The cycle id (the first robot's).
        id: u64,
        continuity: IdContinuity,
        /// The previous sensors datagram got no answer: the robot held its targets for that cycle.
        previous_unanswered: bool,
    },
}

/// Misuse of the link or a bad datagram; the link's state is unchanged by any error.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum LinkError {
    #[error("a datagram from the robot before any hello was sent")]
    NotStarted,
    #[error("sensors datagram: {0}")]
    Decode(#[from] DecodeError),
    #[error("control datagram: {0}")]
    Encode(#[from] EncodeError),
    #[error("a sensors datagram without robots has no id to answer")]
    EmptySensors,
    #[error("no streamed sensors datagram is waiting for an answer")]
    NothingToAnswer,
    #[error(
        "control robots[{robot_index}] `{robot_name}` is not in the sensors datagram it answers"
    )]
    UnknownRobot {
        robot_index: usize,
        robot_name: String,
    },
}

/// The controller's end of the link: the handshake state, the id bookkeeping and the latest sensors.
///
/// Reusable buffers only: once they have grown to the robot's datagram sizes, a cycle
/// ([`Self::on_datagram`] then [`Self::reply`]) allocates nothing.
#[derive(Clone, Debug)]
pub struct ControllerLink {
    state: LinkState,
    /// The latest valid sensors datagram.
    sensors: SensorsDatagram,
    /// Where the next datagram is decoded, swapped with `sensors` once valid, so that a bad datagram
    /// never spoils the one waiting for an answer.
    scratch: SensorsDatagram,
    /// The streamed cycle id of `sensors`, once streaming.
    last_id: Option<u64>,
    answer_pending: bool,
    missed_replies: u64,
    /// The event of the datagram decoded into `scratch` by `inspect`, until accepted.
    inspected: Option<Event>,
}

impl Default for ControllerLink {
    fn default() -> Self {
        Self::new()
    }
}

impl ControllerLink {
    pub fn new() -> Self {
        Self {
            state: LinkState::Idle,
            sensors: SensorsDatagram::default(),
            scratch: SensorsDatagram::default(),
            last_id: None,
            answer_pending: false,
            missed_replies: 0,
            inspected: None,
        }
    }

    pub fn state(&self) -> LinkState {
        self.state
    }

    /// The latest valid sensors datagram (empty before the first).
    pub fn sensors(&self) -> &SensorsDatagram {
        &self.sensors
    }

    /// Whether the latest streamed sensors datagram still waits for its answer ([`Self::reply`]).
    pub fn awaiting_reply(&self) -> bool {
        self.state == LinkState::Streaming && self.answer_pending
    }

    /// Streamed sensors datagrams that got no answer, since the last hello.
    pub fn missed_replies(&self) -> u64 {
        self.missed_replies
    }

    /// Starts (or restarts) the handshake: returns the hello to send.
    pub fn hello(&mut self) -> &'static [u8; 4] {
        self.state = LinkState::HelloSent;
        self.last_id = None;
        self.answer_pending = false;
        self.missed_replies = 0;
        self.inspected = None;
        &HELLO
    }

    /// Takes in a datagram from the robot: [`Self::inspect`] then [`Self::accept`].
    pub fn on_datagram(&mut self, bytes: &[u8]) -> Result<Event, LinkError> {
        let event = self.inspect(bytes)?;
        self.accept();
        Ok(event)
    }

    /// Decodes a datagram from the robot and says what it would mean, without taking it in: the
    /// link's state, its latest sensors and its id bookkeeping are unchanged until [`Self::accept`].
    /// A caller that drops some datagrams (a stale id, another robot's) inspects, decides, and
    /// accepts only the ones it keeps. The decoded datagram is [`Self::inspected`].
    pub fn inspect(&mut self, bytes: &[u8]) -> Result<Event, LinkError> {
        self.inspected = None;
        if self.state == LinkState::Idle {
            return Err(LinkError::NotStarted);
        }
        decode_sensors_into(bytes, &mut self.scratch)?;
        let Some(first) = self.scratch.robots.first() else {
            return Err(LinkError::EmptySensors);
        };
        let id = first.message.id;
        let event = match self.state {
            LinkState::Idle | LinkState::HelloSent => Event::SendInit,
            LinkState::InitSent | LinkState::Streaming => Event::Sensors {
                id,
                continuity: self.continuity(id),
                previous_unanswered: self.answer_pending,
            },
        };
        self.inspected = Some(event);
        Ok(event)
    }

    /// The datagram of the last successful [`Self::inspect`], until it is accepted or another
    /// datagram is inspected.
    pub fn inspected(&self) -> Option<&SensorsDatagram> {
        self.inspected.map(|_| &self.scratch)
    }

    /// Takes in the datagram of the last successful [`Self::inspect`] (it becomes
    /// [`Self::sensors`]); returns its event, or `None` (and changes nothing) when there is none.
    pub fn accept(&mut self) -> Option<Event> {
        let event = self.inspected.take()?;
        std::mem::swap(&mut self.sensors, &mut self.scratch);
        match event {
            Event::SendInit => self.state = LinkState::InitSent,
            Event::Sensors {
                id,
                previous_unanswered,
                ..
            } => {
                if previous_unanswered {
                    self.missed_replies += 1;
                }
                self.state = LinkState::Streaming;
                self.last_id = Some(id);
                self.answer_pending = true;
            }
        }
        Some(event)
    }

    /// The id of the latest accepted streamed sensors datagram.
    pub fn last_id(&self) -> Option<u64> {
        self.last_id
    }

    /// What a streamed sensors datagram of id `id` would be against the latest accepted one.
    pub fn continuity(&self, id: u64) -> IdContinuity {
        match self.last_id {
            None if id == 0 => IdContinuity::Start,
            None => IdContinuity::StartNotZero,
            Some(previous_id) if previous_id.checked_add(1) == Some(id) => IdContinuity::Next,
            Some(previous_id) if id > previous_id => IdContinuity::Jump {
                missed: id - previous_id - 1,
            },
            Some(previous_id) => IdContinuity::Reset { previous_id },
        }
    }

    /// Answers the latest streamed sensors datagram: sets each robot's control id to the id of the
    /// robot of the same name in it, and encodes `control` into `out` (cleared first; at least
    /// [`MIN_CONTROL_DATAGRAM_BYTES`] long, so never a handshake length).
    pub fn reply(
        &mut self,
        control: &mut ControlDatagram,
        out: &mut Vec<u8>,
    ) -> Result<(), LinkError> {
        if self.state != LinkState::Streaming || !self.answer_pending {
            return Err(LinkError::NothingToAnswer);
        }
        for (robot_index, robot) in control.robots.iter_mut().enumerate() {
            let Some(sensors) = self.sensors.robot(&robot.robot_name) else {
                return Err(LinkError::UnknownRobot {
                    robot_index,
                    robot_name: robot.robot_name.clone(),
                });
            };
            robot.message.id = sensors.id;
        }
        encode_control(control, out)?;
        debug_assert!(out.len() >= MIN_CONTROL_DATAGRAM_BYTES);
        self.answer_pending = false;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::udp::{
        decode_control, encode_sensors, ControlMessage, ForceSensorReading, SensorsMessage,
    };

    /// A robot that follows the protocol as described in the module documentation, driven by the test.
    struct ScriptedRobot {
        name: &'static str,
        joint_count: usize,
        /// Id of the next sensors datagram.
        next_id: u64,
        streaming: bool,
        /// Id of the last streamed sensors datagram, until a control message answers it.
        unanswered_id: Option<u64>,
        dropped_first_large: bool,
        /// Cycles the robot held its targets for want of a control message.
        held_cycles: u64,
        /// Ids of the control messages applied, in order.
        applied_ids: Vec<u64>,
        targets_rad: Vec<f64>,
        /// Control datagrams whose id was not the one awaited.
        wrong_ids: u64,
    }

    impl ScriptedRobot {
        fn new(name: &'static str, joint_count: usize) -> Self {
            Self {
                name,
                joint_count,
                next_id: 41, // anything before init
                streaming: false,
                unanswered_id: None,
                dropped_first_large: false,
                held_cycles: 0,
                applied_ids: Vec::new(),
                targets_rad: Vec::new(),
                wrong_ids: 0,
            }
        }

        fn sensors(&mut self) -> Vec<u8> {
            let message = SensorsMessage {
                id: self.next_id,
                encoders: vec![0.1; self.joint_count],
                force_sensors: ["rfsensor", "lfsensor"]
                    .iter()
                    .map(|name| ForceSensorReading {
                        name: (*name).to_owned(),
                        wrench: [0.0, 0.0, 190.0, 0.0, 0.0, 0.0],
                    })
                    .collect(),
                linear_acceleration: [0.0, 0.0, 9.81],
                ..SensorsMessage::default()
            };
            self.next_id += 1;
            let mut out = Vec::new();
            encode_sensors(&SensorsDatagram::single(self.name, message), &mut out).expect("finite");
            out
        }

        /// Takes a datagram from the controller; returns the answer to a hello.
        fn receive(&mut self, bytes: &[u8]) -> Option<Vec<u8>> {
            if bytes.len() >= ROBOT_FIRST_DATAGRAM_LIMIT_BYTES && !self.dropped_first_large {
                self.dropped_first_large = true;
                return None;
            }
            match classify(bytes) {
                Incoming::Hello => {
                    assert_eq!(bytes, HELLO);
                    self.streaming = false;
                    Some(self.sensors())
                }
                Incoming::Init => {
                    assert_eq!(bytes, INIT);
                    self.next_id = 0;
                    self.streaming = true;
                    None
                }
                Incoming::Message => {
                    let control = decode_control(bytes).expect("valid control datagram");
                    let message = control.robot(self.name).expect("our robot");
                    if Some(message.id) == self.unanswered_id {
                        self.unanswered_id = None;
                        self.applied_ids.push(message.id);
                        self.targets_rad.clone_from(&message.joint_positions);
                    } else {
                        self.wrong_ids += 1;
                    }
                    None
                }
            }
        }

        /// One 5 ms cycle: the streamed sensors datagram.
        fn tick(&mut self) -> Vec<u8> {
            assert!(self.streaming, "the robot streams only after init");
            if self.unanswered_id.is_some() {
                self.held_cycles += 1;
            }
            self.unanswered_id = Some(self.next_id);
            self.sensors()
        }
    }

    fn control_for(name: &str, joint_count: usize, cycle: u64) -> ControlDatagram {
        ControlDatagram::single(
            name,
            ControlMessage {
                id: u64::MAX, // set by reply
                joint_positions: vec![0.001 * cycle as f64; joint_count],
                joint_velocities: Vec::new(),
            },
        )
    }

    /// Hello, the robot's answer, init.
    fn connect(link: &mut ControllerLink, robot: &mut ScriptedRobot) {
        let hello = *link.hello();
        assert_eq!(hello, [0xFF; 4]);
        let answer = robot.receive(&hello).expect("the robot answers a hello");
        assert_eq!(link.on_datagram(&answer), Ok(Event::SendInit));
        assert_eq!(link.state(), LinkState::InitSent);
        assert_eq!(link.sensors().robots[0].message.id, robot.next_id - 1);
        assert_eq!(INIT, [0xFF; 8]);
        assert_eq!(robot.receive(&INIT), None);
    }

    #[test]
    fn handshake_then_one_answer_per_sensors_message_echoing_its_id() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 34);
        assert_eq!(link.state(), LinkState::Idle);
        connect(&mut link, &mut robot);
        let mut out = Vec::new();
        for cycle in 0..20 {
            let sensors = robot.tick();
            let event = link.on_datagram(&sensors).expect("valid");
            let continuity = if cycle == 0 {
                IdContinuity::Start
            } else {
                IdContinuity::Next
            };
            assert_eq!(
                event,
                Event::Sensors {
                    id: cycle,
                    continuity,
                    previous_unanswered: false
                }
            );
            let mut control = control_for("hrp4", 34, cycle);
            link.reply(&mut control, &mut out).expect("answerable");
            assert_eq!(control.robots[0].message.id, cycle);
            assert_ne!(classify(&out), Incoming::Hello);
            assert_ne!(classify(&out), Incoming::Init);
            assert!(
                out.len() < ROBOT_FIRST_DATAGRAM_LIMIT_BYTES,
                "{}",
                out.len()
            );
            assert_eq!(robot.receive(&out), None);
        }
        assert_eq!(robot.applied_ids, (0..20).collect::<Vec<_>>());
        assert_eq!(robot.targets_rad, vec![0.019; 34]);
        assert_eq!((robot.held_cycles, robot.wrong_ids), (0, 0));
        assert_eq!(link.missed_replies(), 0);
        assert_eq!(out.len(), 316); // 8 + 8 + 4 + 8 + (8 + 34 × 8) + 8
    }

    #[test]
    fn a_missed_answer_is_reported_and_the_robot_holds() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 6);
        connect(&mut link, &mut robot);
        let mut out = Vec::new();
        for cycle in 0..5 {
            let event = link.on_datagram(&robot.tick()).expect("valid");
            let Event::Sensors {
                previous_unanswered,
                ..
            } = event
            else {
                panic!("{event:?}");
            };
            assert_eq!(previous_unanswered, cycle == 3);
            if cycle == 2 {
                continue; // the controller misses this cycle
            }
            link.reply(&mut control_for("hrp4", 6, cycle), &mut out)
                .expect("answerable");
            robot.receive(&out);
        }
        assert_eq!(link.missed_replies(), 1);
        assert_eq!(robot.held_cycles, 1);
        assert_eq!(robot.applied_ids, vec![0, 1, 3, 4]);
    }

    #[test]
    fn id_jumps_resets_and_a_start_without_reset_are_reported() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 2);
        let hello = *link.hello();
        let answer = robot.receive(&hello).expect("answer");
        assert_eq!(link.on_datagram(&answer), Ok(Event::SendInit));
        // The init is lost: the robot keeps counting from its pre-init id.
        robot.streaming = true;
        let continuity = |event| match event {
            Ok(Event::Sensors { continuity, .. }) => continuity,
            other => panic!("{other:?}"),
        };
        assert_eq!(
            continuity(link.on_datagram(&robot.tick())),
            IdContinuity::StartNotZero
        );
        assert_eq!(
            continuity(link.on_datagram(&robot.tick())),
            IdContinuity::Next
        );
        robot.next_id += 3;
        assert_eq!(
            continuity(link.on_datagram(&robot.tick())),
            IdContinuity::Jump { missed: 3 }
        );
        robot.next_id = 0;
        assert_eq!(
            continuity(link.on_datagram(&robot.tick())),
            IdContinuity::Reset { previous_id: 47 }
        );
        // The same datagram twice is a reset too.
        let repeated = robot.tick();
        link.on_datagram(&repeated).expect("valid");
        assert_eq!(
            continuity(link.on_datagram(&repeated)),
            IdContinuity::Reset { previous_id: 1 }
        );
    }

    #[test]
    fn a_first_control_datagram_of_1024_bytes_or_more_is_dropped_by_the_robot() {
        let joint_count = 130; // 8 + 8 + 4 + 8 + (8 + 1040) + 8 = 1084 bytes
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("big_", joint_count);
        connect(&mut link, &mut robot);
        let mut out = Vec::new();
        for cycle in 0..3 {
            link.on_datagram(&robot.tick()).expect("valid");
            link.reply(&mut control_for("big_", joint_count, cycle), &mut out)
                .expect("answerable");
            assert_eq!(out.len(), 1084);
            robot.receive(&out);
        }
        // The controller cannot see it; the robot held once.
        assert_eq!(link.missed_replies(), 0);
        assert_eq!(robot.held_cycles, 1);
        assert_eq!(robot.applied_ids, vec![1, 2]);
    }

    #[test]
    fn misuse_and_bad_datagrams_are_errors_that_leave_the_state_alone() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 3);
        let mut out = Vec::new();
        assert_eq!(
            link.on_datagram(&robot.sensors()),
            Err(LinkError::NotStarted)
        );
        assert_eq!(
            link.reply(&mut control_for("hrp4", 3, 0), &mut out),
            Err(LinkError::NothingToAnswer)
        );
        connect(&mut link, &mut robot);
        assert_eq!(
            link.reply(&mut control_for("hrp4", 3, 0), &mut out),
            Err(LinkError::NothingToAnswer)
        );
        link.on_datagram(&robot.tick()).expect("valid");
        // Garbage and an empty datagram do not spoil the message waiting for an answer.
        assert!(matches!(
            link.on_datagram(&[1, 2, 3]),
            Err(LinkError::Decode(DecodeError::Truncated { .. }))
        ));
        assert_eq!(
            link.on_datagram(&0u64.to_le_bytes()),
            Err(LinkError::EmptySensors)
        );
        assert_eq!(link.state(), LinkState::Streaming);
        assert_eq!(
            link.reply(&mut control_for("hrp2", 3, 0), &mut out),
            Err(LinkError::UnknownRobot {
                robot_index: 0,
                robot_name: "hrp2".to_owned()
            })
        );
        assert_eq!(
            link.reply(&mut ControlDatagram::default(), &mut out),
            Err(LinkError::Encode(EncodeError::NoRobots))
        );
        let mut control = control_for("hrp4", 3, 0);
        link.reply(&mut control, &mut out).expect("answerable");
        assert_eq!(control.robots[0].message.id, 0);
        assert_eq!(
            link.reply(&mut control, &mut out),
            Err(LinkError::NothingToAnswer)
        );
        robot.receive(&out);
        assert_eq!(robot.applied_ids, vec![0]);
    }

    #[derive(Clone, Debug)]
    enum Step {
        Hello,
        Sensors(u64),
        Garbage(Vec<u8>),
        Reply,
    }

    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Any sequence of calls and datagrams: no panic, and every successful reply echoes the id of
        /// the latest valid sensors datagram and is never of a handshake length.
        #[test]
        fn any_sequence_never_panics_and_replies_echo_the_latest_id(
            steps in prop::collection::vec(
                prop_oneof![
                    Just(Step::Hello),
                    (0..6u64).prop_map(Step::Sensors),
                    prop::collection::vec(any::<u8>(), 0..80).prop_map(Step::Garbage),
                    Just(Step::Reply),
                ],
                0..40,
            )
        ) {
            let mut link = ControllerLink::new();
            let mut robot = ScriptedRobot::new("r", 2);
            let mut out = Vec::new();
            for step in steps {
                match step {
                    Step::Hello => {
                        link.hello();
                    }
                    Step::Sensors(id) => {
                        robot.next_id = id;
                        let _ = link.on_datagram(&robot.sensors());
                    }
                    Step::Garbage(bytes) => {
                        let _ = link.on_datagram(&bytes);
                    }
                    Step::Reply => {
                        let mut control = control_for("r", 2, 0);
                        if link.reply(&mut control, &mut out).is_ok() {
                            let sent = decode_control(&out).expect("valid");
                            let expected = link.sensors().robots[0].message.id;
                            prop_assert_eq!(sent.robots[0].message.id, expected);
                            prop_assert_eq!(classify(&out), Incoming::Message);
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn inspect_changes_nothing_until_accepted() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 2);
        connect(&mut link, &mut robot);
        let mut out = Vec::new();
        for _ in 0..3 {
            link.on_datagram(&robot.tick()).expect("valid");
            link.reply(&mut control_for("hrp4", 2, 0), &mut out)
                .expect("answerable");
        }
        assert_eq!(link.last_id(), Some(2));
        // A late datagram (id 1 again) is inspected, found stale, not accepted.
        robot.next_id = 1;
        let late = robot.tick();
        assert_eq!(
            link.inspect(&late),
            Ok(Event::Sensors {
                id: 1,
                continuity: IdContinuity::Reset { previous_id: 2 },
                previous_unanswered: false,
            })
        );
        assert_eq!(link.inspected().map(|d| d.robots[0].message.id), Some(1));
        assert_eq!(link.last_id(), Some(2));
        assert_eq!(link.sensors().robots[0].message.id, 2);
        assert_eq!(link.continuity(3), IdContinuity::Next);
        // The next one is taken in as if the late one never came.
        robot.next_id = 3;
        let next = robot.tick();
        link.inspect(&next).expect("valid");
        assert_eq!(
            link.accept(),
            Some(Event::Sensors {
                id: 3,
                continuity: IdContinuity::Next,
                previous_unanswered: false,
            })
        );
        assert_eq!(link.accept(), None, "accepted once");
        assert_eq!(link.inspected(), None);
        assert_eq!(link.sensors().robots[0].message.id, 3);
        // A bad datagram clears what was inspected.
        link.inspect(&robot.tick()).expect("valid");
        assert!(link.inspect(&[0; 3]).is_err());
        assert_eq!(link.accept(), None);
        assert_eq!(link.missed_replies(), 0);
    }

    #[test]
    fn classify_reads_the_length_only() {
        assert_eq!(classify(&HELLO), Incoming::Hello);
        assert_eq!(classify(&[0; 4]), Incoming::Hello);
        assert_eq!(classify(&INIT), Incoming::Init);
        assert_eq!(classify(&[0; 8]), Incoming::Init);
        for len in [0, 1, 3, 5, 7, 9, MIN_CONTROL_DATAGRAM_BYTES] {
            assert_eq!(classify(&vec![0xFF; len]), Incoming::Message);
        }
    }

    #[test]
    fn a_cycle_allocates_nothing_once_the_buffers_have_grown() {
        let mut link = ControllerLink::new();
        let mut robot = ScriptedRobot::new("hrp4", 34);
        connect(&mut link, &mut robot);
        let mut out = Vec::new();
        let mut control = control_for("hrp4", 34, 0);
        let mut cycle = |link: &mut ControllerLink, out: &mut Vec<u8>| {
            link.on_datagram(&robot.tick()).expect("valid");
            link.reply(&mut control, out).expect("answerable");
        };
        cycle(&mut link, &mut out);
        cycle(&mut link, &mut out); // both sensors buffers have grown now
        let pointers = |link: &ControllerLink, out: &Vec<u8>| {
            let m = &link.sensors().robots[0].message;
            (out.as_ptr(), m.encoders.as_ptr(), m.force_sensors.as_ptr())
        };
        let mut seen = vec![pointers(&link, &out)];
        cycle(&mut link, &mut out);
        seen.push(pointers(&link, &out));
        for _ in 0..10 {
            cycle(&mut link, &mut out);
            let now = pointers(&link, &out);
            assert!(seen.contains(&now), "a buffer moved");
        }
    }
}
