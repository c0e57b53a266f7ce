//! Limbs without a contact in the state hold the pose they had when the state began. A limb
//! released earlier in the plan holds it in the floating base's frame, moving with the body:
//! held in the world, the paper plan's released hands anchored the upper body while the CoM
//! shifted 17 cm for the step-down (CHEST_P at its limit, the CoM 3.4 cm short). A limb never in
//! contact holds it in the world: moving with the body, the steep slope's right hand swung into
//! the handrail during the first weight shift.

use nalgebra::Isometry3;

use planner::robot::{frame_jacobian, FrameId, RobotData};

use super::{tracking_angular_velocity, Task, TaskContext};
use crate::control::wbc::WholeBodyQp;

/// Where a free limb holds its pose.
#[derive(Clone, Copy, Debug, PartialEq)]
enum FreeHold {
    World(Isometry3<f64>),
    /// In the floating base's frame.
    Base(Isometry3<f64>),
}

/// The free limbs of the current state.
#[derive(Clone, Debug)]
pub struct FreeLimbTask {
    /// The surface frame of each slot.
    frames: Vec<FrameId>,
    /// Per surface slot: the pose it holds (`None`: not free in this state).
    holds: Vec<Option<FreeHold>>,
    /// Per surface slot: whether the limb has been in contact in a state already run.
    ever_in_contact: Vec<bool>,
}

impl FreeLimbTask {
    pub fn new(frames: Vec<FrameId>) -> Self {
        let n = frames.len();
        Self {
            frames,
            holds: vec![None; n],
            ever_in_contact: vec![false; n],
        }
    }

    /// A state begins: the limbs neither in it (`in_state(slot)`) nor just released
    /// (`released(slot)`) hold where they are.
    pub fn enter(
        &mut self,
        data: &RobotData,
        pose_world_base: &Isometry3<f64>,
        in_state: impl Fn(usize) -> bool,
        released: impl Fn(usize) -> bool,
    ) {
        for (slot, frame) in self.frames.iter().enumerate() {
            let here = in_state(slot);
            let pose_world_limb = data.pose_world_frame[frame.0];
            self.holds[slot] = (!here && !released(slot)).then(|| {
                if self.ever_in_contact[slot] {
                    FreeHold::Base(pose_world_base.inverse() * pose_world_limb)
                } else {
                    FreeHold::World(pose_world_limb)
                }
            });
            self.ever_in_contact[slot] |= here;
        }
    }
}

impl Task for FreeLimbTask {
    fn name(&self) -> &'static str {
        "free_limbs"
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        let s = cx.settings;
        for (slot, hold) in self.holds.iter().enumerate() {
            let goal = match hold {
                None => continue,
                Some(FreeHold::World(p)) => *p,
                Some(FreeHold::Base(p)) => cx.base_pose_world * p,
            };
            let frame = self.frames[slot];
            let pose = cx.data.pose_world_frame[frame.0];
            frame_jacobian(cx.model, cx.data, frame, &mut cx.scratch.frame);
            let v = ((goal.translation.vector - pose.translation.vector) * s.trajectory_gain_per_s)
                .cap_magnitude(s.max_tracking_speed_mps);
            let w = tracking_angular_velocity(s, &goal.rotation, &pose.rotation);
            qp.add_task_rows(
                &cx.scratch.frame,
                &[v.x, v.y, v.z, w.x, w.y, w.z],
                &[s.free_limb_weight; 6],
            );
        }
    }
}
