//! One state of a plan: a transition or a task, with its contact set, CoM target, motions,
//! duration and completion conditions.

use serde::{Deserialize, Serialize};

use super::completion::Completion;
use super::contact::PlanContact;
use super::trajectory::Trajectory;

/// What a state does. Only the changes its kind allows may happen between the previous state's
/// contact set and this one's (see `planner validate`, check `continuity`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum StateKind {
    /// Nothing changes: balance on the contacts (e.g. the start).
    Hold,
    /// A limb swings to a new placement and lands on it (the contact appears).
    AddContact,
    /// A contact is released (it vanishes from the set).
    RemoveContact,
    /// A fixed contact starts sliding.
    FixedToSliding,
    /// Sliding contacts move along their surfaces.
    Slide,
    /// A sliding contact sticks.
    SlidingToFixed,
    /// Normal-force targets ramp; nothing moves.
    ForceRamp,
}

impl StateKind {
    pub fn as_str(self) -> &'static str {
        match self {
            StateKind::Hold => "hold",
            StateKind::AddContact => "add_contact",
            StateKind::RemoveContact => "remove_contact",
            StateKind::FixedToSliding => "fixed_to_sliding",
            StateKind::Slide => "slide",
            StateKind::SlidingToFixed => "sliding_to_fixed",
            StateKind::ForceRamp => "force_ramp",
        }
    }
}

/// One state of the plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct PlanState {
    /// Unique, readable name, e.g. `left_foot_to_slope`.
    pub name: String,
    pub kind: StateKind,
    /// The contact set once the state has completed (an added contact is in it, a removed one
    /// is not), with the poses at the end of the state.
    pub contacts: Vec<PlanContact>,
    /// CoM target for the whole state, from the Chebyshev QP (world, m).
    pub com_target_world_m: [f64; 3],
    /// The Chebyshev radius the planner found for this state (fraction of the weight; the
    /// smallest over the state's samples). Informative: `planner validate` recomputes it.
    pub chebyshev_radius: f64,
    /// Swing trajectories (of an added contact's limb) and slide trajectories (of sliding
    /// contacts), one per moving contact.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub trajectories: Vec<Trajectory>,
    /// Nominal duration of the state, s.
    pub duration_s: f64,
    /// The state completes when all of these hold.
    pub completion: Vec<Completion>,
}
