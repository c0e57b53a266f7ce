//! The controller: one call per 5 ms cycle that only sequences its stages (Samadi 2021, §IV):
//! estimator → plan runner (with the state's [lifecycle](super::lifecycle)) → friction
//! estimation → Chebyshev QP and CoM reference → [tasks](super::tasks) → whole-body QP →
//! safety → joint targets and the cycle's report. Each stage is a method of its own file:
//! [`stages`] (estimation, plan, friction, balance), [`commands`] (what each contact is asked
//! this cycle, and its report), [`safety_checks`], [`report`].

mod commands;
mod report;
mod safety_checks;
mod stages;

use nalgebra::{DVector, Vector3};

use planner::balance::ChebyshevSettings;
use planner::plan::{LoadedPlan, PlanContactMode};
use planner::qp::QpStatus;
use planner::robot::{FrameId, RobotDescription, RobotModel};

use super::balance::{BalanceContactInput, OnlineBalance};
use super::clock::{MonotonicClock, StageClock};
use super::com_force::{ComForceLoop, RegulatedSupport};
use super::error::ControlError;
use super::estimator::{Anchor, PatchWrench, StateEstimator};
use super::friction::FrictionEstimator;
use super::fsm::{FsmStatus, PlanRunner};
use super::lifecycle::StateLifecycle;
use super::output::{BalanceReport, CycleOutput, CycleStatus, StageTimings};
use super::safety::{SafetyMonitor, StopReason};
use super::settings::ControllerSettings;
use super::tasks::com::ComTask;
use super::tasks::contact::ContactTasks;
use super::tasks::free_limb::FreeLimbTask;
use super::tasks::joint_limits::{JointLimits, JointSlot};
use super::tasks::orientation::{OrientationTask, OrientedBody};
use super::tasks::posture::PostureTask;
use super::tasks::release::ReleaseTask;
use super::tasks::{Jacobians, Task, TaskContext};
use super::wbc::WholeBodyQp;
use crate::backend::{JointTargets, Sensors};

/// A robot contact surface with the force sensor on its link.
#[derive(Clone, Debug)]
struct SurfaceSlot {
    name: String,
    frame: FrameId,
    sensor: Option<(String, FrameId)>,
}

/// The whole-body QP's tasks, in the order they add their rows.
#[derive(Debug)]
struct Tasks {
    posture: PostureTask,
    com: ComTask,
    base_orientation: OrientationTask,
    torso_tilt: Option<OrientationTask>,
    contacts: ContactTasks,
    release: ReleaseTask,
    free_limbs: FreeLimbTask,
}

impl Tasks {
    /// Every task, in row order.
    fn all(&mut self) -> impl Iterator<Item = &mut dyn Task> {
        let torso = self.torso_tilt.as_mut().map(|t| t as &mut dyn Task);
        [
            Some(&mut self.posture as &mut dyn Task),
            Some(&mut self.com as &mut dyn Task),
            Some(&mut self.base_orientation as &mut dyn Task),
            torso,
            Some(&mut self.contacts as &mut dyn Task),
            Some(&mut self.release as &mut dyn Task),
            Some(&mut self.free_limbs as &mut dyn Task),
        ]
        .into_iter()
        .flatten()
    }
}

/// The whole-body admittance controller of Samadi 2021, §IV, running one plan.
#[derive(Debug)]
pub struct Controller {
    model: RobotModel,
    plan: LoadedPlan,
    settings: ControllerSettings,
    joint_names: Vec<String>,
    limits: JointLimits,
    surfaces: Vec<SurfaceSlot>,
    /// `frames[slot]`: the surface frame of each slot.
    frames: Vec<FrameId>,
    /// `slots[state][k]`: the surface slot of contact k of that state.
    slots: Vec<Vec<usize>>,
    fsm: PlanRunner,
    lifecycle: StateLifecycle,
    estimator: StateEstimator,
    balance: OnlineBalance,
    wbc: WholeBodyQp,
    tasks: Tasks,
    scratch: Jacobians,
    safety: SafetyMonitor,
    friction: Vec<Option<FrictionEstimator>>,
    friction_gamma: f64,
    /// Per surface slot: the low-passed in-plane speed of the patch (the friction
    /// estimator's slip gate).
    patch_motion: Vec<stages::PatchMotion>,
    measured: Vec<Option<PatchWrench>>,
    targets: JointTargets,
    started: bool,
    /// The base's z axis (world) at the first cycle: the falling check measures the tilt from it.
    initial_base_z: Option<Vector3<f64>>,
    anchors: Vec<Anchor>,
    balance_members: Vec<usize>,
    balance_inputs: Vec<BalanceContactInput>,
    /// Desired (force, torque, in balance) per contact of the current state.
    desired: Vec<(Vector3<f64>, Vector3<f64>, bool)>,
    /// The force-to-CoM admittance's offset of the CoM reference ([`super::com_force`]).
    com_force: ComForceLoop,
    /// This cycle's regulated supports (a buffer kept between cycles).
    supports: Vec<RegulatedSupport>,
    /// `m ‖g‖`, N.
    weight_n: f64,
    /// Times the stages for the report (not the control time, which is the sensors').
    clock: Box<dyn StageClock>,
    output: CycleOutput,
}

impl Controller {
    /// A controller for `plan` on the robot `model` + `description`. The backend's joints must
    /// be the model's actuated joints in model order ([`Self::joint_names`]). Errors name the
    /// plan field or setting that cannot be executed (a contact that is not a robot surface).
    pub fn new(
        model: &RobotModel,
        description: &RobotDescription,
        plan: LoadedPlan,
        settings: ControllerSettings,
    ) -> Result<Self, ControlError> {
        settings.validate()?;
        if !model.has_floating_base() {
            return Err(ControlError::invalid(
                "robot",
                "the controller needs a floating-base model",
            ));
        }
        let (joint_names, joints) = joint_slots(model, &settings);
        let surfaces = surface_slots(model, description)?;
        let torso = match &description.torso_link {
            Some(link) => Some(model.frame_id(link).ok_or_else(|| {
                ControlError::invalid(
                    format!("robot torso_link `{link}`"),
                    "not a frame of the model",
                )
            })?),
            None => None,
        };
        let slots = contact_slots(&plan, &surfaces)?;
        let gravity = plan.gravity_world_mps2;
        let q_index: Vec<usize> = joints.iter().map(|j| j.q).collect();
        let nv = model.nv();
        let n_surfaces = surfaces.len();
        let frames: Vec<FrameId> = surfaces.iter().map(|s| s.frame).collect();
        let tilt = settings.torso_tilt_weight;
        let tasks = Tasks {
            posture: PostureTask::new(
                description.half_sitting(model),
                joints.iter().map(|j| (j.q, j.v)).collect(),
            ),
            com: ComTask::default(),
            base_orientation: OrientationTask::new(
                OrientedBody::Base,
                [settings.base_orientation_weight; 3],
            ),
            torso_tilt: torso
                .map(|f| OrientationTask::new(OrientedBody::Frame(f), [tilt, tilt, 0.0])),
            contacts: ContactTasks::new(n_surfaces),
            release: ReleaseTask::new(n_surfaces),
            free_limbs: FreeLimbTask::new(frames.clone()),
        };
        let fsm = PlanRunner::new(&plan.plan.states, 0.0);
        let output = report::initial_output(&fsm, joints.len());
        Ok(Self {
            estimator: StateEstimator::new(model, q_index, gravity),
            balance: OnlineBalance::new(ChebyshevSettings::default(), plan.plan.mass_kg, gravity)?,
            wbc: WholeBodyQp::new(nv),
            tasks,
            scratch: Jacobians::new(nv),
            safety: SafetyMonitor::new(n_surfaces),
            friction: vec![None; n_surfaces],
            friction_gamma: FrictionEstimator::gamma_for(
                settings.control_period_s,
                settings.friction_time_constant_s,
            ),
            patch_motion: vec![stages::PatchMotion::default(); n_surfaces],
            measured: vec![None; n_surfaces],
            targets: JointTargets {
                positions_rad: vec![0.0; joints.len()],
            },
            started: false,
            initial_base_z: None,
            anchors: Vec::with_capacity(n_surfaces),
            balance_members: Vec::with_capacity(n_surfaces),
            balance_inputs: Vec::with_capacity(n_surfaces),
            desired: Vec::with_capacity(n_surfaces),
            com_force: ComForceLoop::default(),
            supports: Vec::with_capacity(8),
            weight_n: plan.plan.mass_kg * Vector3::from(gravity).norm(),
            lifecycle: StateLifecycle::new(n_surfaces),
            clock: Box::new(MonotonicClock::default()),
            model: model.clone(),
            plan,
            settings,
            joint_names,
            limits: JointLimits { joints },
            surfaces,
            frames,
            slots,
            fsm,
            output,
        })
    }

    /// The same controller timing its stages with `clock` (a replay uses a frozen one, so
    /// that every output is a function of the sensors alone).
    pub fn with_clock(mut self, clock: Box<dyn StageClock>) -> Self {
        self.clock = clock;
        self
    }

    /// The joints the controller expects, in the order of sensors and targets.
    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    pub fn settings(&self) -> &ControllerSettings {
        &self.settings
    }

    /// The plan being executed.
    pub fn plan(&self) -> &LoadedPlan {
        &self.plan
    }

    /// The last cycle's output.
    pub fn output(&self) -> &CycleOutput {
        &self.output
    }

    /// The generalised velocity of the last whole-body QP solve.
    pub fn whole_body_velocity(&self) -> &DVector<f64> {
        self.wbc.velocity()
    }

    /// The state estimate of the last cycle.
    pub fn estimator(&self) -> &StateEstimator {
        &self.estimator
    }

    /// One control cycle on `sensors`; returns everything it did (reused buffer).
    pub fn cycle(&mut self, sensors: &Sensors) -> &CycleOutput {
        let t0 = self.clock.now_s();
        let time = sensors.time_s;
        self.check_sensors(sensors);
        self.start(sensors);
        self.estimate(sensors);
        let t1 = self.clock.now_s();
        let fsm_status = self.run_plan(time);
        let state_index = self.fsm.current_index();
        let t_state = self.fsm.time_in_state_s(time);
        let t2 = self.clock.now_s();
        self.estimate_friction(time, t_state);
        let running = fsm_status == FsmStatus::Running;
        let balance = self.balance_step(time, t_state, running);
        let t3 = self.clock.now_s();
        let wbc_status = self.whole_body_step(time, t_state, running);
        if running {
            self.check_safety(time, state_index, t_state);
        }
        let hold = self.safety.stopped().is_some() || !running;
        if !hold {
            // The integration starts from the last *targets*, not the encoders: a
            // position-controlled joint lags its target by what its servo needs to carry the
            // load, and restarting from the encoders every cycle would drop that offset (the
            // robot would sag). The tasks see the measured state, so the lag is corrected
            // through them.
            let dt = self.settings.control_period_s;
            self.limits
                .integrate(self.wbc.velocity(), dt, &mut self.targets.positions_rad);
        }
        let t4 = self.clock.now_s();
        let timings = StageTimings {
            estimator_s: t1 - t0,
            fsm_s: t2 - t1,
            balance_s: t3 - t2,
            whole_body_s: t4 - t3,
            total_s: self.clock.now_s() - t0,
        };
        self.write_output(sensors, &fsm_status, t_state, balance, wbc_status, timings);
        &self.output
    }

    /// The whole-body stage: this cycle's contact and release commands, every task's rows, the
    /// joint limits, the solve.
    fn whole_body_step(&mut self, time: f64, t_state: f64, running: bool) -> QpStatus {
        self.contact_commands(time, t_state);
        self.release_commands(t_state);
        self.wbc.begin(self.settings.velocity_regularization);
        let base_pose_world = self.estimator.base().pose_world_base;
        let (q, data) = self.estimator.kinematics_mut();
        let mut cx = TaskContext {
            model: &self.model,
            q,
            data,
            settings: &self.settings,
            base_pose_world,
            scratch: &mut self.scratch,
        };
        for task in self.tasks.all() {
            task.add_rows(&mut cx, &mut self.wbc);
        }
        self.limits
            .apply(&self.settings, &self.targets.positions_rad, &mut self.wbc);
        let status = self.wbc.solve();
        if running && status != QpStatus::Optimal {
            let state = self.fsm.current();
            self.safety.trip(
                time,
                StopReason::WholeBodyQpFailed {
                    detail: format!("{status:?} in state `{}`", state.name),
                },
            );
        }
        status
    }

    /// Writes the cycle's report into the reused output buffer.
    fn write_output(
        &mut self,
        sensors: &Sensors,
        fsm_status: &FsmStatus,
        t_state: f64,
        balance: BalanceReport,
        wbc_status: QpStatus,
        timings: StageTimings,
    ) {
        let status = if let Some((_, reason)) = self.safety.stopped() {
            CycleStatus::SafetyStop(reason.clone())
        } else {
            match fsm_status {
                FsmStatus::Running => CycleStatus::Running,
                FsmStatus::Completed => CycleStatus::Completed,
                FsmStatus::Failed { state, reason } => CycleStatus::Failed {
                    state: state.clone(),
                    reason: reason.clone(),
                },
            }
        };
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        let base = *self.estimator.base();
        let o = &mut self.output;
        o.cycle = sensors.cycle;
        o.time_s = sensors.time_s;
        o.state_index = state_index;
        o.state_name.clone_from(&state.name);
        o.state_kind = state.kind;
        o.time_in_state_s = t_state;
        o.state_progress = self.fsm.progress(sensors.time_s);
        o.status = status;
        o.com_measured_world_m = self.estimator.com_world_m();
        o.com_target_world_m = self.tasks.com.target_world_m();
        o.balance = balance;
        o.base_pose_world = base.pose_world_base;
        o.base_anchor_residual_m = base.anchor_residual_m;
        o.base_tilt_rad = base.tilt_rad;
        o.whole_body_status = match wbc_status {
            QpStatus::Optimal => "optimal",
            QpStatus::Infeasible => "infeasible",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::NumericalError => "numerical_error",
        };
        o.targets
            .positions_rad
            .clone_from(&self.targets.positions_rad);
        o.timings = timings;
        self.contact_reports();
    }
}

/// The model's actuated joints: their names and slots (velocity limit scaled by
/// `velocity_limit_fraction`; 1 rad/s when the URDF gives none).
fn joint_slots(model: &RobotModel, settings: &ControllerSettings) -> (Vec<String>, Vec<JointSlot>) {
    model
        .actuated_joints()
        .map(|j| {
            let slot = JointSlot {
                q: j.idx_q,
                v: j.idx_v,
                lower: j.limits.lower,
                upper: j.limits.upper,
                max_velocity: if j.limits.velocity.is_finite() {
                    j.limits.velocity * settings.velocity_limit_fraction
                } else {
                    1.0
                },
            };
            (j.name.clone(), slot)
        })
        .unzip()
}

/// The description's surfaces as model frames, each with the force sensor on its link.
fn surface_slots(
    model: &RobotModel,
    description: &RobotDescription,
) -> Result<Vec<SurfaceSlot>, ControlError> {
    description
        .surfaces
        .iter()
        .map(|s| {
            let frame = model.frame_id(&s.name).ok_or_else(|| {
                ControlError::invalid(
                    format!("robot surfaces.{}", s.name),
                    "not a frame of the model",
                )
            })?;
            let body = model.frame(frame).body;
            let sensor = description.force_sensors.iter().find_map(|fs| {
                let f = model.frame_id(&fs.frame)?;
                (model.frame(f).body == body).then(|| (fs.name.clone(), f))
            });
            Ok(SurfaceSlot {
                name: s.name.clone(),
                frame,
                sensor,
            })
        })
        .collect()
}

/// `slots[state][k]`: the surface slot of each plan contact; errors name the contact that is no
/// robot surface, or is force-controlled without a force sensor on its link.
fn contact_slots(
    plan: &LoadedPlan,
    surfaces: &[SurfaceSlot],
) -> Result<Vec<Vec<usize>>, ControlError> {
    let mut slots = Vec::new();
    for (i, state) in plan.plan.states.iter().enumerate() {
        let mut row = Vec::new();
        for (k, c) in state.contacts.iter().enumerate() {
            let slot = surfaces
                .iter()
                .position(|s| s.name == c.name)
                .ok_or_else(|| {
                    ControlError::invalid(
                        format!("states[{i}].contacts[{k}].name"),
                        format!(
                            "`{}` is not a contact surface of the robot (it has: {})",
                            c.name,
                            surfaces
                                .iter()
                                .map(|s| s.name.as_str())
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                    )
                })?;
            let needs_sensor = c.normal_force.is_some() || c.mode == PlanContactMode::Sliding;
            if needs_sensor && surfaces[slot].sensor.is_none() {
                return Err(ControlError::invalid(
                    format!("states[{i}].contacts[{k}]"),
                    format!(
                        "`{}` is force-controlled but no force sensor is on its link",
                        c.name
                    ),
                ));
            }
            row.push(slot);
        }
        slots.push(row);
    }
    Ok(slots)
}
