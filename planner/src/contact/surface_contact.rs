//! One contact of a stance: which limb touches where, on what, and how.

use nalgebra::{Isometry3, Point3, Rotation3};

use super::mode::ContactMode;
use super::properties::{FrictionCoefficient, NormalForceBounds, RectangleHalfExtents};
use crate::error::InvalidValue;

/// A rectangular surface contact. Its frame `pose_world_surface` is centred on the patch with z
/// along the surface normal, from the environment into the robot.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// Unique name in the stance, e.g. `RightFoot`.
    pub name: String,
    /// The robot limb that makes the contact, e.g. `right_foot`. At most one contact per limb.
    pub limb: String,
    pub pose_world_surface: Isometry3<f64>,
    pub half_extents: RectangleHalfExtents,
    pub friction: FrictionCoefficient,
    pub normal_force: NormalForceBounds,
    pub mode: ContactMode,
}

impl Contact {
    /// Becomes a copy of `source`, reusing this contact's name buffers (no allocation when they
    /// are long enough).
    pub fn assign_from(&mut self, source: &Contact) {
        self.name.clone_from(&source.name);
        self.limb.clone_from(&source.limb);
        self.pose_world_surface = source.pose_world_surface;
        self.half_extents = source.half_extents;
        self.friction = source.friction;
        self.normal_force = source.normal_force;
        self.mode = source.mode;
    }

    /// Checks the rules that tie the fields together (the fields check themselves).
    pub fn validate(&self) -> Result<(), InvalidValue> {
        if self.name.trim().is_empty() {
            return Err(InvalidValue::new("name", "must not be empty"));
        }
        if self.limb.trim().is_empty() {
            return Err(InvalidValue::new("limb", "must not be empty"));
        }
        if let ContactMode::Sliding(s) = &self.mode {
            if !self.normal_force.contains(s.normal_force_n()) {
                return Err(InvalidValue::new(
                    "mode.sliding.normal_force_n",
                    format!(
                        "{} N is outside the contact's normal_force_n bounds [{}, {}] N",
                        s.normal_force_n(),
                        self.normal_force.min_n(),
                        self.normal_force
                            .max_n()
                            .map_or("unbounded".to_owned(), |m| m.to_string()),
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Contact point `p_i` of eq. (2): the patch centre, in the world frame.
    pub fn position_world(&self) -> Point3<f64> {
        Point3::from(self.pose_world_surface.translation.vector)
    }

    /// Rotation `[R]_i` of eq. (3) from the surface frame to the world frame.
    pub fn rotation_world_surface(&self) -> Rotation3<f64> {
        self.pose_world_surface.rotation.to_rotation_matrix()
    }
}
