//! Before a plan runs on hardware: a slow move from the measured encoders to the plan's first
//! posture, so the controller starts where the plan starts.

use std::sync::atomic::{AtomicBool, Ordering};

use crate::backend::{BackendError, JointTargets, Robot};

/// How the move went.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StartupMotion {
    /// Largest joint distance covered, rad.
    pub largest_move_rad: f64,
    pub duration_s: f64,
    pub cycles: u64,
    /// False when `stop` was raised before the posture was reached.
    pub reached: bool,
}

/// Moves every joint from its first measured angle to `target_rad` along a straight line in
/// joint space, at most `max_speed_radps` for the joint that moves most (all joints arrive
/// together), then holds one more cycle. One `read_sensors` / `write_targets` per cycle.
pub fn move_to_posture<R: Robot + ?Sized>(
    robot: &mut R,
    target_rad: &[f64],
    max_speed_radps: f64,
    stop: &AtomicBool,
) -> Result<StartupMotion, BackendError> {
    let n = robot.joint_names().len();
    if target_rad.len() != n {
        return Err(BackendError::InvalidTargets(format!(
            "start posture has {} joints, the robot {n}",
            target_rad.len()
        )));
    }
    if !(max_speed_radps.is_finite() && max_speed_radps > 0.0) {
        return Err(BackendError::InvalidTargets(format!(
            "start speed {max_speed_radps} rad/s: must be finite and > 0"
        )));
    }
    let dt = robot.control_period_s();
    let start: Vec<f64> = robot.read_sensors()?.joint_positions_rad.clone();
    if start.len() != n {
        return Err(BackendError::Link(format!(
            "the robot reports {} encoders for {n} joints",
            start.len()
        )));
    }
    let largest = start
        .iter()
        .zip(target_rad)
        .map(|(a, b)| (b - a).abs())
        .fold(0.0, f64::max);
    let duration_s = largest / max_speed_radps;
    // (A move of exactly k periods, up to rounding, takes k periods.)
    let steps = ((duration_s / dt - 1e-9).ceil() as u64).max(1);
    let mut targets = JointTargets {
        positions_rad: start.clone(),
    };
    let mut cycles = 0;
    for k in 1..=steps + 1 {
        if k > 1 {
            robot.read_sensors()?;
        }
        if stop.load(Ordering::Relaxed) {
            return Ok(StartupMotion {
                largest_move_rad: largest,
                duration_s: cycles as f64 * dt,
                cycles,
                reached: false,
            });
        }
        let s = (k.min(steps) as f64) / steps as f64;
        for ((t, a), b) in targets.positions_rad.iter_mut().zip(&start).zip(target_rad) {
            *t = a + s * (b - a);
        }
        robot.write_targets(&targets)?;
        cycles += 1;
    }
    Ok(StartupMotion {
        largest_move_rad: largest,
        duration_s: cycles as f64 * dt,
        cycles,
        reached: true,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::udp::test_robot::TestRobot;

    fn robot() -> TestRobot {
        let names = (0..5).map(|i| format!("J{i}")).collect();
        // τ = 1 µs: the joints follow their targets within a period.
        TestRobot::new(names, vec![0.1, -0.2, 0.0, 0.3, 0.0], 0.005, 1e-6)
    }

    #[test]
    fn joints_arrive_together_at_the_speed_limit() {
        let mut robot = robot();
        let n = robot.joint_names().len();
        let start = robot.read_sensors().unwrap().joint_positions_rad.clone();
        let mut target = start.clone();
        target[0] += 0.2;
        target[n - 1] -= 0.05;
        let stop = AtomicBool::new(false);
        let motion = move_to_posture(&mut robot, &target, 0.1, &stop).unwrap();
        assert!(motion.reached);
        // 0.2 rad at 0.1 rad/s: 2 s (+ the hold cycle).
        assert!((motion.duration_s - 2.005).abs() < 1e-9, "{motion:?}");
        assert!((robot.targets_rad()[0] - target[0]).abs() < 1e-12);
        assert!((robot.targets_rad()[n - 1] - target[n - 1]).abs() < 1e-12);
        // Never faster than the limit: 401 writes for 0.2 rad at 0.1 rad/s × 5 ms.
        assert_eq!(robot.writes(), 401);
    }

    #[test]
    fn wrong_length_and_bad_speed_are_refused() {
        let mut robot = robot();
        let stop = AtomicBool::new(false);
        assert!(move_to_posture(&mut robot, &[0.0], 0.1, &stop).is_err());
        let n = robot.joint_names().len();
        assert!(move_to_posture(&mut robot, &vec![0.0; n], f64::NAN, &stop).is_err());
    }
}
