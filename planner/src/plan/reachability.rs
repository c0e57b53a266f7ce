//! The posture checks of `planner validate` and of the search (one implementation for both):
//! whole-body IK of each state's stance (contact targets and the CoM target) against the plan's
//! obstacles, the joint-limit margins ([`super::joint_margin`]) and the joint torques
//! ([`super::torque_check`]) at that posture, and the IK along its swings and slides
//! ([`super::path_check`]).

use nalgebra::{DVector, Point3};

use super::contact::PlanContactMode;
use super::ik_memo::IkMemo;
use super::joint_margin::check_joint_margins;
use super::load::LoadedPlan;
use super::state::PlanState;
use super::torque_check::{TorqueChecker, DEFAULT_TORQUE_MARGIN};
use super::validate::{end_contacts, Check, StanceCheck};
use crate::ik::{
    describe_shortfalls, solve_from_half_sitting, ContactTarget, IkResult, IkSettings, IkStatus,
    IkTargets, TargetMode, WholeBodyIk, DEFAULT_JOINT_LIMIT_MARGIN_RAD,
};
use crate::robot::collision::{Environment, Obstacle, RobotCollision};
use crate::robot::{LoadedRobot, RobotData};

/// Checks each state's end-of-state stance with [`WholeBodyIk`], seeded at half-sitting, and
/// its swings and slides at every waypoint and the midpoints between them.
pub struct IkReachability<'a> {
    robot: &'a LoadedRobot,
    collision: RobotCollision,
    environment: Environment,
    ik: WholeBodyIk,
    data: RobotData,
    torque: TorqueChecker,
    torque_margin: f64,
    joint_limit_margin_rad: f64,
    /// The last state reached and its posture, reused by the torque check.
    posture: Option<(String, DVector<f64>)>,
    /// Every solve's result by its exact inputs (the IK is deterministic).
    memo: IkMemo,
}

impl<'a> IkReachability<'a> {
    /// The checker for `plan`'s obstacles and margins; `Err` names an invalid IK setting.
    pub fn new(robot: &'a LoadedRobot, plan: &LoadedPlan) -> Result<Self, crate::Error> {
        Self::with_margins(
            robot,
            plan.obstacles.clone(),
            plan.plan.torque_margin.unwrap_or(DEFAULT_TORQUE_MARGIN),
            plan.plan
                .joint_limit_margin_rad
                .unwrap_or(DEFAULT_JOINT_LIMIT_MARGIN_RAD),
        )
    }

    /// The checker for `obstacles`, the torque check's `torque_margin` and the IK's and the
    /// joint-limit check's `joint_limit_margin_rad` (the search's, from its scenario).
    pub fn with_margins(
        robot: &'a LoadedRobot,
        obstacles: Vec<Obstacle>,
        torque_margin: f64,
        joint_limit_margin_rad: f64,
    ) -> Result<Self, crate::Error> {
        let model = &robot.model;
        let (collision, _warnings) =
            RobotCollision::new(model, &robot.description.collision_ignore);
        let settings = IkSettings {
            joint_limit_margin_rad,
            ..IkSettings::default()
        };
        Ok(Self {
            robot,
            collision,
            environment: Environment::new(obstacles),
            ik: WholeBodyIk::new(model, settings).map_err(crate::Error::Settings)?,
            data: RobotData::new(model),
            torque: TorqueChecker::new(model)?,
            torque_margin,
            joint_limit_margin_rad,
            posture: None,
            memo: IkMemo::default(),
        })
    }
}

impl IkReachability<'_> {
    /// The whole-body configuration of `state`'s end-of-state stance (its contact poses and CoM
    /// target), or why the IK cannot reach it.
    pub fn configuration(&mut self, state: &PlanState) -> Result<IkResult, String> {
        let result = self.solve(&state_targets(state, None), None)?;
        match &result.status {
            IkStatus::Reached => Ok(result),
            IkStatus::Unreachable(short) => {
                Err(format!("unreachable: {}", describe_shortfalls(short)))
            }
            IkStatus::Colliding(pair) => Err(format!("colliding: {pair}")),
            IkStatus::SolverFailed(s) => Err(format!("the IK's QP solver failed ({s:?})")),
        }
    }

    /// The IK's posture for `targets` against the plan's obstacles, from `seed` (default:
    /// half-sitting moved onto the support targets, as [`Self::configuration`]), pulled towards
    /// half-sitting: whatever its status (reached, unreachable, colliding); `Err` only for
    /// targets the IK cannot use.
    pub fn solve(
        &mut self,
        targets: &IkTargets,
        seed: Option<&DVector<f64>>,
    ) -> Result<IkResult, String> {
        let (ik, data) = (&mut self.ik, &mut self.data);
        let scene = (&self.collision, &self.environment);
        self.memo
            .get_or_solve(targets, seed, || {
                solve_from_half_sitting(ik, self.robot, data, scene, targets, seed)
            })
            .map_err(|e| format!("the IK cannot use this stance: {e}"))
    }

    /// `(hits, misses)` of the memo of IK solves ([`super::ik_memo`]).
    pub fn memo_counts(&self) -> (usize, usize) {
        (self.memo.hits, self.memo.misses)
    }

    /// The end-of-state posture of `state`: the one [`StanceCheck::check`] found last, or
    /// computed again.
    fn end_posture(&mut self, state: &PlanState) -> Result<DVector<f64>, String> {
        match &self.posture {
            Some((name, q)) if *name == state.name => Ok(q.clone()),
            _ => {
                let q = self
                    .configuration(state)
                    .map_err(|e| format!("no posture to check: {e}"))?
                    .q;
                self.posture = Some((state.name.clone(), q.clone()));
                Ok(q)
            }
        }
    }

    /// Every posture check of `state` as `planner validate` runs them (reachability, joint
    /// limits, torque, paths), stopping at the first failure: its check and why. The search
    /// runs this on every state it emits. `Ok`: the end-of-state posture.
    pub fn check_state(
        &mut self,
        plan: &LoadedPlan,
        state: &PlanState,
    ) -> Result<DVector<f64>, (Check, String)> {
        self.check_end_posture(plan, state)?;
        self.path(plan, state).map_err(|e| (Check::Path, e))?;
        self.end_posture(state)
            .map_err(|e| (Check::Reachability, e))
    }

    /// The posture checks of `state`'s end ([`Self::check_state`] without `path`, the costly
    /// one: the search runs them on every state it generates, and `check_state` on the states
    /// of a node before it expands it). `Ok`: the end-of-state posture.
    pub fn check_end_posture(
        &mut self,
        plan: &LoadedPlan,
        state: &PlanState,
    ) -> Result<DVector<f64>, (Check, String)> {
        let checks: [(Check, StanceFn); 3] = [
            (Check::Reachability, |r, p, s| r.check(p, s)),
            (Check::JointLimits, |r, p, s| r.joint_limits(p, s)),
            (Check::Torque, |r, p, s| r.torque(p, s)),
        ];
        for (check, run) in checks {
            run(self, plan, state).map_err(|e| (check, e))?;
        }
        self.end_posture(state)
            .map_err(|e| (Check::Reachability, e))
    }

    /// The robot's collision shapes (as the IK checks them).
    pub fn collision(&self) -> &RobotCollision {
        &self.collision
    }

    /// The plan's obstacles.
    pub fn environment(&self) -> &Environment {
        &self.environment
    }
}

/// The IK targets of `state`: its CoM target and its contacts at their end-of-state poses or,
/// with `time_s` (from the start of the state), each contact that has a trajectory at the
/// trajectory's pose then ([`super::Trajectory::sample`]).
pub fn state_targets(state: &PlanState, time_s: Option<f64>) -> IkTargets {
    IkTargets {
        contacts: state
            .contacts
            .iter()
            .map(|c| {
                let moving = state.trajectories.iter().find(|t| t.contact == c.name);
                let pose_world_surface = match (moving, time_s) {
                    (Some(t), Some(time_s)) => t.sample(time_s).0,
                    _ => c.pose_world_surface(),
                };
                ContactTarget {
                    surface: c.name.clone(),
                    pose_world_surface,
                    // The end-of-state pose of every contact is known, sliding or not (a slide
                    // ends where its trajectory does): target it exactly, so that the check
                    // is of that pose and not of some other point of the plane.
                    mode: match c.mode {
                        PlanContactMode::Fixed | PlanContactMode::Sliding => TargetMode::Fixed,
                    },
                }
            })
            .collect(),
        com_world: Some(Point3::from(state.com_target_world_m)),
    }
}

/// One of [`IkReachability`]'s [`StanceCheck`] methods.
type StanceFn = fn(&mut IkReachability<'_>, &LoadedPlan, &PlanState) -> Result<String, String>;

impl StanceCheck for IkReachability<'_> {
    fn check(&mut self, _plan: &LoadedPlan, state: &PlanState) -> Result<String, String> {
        let result = self.configuration(state)?;
        self.posture = Some((state.name.clone(), result.q.clone()));
        Ok(format!(
            "reached in {} iterations (CoM {:.2} mm from its target)",
            result.iterations,
            result.com_error_m * 1e3
        ))
    }

    /// The joint-limit margins at the posture [`Self::check`] found for `state`.
    fn joint_limits(&mut self, _plan: &LoadedPlan, state: &PlanState) -> Result<String, String> {
        let q = self.end_posture(state)?;
        check_joint_margins(&self.robot.model, &q, self.joint_limit_margin_rad)
    }

    /// The joint torques at the posture [`Self::check`] found for `state` (computed again when
    /// it was not the last state checked).
    fn torque(&mut self, _plan: &LoadedPlan, state: &PlanState) -> Result<String, String> {
        let q = self.end_posture(state)?;
        let contacts = end_contacts(state)?;
        self.torque
            .check(&self.robot.model, &q, contacts, self.torque_margin)
    }

    /// The IK along `state`'s swings and slides ([`super::path_check`]).
    fn path(&mut self, _plan: &LoadedPlan, state: &PlanState) -> Result<String, String> {
        super::path_check::check_paths(self, state)
    }
}
