//! `planner validate`'s checks: every state of a plan re-checked on its own, independently of
//! any search and of what the plan says about itself (balance margin, friction, surfaces,
//! continuity, trajectory limits, completion, and reachability / collision when a robot is
//! given), against its sources of truth ([`Sources`]: the planner's limits, the robot). The
//! newer checks live one per file beside this one (`equilibrium`, `sliding_law`, ...).
//!
//! An infeasible state is a result ([`CheckOutcome::failure`]), never an error.

use nalgebra::{Isometry3, Point3, Vector2, Vector3};

use super::completion::Completion;
use super::contact::{pose_from_file, PlanContact, PlanContactMode};
use super::equilibrium::{check_equilibrium, Gravity};
use super::force_rate::check_force_rate;
use super::load::LoadedPlan;
use super::motion_limits::{check_declared_limits, effective_limits, planner_limits_for};
use super::patch_size::check_patch_size;
use super::robot_mass::check_robot_mass;
use super::sliding_law::check_sliding_law;
use super::sources::{PlannerLimits, Sources};
use super::state::{PlanState, StateKind};
use super::surface_friction::check_surface_friction;
use super::swing_clearance::check_swing_clearance;
use super::trajectory::Trajectory;
use crate::balance::{BalanceStatus, ChebyshevQp, ChebyshevSettings, Limiter};
use crate::contact::{Contact, ContactMode, NormalForceBounds, SlidingMotion};
use crate::qp::ActiveSetSolver;
use crate::stance::{ComConstraint, Stance};

/// Poses of a contact that does not move must agree to this (m, and rad for the rotation angle).
pub const POSE_TOLERANCE: f64 = 1e-6;
/// Relative slack on the trajectory limits (finite differences of exactly timed waypoints).
pub const LIMIT_SLACK: f64 = 1e-6;
/// Slack on the friction cone of a stored force target, N (plans store forces to 0.1 mN).
pub const FORCE_TOLERANCE_N: f64 = 1e-3;

/// The checks, in the order they are run and reported.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Check {
    /// The plan's `mass_kg` is the named robot's model mass (plan-wide, with the first state).
    RobotMass,
    /// Every contact lies on its named surface, which allows its limb; slide waypoints too.
    OnSurface,
    /// No contact's μ exceeds its surface's.
    SurfaceFriction,
    /// Every patch is one of the robot's contact surfaces, no larger than it.
    PatchSize,
    /// Each contact's stored force target is inside its friction cone and bounds.
    Friction,
    /// A sliding contact's stored force opposes its velocity on the friction cone (eq. 8–9).
    SlidingLaw,
    /// The stored force targets balance gravity at the CoM target (eq. 1–2).
    Equilibrium,
    /// The contact set balances at the stored CoM with Chebyshev radius ≥ the plan's margin.
    Balance,
    /// Only the changes the state's kind allows happen between consecutive contact sets.
    Continuity,
    /// Waypoint timing and finite-difference velocity, acceleration and jerk within the
    /// tighter of the declared and the planner's limits.
    Trajectory,
    /// Declared trajectory limits no looser than the planner's.
    DeclaredLimits,
    /// No trajectory waypoint puts its patch into an obstacle.
    SwingClearance,
    /// Regulated normal forces ramp no faster than the planner's limit.
    ForceRate,
    /// Completion conditions refer to the state's regulated forces consistently.
    Completion,
    /// Whole-body IK reaches the stance without collision (only when a robot is given).
    Reachability,
    /// The IK posture keeps every joint `joint_limit_margin_rad` inside its limits.
    JointLimits,
    /// A balanced wrench distribution keeps the IK posture's joint torques within the efforts.
    Torque,
    /// Whole-body IK reaches every swing and slide at each waypoint and between each two.
    Path,
}

impl Check {
    pub const ALL: [Check; 18] = [
        Check::RobotMass,
        Check::OnSurface,
        Check::SurfaceFriction,
        Check::PatchSize,
        Check::Friction,
        Check::SlidingLaw,
        Check::Equilibrium,
        Check::Balance,
        Check::Continuity,
        Check::Trajectory,
        Check::DeclaredLimits,
        Check::SwingClearance,
        Check::ForceRate,
        Check::Completion,
        Check::Reachability,
        Check::JointLimits,
        Check::Torque,
        Check::Path,
    ];

    pub fn as_str(self) -> &'static str {
        match self {
            Check::RobotMass => "robot_mass",
            Check::OnSurface => "on_surface",
            Check::SurfaceFriction => "surface_friction",
            Check::PatchSize => "patch_size",
            Check::Friction => "friction",
            Check::SlidingLaw => "sliding_law",
            Check::Equilibrium => "equilibrium",
            Check::Balance => "balance",
            Check::Continuity => "continuity",
            Check::Trajectory => "trajectory",
            Check::DeclaredLimits => "declared_limits",
            Check::SwingClearance => "swing_clearance",
            Check::ForceRate => "force_rate",
            Check::Completion => "completion",
            Check::Reachability => "reachability",
            Check::JointLimits => "joint_limits",
            Check::Torque => "torque",
            Check::Path => "path",
        }
    }
}

/// The outcome of one check of one state.
#[derive(Clone, Debug, PartialEq)]
pub struct CheckOutcome {
    pub check: Check,
    /// `None`: passed. Otherwise what failed, with its numbers.
    pub failure: Option<String>,
    /// What was checked (e.g. the smallest radius found), for the report.
    pub detail: String,
}

/// Every check of one state.
#[derive(Clone, Debug, PartialEq)]
pub struct StateReport {
    pub name: String,
    pub kind: StateKind,
    pub checks: Vec<CheckOutcome>,
    /// The smallest Chebyshev radius recomputed over the state's samples.
    pub min_radius: Option<f64>,
}

/// The validation of one plan.
#[derive(Clone, Debug, PartialEq)]
pub struct PlanReport {
    pub plan: String,
    pub margin: f64,
    pub states: Vec<StateReport>,
}

impl PlanReport {
    /// The first failing state and check, in plan order.
    pub fn first_failure(&self) -> Option<(&StateReport, &CheckOutcome)> {
        self.states.iter().find_map(|s| {
            s.checks
                .iter()
                .find(|c| c.failure.is_some())
                .map(|c| (s, c))
        })
    }

    pub fn is_feasible(&self) -> bool {
        self.first_failure().is_none()
    }
}

/// A per-state check that needs more than the plan (the robot): `Ok(detail)` or `Err(failure)`.
pub trait StanceCheck {
    fn check(&mut self, plan: &LoadedPlan, state: &PlanState) -> Result<String, String>;

    /// [`Check::Torque`] of the state (see `plan::torque_check`); skipped by default.
    fn torque(&mut self, _plan: &LoadedPlan, _state: &PlanState) -> Result<String, String> {
        Ok("skipped: this checker computes no posture".to_owned())
    }

    /// [`Check::JointLimits`] of the state (see `plan::joint_margin`); skipped by default.
    fn joint_limits(&mut self, _plan: &LoadedPlan, _state: &PlanState) -> Result<String, String> {
        Ok("skipped: this checker computes no posture".to_owned())
    }

    /// [`Check::Path`] of the state (see `plan::path_check`); skipped by default.
    fn path(&mut self, _plan: &LoadedPlan, _state: &PlanState) -> Result<String, String> {
        Ok("skipped: this checker computes no posture".to_owned())
    }
}

/// Validates every state of `plan` against the planner's limits only (no robot: the checks
/// that need it pass as "skipped"). `reachability` runs [`Check::Reachability`]; without it
/// that check passes as "skipped".
pub fn validate_plan(plan: &LoadedPlan, reachability: Option<&mut dyn StanceCheck>) -> PlanReport {
    validate_plan_with(plan, &Sources::default(), reachability)
}

/// Validates every state of `plan` against `sources` (the planner's limits, the robot).
pub fn validate_plan_with(
    plan: &LoadedPlan,
    sources: &Sources,
    mut reachability: Option<&mut dyn StanceCheck>,
) -> PlanReport {
    let mut balance = BalanceChecker::new(plan);
    let states = &plan.plan.states;
    let reports = states
        .iter()
        .enumerate()
        .map(|(i, state)| {
            let previous = i.checked_sub(1).map(|p| &states[p]);
            let mut min_radius = None;
            let end = end_contacts(state);
            let checks = Check::ALL
                .iter()
                .map(|&check| {
                    let result = match check {
                        Check::Balance => balance.check(state, previous, &mut min_radius),
                        Check::Reachability => match reachability.as_deref_mut() {
                            Some(r) => r.check(plan, state),
                            None => Ok("skipped: the plan names no robot".to_owned()),
                        },
                        Check::Equilibrium => end.as_ref().map_err(Clone::clone).and_then(|c| {
                            let gravity = Gravity {
                                mass_kg: plan.plan.mass_kg,
                                gravity_world_mps2: plan.gravity_world_mps2,
                                com_world_m: Point3::from(state.com_target_world_m),
                            };
                            check_equilibrium(state, c, &gravity, &mut balance.solver)
                        }),
                        Check::SlidingLaw => end
                            .as_ref()
                            .map_err(Clone::clone)
                            .and_then(|c| check_sliding_law(state, c)),
                        Check::Torque => match reachability.as_deref_mut() {
                            Some(r) => r.torque(plan, state),
                            None => Ok("skipped: the plan names no robot".to_owned()),
                        },
                        Check::JointLimits => match reachability.as_deref_mut() {
                            Some(r) => r.joint_limits(plan, state),
                            None => Ok("skipped: the plan names no robot".to_owned()),
                        },
                        Check::Path => match reachability.as_deref_mut() {
                            Some(r) => r.path(plan, state),
                            None => Ok("skipped: the plan names no robot".to_owned()),
                        },
                        other => run_check(other, plan, sources, i, state, previous),
                    };
                    outcome(check, result)
                })
                .collect();
            StateReport {
                name: state.name.clone(),
                kind: state.kind,
                checks,
                min_radius,
            }
        })
        .collect();
    PlanReport {
        plan: plan.plan.name.clone(),
        margin: plan.plan.margin,
        states: reports,
    }
}

/// The checks that need only the plan, the sources and the state (and the previous one).
fn run_check(
    check: Check,
    plan: &LoadedPlan,
    sources: &Sources,
    index: usize,
    state: &PlanState,
    previous: Option<&PlanState>,
) -> Result<String, String> {
    let robot = sources.robot.as_ref();
    match check {
        Check::RobotMass => check_robot_mass(plan, robot, index == 0),
        Check::OnSurface => check_on_surface(plan, state),
        Check::SurfaceFriction => check_surface_friction(plan, state),
        Check::PatchSize => check_patch_size(state, robot),
        Check::Friction => check_friction(state),
        Check::Continuity => check_continuity(state, previous),
        Check::Trajectory => check_trajectories(state, &sources.limits),
        Check::DeclaredLimits => check_declared_limits(state, &sources.limits),
        Check::SwingClearance => check_swing_clearance(plan, state),
        Check::ForceRate => check_force_rate(state, &sources.limits),
        Check::Completion => check_completion(state),
        Check::Balance
        | Check::Equilibrium
        | Check::SlidingLaw
        | Check::Reachability
        | Check::JointLimits
        | Check::Torque
        | Check::Path => Err(format!("{} is run by validate_plan_with", check.as_str())),
    }
}

fn outcome(check: Check, result: Result<String, String>) -> CheckOutcome {
    match result {
        Ok(detail) => CheckOutcome {
            check,
            failure: None,
            detail,
        },
        Err(failure) => CheckOutcome {
            check,
            detail: String::new(),
            failure: Some(failure),
        },
    }
}

/// The balance contacts at the end of `state`, where its force targets are stored (also the
/// torque check's).
pub fn end_contacts(state: &PlanState) -> Result<Vec<Contact>, String> {
    let end = Sample {
        label: "end".to_owned(),
        time_s: state.duration_s,
        without: Vec::new(),
    };
    sample_contacts(state, &end).map_err(|e| format!("end of the state: {e}"))
}

fn check_on_surface(plan: &LoadedPlan, state: &PlanState) -> Result<String, String> {
    for c in &state.contacts {
        let Some(surface) = plan.surface(&c.surface) else {
            return Err(format!("{}: no surface `{}`", c.name, c.surface));
        };
        if !surface.allows(&c.limb) {
            return Err(format!(
                "{}: limb `{}` may not touch surface `{}` (allowed: {})",
                c.name,
                c.limb,
                surface.name,
                surface.limbs.join(", ")
            ));
        }
        surface
            .check_patch(&c.pose_world_surface(), c.half_extents_m)
            .map_err(|off| format!("{} is off surface `{}`: {off}", c.name, surface.name))?;
        let sliding_trajectory = state
            .trajectories
            .iter()
            .filter(|t| t.contact == c.name && c.mode == PlanContactMode::Sliding);
        for t in sliding_trajectory {
            for w in &t.waypoints {
                surface
                    .check_patch(
                        &pose_from_file(w.position_world_m, w.rpy_world_rad),
                        c.half_extents_m,
                    )
                    .map_err(|off| {
                        format!(
                            "{} slides off surface `{}` at t = {:.3} s: {off}",
                            c.name, surface.name, w.time_s
                        )
                    })?;
            }
        }
    }
    Ok(format!(
        "{} contacts on their surfaces",
        state.contacts.len()
    ))
}

fn check_friction(state: &PlanState) -> Result<String, String> {
    let mut worst_ratio: f64 = 0.0;
    for c in &state.contacts {
        let [fx, fy, fz] = c.force_target_local_n;
        let tangential = fx.hypot(fy);
        if fz < 0.0 {
            return Err(format!(
                "{}: force target pulls on the surface: f_n = {fz:.3} N < 0",
                c.name
            ));
        }
        let limit = c.friction * fz;
        if tangential > limit + FORCE_TOLERANCE_N {
            return Err(format!(
                "{}: force target outside the friction cone: |f_t| = {tangential:.3} N > μ f_n = {} × {fz:.3} = {limit:.3} N",
                c.name, c.friction
            ));
        }
        if let Some(b) = &c.normal_force_bounds_n {
            if fz < b.min - FORCE_TOLERANCE_N || b.max.is_some_and(|m| fz > m + FORCE_TOLERANCE_N) {
                return Err(format!(
                    "{}: f_n = {fz:.3} N outside its bounds [{}, {}] N",
                    c.name,
                    b.min,
                    b.max.map_or("∞".to_owned(), |m| m.to_string())
                ));
            }
        }
        if let Some(t) = &c.normal_force {
            if (fz - t.target_n).abs() > t.tolerance_n + FORCE_TOLERANCE_N {
                return Err(format!(
                    "{}: force target's f_n = {fz:.3} N differs from the regulated target {} N by more than {} N",
                    c.name, t.target_n, t.tolerance_n
                ));
            }
        }
        if fz > 0.0 && c.friction > 0.0 {
            worst_ratio = worst_ratio.max(tangential / limit);
        }
    }
    Ok(format!("largest |f_t| / (μ f_n) = {worst_ratio:.3}"))
}

/// One instant at which a state's contact set is balanced.
struct Sample {
    label: String,
    time_s: f64,
    /// Contacts left out (an added contact during its swing).
    without: Vec<String>,
}

/// Re-solves the Chebyshev QP for the samples of every state.
struct BalanceChecker {
    qp: Option<ChebyshevQp>,
    solver: ActiveSetSolver,
    mass_kg: f64,
    gravity_world_mps2: Vector3<f64>,
    margin: f64,
}

impl BalanceChecker {
    fn new(plan: &LoadedPlan) -> Self {
        Self {
            qp: ChebyshevQp::new(ChebyshevSettings::default()).ok(),
            solver: ActiveSetSolver::default(),
            mass_kg: plan.plan.mass_kg,
            gravity_world_mps2: plan.gravity_world_mps2,
            margin: plan.plan.margin,
        }
    }

    fn samples(state: &PlanState, previous: Option<&PlanState>) -> Vec<Sample> {
        let mut out = Vec::new();
        if state.kind == StateKind::AddContact {
            if let Some(prev) = previous {
                let added: Vec<String> = state
                    .contacts
                    .iter()
                    .filter(|c| !prev.contacts.iter().any(|p| p.name == c.name))
                    .map(|c| c.name.clone())
                    .collect();
                if !added.is_empty() {
                    out.push(Sample {
                        label: format!("swing (without {})", added.join(", ")),
                        time_s: 0.0,
                        without: added,
                    });
                }
            }
        }
        let mut times: Vec<f64> = vec![0.0, state.duration_s];
        for t in &state.trajectories {
            if state
                .contacts
                .iter()
                .any(|c| c.name == t.contact && c.mode == PlanContactMode::Sliding)
            {
                times.extend(t.waypoints.iter().map(|w| w.time_s));
            }
        }
        times.retain(|t| t.is_finite());
        times.sort_by(f64::total_cmp);
        times.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
        for t in times {
            out.push(Sample {
                label: format!("t = {t:.3} s"),
                time_s: t,
                without: Vec::new(),
            });
        }
        out
    }

    fn check(
        &mut self,
        state: &PlanState,
        previous: Option<&PlanState>,
        min_radius: &mut Option<f64>,
    ) -> Result<String, String> {
        let Some(qp) = self.qp.as_mut() else {
            return Err("the Chebyshev QP's default settings are invalid".to_owned());
        };
        let com = Point3::from(state.com_target_world_m);
        let samples = Self::samples(state, previous);
        let mut worst: Option<(f64, String)> = None;
        for sample in &samples {
            let contacts = sample_contacts(state, sample)
                .map_err(|e| format!("{}: cannot form the stance: {e}", sample.label))?;
            let stance = Stance::new(
                self.mass_kg,
                self.gravity_world_mps2,
                contacts,
                ComConstraint::Fixed {
                    position_world: com,
                },
            )
            .map_err(|e| format!("{}: cannot form the stance: {e}", sample.label))?;
            let result = qp.solve(&stance, &mut self.solver, None);
            let radius = result.radius();
            let blocked_by = result
                .limiting
                .first()
                .map(|l| match l.limiter {
                    Limiter::Contact { contact, family } => format!(
                        "; limited by {}: {}",
                        stance.contacts()[contact].name,
                        family.describe()
                    ),
                    Limiter::ComBox => "; limited by the CoM box".to_owned(),
                    Limiter::Equilibrium => {
                        "; the equilibrium with the sliding forces cannot hold".to_owned()
                    }
                    Limiter::JointTorque { coordinate } => {
                        format!("; limited by the torque of coordinate {coordinate}")
                    }
                })
                .unwrap_or_default();
            let r = match (result.status, radius) {
                (BalanceStatus::SolverFailed(s), _) => {
                    return Err(format!("{}: the QP solver failed ({s:?})", sample.label))
                }
                (_, Some(r)) => r,
                (status, None) => {
                    return Err(format!(
                        "{}: {} at CoM [{:.4}, {:.4}, {:.4}] m{blocked_by}",
                        sample.label,
                        status.as_str(),
                        com.x,
                        com.y,
                        com.z
                    ))
                }
            };
            *min_radius = Some(min_radius.map_or(r, |m: f64| m.min(r)));
            if r < self.margin || result.status != BalanceStatus::Feasible {
                return Err(format!(
                    "{}: Chebyshev radius r = {r:.5} < margin {} ({}) at CoM [{:.4}, {:.4}, {:.4}] m{blocked_by}",
                    sample.label,
                    self.margin,
                    result.status.as_str(),
                    com.x,
                    com.y,
                    com.z
                ));
            }
            if worst.as_ref().is_none_or(|(w, _)| r < *w) {
                worst = Some((r, sample.label.clone()));
            }
        }
        let (r, at) = worst.unwrap_or((f64::NAN, String::new()));
        Ok(format!(
            "smallest r = {r:.5} ≥ margin {} over {} samples (at {at}; the plan says {:.5})",
            self.margin,
            samples.len(),
            state.chebyshev_radius
        ))
    }
}

/// The regulated normal force of `c` at `time_s` from the start of the state, N.
fn regulated_force_n(c: &PlanContact, time_s: f64) -> Option<f64> {
    c.normal_force.as_ref().map(|t| t.at_n(time_s))
}

/// The stance contacts of one sample: regulated forces pinned to their value at the sample's
/// time (within their tolerance), sliding contacts moving with their trajectory's velocity
/// (a sliding contact at rest sticks, so it is checked as fixed).
fn sample_contacts(state: &PlanState, sample: &Sample) -> Result<Vec<Contact>, String> {
    let mut out = Vec::with_capacity(state.contacts.len());
    for c in &state.contacts {
        if sample.without.contains(&c.name) {
            continue;
        }
        let mut contact = c.to_fixed_contact().map_err(|e| e.to_string())?;
        let regulated = regulated_force_n(c, sample.time_s);
        if let (Some(f), Some(t)) = (regulated, &c.normal_force) {
            contact.normal_force = NormalForceBounds::regulated(f, t.tolerance_n)
                .map_err(|e| format!("{}: {e}", c.name))?;
        }
        let trajectory = state.trajectories.iter().find(|t| t.contact == c.name);
        if let (PlanContactMode::Sliding, Some(t)) = (c.mode, trajectory) {
            let (pose, velocity_world) = t.sample(sample.time_s);
            contact.pose_world_surface = pose;
            let velocity_local = pose.rotation.inverse() * velocity_world;
            let velocity_local = Vector2::new(velocity_local.x, velocity_local.y);
            if velocity_local.norm() >= crate::contact::MIN_SLIDING_SPEED_MPS {
                let f_n = regulated.unwrap_or(c.force_target_local_n[2]);
                contact.mode = ContactMode::Sliding(
                    SlidingMotion::new(velocity_local, f_n)
                        .map_err(|e| format!("{}: {e}", c.name))?,
                );
            }
        }
        out.push(contact);
    }
    Ok(out)
}

/// Angle of the rotation between two poses (rad) and distance between their origins (m).
fn pose_difference(a: &Isometry3<f64>, b: &Isometry3<f64>) -> (f64, f64) {
    let d = a.inverse() * b;
    (d.translation.vector.norm(), d.rotation.angle())
}

fn check_continuity(state: &PlanState, previous: Option<&PlanState>) -> Result<String, String> {
    let Some(prev) = previous else {
        return Ok("first state: nothing to compare with".to_owned());
    };
    let kind = state.kind;
    let (mut added, mut removed, mut switched, mut moved) = (0, 0, 0, 0);
    for c in &state.contacts {
        let trajectory = state.trajectories.iter().find(|t| t.contact == c.name);
        let end_of = |t: &Trajectory| -> Isometry3<f64> {
            let w = &t.waypoints[t.waypoints.len() - 1];
            pose_from_file(w.position_world_m, w.rpy_world_rad)
        };
        let Some(p) = prev.contacts.iter().find(|p| p.name == c.name) else {
            if kind != StateKind::AddContact {
                return Err(format!(
                    "{} appears in a `{}` state (only `add_contact` may add a contact)",
                    c.name,
                    kind.as_str()
                ));
            }
            let Some(t) = trajectory else {
                return Err(format!("{} is added without a swing trajectory", c.name));
            };
            let (dp, da) = pose_difference(&end_of(t), &c.pose_world_surface());
            if dp > POSE_TOLERANCE || da > POSE_TOLERANCE {
                return Err(format!(
                    "{}'s swing ends {dp:.6} m / {da:.6} rad from where it lands",
                    c.name
                ));
            }
            added += 1;
            continue;
        };
        if p.limb != c.limb
            || p.surface != c.surface
            || p.half_extents_m != c.half_extents_m
            || p.friction != c.friction
        {
            return Err(format!(
                "{} changes its limb, surface, size or friction between states",
                c.name
            ));
        }
        if p.mode != c.mode {
            let allowed = matches!(
                (kind, p.mode, c.mode),
                (
                    StateKind::FixedToSliding,
                    PlanContactMode::Fixed,
                    PlanContactMode::Sliding
                ) | (
                    StateKind::SlidingToFixed,
                    PlanContactMode::Sliding,
                    PlanContactMode::Fixed
                )
            );
            if !allowed {
                return Err(format!(
                    "{} switches from {:?} to {:?} in a `{}` state",
                    c.name,
                    p.mode,
                    c.mode,
                    kind.as_str()
                ));
            }
            switched += 1;
        }
        if let (Some(before), Some(now)) = (&p.normal_force, &c.normal_force) {
            // A regulated force starts where the previous state left it (no step in the force).
            if (now.start_n() - before.target_n).abs() > now.tolerance_n {
                return Err(format!(
                    "{}'s regulated normal force jumps from {} N to {} N at the start of the state",
                    c.name,
                    before.target_n,
                    now.start_n()
                ));
            }
        }
        let (dp, da) = pose_difference(&p.pose_world_surface(), &c.pose_world_surface());
        let jumps = dp > POSE_TOLERANCE || da > POSE_TOLERANCE;
        match trajectory {
            Some(t) => {
                if kind != StateKind::Slide || c.mode != PlanContactMode::Sliding {
                    return Err(format!(
                        "{} has a trajectory in a `{}` state while {:?} (only sliding contacts move, in `slide` states)",
                        c.name,
                        kind.as_str(),
                        c.mode
                    ));
                }
                let first = &t.waypoints[0];
                let (sp, sa) = pose_difference(
                    &p.pose_world_surface(),
                    &pose_from_file(first.position_world_m, first.rpy_world_rad),
                );
                let (ep, ea) = pose_difference(&end_of(t), &c.pose_world_surface());
                if sp > POSE_TOLERANCE || sa > POSE_TOLERANCE {
                    return Err(format!(
                        "{}'s slide starts {sp:.6} m / {sa:.6} rad from where the previous state left it",
                        c.name
                    ));
                }
                if ep > POSE_TOLERANCE || ea > POSE_TOLERANCE {
                    return Err(format!(
                        "{}'s slide ends {ep:.6} m / {ea:.6} rad from its pose in the state",
                        c.name
                    ));
                }
                moved += 1;
            }
            None if jumps => {
                return Err(format!(
                    "{} jumps {dp:.6} m / {da:.6} rad from the previous state without a trajectory",
                    c.name
                ))
            }
            None => {}
        }
    }
    for p in &prev.contacts {
        if !state.contacts.iter().any(|c| c.name == p.name) {
            if kind != StateKind::RemoveContact {
                return Err(format!(
                    "{} vanishes in a `{}` state (only `remove_contact` may remove a contact)",
                    p.name,
                    kind.as_str()
                ));
            }
            removed += 1;
        }
    }
    let did = match kind {
        StateKind::AddContact => added > 0,
        StateKind::RemoveContact => removed > 0,
        StateKind::FixedToSliding | StateKind::SlidingToFixed => switched > 0,
        StateKind::Slide => moved > 0,
        StateKind::Hold | StateKind::ForceRamp => true,
    };
    if !did {
        return Err(format!(
            "a `{}` state that changes nothing of its kind",
            kind.as_str()
        ));
    }
    Ok(format!(
        "from `{}`: {added} added, {removed} removed, {switched} switched, {moved} moved",
        prev.name
    ))
}

fn check_trajectories(state: &PlanState, planner: &PlannerLimits) -> Result<String, String> {
    let mut worst = (0.0f64, 0.0f64, 0.0f64);
    for t in &state.trajectories {
        let w = &t.waypoints;
        if w[0].time_s.abs() > 1e-9 {
            return Err(format!(
                "{}: the first waypoint is at {} s, not 0",
                t.contact, w[0].time_s
            ));
        }
        for k in 1..w.len() {
            if w[k].time_s <= w[k - 1].time_s {
                return Err(format!(
                    "{}: waypoint times must increase: waypoint {k} at {} s after {} s",
                    t.contact,
                    w[k].time_s,
                    w[k - 1].time_s
                ));
            }
        }
        let end = w[w.len() - 1].time_s;
        if end > state.duration_s + 1e-9 {
            return Err(format!(
                "{}: the trajectory lasts {end} s, longer than the state ({} s)",
                t.contact, state.duration_s
            ));
        }
        // Finite differences: velocity per segment, acceleration between segments, jerk between
        // accelerations, each at the midpoints of what it differentiates.
        let mut v: Vec<(f64, Vector3<f64>)> = Vec::with_capacity(w.len() - 1);
        for k in 0..w.len() - 1 {
            let dt = w[k + 1].time_s - w[k].time_s;
            let dp =
                Vector3::from(w[k + 1].position_world_m) - Vector3::from(w[k].position_world_m);
            v.push((0.5 * (w[k].time_s + w[k + 1].time_s), dp / dt));
        }
        let derivative = |x: &[(f64, Vector3<f64>)]| -> Vec<(f64, Vector3<f64>)> {
            x.windows(2)
                .map(|p| {
                    let dt = p[1].0 - p[0].0;
                    (0.5 * (p[0].0 + p[1].0), (p[1].1 - p[0].1) / dt)
                })
                .collect()
        };
        let a = derivative(&v);
        let j = derivative(&a);
        let limits = effective_limits(&t.limits, &planner_limits_for(state, t, planner).0);
        for (name, values, limit, unit) in [
            ("velocity", &v, limits.max_velocity_mps, "m/s"),
            ("acceleration", &a, limits.max_acceleration_mps2, "m/s²"),
            ("jerk", &j, limits.max_jerk_mps3, "m/s³"),
        ] {
            for (time, x) in values.iter() {
                if x.norm() > limit * (1.0 + LIMIT_SLACK) {
                    return Err(format!(
                        "{}: {name} {:.4} {unit} at t = {time:.3} s exceeds its limit {limit} {unit}",
                        t.contact,
                        x.norm()
                    ));
                }
            }
        }
        let peak = |x: &[(f64, Vector3<f64>)]| x.iter().map(|(_, v)| v.norm()).fold(0.0, f64::max);
        worst = (
            worst.0.max(peak(&v) / limits.max_velocity_mps),
            worst.1.max(peak(&a) / limits.max_acceleration_mps2),
            worst.2.max(peak(&j) / limits.max_jerk_mps3),
        );
    }
    if state.trajectories.is_empty() {
        return Ok("no trajectory".to_owned());
    }
    Ok(format!(
        "{} trajectories; peak fraction of the limits: velocity {:.2}, acceleration {:.2}, jerk {:.2}",
        state.trajectories.len(),
        worst.0,
        worst.1,
        worst.2
    ))
}

fn check_completion(state: &PlanState) -> Result<String, String> {
    for c in &state.completion {
        if let Completion::NormalForceReached {
            contact,
            target_n,
            tolerance_n,
            timeout_s,
        } = c
        {
            let Some(pc) = state.contacts.iter().find(|p| &p.name == contact) else {
                return Err(format!("waits for the force of absent contact {contact}"));
            };
            let Some(t) = &pc.normal_force else {
                return Err(format!(
                    "waits for {contact}'s normal force {target_n} N, which is not regulated"
                ));
            };
            if (t.target_n - target_n).abs() > *tolerance_n {
                return Err(format!(
                    "waits for {contact} at {target_n} N but regulates it to {} N",
                    t.target_n
                ));
            }
            if *timeout_s < t.ramp_duration_s {
                return Err(format!(
                    "{contact}'s timeout {timeout_s} s is shorter than its ramp ({} s)",
                    t.ramp_duration_s
                ));
            }
        }
    }
    Ok(format!("{} conditions", state.completion.len()))
}
