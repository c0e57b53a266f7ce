//! The control loop on a [`Robot`] backend: one controller cycle per control period until the
//! plan ends, fails or safety stops it.

use super::controller::Controller;
use super::error::ControlError;
use super::output::{CycleOutput, CycleStatus};
use crate::backend::Robot;

/// Options of [`run`].
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Keep cycling (holding the targets) this long after the run ends, s: lets a simulation
    /// show that a stopped robot stays up.
    pub hold_after_end_s: f64,
    /// Give up after this much robot time, s (a plan that never ends).
    pub max_duration_s: f64,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self {
            hold_after_end_s: 0.0,
            max_duration_s: 3600.0,
        }
    }
}

/// How a run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    /// The final status (never `Running` unless `max_duration_s` ran out).
    pub status: CycleStatus,
    pub cycles: u64,
    pub duration_s: f64,
}

/// Runs `controller` on `robot`: `read_sensors`, `cycle`, `write_targets`, until the plan
/// completes, fails or a safety stop fires (then holds for `hold_after_end_s`). `observe` sees
/// every cycle's output with the cycle's encoder angles and the robot (a logger reads a
/// simulator's ground truth from it), before the targets are written; it returns `false` to end
/// the run after this cycle's targets (Ctrl-C). Backend errors end the run as errors.
pub fn run<R: Robot + ?Sized>(
    robot: &mut R,
    controller: &mut Controller,
    options: &RunOptions,
    mut observe: impl FnMut(&CycleOutput, &[f64], &R) -> bool,
) -> Result<RunSummary, ControlError> {
    if robot.joint_names() != controller.joint_names() {
        let first = robot
            .joint_names()
            .iter()
            .zip(controller.joint_names())
            .position(|(a, b)| a != b)
            .unwrap_or(
                robot
                    .joint_names()
                    .len()
                    .min(controller.joint_names().len()),
            );
        return Err(ControlError::JointMismatch(format!(
            "the robot has {} joints, the controller {}; first difference at index {first}",
            robot.joint_names().len(),
            controller.joint_names().len()
        )));
    }
    let dt_robot = robot.control_period_s();
    let dt = controller.settings().control_period_s;
    if (dt_robot - dt).abs() > 1e-9 {
        return Err(ControlError::invalid(
            "control_period_s",
            format!("the controller runs at {dt} s, the robot at {dt_robot} s"),
        ));
    }
    let mut ended_at: Option<f64> = None;
    let mut cycles = 0;
    let mut encoders_rad = Vec::with_capacity(robot.joint_names().len());
    loop {
        let sensors = robot.read_sensors()?;
        let time = sensors.time_s;
        encoders_rad.clear();
        encoders_rad.extend_from_slice(&sensors.joint_positions_rad);
        let output = controller.cycle(sensors);
        cycles += 1;
        let go_on = observe(output, &encoders_rad, robot);
        robot.write_targets(&output.targets)?;
        let status = output.status.clone();
        if status.is_final() && ended_at.is_none() {
            ended_at = Some(time);
        }
        let over = !go_on
            || match ended_at {
                Some(t) => time - t >= options.hold_after_end_s,
                None => time >= options.max_duration_s,
            };
        if over {
            return Ok(RunSummary {
                status,
                cycles,
                duration_s: time,
            });
        }
    }
}
