//! A node of the stance graph: the contact set with modes and regulated forces, the CoM target,
//! the posture found for it, and how far through the goal it is.

use nalgebra::{DVector, Isometry3, Vector2};

use crate::contact::{Contact, ContactMode, NormalForceBounds, SlidingMotion};
use crate::plan::{pose_from_file, NormalForceTarget, PlanContact, PlanContactMode, PlanState};
use crate::stance::{ContactFile, ModeFile, NormalForceFile};

/// Rpy of a pose, `[roll, pitch, yaw]` with `R = Rz·Ry·Rx` (the plan files' convention).
pub fn rpy_of(pose: &Isometry3<f64>) -> [f64; 3] {
    let (r, p, y) = pose.rotation.euler_angles();
    [r, p, y]
}

/// A limb just released from its contact, lifted off along the surface's normal (as the
/// executor lifts a removed contact): the removal's IK holds it there, and a swing of that limb
/// right after the removal starts there.
#[derive(Clone, Debug, PartialEq)]
pub struct FreeLimb {
    pub limb: String,
    /// The robot's contact surface on that limb, e.g. `LeftFoot`.
    pub surface_name: String,
    pub pose_world_patch: Isometry3<f64>,
}

/// A contact of a stance-graph node.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeContact {
    /// The robot's contact surface, e.g. `RightFoot`.
    pub name: String,
    pub limb: String,
    /// Index of the environment surface in the scenario's `surfaces`.
    pub surface: usize,
    pub pose_world_patch: Isometry3<f64>,
    pub half_extents_m: [f64; 2],
    pub friction: f64,
    pub bounds_n: Option<NormalForceFile>,
    pub sliding: bool,
    /// The regulated normal force at the end of the last state, if regulated.
    pub regulated: Option<NormalForceTarget>,
    /// Force target of the last state (surface frame), N.
    pub force_local_n: [f64; 3],
    /// Placed by the search to help the balance (no task asked for it): its force is left to
    /// the balance once it has landed.
    pub auxiliary: bool,
}

impl NodeContact {
    /// The balance core's contact: fixed, or sliding with `velocity_local` at the normal force
    /// `regulated_n`; the normal force regulated in `band_n` (target, tolerance; N) when given.
    pub fn to_contact(
        &self,
        pose: &Isometry3<f64>,
        band_n: Option<(f64, f64)>,
        sliding: Option<(Vector2<f64>, f64)>,
    ) -> Result<Contact, String> {
        let mut c = ContactFile {
            name: self.name.clone(),
            limb: self.limb.clone(),
            position_world_m: pose.translation.vector.into(),
            rpy_world_rad: rpy_of(pose),
            half_extents_m: self.half_extents_m,
            friction: self.friction,
            normal_force_n: self.bounds_n,
            mode: ModeFile::Fixed,
        }
        .to_contact()
        .map_err(|e| format!("{}: {e}", self.name))?;
        // Exactly the pose (no round trip through rpy).
        c.pose_world_surface = *pose;
        if let Some((target_n, tolerance_n)) = band_n {
            c.normal_force = NormalForceBounds::regulated(target_n, tolerance_n)
                .map_err(|e| format!("{}: {e}", self.name))?;
        }
        if let Some((v, f_n)) = sliding {
            c.mode = ContactMode::Sliding(
                SlidingMotion::new(v, f_n).map_err(|e| format!("{}: {e}", self.name))?,
            );
        }
        Ok(c)
    }

    /// The plan's contact for the end of a state.
    pub fn to_plan(&self, surfaces: &[crate::scenario::Surface]) -> PlanContact {
        PlanContact {
            name: self.name.clone(),
            limb: self.limb.clone(),
            surface: surfaces[self.surface].name.clone(),
            position_world_m: self.pose_world_patch.translation.vector.into(),
            rpy_world_rad: rpy_of(&self.pose_world_patch),
            half_extents_m: self.half_extents_m,
            friction: self.friction,
            normal_force_bounds_n: self.bounds_n,
            mode: if self.sliding {
                PlanContactMode::Sliding
            } else {
                PlanContactMode::Fixed
            },
            force_target_local_n: self.force_local_n,
            normal_force: self.regulated,
        }
    }

    /// The pose as the plan file stores it (through rpy), so that the next state's continuity
    /// is exact.
    pub fn canonical_pose(pose: &Isometry3<f64>) -> Isometry3<f64> {
        pose_from_file(pose.translation.vector.into(), rpy_of(pose))
    }
}

/// A node of the search.
#[derive(Clone, Debug)]
pub struct Node {
    pub contacts: Vec<NodeContact>,
    pub com_world_m: [f64; 3],
    /// The whole-body posture of the last state's end.
    pub q: DVector<f64>,
    /// Limbs released by the last state, if it was a removal (a limb free for longer is
    /// placed by the IK).
    pub free_limbs: Vec<FreeLimb>,
    /// Limbs with a contact surface that have not touched anything yet, at their pose in the
    /// start posture: the executor holds such a limb there, in the world, until its swing.
    pub idle_limbs: Vec<FreeLimb>,
    /// Index of the goal step being worked on (`goal.len()`: done).
    pub step: usize,
    /// Tasks of the current step already achieved (bit i: task i).
    pub done: u64,
    /// The plan states of the move that led here (empty for the start).
    pub states: Vec<PlanState>,
    pub parent: Option<usize>,
    /// Moves from the start.
    pub moves: usize,
    /// What the move was, for progress and reports.
    pub label: String,
    /// The move from the parent and the task bits it achieves, while the node is unverified
    /// (generated without the `path` check, [`super::lazy`]); `None` once verified.
    pub unverified: Option<(super::moves::Move, u64)>,
}

impl Node {
    pub fn contact(&self, limb: &str) -> Option<&NodeContact> {
        self.contacts.iter().find(|c| c.limb == limb)
    }

    /// A key that identifies the stance up to 1 mm / 1 mrad, for duplicate detection.
    pub fn key(&self) -> String {
        let mut parts: Vec<String> = self
            .contacts
            .iter()
            .map(|c| {
                let p = c.pose_world_patch.translation.vector;
                let r = rpy_of(&c.pose_world_patch);
                format!(
                    "{}@{}:{:.3},{:.3},{:.3}/{:.3},{:.3},{:.3}/{}/{:?}",
                    c.limb,
                    c.surface,
                    p.x,
                    p.y,
                    p.z,
                    r[0],
                    r[1],
                    r[2],
                    c.sliding,
                    c.regulated.map(|t| (t.target_n * 10.0).round() as i64)
                )
            })
            .collect();
        parts.sort();
        format!("{}|{}|{}", self.step, self.done, parts.join(";"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rpy_of_inverts_the_plan_files_convention() {
        let rpy = [0.3, -0.873, -0.4];
        let pose = pose_from_file([0.1, 0.2, 0.3], rpy);
        let back = rpy_of(&pose);
        for (a, b) in rpy.iter().zip(back) {
            assert!((a - b).abs() < 1e-12);
        }
        assert!(
            (NodeContact::canonical_pose(&pose)
                .rotation
                .angle_to(&pose.rotation))
                < 1e-12
        );
    }
}
