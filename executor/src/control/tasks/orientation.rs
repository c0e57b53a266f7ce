//! Orientation tasks: a body's orientation held at the one it had at the first cycle,
//! `ω_world* = K log(R_ref Rᵀ)`, on chosen world axes (the base: all three; the torso: roll and
//! pitch, its yaw free — the paper's co-wiping turns the chest by ±0.7 rad).

use nalgebra::UnitQuaternion;

use planner::robot::{frame_jacobian, FrameId};

use super::{tracking_angular_velocity, Task, TaskContext};
use crate::control::wbc::WholeBodyQp;

/// Whose orientation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrientedBody {
    /// The floating base: `ω_world = R_base v[3..6]`.
    Base,
    /// A frame of the model (its world-aligned Jacobian's angular rows).
    Frame(FrameId),
}

/// Holds `body`'s orientation about the world axes with a weight `> 0`.
#[derive(Clone, Debug)]
pub struct OrientationTask {
    body: OrientedBody,
    /// Weight per world axis (x, y, z); 0 leaves the axis free.
    weights: [f64; 3],
    reference: Option<UnitQuaternion<f64>>,
}

impl OrientationTask {
    pub fn new(body: OrientedBody, weights: [f64; 3]) -> Self {
        Self {
            body,
            weights,
            reference: None,
        }
    }
}

impl Task for OrientationTask {
    fn name(&self) -> &'static str {
        match self.body {
            OrientedBody::Base => "base_orientation",
            OrientedBody::Frame(_) => "torso_tilt",
        }
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        if self.weights.iter().all(|w| *w <= 0.0) {
            return;
        }
        let jac = &mut cx.scratch.frame;
        let rotation = match self.body {
            OrientedBody::Base => {
                let r = cx.base_pose_world.rotation;
                let m = r.to_rotation_matrix();
                jac.fill(0.0);
                for row in 0..3 {
                    for col in 0..3 {
                        jac[(3 + row, 3 + col)] = m[(row, col)];
                    }
                }
                r
            }
            OrientedBody::Frame(f) => {
                frame_jacobian(cx.model, cx.data, f, jac);
                cx.data.pose_world_frame[f.0].rotation
            }
        };
        let reference = *self.reference.get_or_insert(rotation);
        let w = tracking_angular_velocity(cx.settings, &reference, &rotation);
        let [wx, wy, wz] = self.weights;
        let target = [0.0, 0.0, 0.0, w.x, w.y, w.z];
        qp.add_task_rows(jac, &target, &[0.0, 0.0, 0.0, wx, wy, wz]);
    }
}
