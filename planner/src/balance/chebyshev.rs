//! The Chebyshev QP (Samadi 2021, eq. 18–39): rows from a stance, one solve, the result read back.
//!
//! Decision vector (eq. 31): `X = [c, W̃_1, …, W̃_l, r]`, with `c` the CoM in metres and
//! `W̃_i = [f_i / W, τ_i / (W ℓ)]` the i-th contact wrench in its surface frame about the patch
//! centre, scaled by the weight `W = m‖g‖` and the reference length `ℓ`
//! ([`ChebyshevSettings::torque_length_m`]).
//!
//! Deviations from the paper, on purpose:
//! - Wrenches are variables in their local frames, so the cone rows (eq. 15–17) are constant
//!   per contact and the rotation `[R]_i` of eq. (3) moves into the equilibrium rows.
//! - The sliding equalities (eq. 9) are written in the surface frame (eq. 13 rotated back), with
//!   the sign that makes the friction force oppose the limb's velocity on the surface.
//! - Eq. 34's row `−r ≤ 0` is dropped: `r` is free. The QP is then feasible whenever its
//!   equalities are, and a negative `r` measures how far an infeasible stance is from balance.
//!   This also removes the degenerate "feasible only at r = 0" vertex that makes Goldfarb–Idnani
//!   codes report infeasibility: such a stance comes out as `r ≈ 0`, i.e. `Marginal`.
//! - A stance whose first solve gives `r ≤ tol` is solved again with the CoM and wrench weights
//!   scaled by [`ChebyshevSettings::verdict_weight_scale`], so that "infeasible" means "the
//!   largest radius is negative", not "the targets pulled r below zero".
//! - Moments are taken about the CoM target `o` rather than the world origin (identical by
//!   eq. 1, better conditioned far from the origin).

use nalgebra::{Matrix3, Point3, Vector3};

use super::result::{
    BalanceResult, BalanceSolution, BalanceStatus, ContactWrench, Limiter, LimitingConstraint,
};
use super::settings::ChebyshevSettings;
use crate::contact::{
    fixed_contact_rows, normal_force_rows, sliding_contact_rows, sliding_yaw_torque_coeffs,
    ConeRow, ContactMode,
};
use crate::error::InvalidValue;
use crate::qp::{QpProblem, QpSolution, QpSolver, QpStatus, SparseRows};
use crate::stance::{ComConstraint, Stance};

/// Where each quantity sits in the decision vector `X` of eq. (31).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct VariableLayout {
    pub contacts: usize,
}

impl VariableLayout {
    /// Index of the CoM's x coordinate (y, z follow).
    pub const COM: usize = 0;

    /// Index of the first component (`f_x / W`) of contact `i`'s scaled local wrench.
    pub fn wrench(&self, i: usize) -> usize {
        3 + 6 * i
    }

    /// Index of the Chebyshev radius `r`.
    pub fn radius(&self) -> usize {
        3 + 6 * self.contacts
    }

    /// Number of variables, `4 + 6 l`.
    pub fn num_variables(&self) -> usize {
        4 + 6 * self.contacts
    }
}

/// The Chebyshev QP of one stance at a time, with its buffers kept between solves.
#[derive(Debug)]
pub struct ChebyshevQp {
    settings: ChebyshevSettings,
    problem: QpProblem,
    /// What each inequality row of `problem` stands for.
    row_limiter: Vec<Limiter>,
    qp_solution: QpSolution,
    verdict_warm_start: Vec<usize>,
    layout: VariableLayout,
}

impl ChebyshevQp {
    pub fn new(settings: ChebyshevSettings) -> Result<Self, InvalidValue> {
        settings.validate()?;
        Ok(Self {
            settings,
            problem: QpProblem::default(),
            row_limiter: Vec::new(),
            qp_solution: QpSolution::default(),
            verdict_warm_start: Vec::new(),
            layout: VariableLayout { contacts: 0 },
        })
    }

    pub fn settings(&self) -> &ChebyshevSettings {
        &self.settings
    }

    /// The QP last built by [`Self::build`].
    pub fn problem(&self) -> &QpProblem {
        &self.problem
    }

    /// The raw QP solution of the last solve (scaled variables, see [`VariableLayout`]).
    pub fn qp_solution(&self) -> &QpSolution {
        &self.qp_solution
    }

    pub fn layout(&self) -> VariableLayout {
        self.layout
    }

    /// What inequality row `j` of [`Self::problem`] stands for.
    pub fn row_limiter(&self, j: usize) -> Limiter {
        self.row_limiter[j]
    }

    /// Writes the QP of `stance` into the reusable problem buffers.
    pub fn build(&mut self, stance: &Stance) {
        let contacts = stance.contacts();
        let layout = VariableLayout {
            contacts: contacts.len(),
        };
        self.layout = layout;
        let n = layout.num_variables();
        let r_col = layout.radius();
        let s = &self.settings;
        let weight_n = stance.weight_n();
        let ell = s.torque_length_m;
        let g_unit: Vector3<f64> = stance.gravity_world_mps2() / stance.gravity_world_mps2().norm();
        let target = stance.com().target_world();
        let p = &mut self.problem;

        // Cost, eq. (35)–(37): ½ Σ w_k (X_k − X_des,k)² − w_r r + ½ ε r².
        p.p_diag.clear();
        p.q.clear();
        for axis in 0..3 {
            p.p_diag.push(s.com_weight);
            p.q.push(-s.com_weight * target[axis]);
        }
        for _ in 0..6 * layout.contacts {
            p.p_diag.push(s.wrench_weight);
            p.q.push(0.0);
        }
        p.p_diag.push(s.radius_regularization);
        p.q.push(-s.radius_weight);
        debug_assert_eq!(p.p_diag.len(), n);

        // Static equilibrium, eq. (1)–(2), (5)–(6), in weight units:
        //   Σ R_i f̃_i = −ĝ,
        //   −[ĝ]× c + Σ ([p_i − o]× R_i f̃_i + ℓ R_i τ̃_i) = −[ĝ]× o.
        p.eq.clear();
        let rotation =
            |i: usize| -> Matrix3<f64> { *contacts[i].rotation_world_surface().matrix() };
        for axis in 0..3 {
            let entries = (0..contacts.len()).flat_map(|i| {
                let col = layout.wrench(i);
                let r = rotation(i);
                (0..3).map(move |j| (col + j, r[(axis, j)]))
            });
            p.eq.push(entries, -g_unit[axis]);
        }
        let g_cross = g_unit.cross_matrix();
        let g_cross_o = g_cross * target.coords;
        for axis in 0..3 {
            let com_entries = (0..3).map(|b| (VariableLayout::COM + b, -g_cross[(axis, b)]));
            let contact_entries = contacts.iter().enumerate().flat_map(|(i, c)| {
                let col = layout.wrench(i);
                let r = rotation(i);
                let lever = (c.position_world() - target).cross_matrix() * r;
                (0..3)
                    .map(move |j| (col + j, lever[(axis, j)]))
                    .chain((0..3).map(move |j| (col + 3 + j, ell * r[(axis, j)])))
            });
            p.eq.push(com_entries.chain(contact_entries), -g_cross_o[axis]);
        }
        // Sliding equalities, eq. (9)/(14) in the surface frame:
        //   f̃_x + μ α_x f̃_z = 0,  f̃_y + μ α_y f̃_z = 0,  f̃_z = f_n / W,
        // and the yaw torque of a translating Coulomb patch, τ̃_z = μ (α_x τ̃_x + α_y τ̃_y)
        // (see `sliding_contact_rows` for why it replaces the sticking yaw rows).
        for (i, c) in contacts.iter().enumerate() {
            if let ContactMode::Sliding(motion) = &c.mode {
                let col = layout.wrench(i);
                let mu = c.friction.get();
                let alpha = motion.direction_local();
                p.eq.push([(col, 1.0), (col + 2, mu * alpha.x)], 0.0);
                p.eq.push([(col + 1, 1.0), (col + 2, mu * alpha.y)], 0.0);
                p.eq.push([(col + 2, 1.0)], motion.normal_force_n() / weight_n);
                let yaw = sliding_yaw_torque_coeffs(c.friction, alpha.into());
                p.eq.push((3..6).map(|j| (col + j, yaw[j])), 0.0);
            }
        }
        if let ComConstraint::Fixed { position_world } = stance.com() {
            for axis in 0..3 {
                p.eq.push([(VariableLayout::COM + axis, 1.0)], position_world[axis]);
            }
        }

        // Inequalities with the Chebyshev margin, eq. (29)–(30): G̃_j W̃ + ‖G̃_j‖ r ≤ h̃_j.
        p.ineq.clear();
        self.row_limiter.clear();
        for (i, c) in contacts.iter().enumerate() {
            let col = layout.wrench(i);
            let mut push = |row: &ConeRow, margin: bool| {
                let mut scaled = [0.0; 6];
                for j in 0..3 {
                    scaled[j] = row.coeffs[j];
                    scaled[j + 3] = ell * row.coeffs[j + 3];
                }
                let xi = if margin {
                    scaled.iter().map(|a| a * a).sum::<f64>().sqrt()
                } else {
                    0.0
                };
                let entries = (0..6).map(|j| (col + j, scaled[j])).chain([(r_col, xi)]);
                p.ineq.push(entries, row.rhs / weight_n);
                self.row_limiter.push(Limiter::Contact {
                    contact: i,
                    family: row.family,
                });
            };
            match c.mode {
                ContactMode::Fixed => {
                    fixed_contact_rows(c.friction, c.half_extents)
                        .iter()
                        .for_each(|row| push(row, true));
                    // A regulated band's rows have no margin (`NormalForceBounds::regulated`).
                    let margin = !c.normal_force.is_regulated();
                    let (min, max) = normal_force_rows(c.normal_force);
                    push(&min, margin);
                    if let Some(max) = max {
                        push(&max, margin);
                    }
                }
                ContactMode::Sliding(_) => {
                    sliding_contact_rows(c.half_extents)
                        .iter()
                        .for_each(|row| push(row, true));
                }
            }
        }
        // The CoM box: hard rows, no margin (they are in metres, not weight units).
        if let ComConstraint::Box {
            min_world,
            max_world,
            ..
        } = stance.com()
        {
            for axis in 0..3 {
                p.ineq
                    .push([(VariableLayout::COM + axis, 1.0)], max_world[axis]);
                self.row_limiter.push(Limiter::ComBox);
                p.ineq
                    .push([(VariableLayout::COM + axis, -1.0)], -min_world[axis]);
                self.row_limiter.push(Limiter::ComBox);
            }
        }
    }

    /// Builds and solves the QP of `stance`; see [`Self::solve_into`].
    pub fn solve(
        &mut self,
        stance: &Stance,
        solver: &mut dyn QpSolver,
        warm_start: Option<&[usize]>,
    ) -> BalanceResult {
        let mut out = BalanceResult::default();
        self.solve_into(stance, solver, warm_start, &mut out);
        out
    }

    /// Builds and solves the QP of `stance` with `solver`, warm-started from the active set of a
    /// previous result when given, and overwrites `out`.
    pub fn solve_into(
        &mut self,
        stance: &Stance,
        solver: &mut dyn QpSolver,
        warm_start: Option<&[usize]>,
        out: &mut BalanceResult,
    ) {
        self.build(stance);
        self.solve_built(stance, solver, warm_start, out);
    }

    /// [`Self::solve_into`] with more inequality rows: `extra` (over the variables of
    /// [`VariableLayout`], in weight units) is appended after the stance's rows as hard rows
    /// (no Chebyshev margin), row `k` reported as `limiters[k]`.
    ///
    /// # Panics
    /// If `limiters` and `extra` differ in length.
    pub fn solve_with_rows_into(
        &mut self,
        stance: &Stance,
        extra: &SparseRows,
        limiters: &[Limiter],
        solver: &mut dyn QpSolver,
        warm_start: Option<&[usize]>,
        out: &mut BalanceResult,
    ) {
        assert_eq!(extra.len(), limiters.len(), "one limiter per extra row");
        self.build(stance);
        for k in 0..extra.len() {
            let (cols, vals) = extra.row(k);
            self.problem
                .ineq
                .push(cols.iter().copied().zip(vals.iter().copied()), extra.rhs[k]);
        }
        self.row_limiter.extend_from_slice(limiters);
        self.solve_built(stance, solver, warm_start, out);
    }

    /// Solves the QP last built (see [`Self::solve_into`]) and reads it back into `out`.
    fn solve_built(
        &mut self,
        stance: &Stance,
        solver: &mut dyn QpSolver,
        warm_start: Option<&[usize]>,
        out: &mut BalanceResult,
    ) {
        solver.solve(&self.problem, warm_start, &mut self.qp_solution);
        let r_col = self.layout.radius();
        let first_iterations = self.qp_solution.iterations;
        if self.qp_solution.status() == QpStatus::Optimal
            && self
                .qp_solution
                .x
                .get(r_col)
                .is_some_and(|&r| r <= self.settings.radius_tolerance)
        {
            // The verdict must rest on the largest radius, not on its trade-off with the CoM
            // and wrench targets: near r = 0 the targets can pull r below zero although a
            // balanced solution exists. Solve again with those weights scaled down, so the
            // radius comes within ~1e-8 of its maximum (r > 0 is already a certificate).
            let scale = self.settings.verdict_weight_scale;
            for (k, (p, q)) in self
                .problem
                .p_diag
                .iter_mut()
                .zip(&mut self.problem.q)
                .enumerate()
            {
                if k != r_col {
                    *p *= scale;
                    *q *= scale;
                }
            }
            self.verdict_warm_start.clear();
            self.verdict_warm_start
                .extend_from_slice(&self.qp_solution.active_set);
            solver.solve(
                &self.problem,
                Some(&self.verdict_warm_start),
                &mut self.qp_solution,
            );
            self.qp_solution.iterations += first_iterations;
        }
        self.read_back(stance, solver.name(), out);
    }

    fn read_back(&self, stance: &Stance, solver: &'static str, out: &mut BalanceResult) {
        let qp = &self.qp_solution;
        out.solver = solver;
        out.iterations = qp.iterations;
        out.active_set.clear();
        out.limiting.clear();
        // Room for every row at once (see the active-set solver's output): no allocation
        // when the active set grows on a problem of the same size.
        out.active_set.reserve(qp.active_set.capacity());
        out.limiting.reserve(qp.y_in.len() + qp.y_eq.len() + 1);
        let status = qp.status();
        let finite =
            qp.x.iter().all(|v| v.is_finite()) && qp.x.len() == self.layout.num_variables();
        if status == QpStatus::Infeasible {
            out.status = BalanceStatus::Infeasible;
            out.solution = None;
            out.limiting.push(LimitingConstraint {
                limiter: Limiter::Equilibrium,
                multiplier: f64::INFINITY,
            });
            return;
        }
        if status != QpStatus::Optimal || !finite {
            out.status = BalanceStatus::SolverFailed(if finite {
                status
            } else {
                QpStatus::NumericalError
            });
            out.solution = None;
            return;
        }
        out.active_set.extend_from_slice(&qp.active_set);

        let layout = self.layout;
        let x = &qp.x;
        let radius = x[layout.radius()];
        let tol = self.settings.radius_tolerance;
        out.status = if radius > tol {
            BalanceStatus::Feasible
        } else if radius >= -tol {
            BalanceStatus::Marginal
        } else {
            BalanceStatus::Infeasible
        };

        let weight_n = stance.weight_n();
        let ell = self.settings.torque_length_m;
        let solution = out.solution.get_or_insert_with(BalanceSolution::default);
        solution.com_world_m = Point3::new(x[0], x[1], x[2]);
        solution.radius = radius;
        solution.radius_n = radius * weight_n;
        solution.whole_body_radius = layout.contacts as f64 * radius; // eq. (39)
        solution.contacts.clear();
        let gravity_force_n = stance.mass_kg() * stance.gravity_world_mps2();
        let mut force_sum = gravity_force_n;
        let mut moment_sum = solution.com_world_m.coords.cross(&gravity_force_n);
        for (i, c) in stance.contacts().iter().enumerate() {
            let col = layout.wrench(i);
            let force_local_n = Vector3::new(x[col], x[col + 1], x[col + 2]) * weight_n;
            let torque_local_nm = Vector3::new(x[col + 3], x[col + 4], x[col + 5]) * weight_n * ell;
            let rotation = c.rotation_world_surface();
            let wrench = ContactWrench {
                contact: i,
                point_world_m: c.position_world(),
                force_world_n: rotation * force_local_n,
                torque_world_nm: rotation * torque_local_nm,
                force_local_n,
                torque_local_nm,
            };
            force_sum += wrench.force_world_n;
            moment_sum +=
                wrench.point_world_m.coords.cross(&wrench.force_world_n) + wrench.torque_world_nm;
            solution.contacts.push(wrench);
        }
        solution.equilibrium_force_residual_n = force_sum.norm();
        solution.equilibrium_moment_residual_nm = moment_sum.norm();

        // Binding families, summed multipliers, strongest first.
        let y_floor = 1e-9 * self.settings.radius_weight;
        for (j, &y) in qp.y_in.iter().enumerate() {
            if y <= y_floor {
                continue;
            }
            let limiter = self.row_limiter[j];
            match out.limiting.iter_mut().find(|l| l.limiter == limiter) {
                Some(l) => l.multiplier += y,
                None => out.limiting.push(LimitingConstraint {
                    limiter,
                    multiplier: y,
                }),
            }
        }
        out.limiting.sort_by(|a, b| {
            b.multiplier
                .total_cmp(&a.multiplier)
                .then(a.limiter.cmp(&b.limiter))
        });
    }

    /// The largest violation of a row by the reported solution, with its margin: for every
    /// inequality `max_j (G̃_j W̃ + ξ_j r − h̃_j)`, in weight units. Used by tests and validators.
    pub fn max_margin_violation(&self) -> f64 {
        let x = &self.qp_solution.x;
        if x.len() != self.layout.num_variables() {
            return f64::INFINITY;
        }
        (0..self.problem.ineq.len())
            .map(|j| self.problem.ineq.dot(j, x) - self.problem.ineq.rhs[j])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}
