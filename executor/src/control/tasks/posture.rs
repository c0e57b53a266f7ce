//! The posture task: every joint towards the plan's posture for the current state,
//! `v_k* = K_p (q_ref − q)`, weight `w_p`.
//!
//! The reference is the posture `planner validate` certified for the state: the whole-body IK
//! of its end-of-state stance ([`planner::plan::IkReachability::solve`] on
//! [`planner::plan::state_targets`], the same call the validator and the search make), blended
//! from the previous state's over the state's nominal duration. Pulled towards half-sitting
//! instead, the redundancy went where the tasks left it: reaching a board 5 cm nearer than the
//! paper's, the right arm ended with the shoulder and the elbow at their limits and the chest
//! turned by 1 rad (the plan's posture has neither), and the hand could not yield to its force.

use std::f64::consts::FRAC_1_SQRT_2;

use nalgebra::{DVector, Vector3};

use planner::plan::{state_targets, IkReachability, LoadedPlan};
use planner::robot::{LoadedRobot, RobotDescription, RobotModel};

use super::{Task, TaskContext};
use crate::control::wbc::WholeBodyQp;

/// Joints towards the plan's posture of the current state.
#[derive(Clone, Debug)]
pub struct PostureTask {
    /// Per plan state, its posture (a full configuration `q`; only the joints are used).
    references: Vec<DVector<f64>>,
    /// Before the first state: the posture the first state blends from (half-sitting).
    initial: DVector<f64>,
    /// `(index in q, index in v)` of each actuated joint.
    joints: Vec<(usize, usize)>,
    /// Per plan state, per coordinate of `q`: in the chain of a support of the state (a contact
    /// whose normal is within 45° of up, a foot), which keeps `initial`.
    support_chain: Vec<Vec<bool>>,
    /// The current state and how far its blend has got (0 → 1), set by the controller.
    state: usize,
    blend: f64,
}

impl PostureTask {
    /// The task with one reference per plan state (`references`; `support_chain[i][k]` whether
    /// coordinate `k` keeps `initial` in state `i`), blending from `initial` into the first.
    pub fn new(
        initial: DVector<f64>,
        references: Vec<DVector<f64>>,
        support_chain: Vec<Vec<bool>>,
        joints: Vec<(usize, usize)>,
    ) -> Self {
        Self {
            references,
            initial,
            support_chain,
            joints,
            state: 0,
            blend: 1.0,
        }
    }

    /// This cycle's place in the plan: state `state`, `fraction` of its nominal duration
    /// elapsed.
    pub fn follow(&mut self, state: usize, fraction: f64) {
        self.state = state;
        self.blend = fraction.clamp(0.0, 1.0);
    }

    /// The reference of joint coordinate `iq` this cycle: in a support's chain (a leg),
    /// `initial`: its joints follow its foot, the base and the CoM, and a foot sliding under
    /// admittance lost its force to the plan's leg posture (HRP-4's slides, 38 → 22–24 N,
    /// blended or held); elsewhere the previous state's posture blended into this one's (held
    /// at the previous state's while a hand swung, the other arm, holding a board, was left at
    /// its elbow's limit by the CoM's 12 cm shift of that state).
    fn reference(&self, iq: usize) -> f64 {
        let support = self
            .support_chain
            .get(self.state)
            .and_then(|m| m.get(iq))
            .copied()
            .unwrap_or(false);
        if support {
            return self.initial[iq];
        }
        let to = self.references.get(self.state).unwrap_or(&self.initial);
        let from = match self.state.checked_sub(1) {
            Some(p) => self.references.get(p).unwrap_or(&self.initial),
            None => &self.initial,
        };
        from[iq] + self.blend * (to[iq] - from[iq])
    }
}

impl Task for PostureTask {
    fn name(&self) -> &'static str {
        "posture"
    }

    fn add_rows(&mut self, cx: &mut TaskContext<'_>, qp: &mut WholeBodyQp) {
        let s = cx.settings;
        for &(iq, iv) in &self.joints {
            let target = s.posture_gain_per_s * (self.reference(iq) - cx.q[iq]);
            qp.add_coordinate_task(iv, target, s.posture_weight);
        }
    }
}

/// Per plan state, per coordinate of `q`: whether it belongs to the chain (root to surface) of
/// one of the state's supports (a contact whose normal is within 45° of up).
pub fn support_chains(model: &RobotModel, plan: &LoadedPlan) -> Vec<Vec<bool>> {
    plan.plan
        .states
        .iter()
        .map(|state| {
            let mut mask = vec![false; model.nq()];
            for c in &state.contacts {
                if (c.pose_world_surface().rotation * Vector3::z()).z < FRAC_1_SQRT_2 {
                    continue;
                }
                let Some(frame) = model.frame_id(&c.name) else {
                    continue;
                };
                let mut body = Some(model.frame(frame).body);
                while let Some(b) = body {
                    let joint = &model.bodies()[b].joint;
                    if joint.is_one_dof() && joint.nq > 0 {
                        mask[joint.idx_q] = true;
                    }
                    body = model.bodies()[b].parent;
                }
            }
            mask
        })
        .collect()
}

/// Each state's posture as `planner validate` finds it: the IK of its end-of-state stance from
/// half-sitting, against the plan's obstacles, whatever the IK's status (a plan run with
/// `--force` may hold a stance it cannot reach: the IK's best effort is still the nearest
/// posture). A state the IK cannot take at all keeps the previous state's posture
/// (half-sitting for the first).
pub fn planned_postures(
    model: &RobotModel,
    description: &RobotDescription,
    plan: &LoadedPlan,
) -> Vec<DVector<f64>> {
    let half_sitting = description.half_sitting(model);
    let robot = LoadedRobot {
        model: model.clone(),
        description: description.clone(),
        warnings: Vec::new(),
    };
    let Ok(mut ik) = IkReachability::new(&robot, plan) else {
        return vec![half_sitting; plan.plan.states.len()];
    };
    let mut postures: Vec<DVector<f64>> = Vec::with_capacity(plan.plan.states.len());
    for state in &plan.plan.states {
        let q = match ik.solve(&state_targets(state, None), None) {
            Ok(result) => result.q,
            Err(_) => postures.last().unwrap_or(&half_sitting).clone(),
        };
        postures.push(q);
    }
    postures
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reference_blends_between_the_states_postures_and_a_leg_keeps_the_initial_one() {
        let initial = DVector::from_vec(vec![0.0, 0.0]);
        let refs = vec![
            DVector::from_vec(vec![1.0, 0.0]),
            DVector::from_vec(vec![3.0, -2.0]),
        ];
        let mut task = PostureTask::new(
            initial,
            refs.clone(),
            vec![vec![false; 2]; 2],
            vec![(0, 0), (1, 1)],
        );
        task.follow(0, 0.25);
        assert_eq!(task.reference(0), 0.25);
        task.follow(1, 0.5);
        assert_eq!((task.reference(0), task.reference(1)), (2.0, -1.0));
        // Past the nominal duration (a held clock, a late completion): the state's posture.
        task.follow(1, 1.7);
        assert_eq!((task.reference(0), task.reference(1)), (3.0, -2.0));
        // A support's chain keeps the initial posture.
        let mut task = PostureTask::new(
            DVector::zeros(2),
            refs,
            vec![vec![false; 2], vec![false, true]],
            vec![(0, 0), (1, 1)],
        );
        task.follow(1, 0.5);
        assert_eq!((task.reference(0), task.reference(1)), (2.0, 0.0));
    }
}
