//! Timed waypoints of a swinging or sliding contact, with the limits they were timed with.

use nalgebra::{Isometry3, Vector3};
use serde::{Deserialize, Serialize};

use super::contact::pose_from_file;

/// The motion of one contact's patch during a state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// The contact (patch) that moves: a sliding contact of the state, or the contact an
    /// `add_contact` state adds (its limb's swing).
    pub contact: String,
    /// The limits the waypoints were timed with.
    pub limits: MotionLimits,
    /// At least two waypoints, times strictly increasing from 0 to at most the state's duration.
    pub waypoints: Vec<Waypoint>,
}

/// Cartesian limits of the patch centre's motion.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct MotionLimits {
    pub max_velocity_mps: f64,
    pub max_acceleration_mps2: f64,
    pub max_jerk_mps3: f64,
}

/// The patch pose at one instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// Time from the start of the state, s.
    pub time_s: f64,
    /// Patch centre (world, m).
    pub position_world_m: [f64; 3],
    /// Patch orientation `[roll, pitch, yaw]` (rad).
    pub rpy_world_rad: [f64; 3],
}

/// A trajectory evaluated at one instant: the patch's pose and velocity, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrajectorySample {
    pub pose_world_patch: Isometry3<f64>,
    pub linear_velocity_world_mps: Vector3<f64>,
    pub angular_velocity_world_radps: Vector3<f64>,
    /// Before the trajectory's last waypoint; from it on the pose is held, at rest.
    pub active: bool,
}

impl Trajectory {
    /// The patch at `time_s` from the start of the state: linear between waypoints (positions
    /// and `[roll, pitch, yaw]`) at the segment's constant velocity (at a waypoint, the segment
    /// that starts there; at the last one, the last segment's); before the first waypoint its
    /// pose, after the last one its pose at rest. The one sampler of a plan's trajectories:
    /// the search, `planner validate`, `planner preview` and the executor all call it, so what
    /// validate certifies is what the executor runs.
    pub fn sample_at(&self, time_s: f64) -> TrajectorySample {
        let w = &self.waypoints;
        // A loaded plan has ≥ 2 waypoints with increasing times; a shorter one is held.
        if w.len() < 2 {
            let (p, rpy) = w
                .first()
                .map(|w| (w.position_world_m, w.rpy_world_rad))
                .unwrap_or_default();
            return TrajectorySample {
                pose_world_patch: pose_from_file(p, rpy),
                linear_velocity_world_mps: Vector3::zeros(),
                angular_velocity_world_radps: Vector3::zeros(),
                active: false,
            };
        }
        let last = w.len() - 1;
        let active = time_s < w[last].time_s;
        let k = (0..last)
            .find(|&k| time_s < w[k + 1].time_s)
            .unwrap_or(last - 1);
        let (a, b) = (&w[k], &w[k + 1]);
        let dt = b.time_s - a.time_s;
        let s = if dt > 0.0 {
            ((time_s - a.time_s) / dt).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let lerp = |x: [f64; 3], y: [f64; 3]| [0, 1, 2].map(|i| x[i] + (y[i] - x[i]) * s);
        let pose = pose_from_file(
            lerp(a.position_world_m, b.position_world_m),
            lerp(a.rpy_world_rad, b.rpy_world_rad),
        );
        // Through the last waypoint's instant the patch moves at its last segment's velocity
        // (the limit from inside the state, where `planner validate` checks a slide's stored
        // force); after it, at rest.
        let (v, w_ang) = if time_s <= w[last].time_s && dt > 0.0 {
            let ra = pose_from_file(a.position_world_m, a.rpy_world_rad).rotation;
            let rb = pose_from_file(b.position_world_m, b.rpy_world_rad).rotation;
            (
                (Vector3::from(b.position_world_m) - Vector3::from(a.position_world_m)) / dt,
                (rb * ra.inverse()).scaled_axis() / dt,
            )
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        TrajectorySample {
            pose_world_patch: pose,
            linear_velocity_world_mps: v,
            angular_velocity_world_radps: w_ang,
            active,
        }
    }

    /// [`Self::sample_at`]'s pose and linear velocity (world, m/s).
    pub fn sample(&self, time_s: f64) -> (Isometry3<f64>, Vector3<f64>) {
        let s = self.sample_at(time_s);
        (s.pose_world_patch, s.linear_velocity_world_mps)
    }

    /// Time of the last waypoint (from the start of the state), s.
    pub fn end_time_s(&self) -> f64 {
        self.waypoints.last().map_or(0.0, |w| w.time_s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_trajectory_interpolates_its_waypoints_and_rests_after_the_last() {
        let traj = Trajectory {
            contact: "X".into(),
            limits: MotionLimits {
                max_velocity_mps: 1.0,
                max_acceleration_mps2: 1.0,
                max_jerk_mps3: 1.0,
            },
            waypoints: vec![
                Waypoint {
                    time_s: 0.0,
                    position_world_m: [0.0, 0.0, 0.0],
                    rpy_world_rad: [0.0, 0.0, 0.0],
                },
                Waypoint {
                    time_s: 2.0,
                    position_world_m: [0.2, 0.0, -0.1],
                    rpy_world_rad: [0.0, 0.0, 0.4],
                },
            ],
        };
        let s = traj.sample_at(0.5);
        assert!(s.active);
        assert!(
            (s.pose_world_patch.translation.vector - Vector3::new(0.05, 0.0, -0.025)).norm()
                < 1e-12
        );
        assert!((s.linear_velocity_world_mps - Vector3::new(0.1, 0.0, -0.05)).norm() < 1e-12);
        assert!((s.angular_velocity_world_radps - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-12);
        // A finite difference of the pose agrees with the velocity.
        let a = traj.sample_at(0.7).pose_world_patch;
        let b = traj.sample_at(0.7 + 1e-6).pose_world_patch;
        assert!(
            ((b.translation.vector - a.translation.vector) / 1e-6 - s.linear_velocity_world_mps)
                .norm()
                < 1e-6
        );
        // At the last waypoint: there, still moving (the limit from inside); after it, at rest.
        let at_end = traj.sample_at(2.0);
        assert!(!at_end.active);
        assert!((at_end.linear_velocity_world_mps - Vector3::new(0.1, 0.0, -0.05)).norm() < 1e-12);
        let after = traj.sample_at(3.0);
        assert!(!after.active && after.linear_velocity_world_mps == Vector3::zeros());
        assert!(
            (after.pose_world_patch.translation.vector - Vector3::new(0.2, 0.0, -0.1)).norm()
                < 1e-12
        );
        assert_eq!(
            traj.sample(0.5),
            (s.pose_world_patch, s.linear_velocity_world_mps)
        );
    }
}
