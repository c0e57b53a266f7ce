//! The dense-QP problem data shared by every backend: a diagonal cost and sparse constraint rows.

/// Constraint rows in compressed sparse row form, each with its right-hand side.
///
/// Row `i` holds the entries `col[row_start[i]..row_start[i + 1]]` / `val[..]`, and its bound
/// is `rhs[i]`. Column indices inside a row are strictly increasing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SparseRows {
    pub row_start: Vec<usize>,
    pub col: Vec<usize>,
    pub val: Vec<f64>,
    pub rhs: Vec<f64>,
}

impl SparseRows {
    pub fn new() -> Self {
        Self {
            row_start: vec![0],
            ..Self::default()
        }
    }

    /// Drops every row but keeps the allocations.
    pub fn clear(&mut self) {
        self.row_start.clear();
        self.row_start.push(0);
        self.col.clear();
        self.val.clear();
        self.rhs.clear();
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.rhs.len()
    }

    pub fn is_empty(&self) -> bool {
        self.rhs.is_empty()
    }

    /// Appends the row `Σ val_k x[col_k] (≤ or =) rhs`. Entries must come in increasing column
    /// order; exact zeros are skipped.
    pub fn push(&mut self, entries: impl IntoIterator<Item = (usize, f64)>, rhs: f64) {
        for (c, v) in entries {
            if v != 0.0 {
                debug_assert!(
                    self.col.len() == *self.row_start.last().unwrap_or(&0)
                        || *self.col.last().unwrap_or(&0) < c,
                    "columns of a row must increase"
                );
                self.col.push(c);
                self.val.push(v);
            }
        }
        self.row_start.push(self.col.len());
        self.rhs.push(rhs);
    }

    /// The `(columns, values)` of row `i`.
    pub fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let range = self.row_start[i]..self.row_start[i + 1];
        (&self.col[range.clone()], &self.val[range])
    }

    /// `a_iᵀ x`.
    pub fn dot(&self, i: usize, x: &[f64]) -> f64 {
        let (cols, vals) = self.row(i);
        cols.iter().zip(vals).map(|(&c, &v)| v * x[c]).sum()
    }

    /// Euclidean norm of row `i`, skipping the columns for which `skip(col)` is true.
    pub fn row_norm_except(&self, i: usize, skip: impl Fn(usize) -> bool) -> f64 {
        let (cols, vals) = self.row(i);
        cols.iter()
            .zip(vals)
            .filter(|(c, _)| !skip(**c))
            .map(|(_, v)| v * v)
            .sum::<f64>()
            .sqrt()
    }
}

/// `min ½ xᵀ diag(p) x + qᵀ x  s.t.  A_eq x = b_eq,  A_in x ≤ b_in`, with every `p_k > 0`.
///
/// The strictly convex diagonal cost is what the Chebyshev QP has (Samadi 2021, eq. 35–37) and
/// what lets the active-set backend skip a Cholesky factorisation.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QpProblem {
    /// Diagonal of the Hessian, length `n`, every entry finite and `> 0`.
    pub p_diag: Vec<f64>,
    /// Linear cost, length `n`.
    pub q: Vec<f64>,
    /// Equality rows `A_eq x = b_eq`.
    pub eq: SparseRows,
    /// Inequality rows `A_in x ≤ b_in`.
    pub ineq: SparseRows,
}

impl QpProblem {
    /// Number of variables.
    pub fn n(&self) -> usize {
        self.p_diag.len()
    }

    /// Cost at `x`.
    pub fn objective(&self, x: &[f64]) -> f64 {
        x.iter()
            .zip(&self.p_diag)
            .zip(&self.q)
            .map(|((xi, pi), qi)| 0.5 * pi * xi * xi + qi * xi)
            .sum()
    }
}

/// How a solve ended. An infeasible problem is an outcome, not an error.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// `x` satisfies the KKT conditions within the backend's tolerance.
    Optimal,
    /// No `x` satisfies the constraints (the backend proved it, or a Goldfarb–Idnani step found
    /// a violated constraint that no dual step can reach).
    Infeasible,
    /// The iteration limit was hit; `x` is the last iterate and must not be trusted.
    MaxIterations,
    /// The backend hit a numerical failure (singular system, NaN).
    NumericalError,
}

/// Result of one solve, written into a reusable buffer.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QpSolution {
    pub status: Option<QpStatus>,
    /// Primal solution, length `n`.
    pub x: Vec<f64>,
    /// Multipliers of the equality rows (sign: `P x + q + A_eqᵀ y_eq + A_inᵀ y_in = 0`).
    pub y_eq: Vec<f64>,
    /// Multipliers of the inequality rows, `≥ 0`, zero on inactive rows.
    pub y_in: Vec<f64>,
    /// Indices of the inequality rows active at the solution, in the order they were added;
    /// feed it back as a warm start for the next, similar problem.
    pub active_set: Vec<usize>,
    /// Iterations (active-set changes, or interior-point iterations).
    pub iterations: usize,
}

impl QpSolution {
    pub fn status(&self) -> QpStatus {
        self.status.unwrap_or(QpStatus::NumericalError)
    }
}

/// A QP backend. Implementations keep their scratch memory between calls.
pub trait QpSolver {
    /// Solves `problem`, optionally warm-started from the active set of a previous, similar
    /// solve (a hint: a wrong or stale set must cost time, never correctness).
    fn solve(&mut self, problem: &QpProblem, warm_start: Option<&[usize]>, out: &mut QpSolution);

    /// A short name for reports (`"active-set"`, `"clarabel"`).
    fn name(&self) -> &'static str;
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sparse_rows_store_and_evaluate() {
        let mut rows = SparseRows::new();
        rows.push([(0, 1.0), (2, -2.0)], 3.0);
        rows.push([(1, 0.0), (3, 4.0)], -1.0);
        assert_eq!(rows.len(), 2);
        assert_eq!(rows.row(1), (&[3usize][..], &[4.0][..]));
        let x = [1.0, 5.0, 2.0, 0.5];
        assert_eq!(rows.dot(0, &x), -3.0);
        assert_eq!(rows.dot(1, &x), 2.0);
        assert!((rows.row_norm_except(0, |c| c == 0) - 2.0).abs() < 1e-15);
        rows.clear();
        assert!(rows.is_empty());
    }
}
