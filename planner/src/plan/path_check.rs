//! Check `path`: the whole-body IK reaches every swing and slide of a state along the way, not
//! only at its end: at every waypoint of its trajectories and at the midpoint between each two
//! (poses from [`super::Trajectory::sample`], the plan's one sampler), without self or
//! environment collision. Each sample is seeded with the previous sample's posture (the robot
//! moves continuously) and falls back to the half-sitting seed when that does not reach (a
//! failure reports the continued solve's shortfall).

use nalgebra::DVector;

use super::reachability::{state_targets, IkReachability};
use super::state::PlanState;
use super::trajectory::Trajectory;
use crate::ik::{describe_shortfalls, IkStatus};

/// The sample times of `t` (from the start of its state), s: every waypoint and the midpoint
/// between each two consecutive ones, in order.
pub fn sample_times_s(t: &Trajectory) -> Vec<f64> {
    let w = &t.waypoints;
    let mut times = Vec::with_capacity(2 * w.len());
    for (k, p) in w.iter().enumerate() {
        if k > 0 {
            times.push(0.5 * (w[k - 1].time_s + p.time_s));
        }
        times.push(p.time_s);
    }
    times
}

/// The sample times of all of `state`'s trajectories, merged, s.
fn state_sample_times_s(state: &PlanState) -> Vec<f64> {
    let mut times: Vec<f64> = state.trajectories.iter().flat_map(sample_times_s).collect();
    times.sort_by(f64::total_cmp);
    times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    times
}

/// `Ok`: how many samples were reached; `Err`: the first sample the IK does not reach or where
/// the posture collides, with the moving contacts, the sample's time and what fails.
pub fn check_paths(ik: &mut IkReachability<'_>, state: &PlanState) -> Result<String, String> {
    if state.trajectories.is_empty() {
        return Ok("no swing or slide".to_owned());
    }
    let moving: Vec<&str> = state
        .trajectories
        .iter()
        .map(|t| t.contact.as_str())
        .collect();
    let times = state_sample_times_s(state);
    let mut seed: Option<DVector<f64>> = None;
    for (k, &time_s) in times.iter().enumerate() {
        let targets = state_targets(state, Some(time_s));
        let mut result = ik.solve(&targets, seed.as_ref())?;
        if seed.is_some() && !result.is_reached() {
            let fresh = ik.solve(&targets, None)?;
            if fresh.is_reached() {
                result = fresh;
            }
        }
        let why = match &result.status {
            IkStatus::Reached => {
                seed = Some(result.q);
                continue;
            }
            IkStatus::Unreachable(short) => format!("unreachable: {}", describe_shortfalls(short)),
            IkStatus::Colliding(pair) => format!("colliding: {pair}"),
            IkStatus::SolverFailed(s) => format!("the IK's QP solver failed ({s:?})"),
        };
        return Err(format!(
            "{} at t = {time_s:.3} s (sample {} of {}): {why}",
            moving.join(", "),
            k + 1,
            times.len()
        ));
    }
    Ok(format!(
        "{} samples of {} reached (every waypoint and the midpoints between them)",
        times.len(),
        moving.join(", ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plan::{MotionLimits, Waypoint};

    #[test]
    fn samples_are_the_waypoints_and_the_midpoints_between_them() {
        let waypoint = |time_s: f64| Waypoint {
            time_s,
            position_world_m: [0.0; 3],
            rpy_world_rad: [0.0; 3],
        };
        let t = Trajectory {
            contact: "c".to_owned(),
            limits: MotionLimits {
                max_velocity_mps: 1.0,
                max_acceleration_mps2: 1.0,
                max_jerk_mps3: 1.0,
            },
            waypoints: vec![waypoint(0.0), waypoint(0.2), waypoint(0.6)],
        };
        assert_eq!(sample_times_s(&t), vec![0.0, 0.1, 0.2, 0.4, 0.6]);
    }
}
