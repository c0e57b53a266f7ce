//! What the whole-body IK is asked for: contact-surface poses and a centre-of-mass position.

use nalgebra::{Isometry3, Point3};

/// How a robot surface must sit on its target.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetMode {
    /// The surface frame must coincide with the target frame (6 task rows).
    Fixed,
    /// The surface must lie on the target's plane (its origin at zero height along the target's
    /// z axis) with its z axis along the target's: free to slide and turn in the plane (3 rows).
    Sliding,
}

/// A robot contact surface and where it must be.
#[derive(Clone, Debug, PartialEq)]
pub struct ContactTarget {
    /// Name of a surface of the robot description (e.g. `RightFoot`).
    pub surface: String,
    /// Target pose of the surface frame in the world; z is the normal into the robot, as for
    /// both the stance contacts and the robot's surfaces.
    pub pose_world_surface: Isometry3<f64>,
    pub mode: TargetMode,
}

/// Every target of one IK solve.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct IkTargets {
    pub contacts: Vec<ContactTarget>,
    /// Where the centre of mass must be (world, m); `None`: anywhere.
    pub com_world: Option<Point3<f64>>,
}

impl IkTargets {
    /// One target per stance contact, on the robot surface of the same name, with the contact's
    /// surface pose. Every target is [`TargetMode::Fixed`]: a stance is one instant, so a
    /// sliding contact is also where the stance puts it.
    pub fn from_stance(stance: &crate::stance::Stance, com_world: Option<Point3<f64>>) -> Self {
        Self {
            contacts: stance
                .contacts()
                .iter()
                .map(|c| ContactTarget {
                    surface: c.name.clone(),
                    pose_world_surface: c.pose_world_surface,
                    mode: TargetMode::Fixed,
                })
                .collect(),
            com_world,
        }
    }
}
