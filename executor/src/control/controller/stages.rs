//! The controller's stages before the tasks: the sensors' check, estimation, the plan runner
//! and the state's entry, friction estimation, and the balance (Chebyshev QP, CoM reference,
//! settling, force-to-CoM offset).

use nalgebra::{Point3, Vector2, Vector3};

use planner::balance::BalanceStatus;
use planner::plan::PlanContactMode;
use planner::qp::QpStatus;

use super::Controller;
use crate::backend::Sensors;
use crate::control::balance::BalanceContactInput;
use crate::control::com_force::{ComForceSettings, RegulatedSupport, MIN_NORMAL_Z};
use crate::control::estimator::Anchor;
use crate::control::friction::FrictionEstimator;
use crate::control::fsm::{FsmStatus, PlanRunner};
use crate::control::lifecycle::Settle;
use crate::control::output::{BalanceReport, ContactRole};
use crate::control::safety::StopReason;
use crate::control::tasks::TOUCH_FORCE_N;

/// Time constant of the low-pass on a sliding patch's measured speed, s: 10 cycles, enough
/// to keep a 0.1 mm jitter of the estimated patch position (2 cm/s over one 5 ms cycle)
/// below the 5 mm/s slip threshold.
const PATCH_SPEED_TAU_S: f64 = 0.05;

/// The measured in-plane speed of a patch: finite differences of its estimated position,
/// low-passed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct PatchMotion {
    last: Option<(f64, Vector3<f64>)>,
    speed_mps: f64,
}

impl PatchMotion {
    /// One sample at `time_s`; returns the filtered speed along the plane of `normal`.
    fn update(
        &mut self,
        time_s: f64,
        position_world_m: &Vector3<f64>,
        normal: &Vector3<f64>,
        tau_s: f64,
    ) -> f64 {
        if let Some((t, p)) = self.last {
            let dt = time_s - t;
            if dt > 0.0 {
                let d = position_world_m - p;
                let raw = (d - normal * normal.dot(&d)).norm() / dt;
                let a = (-dt / tau_s).exp();
                self.speed_mps = a * self.speed_mps + (1.0 - a) * raw;
            }
        }
        self.last = Some((time_s, *position_world_m));
        self.speed_mps
    }
}

impl Controller {
    /// Joint positions that are missing or not finite stop the robot.
    pub(super) fn check_sensors(&mut self, sensors: &Sensors) {
        let q = &sensors.joint_positions_rad;
        if q.len() != self.limits.joints.len() || q.iter().any(|v| !v.is_finite()) {
            self.safety.trip(
                sensors.time_s,
                StopReason::Falling {
                    detail: format!(
                        "sensors: {} finite joint positions expected, got {}",
                        self.limits.joints.len(),
                        q.iter().filter(|v| v.is_finite()).count()
                    ),
                },
            );
        }
    }

    /// The first cycle: the plan starts now, the targets at the encoders.
    pub(super) fn start(&mut self, sensors: &Sensors) {
        if self.started {
            return;
        }
        self.started = true;
        self.fsm = PlanRunner::new(&self.plan.plan.states, sensors.time_s);
        for (j, target) in self.targets.positions_rad.iter_mut().enumerate() {
            *target = sensors.joint_positions_rad.get(j).copied().unwrap_or(0.0);
        }
    }

    /// 1. The estimator, anchored on the held contacts of the current state, and on the
    ///    contacts it removes while the CoM is still moving over the remaining ones (they are
    ///    still on the ground, held in place); the contact wrenches at the patches.
    pub(super) fn estimate(&mut self, sensors: &Sensors) {
        let state_index = self.fsm.current_index();
        let t_state = self.fsm.time_in_state_s(sensors.time_s);
        self.anchors.clear();
        let state = self.fsm.current();
        for (k, c) in state.contacts.iter().enumerate() {
            if self.fsm.role(k, t_state) == ContactRole::Held {
                self.anchors.push(Anchor {
                    patch_frame: self.surfaces[self.slots[state_index][k]].frame,
                    pose_world_patch: c.pose_world_surface(),
                });
            }
        }
        if self.lifecycle.is_settling() && !self.lifecycle.is_new(state_index) {
            for c in self.fsm.removed() {
                if let Some(s) = self.surfaces.iter().find(|s| s.name == c.name) {
                    self.anchors.push(Anchor {
                        patch_frame: s.frame,
                        pose_world_patch: c.pose_world_surface(),
                    });
                }
            }
        }
        self.estimator.update(&self.model, sensors, &self.anchors);
        for (slot, s) in self.surfaces.iter().enumerate() {
            self.measured[slot] = s.sensor.as_ref().and_then(|(name, frame)| {
                sensors
                    .force_sensor(name)
                    .filter(|r| {
                        r.force_sensor_n
                            .iter()
                            .chain(&r.torque_sensor_nm)
                            .all(|v| v.is_finite())
                    })
                    .map(|r| self.estimator.patch_wrench(s.frame, *frame, r))
            });
        }
        self.initial_base_z
            .get_or_insert(self.estimator.base().pose_world_base.rotation * Vector3::z());
    }

    /// 2. The plan runner: completion, the next state's entry, a swing's pre-move.
    pub(super) fn run_plan(&mut self, time: f64) -> FsmStatus {
        let status_before = self.fsm.status().clone();
        {
            let surfaces = &self.surfaces;
            let measured = &self.measured;
            let com_world_m = self.estimator.com_world_m();
            self.fsm.update(
                time,
                |name| {
                    surfaces
                        .iter()
                        .position(|s| s.name == name)
                        .and_then(|slot| measured[slot])
                        .map(|w| w.force_local_n.z)
                },
                Some(&com_world_m),
            );
        }
        let fsm_status = self.fsm.status().clone();
        let state_index = self.fsm.current_index();
        if status_before == FsmStatus::Running && state_index != self.output.state_index {
            for slot in 0..self.surfaces.len() {
                self.safety.reset_slot(slot);
            }
        }
        if self.lifecycle.is_new(state_index) {
            self.enter_state(state_index, time);
        }
        if self.lifecycle.pre_moving(time) {
            self.fsm.hold_clock(time);
        }
        self.detect_landings(time);
        fsm_status
    }

    /// A swinging contact that touches near its planned pose has landed
    /// ([`crate::control::fsm::PlanRunner::note_landing`]): its normal force above
    /// `landing_touch_force_n`, its patch within `landing_window_m` of the plan's pose.
    fn detect_landings(&mut self, time: f64) {
        let state_index = self.fsm.current_index();
        let t_state = self.fsm.time_in_state_s(time);
        let data = self.estimator.data();
        for (k, c) in self.plan.plan.states[state_index]
            .contacts
            .iter()
            .enumerate()
        {
            if self.fsm.role(k, t_state) != ContactRole::Swing {
                continue;
            }
            let slot = self.slots[state_index][k];
            let touching = self.measured[slot]
                .is_some_and(|w| w.force_local_n.z > self.settings.landing_touch_force_n);
            let pose = data.pose_world_frame[self.surfaces[slot].frame.0];
            let near = (pose.translation.vector - c.pose_world_surface().translation.vector).norm()
                <= self.settings.landing_window_m;
            if touching && near {
                self.fsm.note_landing(k);
            }
        }
    }

    /// A state begins: the lifecycle's entry, the tasks' resets, the free limbs' holds.
    fn enter_state(&mut self, state_index: usize, time: f64) {
        let state = &self.plan.plan.states[state_index];
        let fsm = &self.fsm;
        self.lifecycle.enter(
            state_index,
            state,
            time,
            &self.slots[state_index],
            &self.frames,
            |k| fsm.is_added(k),
            &self.measured,
            self.estimator.data(),
        );
        for task in self.tasks.all() {
            task.on_state_entry();
        }
        let removed = self.fsm.removed();
        let surfaces = &self.surfaces;
        let in_state = &self.slots[state_index];
        self.tasks.free_limbs.enter(
            self.estimator.data(),
            &self.estimator.base().pose_world_base,
            |slot| in_state.contains(&slot),
            |slot| removed.iter().any(|c| c.name == surfaces[slot].name),
        );
    }

    /// 3. Friction estimation (eq. 40–42) on the sliding contacts, from their own sensor.
    pub(super) fn estimate_friction(&mut self, time: f64, t_state: f64) {
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        for (k, c) in state.contacts.iter().enumerate() {
            let slot = self.slots[state_index][k];
            if c.mode != PlanContactMode::Sliding || self.fsm.is_added(k) {
                continue;
            }
            let planned_speed = self
                .fsm
                .trajectory(&c.name)
                .map(|tr| {
                    let s = tr.sample_at(t_state);
                    let n = s.pose_world_patch.rotation * Vector3::z();
                    let v = s.linear_velocity_world_mps;
                    (v - n * n.dot(&v)).norm()
                })
                .unwrap_or(0.0);
            // Eq. (40) holds while the patch *slips*: a commanded slide whose patch still
            // sticks (the tangential force building up towards μ f_n, as at the start of
            // every slide) measures less than μ. The slip is the patch's measured motion in
            // its plane (estimated kinematics, low-passed over PATCH_SPEED_TAU_S).
            let position = self.estimator.data().pose_world_frame[self.surfaces[slot].frame.0]
                .translation
                .vector;
            let normal = c.pose_world_surface().rotation * Vector3::z();
            let measured_speed =
                self.patch_motion[slot].update(time, &position, &normal, PATCH_SPEED_TAU_S);
            let min_speed = self.settings.friction_min_speed_mps;
            let slipping = planned_speed > min_speed && measured_speed > min_speed;
            let est = self.friction[slot].get_or_insert_with(|| {
                FrictionEstimator::new(
                    c.friction,
                    self.friction_gamma,
                    self.settings.friction_min_normal_force_n,
                    self.settings.friction_seed_with_first_measurement,
                )
            });
            if let Some(w) = self.measured[slot] {
                est.update(&w.force_local_n, slipping);
            }
        }
    }

    /// 4. The Chebyshev QP on the current contact set (estimated friction), the CoM reference's
    ///    approach, a removal's settling, the force-to-CoM offset; the desired wrenches.
    pub(super) fn balance_step(&mut self, time: f64, t_state: f64, running: bool) -> BalanceReport {
        self.balance_inputs(t_state);
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        let com_plan = Point3::from(state.com_target_world_m);
        let balance = self.balance.solve(
            &state.contacts,
            &self.balance_members,
            &self.slots[state_index],
            &self.balance_inputs,
            com_plan,
        );
        let (status, radius, iterations, chebyshev_com) = match balance {
            Ok(r) => (
                r.status,
                r.radius().unwrap_or(f64::NAN),
                r.iterations,
                r.solution
                    .as_ref()
                    .filter(|_| r.status != BalanceStatus::Infeasible)
                    .map_or(com_plan.coords, |s| s.com_world_m.coords),
            ),
            Err(_) => (
                BalanceStatus::SolverFailed(QpStatus::NumericalError),
                f64::NAN,
                0,
                com_plan.coords,
            ),
        };
        // The same contacts' margin at the measured CoM: whether the robot, where it is, stays
        // within the balance region. Not while a removed contact is still being unloaded: it
        // carries weight until the CoM has moved over the others, and the balance set no
        // longer has it.
        let radius_at_measured_com = if radius.is_finite() && !self.lifecycle.is_settling() {
            let com = Point3::from(self.estimator.com_world_m());
            self.balance
                .radius_at(com)
                .ok()
                .flatten()
                .unwrap_or(f64::NAN)
        } else {
            f64::NAN
        };
        let com_reference = self.tasks.com.approach(&self.settings, chebyshev_com);
        self.settle(time, &com_reference, &chebyshev_com);
        let offset = self.com_force_offset(t_state, &com_reference);
        self.tasks.com.set_target(com_reference + offset);
        if running
            && matches!(
                status,
                BalanceStatus::Infeasible | BalanceStatus::SolverFailed(_)
            )
        {
            let name = &self.plan.plan.states[state_index].name;
            self.safety.trip(
                time,
                StopReason::BalanceInfeasible {
                    detail: format!(
                        "state `{name}`: Chebyshev QP {} (r = {radius:.5})",
                        status.as_str()
                    ),
                },
            );
        }
        self.desired_wrenches();
        BalanceReport {
            status,
            radius,
            radius_at_measured_com,
            iterations,
        }
    }

    /// The balance set: every contact of the state but the swinging and approaching ones, a
    /// sliding one at its trajectory's pose and velocity with its estimated friction.
    fn balance_inputs(&mut self, t_state: f64) {
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        self.balance_members.clear();
        self.balance_inputs.clear();
        for (k, c) in state.contacts.iter().enumerate() {
            let role = self.fsm.role(k, t_state);
            if matches!(role, ContactRole::Swing | ContactRole::Approach) {
                continue;
            }
            let slot = self.slots[state_index][k];
            let (pose, velocity) = match (role, self.fsm.trajectory(&c.name)) {
                (ContactRole::Sliding, Some(tr)) => {
                    let s = tr.sample_at(t_state);
                    let v_local =
                        s.pose_world_patch.rotation.inverse() * s.linear_velocity_world_mps;
                    (s.pose_world_patch, Some(Vector2::new(v_local.x, v_local.y)))
                }
                (ContactRole::Sliding, None) => (c.pose_world_surface(), Some(Vector2::zeros())),
                _ => (c.pose_world_surface(), None),
            };
            let friction = match (role, &self.friction[slot]) {
                (ContactRole::Sliding, Some(e)) => e.estimate(),
                _ => c.friction,
            };
            self.balance_members.push(k);
            self.balance_inputs.push(BalanceContactInput {
                pose_world_surface: pose,
                friction,
                regulated_normal_force_n: self
                    .lifecycle
                    .ramp_target_n(c, slot, t_state)
                    .zip(c.normal_force.map(|n| n.tolerance_n)),
                sliding_velocity_local_mps: velocity,
            });
        }
    }

    /// A removal's settling ([`crate::control::lifecycle::StateLifecycle::settle`]): holds the
    /// state's clock, or stops when the CoM does not settle in time.
    fn settle(&mut self, time: f64, com_reference: &Vector3<f64>, chebyshev_com: &Vector3<f64>) {
        // The largest measured normal force among the departing contacts.
        let departing_n = if self.lifecycle.is_settling() {
            self.fsm
                .removed()
                .iter()
                .filter_map(|c| self.surfaces.iter().position(|s| s.name == c.name))
                .filter_map(|slot| self.measured[slot].map(|w| w.force_local_n.z))
                .fold(0.0, f64::max)
        } else {
            0.0
        };
        let com = self.estimator.com_world_m();
        match self.lifecycle.settle(
            &self.settings,
            time,
            com_reference,
            chebyshev_com,
            &com,
            departing_n,
        ) {
            Settle::Hold => self.fsm.hold_clock(time),
            Settle::TimedOut(detail) => self.safety.trip(time, StopReason::Falling { detail }),
            Settle::Idle | Settle::Settled => {}
        }
    }

    /// The force-to-CoM offset ([`crate::control::com_force`]) from the regulated supports'
    /// force errors; only when everything in balance is a support (feet, hands on a table).
    fn com_force_offset(&mut self, t_state: f64, com_reference: &Vector3<f64>) -> Vector3<f64> {
        let settings = ComForceSettings {
            time_constant_s: self.settings.com_force_time_constant_s,
            max_offset_m: self.settings.com_force_max_offset_m,
            max_speed_mps: self.settings.com_force_max_speed_mps,
        };
        let state_index = self.fsm.current_index();
        let state = &self.plan.plan.states[state_index];
        let mut supports = std::mem::take(&mut self.supports);
        supports.clear();
        let all_supports = state.contacts.iter().enumerate().all(|(k, c)| {
            matches!(
                self.fsm.role(k, t_state),
                ContactRole::Swing | ContactRole::Approach | ContactRole::Released
            ) || (c.pose_world_surface().rotation * Vector3::z()).z >= MIN_NORMAL_Z
        });
        if all_supports {
            supports.extend(state.contacts.iter().enumerate().filter_map(|(k, c)| {
                let role = self.fsm.role(k, t_state);
                if !matches!(role, ContactRole::Regulated | ContactRole::Sliding) {
                    return None;
                }
                let slot = self.slots[state_index][k];
                let target_n = self.lifecycle.ramp_target_n(c, slot, t_state)?;
                let measured_n = self.measured[slot]
                    .map(|w| w.force_local_n.z)
                    .filter(|f| *f > TOUCH_FORCE_N)?;
                let pose = self
                    .fsm
                    .trajectory(&c.name)
                    .map_or(c.pose_world_surface(), |tr| {
                        tr.sample_at(t_state).pose_world_patch
                    });
                Some(RegulatedSupport {
                    position_world_m: Point3::from(pose.translation.vector),
                    normal_world: pose.rotation * Vector3::z(),
                    measured_n,
                    target_n,
                })
            }));
        }
        let offset = self.com_force.update(
            &settings,
            supports.iter().copied(),
            com_reference,
            self.weight_n,
            self.settings.control_period_s,
        );
        self.supports = supports;
        offset
    }

    /// The Chebyshev QP's wrench per contact of the state (zero outside its balance set).
    fn desired_wrenches(&mut self) {
        let n = self.fsm.current().contacts.len();
        let r = self.balance.result();
        self.desired.clear();
        for k in 0..n {
            let d = match (
                self.balance_members.iter().position(|&m| m == k),
                r.solution.as_ref(),
            ) {
                (Some(i), Some(s)) => (
                    s.contacts[i].force_local_n,
                    s.contacts[i].torque_local_nm,
                    true,
                ),
                (Some(_), None) => (Vector3::zeros(), Vector3::zeros(), true),
                _ => (Vector3::zeros(), Vector3::zeros(), false),
            };
            self.desired.push(d);
        }
    }
}
