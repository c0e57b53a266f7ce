//! The posture task: every joint towards half-sitting, `v_k* = K_p (q_hs − q)`, weight `w_p`.

use nalgebra::DVector;

use super::{Task, TaskContext};
use crate::control::wbc::WholeBodyQp;

/// Joints towards a reference posture (the description's half-sitting).
#[derive(Clone, Debug)]
pub struct PostureTask {
    reference: DVector<f64>,
    /// `(index in q, index in v)` of each actuated joint.
    joints: Vec<(usize, usize)>,
}

impl PostureTask {
    pub fn new(reference: DVector<f64>, joints: Vec<(usize, usize)>) -> Self {
        Self { reference, joints }
    }
}

impl Task for PostureTask {
    fn name(&self) -> &'static str {
        "posture"
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        let s = cx.settings;
        for &(iq, iv) in &self.joints {
            let target = s.posture_gain_per_s * (self.reference[iq] - cx.q[iq]);
            qp.add_coordinate_task(iv, target, s.posture_weight);
        }
    }
}
