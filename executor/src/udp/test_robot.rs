//! A scripted robot for link tests: joints follow their targets as a first-order lag, force sensors
//! and IMU read fixed values. Public so that end-to-end tests can put it behind a [`super::RobotServer`].

use nalgebra::{UnitQuaternion, Vector3};

use crate::backend::{BackendError, ForceSensorReading, ImuReading, JointTargets, Robot, Sensors};

/// A robot whose joints move towards their targets at a first-order rate:
/// `q ← q + (q_target − q)·(1 − e^(−T/τ))` per control period `T`, time constant `τ`.
#[derive(Clone, Debug)]
pub struct TestRobot {
    joint_names: Vec<String>,
    control_period_s: f64,
    /// `1 − e^(−T/τ)`.
    gain: f64,
    positions_rad: Vec<f64>,
    targets_rad: Vec<f64>,
    sensors: Sensors,
    cycle: u64,
    /// `write_targets` calls.
    writes: u64,
}

impl TestRobot {
    /// `joint_names` at `start_rad`, targets at the start; HRP-4's four force sensors reading a
    /// standing robot's wrenches, IMU level and still.
    pub fn new(
        joint_names: Vec<String>,
        start_rad: Vec<f64>,
        control_period_s: f64,
        time_constant_s: f64,
    ) -> Self {
        assert_eq!(
            joint_names.len(),
            start_rad.len(),
            "one start angle per joint"
        );
        let reading = |name: &str, fz: f64| ForceSensorReading {
            name: name.into(),
            force_sensor_n: Vector3::new(1.5, -0.5, fz),
            torque_sensor_nm: Vector3::new(0.25, -0.75, 0.05),
        };
        let mut sensors = Sensors::empty();
        sensors.force_sensors = vec![
            reading("RightFootForceSensor", 191.0),
            reading("LeftFootForceSensor", 189.0),
            reading("RightHandForceSensor", 0.0),
            reading("LeftHandForceSensor", 0.0),
        ];
        sensors.imu = ImuReading {
            orientation_world_imu: UnitQuaternion::from_euler_angles(0.01, -0.02, 0.3),
            angular_velocity_imu_radps: Vector3::new(0.001, -0.002, 0.0),
            linear_acceleration_imu_mps2: Vector3::new(0.0, 0.0, 9.80665),
        };
        Self {
            gain: 1.0 - (-control_period_s / time_constant_s).exp(),
            targets_rad: start_rad.clone(),
            positions_rad: start_rad,
            joint_names,
            control_period_s,
            sensors,
            cycle: 0,
            writes: 0,
        }
    }

    /// The joints' current angles.
    pub fn positions_rad(&self) -> &[f64] {
        &self.positions_rad
    }

    /// The targets last written.
    pub fn targets_rad(&self) -> &[f64] {
        &self.targets_rad
    }

    /// Control periods simulated (one per `write_targets`).
    pub fn writes(&self) -> u64 {
        self.writes
    }

    /// The fixed force-sensor and IMU readings, to compare with what went over the link.
    pub fn fixed_readings(&self) -> (&[ForceSensorReading], &ImuReading) {
        (&self.sensors.force_sensors, &self.sensors.imu)
    }
}

impl Robot for TestRobot {
    fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    fn control_period_s(&self) -> f64 {
        self.control_period_s
    }

    fn read_sensors(&mut self) -> Result<&Sensors, BackendError> {
        self.sensors.cycle = self.cycle;
        self.sensors.time_s = self.cycle as f64 * self.control_period_s;
        self.sensors
            .joint_positions_rad
            .clone_from(&self.positions_rad);
        Ok(&self.sensors)
    }

    fn write_targets(&mut self, targets: &JointTargets) -> Result<(), BackendError> {
        if targets.positions_rad.len() != self.joint_names.len() {
            return Err(BackendError::InvalidTargets(format!(
                "{} targets for {} joints",
                targets.positions_rad.len(),
                self.joint_names.len()
            )));
        }
        if targets.positions_rad.iter().any(|v| !v.is_finite()) {
            return Err(BackendError::InvalidTargets("a non-finite target".into()));
        }
        self.targets_rad.clone_from(&targets.positions_rad);
        for (q, target) in self.positions_rad.iter_mut().zip(&self.targets_rad) {
            *q += (target - *q) * self.gain;
        }
        self.cycle += 1;
        self.writes += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn joints_follow_a_first_order_lag() {
        let mut robot = TestRobot::new(vec!["a".into()], vec![0.0], 0.005, 0.05);
        let targets = JointTargets {
            positions_rad: vec![1.0],
        };
        for _ in 0..10 {
            robot.read_sensors().expect("sensors");
            robot.write_targets(&targets).expect("valid");
        }
        // After t = 10 T = τ: 1 − e^(−1).
        let expected = 1.0 - (-1.0f64).exp();
        assert!((robot.positions_rad()[0] - expected).abs() < 1e-12);
        assert_eq!(robot.read_sensors().expect("sensors").cycle, 10);
        assert!(robot
            .write_targets(&JointTargets {
                positions_rad: vec![]
            })
            .is_err());
    }
}
