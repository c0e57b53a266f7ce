//! What one controller cycle reports: everything a logger plots, and the joint targets.

use nalgebra::{Isometry3, Vector3};

use planner::balance::BalanceStatus;
use planner::plan::StateKind;

use super::safety::StopReason;
use crate::backend::JointTargets;

/// Where the run stands after a cycle.
#[derive(Clone, Debug, PartialEq)]
pub enum CycleStatus {
    /// A plan state is running.
    Running,
    /// The plan completed; the controller holds the final targets.
    Completed,
    /// A state failed (a completion condition timed out); the controller holds.
    Failed { state: String, reason: String },
    /// Safety stopped the motion; the controller holds.
    SafetyStop(StopReason),
}

impl CycleStatus {
    /// Whether the run is over (completed, failed or stopped).
    pub fn is_final(&self) -> bool {
        !matches!(self, CycleStatus::Running)
    }
}

/// How a contact is controlled this cycle.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactRole {
    /// Fixed, held by equality rows (the base estimate is anchored on it).
    Held,
    /// Fixed with a regulated normal force: normal and CoP admittance, tangential hold.
    Regulated,
    /// Sliding: tangential trajectory, normal and CoP admittance.
    Sliding,
    /// Being added, its swing trajectory running.
    Swing,
    /// Being added, after its swing: guarded approach (normal admittance) until the force holds.
    Approach,
    /// Removed by the current state: lifts off its surface and holds.
    Released,
}

impl ContactRole {
    pub fn as_str(self) -> &'static str {
        match self {
            ContactRole::Held => "held",
            ContactRole::Regulated => "regulated",
            ContactRole::Sliding => "sliding",
            ContactRole::Swing => "swing",
            ContactRole::Approach => "approach",
            ContactRole::Released => "released",
        }
    }
}

/// One contact's numbers this cycle (patch frame, about the patch centre, unless named world).
#[derive(Clone, Debug, PartialEq)]
pub struct ContactReport {
    pub name: String,
    pub role: ContactRole,
    /// In this cycle's Chebyshev QP.
    pub in_balance: bool,
    /// Desired wrench from the Chebyshev QP (zero when not in the balance).
    pub desired_force_local_n: Vector3<f64>,
    pub desired_torque_local_nm: Vector3<f64>,
    /// Measured wrench from the limb's force sensor (`None` without a sensor or reading).
    pub measured_force_local_n: Option<Vector3<f64>>,
    pub measured_torque_local_nm: Option<Vector3<f64>>,
    /// The normal force the admittance regulates to, N.
    pub normal_force_target_n: Option<f64>,
    /// Friction estimate (sliding contacts that have one) and the plan's μ.
    pub friction_estimate: Option<f64>,
    pub friction_plan: f64,
    /// Where the patch should be (trajectory or plan pose) and where it is (estimate), world, m.
    pub patch_position_desired_world_m: Vector3<f64>,
    pub patch_position_actual_world_m: Vector3<f64>,
}

/// Wall-clock time of each stage of the cycle, s (measurement only; control never reads it).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimings {
    pub estimator_s: f64,
    pub fsm_s: f64,
    pub balance_s: f64,
    pub whole_body_s: f64,
    pub total_s: f64,
}

/// The Chebyshev QP's verdict this cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BalanceReport {
    pub status: BalanceStatus,
    /// Radius in units of the weight (`NaN` without a solution).
    pub radius: f64,
    /// The radius of the same contacts with the CoM held where the estimator measures it:
    /// `≥ 0` when the measured CoM can be balanced by them (`NaN` without a solution).
    pub radius_at_measured_com: f64,
    pub iterations: usize,
}

/// Everything one cycle reports.
#[derive(Clone, Debug, PartialEq)]
pub struct CycleOutput {
    pub cycle: u64,
    pub time_s: f64,
    pub state_index: usize,
    pub state_name: String,
    pub state_kind: StateKind,
    pub time_in_state_s: f64,
    /// Elapsed fraction of the state's nominal duration, [0, 1].
    pub state_progress: f64,
    pub status: CycleStatus,
    pub com_measured_world_m: Vector3<f64>,
    /// The Chebyshev CoM the CoM task tracks (the plan's target when the QP has no solution).
    pub com_target_world_m: Vector3<f64>,
    pub balance: BalanceReport,
    pub contacts: Vec<ContactReport>,
    pub base_pose_world: Isometry3<f64>,
    pub base_anchor_residual_m: f64,
    pub base_tilt_rad: f64,
    /// Status of the whole-body QP (`"optimal"` …).
    pub whole_body_status: &'static str,
    pub timings: StageTimings,
    pub targets: JointTargets,
}
