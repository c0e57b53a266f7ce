//! The Clarabel interior-point backend: robust, certifies infeasibility, slower than the active set.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};

use super::problem::{QpProblem, QpSolution, QpSolver, QpStatus};

/// Settings of the Clarabel backend; defaults are tighter than Clarabel's own so that the two
/// backends can be compared to 1e-6 on the Chebyshev QP.
#[derive(Clone, Debug, PartialEq)]
pub struct ClarabelSettings {
    /// Absolute and relative gap / feasibility tolerance.
    pub tolerance: f64,
    pub max_iterations: u32,
    /// A row is reported active when its slack is below this value.
    pub active_tol: f64,
    /// Polish the interior-point solution: re-solve the KKT system of the rows Clarabel found
    /// active, exactly, and keep it when it passes a full KKT check (see [`polish`]).
    pub polish: bool,
    /// Relative tolerance of the polished solution's KKT check.
    pub polish_tol: f64,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 200,
            active_tol: 1e-7,
            polish: true,
            polish_tol: 1e-9,
        }
    }
}

impl ClarabelSettings {
    pub fn validate(&self) -> Result<(), String> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(format!(
                "tolerance must be in (0, 1), got {}",
                self.tolerance
            ));
        }
        if self.max_iterations == 0 {
            return Err("max_iterations must be at least 1".into());
        }
        if !(self.polish_tol.is_finite() && self.polish_tol > 0.0) {
            return Err(format!("polish_tol must be > 0, got {}", self.polish_tol));
        }
        if !(self.active_tol.is_finite() && self.active_tol > 0.0) {
            return Err(format!("active_tol must be > 0, got {}", self.active_tol));
        }
        Ok(())
    }

    fn clarabel(&self) -> DefaultSettings<f64> {
        DefaultSettingsBuilder::default()
            .verbose(false)
            .max_iter(self.max_iterations)
            .tol_gap_abs(self.tolerance)
            .tol_gap_rel(self.tolerance)
            .tol_feas(self.tolerance)
            .tol_ktratio(self.tolerance.sqrt().min(1e-6))
            .build()
            .expect("every field of the builder has a default")
    }
}

/// Clarabel on the [`QpProblem`]: `A = [A_eq; A_in]`, cones `[Zero(m_eq), Nonnegative(m_in)]`.
/// Clarabel's KKT convention `P x + q + Aᵀ z = 0`, `A x + s = b`, `s ∈ K` gives our multipliers
/// directly (`y = z`).
#[derive(Debug, Default)]
pub struct ClarabelSolver {
    pub settings: ClarabelSettings,
}

impl ClarabelSolver {
    pub fn new(settings: ClarabelSettings) -> Self {
        Self { settings }
    }
}

/// `[A_eq; A_in]` in compressed sparse column form.
fn stacked_csc(problem: &QpProblem) -> CscMatrix<f64> {
    let n = problem.n();
    let m_eq = problem.eq.len();
    let m = m_eq + problem.ineq.len();
    let mut counts = vec![0usize; n + 1];
    for rows in [&problem.eq, &problem.ineq] {
        for &c in &rows.col {
            counts[c + 1] += 1;
        }
    }
    for j in 0..n {
        counts[j + 1] += counts[j];
    }
    let colptr = counts.clone();
    let nnz = colptr[n];
    let mut rowval = vec![0usize; nnz];
    let mut nzval = vec![0.0; nnz];
    let mut next = counts;
    // Rows are visited in increasing order, so row indices inside each column come out sorted.
    for (offset, rows) in [(0, &problem.eq), (m_eq, &problem.ineq)] {
        for i in 0..rows.len() {
            let (cols, vals) = rows.row(i);
            for (&c, &v) in cols.iter().zip(vals) {
                rowval[next[c]] = offset + i;
                nzval[next[c]] = v;
                next[c] += 1;
            }
        }
    }
    CscMatrix::new(m, n, colptr, rowval, nzval)
}

/// Polishing, as OSQP does it (Stellato et al., "OSQP: an operator splitting solver for quadratic
/// programs", Math. Prog. Comp. 2020, §5.2): an interior point stops with every `s_i z_i` near
/// its tolerance, which on the flat, degenerate optima of the Chebyshev QP can leave `x` 1e-5
/// away from the optimum. Start from the rows Clarabel's solution says are active (`z_i > s_i`),
/// solve `min ½xᵀPx + qᵀx s.t. A_W x = b_W` exactly, and repair the working set a few times
/// (drop the most negative inequality multiplier, else add the most violated row) until the
/// point passes a full KKT check — which, for a convex QP, certifies the optimum. If no repair
/// succeeds, the raw interior-point solution stays.
fn polish(problem: &QpProblem, slack_in: &[f64], tol: f64, out: &mut QpSolution) {
    const MAX_REPAIRS: usize = 8;
    let m_in = problem.ineq.len();
    let mut working: Vec<usize> = (0..m_in).filter(|&i| out.y_in[i] > slack_in[i]).collect();
    working.sort_by(|&a, &b| out.y_in[b].total_cmp(&out.y_in[a]));
    let scale = |b: f64| tol * b.abs().max(1.0);
    for _ in 0..=MAX_REPAIRS {
        let Some((x, y_eq, kept)) = equality_constrained_minimum(problem, &working) else {
            return;
        };
        let y_scale = tol * kept.iter().map(|(_, l)| l.abs()).fold(1.0, f64::max);
        let most_negative = kept
            .iter()
            .filter(|(_, l)| *l < -y_scale)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| *i);
        let most_violated = (0..m_in)
            .map(|i| {
                (
                    i,
                    problem.ineq.dot(i, &x) - problem.ineq.rhs[i] - scale(problem.ineq.rhs[i]),
                )
            })
            .filter(|(_, v)| *v > 0.0)
            .max_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i);
        let eq_ok = (0..problem.eq.len())
            .all(|i| (problem.eq.dot(i, &x) - problem.eq.rhs[i]).abs() <= scale(problem.eq.rhs[i]));
        match (most_negative, most_violated) {
            (Some(i), _) => working.retain(|&w| w != i),
            (None, Some(i)) => working.push(i),
            (None, None) if eq_ok && x.iter().all(|v| v.is_finite()) => {
                out.x.copy_from_slice(&x);
                out.y_eq.copy_from_slice(&y_eq);
                out.y_in.iter_mut().for_each(|y| *y = 0.0);
                for (i, l) in kept {
                    out.y_in[i] = l.max(0.0);
                }
                return;
            }
            (None, None) => return,
        }
    }
}

/// `argmin ½xᵀPx + qᵀx s.t. A_eq x = b_eq, (A_in x)_W = (b_in)_W` for the inequality rows `W`,
/// skipping rows linearly dependent on earlier ones (Gram–Schmidt in the `P⁻¹` metric). Returns
/// `x`, the equality multipliers and the kept inequality rows with their multipliers.
#[allow(clippy::type_complexity)]
fn equality_constrained_minimum(
    problem: &QpProblem,
    working: &[usize],
) -> Option<(Vec<f64>, Vec<f64>, Vec<(usize, f64)>)> {
    let n = problem.n();
    let m_eq = problem.eq.len();
    let p_inv: Vec<f64> = problem.p_diag.iter().map(|p| 1.0 / p).collect();
    let dense = |rows: &super::SparseRows, i: usize| -> Vec<f64> {
        let mut a = vec![0.0; n];
        let (cols, vals) = rows.row(i);
        for (&c, &v) in cols.iter().zip(vals) {
            a[c] = v;
        }
        a
    };
    let candidates = (0..m_eq)
        .map(|i| (true, i, dense(&problem.eq, i), problem.eq.rhs[i]))
        .chain(
            working
                .iter()
                .map(|&i| (false, i, dense(&problem.ineq, i), problem.ineq.rhs[i])),
        );
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let mut rows: Vec<(bool, usize, Vec<f64>, f64)> = Vec::new();
    for (is_eq, i, a, b) in candidates {
        let mut v: Vec<f64> = a
            .iter()
            .zip(&p_inv)
            .map(|(ai, pi)| ai * pi.sqrt())
            .collect();
        let norm0 = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        for e in &basis {
            let dot: f64 = v.iter().zip(e).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(e).for_each(|(x, y)| *x -= dot * y);
        }
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        if norm0 == 0.0 || norm <= 1e-9 * norm0 {
            continue;
        }
        v.iter_mut().for_each(|x| *x /= norm);
        basis.push(v);
        rows.push((is_eq, i, a, b));
    }
    let k = rows.len();
    let mut m = nalgebra::DMatrix::<f64>::zeros(k, k);
    let mut rhs = nalgebra::DVector::<f64>::zeros(k);
    for (r, (_, _, a, b)) in rows.iter().enumerate() {
        for (c, (_, _, a2, _)) in rows.iter().enumerate() {
            m[(r, c)] = (0..n).map(|j| a[j] * p_inv[j] * a2[j]).sum();
        }
        rhs[r] = -b - (0..n).map(|j| a[j] * p_inv[j] * problem.q[j]).sum::<f64>();
    }
    let lambda = nalgebra::Cholesky::new(m)?.solve(&rhs);
    let mut x: Vec<f64> = problem.q.clone();
    for (r, (_, _, a, _)) in rows.iter().enumerate() {
        x.iter_mut()
            .zip(a)
            .for_each(|(xj, aj)| *xj += lambda[r] * aj);
    }
    x.iter_mut().zip(&p_inv).for_each(|(xj, pj)| *xj *= -pj);
    let mut y_eq = vec![0.0; m_eq];
    let mut kept = Vec::new();
    for ((is_eq, i, _, _), &l) in rows.iter().zip(lambda.iter()) {
        if *is_eq {
            y_eq[*i] = l;
        } else {
            kept.push((*i, l));
        }
    }
    Some((x, y_eq, kept))
}

impl QpSolver for ClarabelSolver {
    fn solve(&mut self, problem: &QpProblem, _warm_start: Option<&[usize]>, out: &mut QpSolution) {
        let n = problem.n();
        let m_eq = problem.eq.len();
        let m_in = problem.ineq.len();
        out.x.clear();
        out.x.resize(n, 0.0);
        out.y_eq.clear();
        out.y_eq.resize(m_eq, 0.0);
        out.y_in.clear();
        out.y_in.resize(m_in, 0.0);
        out.active_set.clear();
        out.iterations = 0;
        let finite = problem
            .p_diag
            .iter()
            .chain(&problem.q)
            .chain(&problem.eq.val)
            .chain(&problem.eq.rhs)
            .chain(&problem.ineq.val)
            .chain(&problem.ineq.rhs)
            .all(|v| v.is_finite());
        if !finite || problem.q.len() != n || problem.p_diag.iter().any(|&p| p <= 0.0) {
            out.status = Some(QpStatus::NumericalError);
            return;
        }

        let p = CscMatrix::new(
            n,
            n,
            (0..=n).collect(),
            (0..n).collect(),
            problem.p_diag.clone(),
        );
        let a = stacked_csc(problem);
        let b: Vec<f64> = problem
            .eq
            .rhs
            .iter()
            .chain(&problem.ineq.rhs)
            .copied()
            .collect();
        let mut cones = Vec::with_capacity(2);
        if m_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(m_eq));
        }
        if m_in > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(m_in));
        }
        let Ok(mut solver) =
            DefaultSolver::new(&p, &problem.q, &a, &b, &cones, self.settings.clarabel())
        else {
            out.status = Some(QpStatus::NumericalError);
            return;
        };
        solver.solve();
        let solution = &solver.solution;
        out.iterations = solution.iterations as usize;
        let status = match solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Optimal,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::Infeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            _ => QpStatus::NumericalError,
        };
        if status == QpStatus::Optimal {
            let all_finite = solution.x.iter().chain(&solution.z).all(|v| v.is_finite());
            if !all_finite {
                out.status = Some(QpStatus::NumericalError);
                return;
            }
            out.x.copy_from_slice(&solution.x);
            out.y_eq.copy_from_slice(&solution.z[..m_eq]);
            out.y_in.copy_from_slice(&solution.z[m_eq..]);
            if self.settings.polish {
                polish(problem, &solution.s[m_eq..], self.settings.polish_tol, out);
            }
            for i in 0..m_in {
                let slack = problem.ineq.rhs[i] - problem.ineq.dot(i, &out.x);
                if slack <= self.settings.active_tol {
                    out.active_set.push(i);
                }
            }
        }
        out.status = Some(status);
    }

    fn name(&self) -> &'static str {
        "clarabel"
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::qp::SparseRows;

    /// min ½(x² + y²) − x − y  s.t. x + y = 1, x ≤ 0.25  →  x = 0.25, y = 0.75.
    fn small_problem() -> QpProblem {
        let mut eq = SparseRows::new();
        eq.push([(0, 1.0), (1, 1.0)], 1.0);
        let mut ineq = SparseRows::new();
        ineq.push([(0, 1.0)], 0.25);
        QpProblem {
            p_diag: vec![1.0, 1.0],
            q: vec![-1.0, -1.0],
            eq,
            ineq,
        }
    }

    #[test]
    fn solves_a_small_qp_with_multipliers() {
        let mut solver = ClarabelSolver::default();
        let mut out = QpSolution::default();
        solver.solve(&small_problem(), None, &mut out);
        assert_eq!(out.status(), QpStatus::Optimal);
        // Polished: exact to rounding, not to the interior point's tolerance.
        assert!(
            (out.x[0] - 0.25).abs() < 1e-14 && (out.x[1] - 0.75).abs() < 1e-14,
            "{:?}",
            out.x
        );
        // Stationarity: x − 1 + y_eq + y_in = 0 and y − 1 + y_eq = 0 → y_eq = 0.25, y_in = 0.5.
        assert!((out.y_eq[0] - 0.25).abs() < 1e-7, "{:?}", out.y_eq);
        assert!((out.y_in[0] - 0.5).abs() < 1e-7, "{:?}", out.y_in);
        assert_eq!(out.active_set, vec![0]);
    }

    /// A degenerate vertex: min ½‖x − (2, 2)‖² s.t. x ≤ 1, y ≤ 1, x + y ≤ 2 — three rows through
    /// (1, 1), one of them redundant. Polishing must drop the dependent row and still certify.
    #[test]
    fn polishes_a_degenerate_vertex() {
        let mut ineq = SparseRows::new();
        ineq.push([(0, 1.0), (1, 1.0)], 2.0);
        ineq.push([(0, 1.0)], 1.0);
        ineq.push([(1, 1.0)], 1.0);
        let problem = QpProblem {
            p_diag: vec![1.0, 1.0],
            q: vec![-2.0, -2.0],
            eq: SparseRows::new(),
            ineq,
        };
        for polish in [false, true] {
            let mut solver = ClarabelSolver::new(ClarabelSettings {
                polish,
                ..Default::default()
            });
            let mut out = QpSolution::default();
            solver.solve(&problem, None, &mut out);
            assert_eq!(out.status(), QpStatus::Optimal);
            let err = (out.x[0] - 1.0).abs().max((out.x[1] - 1.0).abs());
            if polish {
                assert!(err < 1e-14, "{:?}", out.x);
                // Stationarity with the polished multipliers: x − 2 + Aᵀy = 0.
                let g0 = out.x[0] - 2.0 + out.y_in[0] + out.y_in[1];
                let g1 = out.x[1] - 2.0 + out.y_in[0] + out.y_in[2];
                assert!(g0.abs() < 1e-12 && g1.abs() < 1e-12, "{:?}", out.y_in);
                assert!(out.y_in.iter().all(|&y| y >= 0.0));
            } else {
                assert!(err < 1e-6, "{:?}", out.x);
            }
        }
    }

    #[test]
    fn certifies_infeasibility() {
        let mut problem = small_problem();
        problem.ineq.push([(0, -1.0)], -0.5); // x ≥ 0.5 contradicts x ≤ 0.25
        let mut out = QpSolution::default();
        ClarabelSolver::default().solve(&problem, None, &mut out);
        assert_eq!(out.status(), QpStatus::Infeasible);
        assert!(out.x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn rejects_nan_input() {
        let mut problem = small_problem();
        problem.q[1] = f64::NAN;
        let mut out = QpSolution::default();
        ClarabelSolver::default().solve(&problem, None, &mut out);
        assert_eq!(out.status(), QpStatus::NumericalError);
        assert!(out.x.iter().all(|v| v.is_finite()));
    }
}
