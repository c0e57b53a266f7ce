//! The whole-body QP at the velocity level: weighted tasks, fixed contacts held, joint position and
//! velocity limits; solved on `planner::qp` after a change of variables that makes the cost the
//! identity.
//!
//! Problem, variables the generalised velocity `v` (base twist in the base frame, then the joint
//! rates; `planner::robot::configuration`):
//!
//! `min ½ Σ_r w_r (j_r v − v*_r)² + ½ w_p Σ_k (v_k − v*_p,k)² + ½ λ ‖v‖²`
//! `s.t. A_eq v = b_eq` (fixed contacts held), `v_lo ≤ v_k ≤ v_hi` (joint position limits over
//! one cycle and velocity limits).
//!
//! **Why a change of variables.** The task rows make the Hessian `H = Σ w JᵀJ + diag(w_p, λ)`
//! dense, while our Goldfarb–Idnani backend wants a diagonal cost. Lifting every task residual
//! into a variable (`e = J v − v*` as equality rows) keeps the cost diagonal but doubles the
//! variables (40 → ~80) and the solver's dense `n × n` factor with them. Instead we factor
//! `H = L Lᵀ` once per cycle (40 × 40, ~2·10⁴ flops) and solve in `y = Lᵀ v`: the cost becomes
//! `½ ‖y‖² + (L⁻¹ g)ᵀ y` — exactly the identity start of Goldfarb–Idnani's method (their `J =
//! L⁻ᵀ`) — and a row `a v ≤ b` becomes `(L⁻¹ a) y ≤ b`. Then `v = L⁻ᵀ y`. The bound rows are
//! the same every cycle, so the previous active set warm-starts the next solve.

use nalgebra::{DMatrix, DVector, Matrix6xX};

use planner::qp::{ActiveSetSolver, QpProblem, QpSolution, QpSolver, QpStatus};

/// The whole-body QP's workspace (preallocated for `nv`; no allocation per cycle once warm).
#[derive(Debug)]
pub struct WholeBodyQp {
    nv: usize,
    hessian: DMatrix<f64>,
    gradient: DVector<f64>,
    /// Equality rows `a v = b`, dense.
    eq_rows: Vec<DVector<f64>>,
    eq_rhs: Vec<f64>,
    eq_len: usize,
    lower: DVector<f64>,
    upper: DVector<f64>,
    bounded: Vec<bool>,
    scratch: DVector<f64>,
    nonzero: Vec<usize>,
    problem: QpProblem,
    solver: ActiveSetSolver,
    solution: QpSolution,
    warm: Vec<usize>,
    velocity: DVector<f64>,
    status: QpStatus,
}

impl WholeBodyQp {
    pub fn new(nv: usize) -> Self {
        Self {
            nv,
            hessian: DMatrix::zeros(nv, nv),
            gradient: DVector::zeros(nv),
            eq_rows: Vec::new(),
            eq_rhs: Vec::new(),
            eq_len: 0,
            lower: DVector::zeros(nv),
            upper: DVector::zeros(nv),
            bounded: vec![false; nv],
            scratch: DVector::zeros(nv),
            nonzero: Vec::with_capacity(nv),
            problem: QpProblem::default(),
            solver: ActiveSetSolver::default(),
            solution: QpSolution::default(),
            warm: Vec::new(),
            velocity: DVector::zeros(nv),
            status: QpStatus::Optimal,
        }
    }

    /// Starts a cycle: cost `½ λ ‖v‖²`, no rows, no bounds.
    pub fn begin(&mut self, regularization: f64) {
        self.hessian.fill(0.0);
        for k in 0..self.nv {
            self.hessian[(k, k)] = regularization;
        }
        self.gradient.fill(0.0);
        self.eq_len = 0;
        self.bounded.iter_mut().for_each(|b| *b = false);
    }

    /// Adds `½ w (v_k − target)²` on one coordinate (the posture task).
    pub fn add_coordinate_task(&mut self, k: usize, target: f64, weight: f64) {
        self.hessian[(k, k)] += weight;
        self.gradient[k] -= weight * target;
    }

    /// Adds `½ Σ_r w_r (J_r v − v*_r)²` for the rows `r` of `jac` with a weight `> 0`.
    pub fn add_task_rows<const R: usize>(
        &mut self,
        jac: &nalgebra::OMatrix<f64, nalgebra::Const<R>, nalgebra::Dyn>,
        target: &[f64; R],
        weight: &[f64; R],
    ) {
        for r in 0..R {
            let w = weight[r];
            if w <= 0.0 {
                continue;
            }
            self.nonzero.clear();
            self.nonzero
                .extend((0..self.nv).filter(|&c| jac[(r, c)] != 0.0));
            for &a in &self.nonzero {
                let ja = jac[(r, a)];
                self.gradient[a] -= w * ja * target[r];
                for &b in &self.nonzero {
                    self.hessian[(a, b)] += w * ja * jac[(r, b)];
                }
            }
        }
    }

    /// Adds the hard rows `J_r v = b_r` for every `r` of a 6 × nv Jacobian.
    pub fn add_equality_rows(&mut self, jac: &Matrix6xX<f64>, rhs: &[f64; 6]) {
        for r in 0..6 {
            if self.eq_rows.len() <= self.eq_len {
                self.eq_rows.push(DVector::zeros(self.nv));
                self.eq_rhs.push(0.0);
            }
            let row = &mut self.eq_rows[self.eq_len];
            for c in 0..self.nv {
                row[c] = jac[(r, c)];
            }
            self.eq_rhs[self.eq_len] = rhs[r];
            self.eq_len += 1;
        }
    }

    /// Bounds `lower ≤ v_k ≤ upper`.
    pub fn set_bounds(&mut self, k: usize, lower: f64, upper: f64) {
        self.lower[k] = lower;
        self.upper[k] = upper;
        self.bounded[k] = true;
    }

    /// Status of the last solve.
    pub fn status(&self) -> QpStatus {
        self.status
    }

    /// The velocity of the last solve (zero when it failed).
    pub fn velocity(&self) -> &DVector<f64> {
        &self.velocity
    }

    /// The Hessian `H` as accumulated (before factorisation), for tests.
    #[cfg(test)]
    pub fn hessian(&self) -> &DMatrix<f64> {
        &self.hessian
    }

    /// Solves; returns the status (the velocity is zero unless optimal).
    pub fn solve(&mut self) -> QpStatus {
        let n = self.nv;
        // Cholesky in place: the lower triangle becomes L.
        if !cholesky_in_place(&mut self.hessian) {
            self.status = QpStatus::NumericalError;
            self.velocity.fill(0.0);
            return self.status;
        }
        let p = &mut self.problem;
        p.p_diag.clear();
        p.p_diag.resize(n, 1.0);
        // q = L⁻¹ g.
        self.scratch.copy_from(&self.gradient);
        forward_substitute(&self.hessian, &mut self.scratch, 0);
        p.q.clear();
        p.q.extend(self.scratch.iter());
        p.eq.clear();
        for i in 0..self.eq_len {
            self.scratch.copy_from(&self.eq_rows[i]);
            forward_substitute(&self.hessian, &mut self.scratch, 0);
            p.eq.push(self.scratch.iter().copied().enumerate(), self.eq_rhs[i]);
        }
        p.ineq.clear();
        for k in 0..n {
            if !self.bounded[k] {
                continue;
            }
            // z = L⁻¹ e_k: zero above k.
            self.scratch.fill(0.0);
            self.scratch[k] = 1.0;
            forward_substitute(&self.hessian, &mut self.scratch, k);
            p.ineq
                .push((k..n).map(|c| (c, self.scratch[c])), self.upper[k]);
            p.ineq
                .push((k..n).map(|c| (c, -self.scratch[c])), -self.lower[k]);
        }
        self.solver
            .solve(&self.problem, Some(&self.warm), &mut self.solution);
        self.status = self.solution.status();
        if self.status != QpStatus::Optimal {
            self.velocity.fill(0.0);
            self.warm.clear();
            return self.status;
        }
        self.warm.clear();
        self.warm.reserve(self.solution.active_set.capacity());
        self.warm.extend_from_slice(&self.solution.active_set);
        // v = L⁻ᵀ y.
        for k in 0..n {
            self.velocity[k] = self.solution.x[k];
        }
        backward_substitute_transposed(&self.hessian, &mut self.velocity);
        self.status
    }
}

/// `A = L Lᵀ` in place (lower triangle); false when `A` is not positive definite.
fn cholesky_in_place(a: &mut DMatrix<f64>) -> bool {
    let n = a.nrows();
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    true
}

/// `x ← L⁻¹ x` for the lower triangle `L` of `a`, knowing `x[..start] = 0`.
fn forward_substitute(a: &DMatrix<f64>, x: &mut DVector<f64>, start: usize) {
    let n = a.nrows();
    for i in start..n {
        let mut s = x[i];
        for k in start..i {
            s -= a[(i, k)] * x[k];
        }
        x[i] = s / a[(i, i)];
    }
}

/// `x ← L⁻ᵀ x`.
fn backward_substitute_transposed(a: &DMatrix<f64>, x: &mut DVector<f64>) {
    let n = a.nrows();
    for i in (0..n).rev() {
        let mut s = x[i];
        for k in i + 1..n {
            s -= a[(k, i)] * x[k];
        }
        x[i] = s / a[(i, i)];
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Matrix3xX;

    /// A small dense problem against its closed form (no active bound): min ½‖Jv − t‖² + ½λ‖v‖²
    /// s.t. a v = b has the KKT system [H aᵀ; a 0][v; y] = [Jᵀt; b].
    #[test]
    fn matches_the_kkt_solution_and_respects_bounds() {
        let n = 5;
        let mut wbc = WholeBodyQp::new(n);
        let jac = Matrix3xX::from_row_slice(&[
            1.0, 0.5, 0.0, -0.3, 0.2, //
            0.0, 1.0, 0.7, 0.0, -0.4, //
            0.3, 0.0, 1.0, 0.6, 0.1,
        ]);
        let target = [0.2, -0.1, 0.3];
        let mut eq = Matrix6xX::zeros(n);
        eq[(0, 0)] = 1.0;
        eq[(0, 4)] = 1.0;
        let lambda = 0.1;
        wbc.begin(lambda);
        wbc.add_task_rows(&jac, &target, &[1.0, 1.0, 1.0]);
        // Only the first equality row matters; the other five are 0 = 0 (dependent, consistent).
        wbc.add_equality_rows(&eq, &[0.05, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let h = wbc.hessian().clone();
        assert_eq!(wbc.solve(), QpStatus::Optimal);
        let v = wbc.velocity().clone();
        let mut kkt = DMatrix::zeros(n + 1, n + 1);
        kkt.view_mut((0, 0), (n, n)).copy_from(&h);
        for c in 0..n {
            kkt[(n, c)] = eq[(0, c)];
            kkt[(c, n)] = eq[(0, c)];
        }
        let mut rhs = DVector::zeros(n + 1);
        rhs.rows_mut(0, n)
            .copy_from(&(jac.transpose() * nalgebra::Vector3::from(target)));
        rhs[n] = 0.05;
        let expected = kkt.lu().solve(&rhs).unwrap();
        assert!(
            (&v - expected.rows(0, n)).amax() < 1e-10,
            "{v} vs {expected}"
        );
        // A bound that the unconstrained solution violates becomes active.
        let limit = 0.5 * v[2];
        wbc.begin(lambda);
        wbc.add_task_rows(&jac, &target, &[1.0, 1.0, 1.0]);
        wbc.add_equality_rows(&eq, &[0.05, 0.0, 0.0, 0.0, 0.0, 0.0]);
        for k in 0..n {
            if k == 2 {
                wbc.set_bounds(k, -limit.abs(), limit.abs());
            } else {
                wbc.set_bounds(k, -10.0, 10.0);
            }
        }
        assert_eq!(wbc.solve(), QpStatus::Optimal);
        let w = wbc.velocity();
        assert!((w[2].abs() - limit.abs()).abs() < 1e-9, "{w}");
        assert!((w[0] + w[4] - 0.05).abs() < 1e-9);
    }
}
