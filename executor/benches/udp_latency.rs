//! Round trip of the HRP-4 link on loopback: the robot sends a sensors datagram, the controller's
//! [`UdpRobot`] (in its own thread) reads it and answers with a control datagram echoing its id, the
//! robot receives it. Timed from the robot's side, from the send to the receipt of the matching control.
//!
//! The controller does no control work (it sends the measured encoders back): this is the link's own
//! latency, two loopback hops plus decode, convert, clamp and encode on the controller.
//!
//! `cargo bench -p executor --bench udp_latency`: the percentiles and the mean over 100,000 timed
//! round trips, printed, then criterion's estimate (of the mean time per round trip).

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use executor::backend::{JointTargets, Robot};
use executor::udp::{
    decode_control_into, encode_sensors, ControlDatagram, ForceSensorReading, LinkModel,
    RobotAddress, SensorsDatagram, SensorsMessage, UdpRobot, UdpRobotOptions, HELLO, INIT,
};

/// Enough to last about a second, so that the percentiles see the machine's scheduling (a burst of
/// 10,000 round trips fits in a few scheduler slices and looks better than the link is).
const PERCENTILE_ROUND_TRIPS: usize = 100_000;

/// The robot's side, by hand: one socket, the handshake, then one sensors datagram per round trip.
struct RobotSide {
    socket: UdpSocket,
    controller: SocketAddr,
    sensors: SensorsDatagram,
    sensors_bytes: Vec<u8>,
    control: ControlDatagram,
    receive_buffer: Vec<u8>,
    next_id: u64,
}

impl RobotSide {
    fn round_trip(&mut self) -> Duration {
        let id = self.next_id;
        self.next_id += 1;
        self.sensors.robots[0].message.id = id;
        encode_sensors(&self.sensors, &mut self.sensors_bytes).expect("finite");
        let start = Instant::now();
        self.socket
            .send_to(&self.sensors_bytes, self.controller)
            .expect("send sensors");
        loop {
            let (length, _) = self
                .socket
                .recv_from(&mut self.receive_buffer)
                .expect("a control datagram");
            decode_control_into(&self.receive_buffer[..length], &mut self.control)
                .expect("valid control");
            if self.control.robots[0].message.id == id {
                return start.elapsed();
            }
        }
    }
}

fn connect() -> (RobotSide, std::thread::JoinHandle<()>) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    let robot = planner::robot::load_robot(&path, &Default::default()).expect("hrp4 loads");
    let link = LinkModel::from_robot(&robot);
    let socket = UdpSocket::bind("127.0.0.1:0").expect("bind");
    socket
        .set_read_timeout(Some(Duration::from_secs(5)))
        .expect("timeout");
    let address = RobotAddress::Single(socket.local_addr().expect("bound"));
    let message = SensorsMessage {
        encoders: vec![0.0; link.reference_joint_order.len()],
        force_sensors: link
            .force_sensors
            .iter()
            .map(|s| ForceSensorReading {
                name: s.wire_name.clone(),
                wrench: [1.0, 2.0, 190.0, 0.1, 0.2, 0.3],
            })
            .collect(),
        linear_acceleration: [0.0, 0.0, 9.81],
        ..SensorsMessage::default()
    };
    let controller = std::thread::spawn(move || {
        let options = UdpRobotOptions {
            watchdog_cycles: 400, // 2 s: criterion pauses between its phases
            ..UdpRobotOptions::default()
        };
        let mut robot = UdpRobot::connect(address, link, options).expect("connects");
        let mut targets = JointTargets {
            positions_rad: Vec::new(),
        };
        // Until the robot goes silent at the end of the bench.
        while let Ok(sensors) = robot.read_sensors() {
            targets
                .positions_rad
                .clone_from(&sensors.joint_positions_rad);
            if robot.write_targets(&targets).is_err() {
                break;
            }
        }
    });
    let mut buffer = vec![0u8; 65_536];
    let (length, from) = socket.recv_from(&mut buffer).expect("hello");
    assert_eq!(&buffer[..length], &HELLO);
    let mut robot = RobotSide {
        socket,
        controller: from,
        sensors: SensorsDatagram::single("hrp4", message),
        sensors_bytes: Vec::new(),
        control: ControlDatagram::default(),
        receive_buffer: buffer,
        next_id: 0,
    };
    encode_sensors(&robot.sensors, &mut robot.sensors_bytes).expect("finite");
    robot
        .socket
        .send_to(&robot.sensors_bytes, from)
        .expect("hello answer");
    let (length, _) = robot
        .socket
        .recv_from(&mut robot.receive_buffer)
        .expect("init");
    assert_eq!(&robot.receive_buffer[..length], &INIT);
    (robot, controller)
}

fn percentile(sorted: &[Duration], p: f64) -> Duration {
    let index = ((sorted.len() - 1) as f64 * p).round() as usize;
    sorted[index]
}

fn udp_latency(c: &mut Criterion) {
    let (mut robot, controller) = connect();
    println!(
        "sensors datagram {} bytes (34 joints, 4 force sensors)",
        robot.sensors_bytes.len()
    );
    for _ in 0..1000 {
        robot.round_trip(); // warm-up
    }
    let mut times: Vec<Duration> = (0..PERCENTILE_ROUND_TRIPS)
        .map(|_| robot.round_trip())
        .collect();
    times.sort();
    let micros = |d: Duration| d.as_secs_f64() * 1e6;
    let mean = times.iter().sum::<Duration>() / times.len() as u32;
    println!(
        "udp round trip over {} round trips: mean {:.1} µs, median {:.1} µs, p90 {:.1} µs, \
         p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
        times.len(),
        micros(mean),
        micros(percentile(&times, 0.5)),
        micros(percentile(&times, 0.9)),
        micros(percentile(&times, 0.99)),
        micros(percentile(&times, 0.999)),
        micros(times[times.len() - 1]),
    );
    c.bench_function("udp_round_trip_sensors_to_control", |b| {
        b.iter_custom(|iterations| (0..iterations).map(|_| robot.round_trip()).sum())
    });
    drop(robot); // silent: the controller's watchdog ends its thread
    controller.join().expect("controller thread");
}

criterion_group!(benches, udp_latency);
criterion_main!(benches);
