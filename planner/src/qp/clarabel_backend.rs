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
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            tolerance: 1e-12,
            max_iterations: 200,
            active_tol: 1e-7,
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
            for i in 0..m_in {
                if solution.s[m_eq + i] <= self.settings.active_tol {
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
        assert!((out.x[0] - 0.25).abs() < 1e-8 && (out.x[1] - 0.75).abs() < 1e-8);
        // Stationarity: x − 1 + y_eq + y_in = 0 and y − 1 + y_eq = 0 → y_eq = 0.25, y_in = 0.5.
        assert!((out.y_eq[0] - 0.25).abs() < 1e-7, "{:?}", out.y_eq);
        assert!((out.y_in[0] - 0.5).abs() < 1e-7, "{:?}", out.y_in);
        assert_eq!(out.active_set, vec![0]);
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
