//! A contact of a plan state: where it is, on which surface, its mode and its force targets.

use serde::{Deserialize, Serialize};

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use crate::contact::Contact;
use crate::error::InvalidValue;
use crate::stance::{ContactFile, ModeFile, NormalForceFile};

/// A contact of a state's contact set. The surface frame convention is the stance file's:
/// origin at the patch centre, z along the surface normal, into the robot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanContact {
    /// Name of the robot's contact surface, e.g. `RightFoot`.
    pub name: String,
    /// The limb making the contact, e.g. `right_foot`.
    pub limb: String,
    /// Name of the environment surface (in the plan's `surfaces`) the patch lies on.
    pub surface: String,
    /// Patch centre at the end of the state (world, m).
    pub position_world_m: [f64; 3],
    /// Patch orientation at the end of the state, `[roll, pitch, yaw]` (rad).
    pub rpy_world_rad: [f64; 3],
    /// Half-extents of the rectangular patch along its x and y axes, m.
    pub half_extents_m: [f64; 2],
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Bounds on the normal force, N (default: `min` 0, unbounded above).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force_bounds_n: Option<NormalForceFile>,
    pub mode: PlanContactMode,
    /// The contact force the planner expects, in the surface frame (z = normal), N: from the
    /// Chebyshev QP, or the regulated normal force with the friction it implies.
    pub force_target_local_n: [f64; 3],
    /// When present, the executor regulates the normal force (admittance) to this target;
    /// otherwise the normal force is whatever the balance distributes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force: Option<NormalForceTarget>,
}

/// How a contact behaves during the state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum PlanContactMode {
    /// Sticking.
    Fixed,
    /// Sliding along its surface: its velocity comes from the state's trajectory for it (at
    /// rest without one, e.g. just after `fixed_to_sliding`).
    Sliding,
}

/// A regulated normal force, ramped linearly from `from_n` to `target_n` over `ramp_duration_s`
/// from the start of the state, then held.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct NormalForceTarget {
    /// Normal force at the end of the ramp, N.
    pub target_n: f64,
    /// Normal force at the start of the state, N (default: `target_n`, no ramp).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub from_n: Option<f64>,
    /// Duration of the ramp, s (default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub ramp_duration_s: f64,
    /// How close the measured force must come to count as reached, N.
    pub tolerance_n: f64,
}

fn is_zero(x: &f64) -> bool {
    *x == 0.0
}

impl NormalForceTarget {
    /// The normal force at the start of the state, N.
    pub fn start_n(&self) -> f64 {
        self.from_n.unwrap_or(self.target_n)
    }

    /// The regulated force `time_s` into the state, N: the linear ramp from [`Self::start_n`]
    /// over `ramp_duration_s`, then the target.
    pub fn at_n(&self, time_s: f64) -> f64 {
        self.ramped_from_n(self.start_n(), time_s)
    }

    /// [`Self::at_n`] with the ramp starting from `start_n` instead (e.g. a measured force).
    pub fn ramped_from_n(&self, start_n: f64, time_s: f64) -> f64 {
        if self.ramp_duration_s <= 0.0 || time_s >= self.ramp_duration_s {
            self.target_n
        } else {
            start_n + (self.target_n - start_n) * (time_s / self.ramp_duration_s).max(0.0)
        }
    }
}

impl PlanContact {
    /// The patch pose `pose_world_surface` at the end of the state.
    pub fn pose_world_surface(&self) -> Isometry3<f64> {
        pose_from_file(self.position_world_m, self.rpy_world_rad)
    }

    /// The balance core's contact, fixed, with the file's bounds; or the invalid field.
    pub fn to_fixed_contact(&self) -> Result<Contact, InvalidValue> {
        ContactFile {
            name: self.name.clone(),
            limb: self.limb.clone(),
            position_world_m: self.position_world_m,
            rpy_world_rad: self.rpy_world_rad,
            half_extents_m: self.half_extents_m,
            friction: self.friction,
            normal_force_n: self.normal_force_bounds_n,
            mode: ModeFile::Fixed,
        }
        .to_contact()
        .map_err(|e| {
            if e.field == "normal_force_n" || e.field.starts_with("normal_force_n.") {
                InvalidValue::new(
                    e.field
                        .replacen("normal_force_n", "normal_force_bounds_n", 1),
                    e.problem,
                )
            } else {
                e
            }
        })
    }
}

/// A pose from a file's position and `[roll, pitch, yaw]` (`R = Rz·Ry·Rx`).
pub fn pose_from_file(position_world_m: [f64; 3], rpy_world_rad: [f64; 3]) -> Isometry3<f64> {
    let [roll, pitch, yaw] = rpy_world_rad;
    Isometry3::from_parts(
        Translation3::from(Vector3::from(position_world_m)),
        UnitQuaternion::from_euler_angles(roll, pitch, yaw),
    )
}
