//! Timed waypoints of a swinging or sliding contact, with the limits they were timed with.

use serde::{Deserialize, Serialize};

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
