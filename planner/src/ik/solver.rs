//! The whole-body IK: iterated QPs with a diagonal cost on `planner::qp`, one `integrate` each.
//!
//! Variables `x = [Δv (nv), s (one slack per task row)]`, cost
//! `½ λ‖Δv‖² + ½ μ‖Δq_j − (q_posture − q)_j‖² + ½ Σ w_r s_r²` (diagonal; the posture term only on the
//! joint coordinates), subject to
//! - task rows `J_r Δv − s_r = −e_r`: a fixed contact's 6 (position error `p − p*`, orientation
//!   error `log(R R*ᵀ)`, world axes), a sliding contact's 3 (height above the target plane, and the
//!   two tangential components of the rotation taking the surface normal onto the target's), the
//!   CoM's 3;
//! - joint limits and step bounds `max(lower − q, −step) ≤ Δq ≤ min(upper − q, step)`, and the
//!   base's step bounds (a mimic joint has no coordinate: only its master's limits are rows);
//!   limit avoidance: a first pass tightens every range by `joint_limit_margin_rad` on each
//!   side, and only a posture that pass cannot reach may use the last margin of a range;
//! - linearised distance constraints `d + ḋ(Δv) ≥ margin` for the pairs closer than the activation
//!   distance, `ḋ = n · (J_b(p_b) − J_a(p_a)) Δv` with the witness points `p_a`, `p_b` and the
//!   normal `n` from `a` to `b` (an obstacle does not move). The links carrying a contact, and
//!   the links they carry (a hand's fingers), are not kept off the obstacles (they are meant to
//!   touch them); they count as colliding beyond `contact_penetration_tolerance_m`.
//!
//! The slack makes every QP feasible whatever the targets: an unreachable target leaves a
//! residual, which is how it is detected. A QP made infeasible by the distance rows (a posture
//! already deeper in collision than one step can undo) is solved again with those rows only
//! asking that no distance decreases (`Δv = 0` is then feasible).
//!
//! Outcome: tasks not met → [`IkStatus::Unreachable`] (worst first); tasks met but a pair
//! penetrating → [`IkStatus::Colliding`]; else [`IkStatus::Reached`].

use nalgebra::{DVector, Matrix3xX, Matrix6xX, Vector3};

use super::result::{ContactResidual, IkResult, IkStatus, Shortfall};
use super::seed::is_support;
use super::settings::IkSettings;
use super::target::{IkTargets, TargetMode};
use crate::error::InvalidValue;
use crate::qp::{ActiveSetSolver, QpProblem, QpSolution, QpSolver, QpStatus};
use crate::robot::collision::{Environment, Other, Proximity, RobotCollision};
use crate::robot::configuration::integrate_into;
use crate::robot::model::JointType;
use crate::robot::{com_jacobian, forward_kinematics, frame_jacobian, point_jacobian};
use crate::robot::{FrameId, RobotData, RobotModel};

/// Largest distance increase a distance row may demand in one step, m.
const MAX_DISTANCE_RECOVERY_M: f64 = 0.02;

/// The IK workspace: settings, the QP and its solver, kinematics scratch. Reuse it between solves.
#[derive(Debug)]
pub struct WholeBodyIk {
    settings: IkSettings,
    data: RobotData,
    solver: ActiveSetSolver,
    problem: QpProblem,
    solution: QpSolution,
    jac: Matrix6xX<f64>,
    jac_b: Matrix6xX<f64>,
    com_jac: Matrix3xX<f64>,
    proximities: Vec<Proximity>,
    q_next: DVector<f64>,
    dv: DVector<f64>,
    /// `(position m, angle rad)` error of every contact target, `errors`.
    errors: Vec<(f64, f64)>,
}

/// A target resolved against the model.
struct Resolved {
    frame: FrameId,
    mode: TargetMode,
    weight: f64,
}

impl WholeBodyIk {
    pub fn new(model: &RobotModel, settings: IkSettings) -> Result<Self, InvalidValue> {
        settings.validate()?;
        Ok(Self {
            settings,
            data: RobotData::new(model),
            solver: ActiveSetSolver::default(),
            problem: QpProblem::default(),
            solution: QpSolution::default(),
            jac: Matrix6xX::zeros(model.nv()),
            jac_b: Matrix6xX::zeros(model.nv()),
            com_jac: Matrix3xX::zeros(model.nv()),
            proximities: Vec::new(),
            q_next: DVector::zeros(model.nq()),
            dv: DVector::zeros(model.nv()),
            errors: Vec::new(),
        })
    }

    pub fn settings(&self) -> &IkSettings {
        &self.settings
    }

    /// Kinematics of the last configuration `solve` looked at.
    pub fn data(&self) -> &RobotData {
        &self.data
    }

    /// Solves for `targets` from `q_seed`, pulling the joints towards `q_posture`. Bad targets
    /// (an unknown surface, a non-finite pose) are errors naming `contacts[i]`; an unreachable or
    /// colliding posture is an [`IkStatus`].
    ///
    /// # Panics
    /// If `q_seed` or `q_posture` do not have the model's `nq`, or `model` is not the one `self`
    /// was built for.
    ///
    /// Limit avoidance: a first pass keeps every joint `joint_limit_margin_rad` inside its
    /// limits; when it does not reach, a second pass goes on from its posture with the full
    /// range (the iterations of both are counted).
    pub fn solve(
        &mut self,
        model: &RobotModel,
        collision: &RobotCollision,
        environment: &Environment,
        targets: &IkTargets,
        q_seed: &DVector<f64>,
        q_posture: &DVector<f64>,
    ) -> Result<IkResult, InvalidValue> {
        let margin = self.settings.joint_limit_margin_rad;
        let scene = (collision, environment);
        let first = self.solve_pass(model, scene, targets, q_seed, q_posture, margin)?;
        if first.is_reached() || margin == 0.0 || matches!(first.status, IkStatus::SolverFailed(_))
        {
            return Ok(first);
        }
        let mut full = self.solve_pass(model, scene, targets, &first.q, q_posture, 0.0)?;
        full.iterations += first.iterations;
        Ok(full)
    }

    /// One IK pass with every joint's limits tightened by `margin` (rad or m) on each side.
    fn solve_pass(
        &mut self,
        model: &RobotModel,
        (collision, environment): (&RobotCollision, &Environment),
        targets: &IkTargets,
        q_seed: &DVector<f64>,
        q_posture: &DVector<f64>,
        margin: f64,
    ) -> Result<IkResult, InvalidValue> {
        let resolved = self.resolve(model, targets)?;
        let s = self.settings.clone();
        // Bodies carrying a contact surface, and everything they carry (a hand and its fingers).
        let contact_bodies: Vec<usize> =
            resolved.iter().map(|r| model.frame(r.frame).body).collect();
        let touching: Vec<bool> = (0..model.bodies().len())
            .map(|b| {
                let mut cursor = Some(b);
                while let Some(i) = cursor {
                    if contact_bodies.contains(&i) {
                        return true;
                    }
                    cursor = model.bodies()[i].parent;
                }
                false
            })
            .collect();
        let on_contact_body = |i: usize| touching[collision.shapes()[i].body];
        // A seed outside the joint limits starts at the nearest limit (the limit rows then hold).
        let mut q = q_seed.clone();
        clamp_to_limits(model, &mut q, margin);
        let mut iterations = 0;
        let mut failure = None;
        let mut warm: Vec<usize> = Vec::new();
        // The closest self and environment pairs of the final `q`, when the loop found them.
        let mut closest: Option<(Option<Proximity>, Option<Proximity>)> = None;
        let apart = |p: &Option<Proximity>| p.is_none_or(|p| p.separation.distance_m >= 0.0);
        for _ in 0..s.max_iterations {
            forward_kinematics(model, &mut self.data, &q);
            let com_error = self.errors(model, targets, &resolved);
            // Targets met is not enough while the posture collides: the distance rows of the
            // next iterations push the shapes apart (a free leg next to the stance leg).
            if self.within_tolerance(com_error) {
                let min_self = collision.closest_self(&self.data);
                if apart(&min_self) {
                    let min_environment =
                        collision.closest_environment(&self.data, environment, on_contact_body);
                    if apart(&min_environment) {
                        closest = Some((min_self, min_environment));
                        break;
                    }
                }
            }
            let joint_rows = self.build(
                model,
                collision,
                environment,
                targets,
                &resolved,
                &q,
                q_posture,
                &on_contact_body,
                margin,
            );
            iterations += 1;
            // Only the joint rows keep their indices from one iteration to the next.
            warm.retain(|&r| r < joint_rows);
            self.solver
                .solve(&self.problem, Some(&warm), &mut self.solution);
            if self.solution.status() != QpStatus::Optimal && self.problem.ineq.len() > joint_rows {
                // Ask the distance rows only not to get worse: Δv = 0 is then feasible.
                for rhs in &mut self.problem.ineq.rhs[joint_rows..] {
                    *rhs = rhs.max(0.0);
                }
                self.solver.solve(&self.problem, None, &mut self.solution);
            }
            if self.solution.status() != QpStatus::Optimal {
                failure = Some(self.solution.status());
                break;
            }
            warm.clone_from(&self.solution.active_set);
            let nv = model.nv();
            for k in 0..nv {
                self.dv[k] = self.solution.x[k];
            }
            integrate_into(model, &q, &self.dv, 1.0, &mut self.q_next);
            clamp_to_limits(model, &mut self.q_next, margin);
            std::mem::swap(&mut q, &mut self.q_next);
            if self.dv.amax() < 1e-9 {
                break;
            }
        }
        forward_kinematics(model, &mut self.data, &q);
        let com_error = self.errors(model, targets, &resolved);
        let residuals: Vec<ContactResidual> = targets
            .contacts
            .iter()
            .zip(&self.errors)
            .map(
                |(t, &(position_error_m, angle_error_rad))| ContactResidual {
                    surface: t.surface.clone(),
                    position_error_m,
                    angle_error_rad,
                },
            )
            .collect();
        let (min_self, min_environment) = closest.unwrap_or_else(|| {
            (
                collision.closest_self(&self.data),
                collision.closest_environment(&self.data, environment, on_contact_body),
            )
        });
        let min_self = min_self.map(|p| collision.describe(&p, environment));
        let min_environment = min_environment.map(|p| collision.describe(&p, environment));
        let contact_touch = collision
            .closest_environment(&self.data, environment, |i| !on_contact_body(i))
            .map(|p| collision.describe(&p, environment));
        let colliding = [
            min_self.clone().filter(|p| p.distance_m < 0.0),
            min_environment.clone().filter(|p| p.distance_m < 0.0),
            contact_touch.filter(|p| p.distance_m < -s.contact_penetration_tolerance_m),
        ]
        .into_iter()
        .flatten()
        .min_by(|a, b| a.distance_m.total_cmp(&b.distance_m));
        let status = if let Some(f) = failure {
            IkStatus::SolverFailed(f)
        } else if !self.within_tolerance(com_error) {
            let mut short: Vec<Shortfall> = residuals
                .iter()
                .filter(|r| {
                    r.position_error_m > s.position_tolerance_m
                        || r.angle_error_rad > s.angle_tolerance_rad
                })
                .map(|r| Shortfall {
                    task: r.surface.clone(),
                    distance_m: r.position_error_m,
                    angle_rad: r.angle_error_rad,
                })
                .collect();
            if com_error > s.com_tolerance_m {
                short.push(Shortfall {
                    task: "CoM".into(),
                    distance_m: com_error,
                    angle_rad: 0.0,
                });
            }
            short.sort_by(|a, b| b.distance_m.total_cmp(&a.distance_m));
            IkStatus::Unreachable(short)
        } else if let Some(pair) = colliding {
            IkStatus::Colliding(pair)
        } else {
            IkStatus::Reached
        };
        Ok(IkResult {
            status,
            q,
            iterations,
            contacts: residuals,
            com_error_m: com_error,
            min_self,
            min_environment,
        })
    }

    fn resolve(
        &self,
        model: &RobotModel,
        targets: &IkTargets,
    ) -> Result<Vec<Resolved>, InvalidValue> {
        let mut out = Vec::with_capacity(targets.contacts.len());
        for (i, t) in targets.contacts.iter().enumerate() {
            let field = format!("contacts[{i}]");
            let frame = model.frame_id(&t.surface).ok_or_else(|| {
                InvalidValue::new(
                    format!("{field}.surface"),
                    format!(
                        "the robot `{}` has no surface or frame `{}`",
                        model.name(),
                        t.surface
                    ),
                )
            })?;
            let pose = t.pose_world_surface.to_homogeneous();
            if !pose.iter().all(|v| v.is_finite()) {
                return Err(InvalidValue::new(
                    format!("{field}.pose_world_surface"),
                    "must be finite",
                ));
            }
            if out.iter().any(|r: &Resolved| r.frame == frame) {
                return Err(InvalidValue::new(
                    format!("{field}.surface"),
                    format!("`{}` has two targets", t.surface),
                ));
            }
            let support = if is_support(&t.pose_world_surface) {
                self.settings.support_weight_factor
            } else {
                1.0
            };
            out.push(Resolved {
                frame,
                mode: t.mode,
                weight: self.settings.contact_weight * support,
            });
        }
        if let Some(c) = targets.com_world {
            if !c.iter().all(|v| v.is_finite()) {
                return Err(InvalidValue::new("com_world", "must be finite"));
            }
        }
        Ok(out)
    }

    /// Errors `(position m, angle rad)` of every contact into `self.errors`, and the CoM's
    /// distance to its target, at the current kinematics. Does not allocate once sized.
    fn errors(&mut self, model: &RobotModel, targets: &IkTargets, resolved: &[Resolved]) -> f64 {
        self.errors.clear();
        for (t, r) in targets.contacts.iter().zip(resolved) {
            let pose = self.data.pose_world_frame(r.frame);
            let target = &t.pose_world_surface;
            self.errors.push(match r.mode {
                TargetMode::Fixed => (
                    (pose.translation.vector - target.translation.vector).norm(),
                    (pose.rotation * target.rotation.inverse()).angle(),
                ),
                TargetMode::Sliding => {
                    let n = target.rotation * Vector3::z();
                    let z = pose.rotation * Vector3::z();
                    (
                        n.dot(&(pose.translation.vector - target.translation.vector))
                            .abs(),
                        z.cross(&n).norm().atan2(z.dot(&n)),
                    )
                }
            });
        }
        match targets.com_world {
            Some(c) => (crate::robot::center_of_mass(model, &mut self.data) - c.coords).norm(),
            None => 0.0,
        }
    }

    /// Whether `self.errors` and `com_error` are within the tolerances.
    fn within_tolerance(&self, com_error: f64) -> bool {
        let s = &self.settings;
        com_error <= s.com_tolerance_m
            && self.errors.iter().all(|&(position, angle)| {
                position <= s.position_tolerance_m && angle <= s.angle_tolerance_rad
            })
    }

    /// Fills `self.problem` for the current kinematics; returns the number of joint-limit and
    /// step rows (the distance rows follow them).
    #[allow(clippy::too_many_arguments)]
    fn build(
        &mut self,
        model: &RobotModel,
        collision: &RobotCollision,
        environment: &Environment,
        targets: &IkTargets,
        resolved: &[Resolved],
        q: &DVector<f64>,
        q_posture: &DVector<f64>,
        on_contact_body: &dyn Fn(usize) -> bool,
        margin: f64,
    ) -> usize {
        let s = &self.settings;
        let nv = model.nv();
        let task_rows: usize = resolved
            .iter()
            .map(|r| match r.mode {
                TargetMode::Fixed => 6,
                TargetMode::Sliding => 3,
            })
            .sum::<usize>()
            + if targets.com_world.is_some() { 3 } else { 0 };
        let p = &mut self.problem;
        p.p_diag.clear();
        p.p_diag.resize(nv + task_rows, s.damping);
        p.q.clear();
        p.q.resize(nv + task_rows, 0.0);
        p.eq.clear();
        p.ineq.clear();
        for body in model.bodies() {
            let j = &body.joint;
            if j.nv == 1 {
                p.p_diag[j.idx_v] += s.posture_weight;
                p.q[j.idx_v] = -s.posture_weight * (q_posture[j.idx_q] - q[j.idx_q]);
            }
        }
        // Task rows.
        let mut row = 0;
        for (t, r) in targets.contacts.iter().zip(resolved) {
            frame_jacobian(model, &self.data, r.frame, &mut self.jac);
            let pose = *self.data.pose_world_frame(r.frame);
            let target = &t.pose_world_surface;
            let jac = &self.jac;
            let mut push = |p: &mut QpProblem, coef: &dyn Fn(usize) -> f64, error: f64| {
                let slack = nv + row;
                p.p_diag[slack] = r.weight;
                p.eq.push((0..nv).map(|k| (k, coef(k))).chain([(slack, -1.0)]), -error);
                row += 1;
            };
            match r.mode {
                TargetMode::Fixed => {
                    let e_p = pose.translation.vector - target.translation.vector;
                    let e_r = (pose.rotation * target.rotation.inverse()).scaled_axis();
                    for a in 0..3 {
                        push(p, &|k| jac[(a, k)], e_p[a]);
                    }
                    for a in 0..3 {
                        push(p, &|k| jac[(3 + a, k)], e_r[a]);
                    }
                }
                TargetMode::Sliding => {
                    let n = target.rotation * Vector3::z();
                    let z = pose.rotation * Vector3::z();
                    let e_n = n.dot(&(pose.translation.vector - target.translation.vector));
                    push(p, &|k| n.dot(&jac.fixed_view::<3, 1>(0, k)), e_n);
                    // The rotation vector taking z onto n; ω must follow it: J_ω Δv = θ â.
                    let axis = z.cross(&n);
                    let theta = axis.norm().atan2(z.dot(&n));
                    let rotation = axis
                        .try_normalize(1e-12)
                        .map_or(Vector3::zeros(), |a| a * theta);
                    for tangent in [
                        target.rotation * Vector3::x(),
                        target.rotation * Vector3::y(),
                    ] {
                        push(
                            p,
                            &|k| tangent.dot(&jac.fixed_view::<3, 1>(3, k)),
                            -tangent.dot(&rotation),
                        );
                    }
                }
            }
        }
        if let Some(c) = targets.com_world {
            com_jacobian(model, &mut self.data, &mut self.com_jac);
            let e = self.data.com_world - c.coords;
            for a in 0..3 {
                let slack = nv + row;
                p.p_diag[slack] = s.com_weight;
                let cj = &self.com_jac;
                p.eq.push(
                    (0..nv).map(|k| (k, cj[(a, k)])).chain([(slack, -1.0)]),
                    -e[a],
                );
                row += 1;
            }
        }
        // Joint limits and step bounds.
        for body in model.bodies() {
            let j = &body.joint;
            match j.joint_type {
                JointType::Floating => {
                    for k in 0..6 {
                        let step = if k < 3 { s.max_step_m } else { s.max_step_rad };
                        p.ineq.push([(j.idx_v + k, 1.0)], step);
                        p.ineq.push([(j.idx_v + k, -1.0)], step);
                    }
                }
                _ if j.nv == 1 => {
                    let step = if j.joint_type == JointType::Prismatic {
                        s.max_step_m
                    } else {
                        s.max_step_rad
                    };
                    let x = q[j.idx_q];
                    let (lower, upper) = tightened(j.limits.lower, j.limits.upper, margin);
                    p.ineq.push([(j.idx_v, 1.0)], step.min(upper - x));
                    p.ineq.push([(j.idx_v, -1.0)], step.min(x - lower));
                }
                _ => {}
            }
        }
        let joint_rows = p.ineq.len();
        // Distance rows.
        self.proximities.clear();
        let prox = &mut self.proximities;
        collision.for_each_self_proximity(&self.data, s.collision_activation_m, |x| prox.push(x));
        collision.for_each_environment_proximity(
            &self.data,
            environment,
            s.collision_activation_m,
            on_contact_body,
            |x| prox.push(x),
        );
        for x in &self.proximities {
            let sep = &x.separation;
            let n = sep.normal_world;
            let body_a = collision.shapes()[x.shape].body;
            point_jacobian(
                model,
                &self.data,
                body_a,
                &sep.point_world_a.coords,
                &mut self.jac,
            );
            let moving_b = match x.other {
                Other::Shape(b) => {
                    let body_b = collision.shapes()[b].body;
                    point_jacobian(
                        model,
                        &self.data,
                        body_b,
                        &sep.point_world_b.coords,
                        &mut self.jac_b,
                    );
                    true
                }
                Other::Obstacle(_) => false,
            };
            let (ja, jb) = (&self.jac, &self.jac_b);
            // −ḋ ≤ d − margin, ḋ = n·(J_b − J_a)Δv.
            let coef = |k: usize| {
                let va = n.dot(&ja.fixed_view::<3, 1>(0, k));
                let vb = if moving_b {
                    n.dot(&jb.fixed_view::<3, 1>(0, k))
                } else {
                    0.0
                };
                va - vb
            };
            let rhs = (sep.distance_m - s.collision_margin_m).max(-MAX_DISTANCE_RECOVERY_M);
            p.ineq.push((0..nv).map(|k| (k, coef(k))), rhs);
        }
        joint_rows
    }
}

/// `[lower + margin, upper − margin]`, or the range's middle when it is narrower than
/// `2 margin` (an unlimited side stays unlimited).
fn tightened(lower: f64, upper: f64, margin: f64) -> (f64, f64) {
    let (l, u) = (lower + margin, upper - margin);
    if l <= u {
        (l, u)
    } else {
        let mid = 0.5 * (lower + upper);
        (mid, mid)
    }
}

/// Puts every joint coordinate back within its limits tightened by `margin` (removes the
/// QP's roundoff; a seed outside starts at the nearest bound).
fn clamp_to_limits(model: &RobotModel, q: &mut DVector<f64>, margin: f64) {
    for body in model.bodies() {
        let j = &body.joint;
        if j.nq == 1 && j.limits.lower <= j.limits.upper {
            let (lower, upper) = tightened(j.limits.lower, j.limits.upper, margin);
            q[j.idx_q] = q[j.idx_q].clamp(lower, upper);
        }
    }
}

/// How far one joint's coordinate is from its nearer limit.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMargin {
    /// URDF joint name.
    pub joint: String,
    /// The coordinate, rad (m for a prismatic joint).
    pub value: f64,
    /// The nearer limit, and which one (`lower` or `upper`).
    pub limit: f64,
    pub side: &'static str,
    /// `value − lower` or `upper − value`, ≥ 0 within the limits.
    pub margin: f64,
}

/// The distance of every limited one-coordinate joint of `model` at `q` to its nearer limit
/// (the IK's limit avoidance keeps these ≥ `joint_limit_margin_rad` when it can).
pub fn joint_limit_margins(model: &RobotModel, q: &DVector<f64>) -> Vec<JointMargin> {
    model
        .bodies()
        .iter()
        .map(|b| &b.joint)
        .filter(|j| j.nq == 1 && j.limits.lower.is_finite() && j.limits.upper.is_finite())
        .map(|j| {
            let x = q[j.idx_q];
            let (to_lower, to_upper) = (x - j.limits.lower, j.limits.upper - x);
            let (limit, side, margin) = if to_lower <= to_upper {
                (j.limits.lower, "lower", to_lower)
            } else {
                (j.limits.upper, "upper", to_upper)
            };
            JointMargin {
                joint: j.name.clone(),
                value: x,
                limit,
                side,
                margin,
            }
        })
        .collect()
}
