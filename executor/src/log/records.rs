//! The typed messages of the run log, one type per channel family (JSON, SI units in field names).
//!
//! Every record is one controller cycle's (or one event's) values; its time is the MCAP message's
//! log time (ns since the start of the run), not a field. Frames: `_world` is the world frame
//! (x forward, y left, z up); `_local` is a contact patch's surface frame (origin at the patch
//! centre, z along the surface normal from the environment into the robot, as in the plan);
//! `_surface` are in-plane coordinates (x, y) in that frame.
//!
//! | topic | record | from |
//! |---|---|---|
//! | `/joints` | [`JointsRecord`] | encoders and the controller's targets; names in the run metadata |
//! | `/contacts/<name>` | [`ContactRecord`] | the Chebyshev QP's wrench vs the F/T sensor's |
//! | `/com` | [`ComRecord`] | estimated CoM vs the Chebyshev CoM target |
//! | `/balance` | [`BalanceRecord`] | the Chebyshev QP of the cycle |
//! | `/friction/<name>` | [`FrictionRecord`] | the online estimator (Samadi 2021, eq. 40–42) |
//! | `/trajectory/<name>` | [`TrajectoryRecord`] | a swing or slide: desired vs actual patch centre |
//! | `/fsm` | [`FsmRecord`] | state transitions (one record per event) |
//! | `/timing` | [`TimingRecord`] | durations of the cycle's parts (wall clock) |
//! | `/ground_truth/base` | [`GroundTruthBaseRecord`] | simulator only |
//! | `/ground_truth/contacts/<name>` | [`GroundTruthContactRecord`] | simulator only |

use schemars::JsonSchema;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

pub use planner::plan::{PlanContactMode as ContactMode, StateKind};

/// A message type of the log: its JSON Schema name (the MCAP schema record's name).
pub trait LogRecord: Serialize + DeserializeOwned + JsonSchema {
    /// Name of the MCAP schema record, e.g. `multicontact.log.Joints`.
    const SCHEMA_NAME: &'static str;
}

macro_rules! log_record {
    ($t:ty, $name:literal) => {
        impl LogRecord for $t {
            const SCHEMA_NAME: &'static str = concat!("multicontact.log.", $name);
        }
    };
}

/// `/joints`: the joints of the robot at one cycle, in the order of the run metadata's
/// `joint_names` (see [`super::RunInfo`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct JointsRecord {
    /// Encoder angles, rad.
    pub positions_measured_rad: Vec<f64>,
    /// Position targets sent to the robot this cycle, rad.
    pub positions_target_rad: Vec<f64>,
}
log_record!(JointsRecord, "Joints");

/// `/contacts/<name>`: one contact's wrench, desired (the Chebyshev QP's distribution) vs measured
/// (the contact's force sensor, moved to the patch centre), in the patch's surface frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ContactRecord {
    /// Sticking or sliding this cycle.
    pub mode: ContactMode,
    /// Desired force on the robot, surface frame, N (z: the normal force).
    pub force_desired_local_n: [f64; 3],
    /// Desired moment about the patch centre, surface frame, N·m.
    pub torque_desired_local_nm: [f64; 3],
    /// Measured force on the robot, surface frame, N.
    pub force_measured_local_n: [f64; 3],
    /// Measured moment about the patch centre, surface frame, N·m.
    pub torque_measured_local_nm: [f64; 3],
    /// The regulated normal force target (the plan's ramp) when the normal force is regulated
    /// by admittance this cycle; absent when it is whatever the balance distributes.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub normal_force_target_n: Option<f64>,
}
log_record!(ContactRecord, "Contact");

/// `/com`: the centre of mass.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ComRecord {
    /// CoM of the estimated robot state (encoders and estimated base), world, m.
    pub position_measured_world_m: [f64; 3],
    /// CoM target of the cycle (the Chebyshev QP's CoM), world, m.
    pub position_target_world_m: [f64; 3],
}
log_record!(ComRecord, "Com");

/// Verdict of the cycle's Chebyshev QP (mirrors `planner::balance::BalanceStatus`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum BalanceVerdict {
    Feasible,
    Marginal,
    Infeasible,
    SolverFailed,
}

impl From<planner::balance::BalanceStatus> for BalanceVerdict {
    fn from(s: planner::balance::BalanceStatus) -> Self {
        use planner::balance::BalanceStatus as S;
        match s {
            S::Feasible => Self::Feasible,
            S::Marginal => Self::Marginal,
            S::Infeasible => Self::Infeasible,
            S::SolverFailed(_) => Self::SolverFailed,
        }
    }
}

/// `/balance`: the cycle's Chebyshev QP (Samadi 2021, eq. 31–37).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct BalanceRecord {
    /// Chebyshev ball radius r as a fraction of the robot's weight (the balance core's scaling;
    /// negative: how far from balance).
    pub chebyshev_radius: f64,
    pub status: BalanceVerdict,
    /// The radius of the same contacts with the CoM held at the measured CoM (negative: the
    /// measured CoM is outside the region they can balance). Absent in older logs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub radius_at_measured_com: Option<f64>,
}
log_record!(BalanceRecord, "Balance");

/// `/friction/<name>`: the online friction estimate of a sliding contact (Samadi 2021,
/// eq. 40–42, with a first-order low-pass).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct FrictionRecord {
    /// Filtered estimate of the friction coefficient (what the Chebyshev QP uses).
    pub estimate: f64,
    /// This cycle's raw measurement `‖f_t‖ / f_n`, when the estimator updated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub measured: Option<f64>,
    /// True when the estimator updated this cycle (the contact slides and its normal force is
    /// above the threshold). A run of updating cycles is one slide.
    pub updating: bool,
    /// The simulator's friction coefficient of the pair (ground truth), when known.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub truth: Option<f64>,
}
log_record!(FrictionRecord, "Friction");

/// What moves a contact's patch along a trajectory.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum Motion {
    /// The limb is in the air, going to its next placement.
    Swing,
    /// The contact slides on its surface.
    Slide,
}

/// `/trajectory/<name>`: a moving contact's patch centre, desired (the trajectory) vs actual
/// (forward kinematics of the estimated state). Written only while the contact follows a
/// trajectory.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryRecord {
    pub motion: Motion,
    /// Desired patch centre, world, m.
    pub position_desired_world_m: [f64; 3],
    /// Actual patch centre, world, m.
    pub position_actual_world_m: [f64; 3],
    /// Desired patch centre in the surface plane (x, y of the surface frame of the contact at the
    /// start of the motion), m.
    pub position_desired_surface_m: [f64; 2],
    /// Actual patch centre in the same plane, m.
    pub position_actual_surface_m: [f64; 2],
}
log_record!(TrajectoryRecord, "Trajectory");

/// What happened to a state of the plan.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "event", rename_all = "snake_case", deny_unknown_fields)]
pub enum FsmEvent {
    /// The state started.
    Started,
    /// The state's completion conditions held.
    Completed,
    /// The state failed (e.g. a completion timeout).
    Failed { reason: String },
    /// The controller's safety stopped the motion during the state and holds.
    SafetyStop { reason: String },
}

/// `/fsm`: one event of the plan's state machine.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct FsmRecord {
    /// Index of the state in the plan, from 0.
    pub state_index: usize,
    /// The state's name in the plan.
    pub state_name: String,
    pub kind: StateKind,
    #[serde(flatten)]
    pub event: FsmEvent,
}
log_record!(FsmRecord, "Fsm");

/// `/timing`: wall-clock durations of one controller cycle's parts.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct TimingRecord {
    /// The cycle's counter (the sensors' `cycle`).
    pub cycle: u64,
    /// The whole cycle (sensors in to targets out), s.
    pub cycle_duration_s: f64,
    /// The Chebyshev QP, s.
    pub chebyshev_duration_s: f64,
    /// The whole-body QP, s.
    pub wbc_duration_s: f64,
}
log_record!(TimingRecord, "Timing");

/// `/ground_truth/base`: the simulator's floating-base pose (never seen by the controller).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GroundTruthBaseRecord {
    /// Origin of the root link, world, m.
    pub position_world_m: [f64; 3],
    /// Orientation of the root link in the world, unit quaternion `[x, y, z, w]`.
    pub orientation_world_xyzw: [f64; 4],
    /// The robot's centre of mass from the simulator's bodies, world, m (compare `/com`'s
    /// estimate).
    pub com_world_m: [f64; 3],
}
log_record!(GroundTruthBaseRecord, "GroundTruthBase");

/// `/ground_truth/contacts/<name>`: the simulator's contact wrench on the contact's links
/// (never seen by the controller), in the patch's surface frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct GroundTruthContactRecord {
    /// Force on the robot, surface frame, N.
    pub force_local_n: [f64; 3],
    /// Moment about the patch centre, surface frame, N·m.
    pub torque_local_nm: [f64; 3],
}
log_record!(GroundTruthContactRecord, "GroundTruthContact");

/// The JSON Schema of a record type, as written into the MCAP schema record.
pub fn schema_json<T: LogRecord>() -> Vec<u8> {
    let schema = schemars::schema_for!(T);
    // A derived schema always serialises.
    serde_json::to_vec(&schema).unwrap_or_default()
}
