//! What a scenario asks of the robot: an ordered list of goal steps, each made of tasks done together.

use serde::{Deserialize, Serialize};

use crate::stance::{ComFile, ContactFile};

/// One step of the goal; its tasks are achieved together (e.g. both hands wiping at once), and
/// the steps in the order given.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GoalStepFile {
    /// Name of the step, used for the plan's state names (e.g. `co_wiping`).
    pub name: String,
    pub tasks: Vec<TaskFile>,
}

/// One task of a goal step.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum TaskFile {
    /// Reach this whole stance (contacts with modes, CoM) — the stance file's types.
    Stance {
        com: ComFile,
        contacts: Vec<ContactFile>,
    },
    /// Put a limb on a surface at a placement (within a tolerance), at a normal force.
    Place(PlacementFile),
    /// Lift a limb off its surface.
    Release { limb: String },
    /// Wipe a circle of radius R on surface S with limb L at normal force F.
    WipeCircle(WipeCircleFile),
    /// Slide a limb along its surface by a displacement in the surface frame.
    Slide(SlideFile),
    /// Bring the CoM into an axis-aligned box.
    ComRegion {
        min_world_m: [f64; 3],
        max_world_m: [f64; 3],
    },
}

/// A target limb placement.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementFile {
    pub limb: String,
    pub surface: String,
    /// Centre of the contact patch (world, m); it must lie on the surface.
    pub position_world_m: [f64; 3],
    /// Yaw of the patch about the surface normal, relative to the surface frame (rad).
    #[serde(default)]
    pub yaw_surface_rad: f64,
    /// How far from `position_world_m` the planner may put the patch (m).
    #[serde(default)]
    pub tolerance_m: f64,
    /// Normal force to reach on landing (N); the state completes when reached.
    pub normal_force_n: f64,
    /// Approach speed along the normal for the last centimetres (m/s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub approach_speed_mps: Option<f64>,
    /// Time budget of the swing (s).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duration_s: Option<f64>,
}

/// A circle to wipe with a sliding limb.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WipeCircleFile {
    pub limb: String,
    pub surface: String,
    pub radius_m: f64,
    /// Normal force held while wiping (N).
    pub normal_force_n: f64,
    /// Time of one circle (s).
    pub period_s: f64,
    #[serde(default = "one")]
    pub turns: u32,
    #[serde(default)]
    pub direction: Rotation,
}

fn one() -> u32 {
    1
}

/// Sense of a circle seen from the surface normal (+z of the surface frame).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Rotation {
    #[default]
    CounterClockwise,
    Clockwise,
}

/// A straight slide of a limb on its surface.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlideFile {
    pub limb: String,
    /// Displacement in the surface frame's x–y plane (m).
    pub displacement_local_m: [f64; 2],
    /// Normal force held while sliding (N).
    pub normal_force_n: f64,
    pub duration_s: f64,
}

impl TaskFile {
    /// The limb the task moves, if one.
    pub fn limb(&self) -> Option<&str> {
        match self {
            TaskFile::Place(p) => Some(&p.limb),
            TaskFile::Release { limb } => Some(limb),
            TaskFile::WipeCircle(w) => Some(&w.limb),
            TaskFile::Slide(s) => Some(&s.limb),
            TaskFile::Stance { .. } | TaskFile::ComRegion { .. } => None,
        }
    }
}
