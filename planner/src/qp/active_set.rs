//! A dense Goldfarb–Idnani dual active-set solver for the diagonal-cost [`QpProblem`].
//!
//! # Method
//!
//! D. Goldfarb and A. Idnani (1983), "A numerically stable dual method for solving strictly
//! convex quadratic programs", *Mathematical Programming* 27, 1–33.
//!
//! The dual method starts at the unconstrained minimum `x = −P⁻¹q` (the paper's step 0) and
//! adds violated constraints one at a time. Every iterate is an *S-pair*: `x` minimises the cost
//! on the affine set where the active constraints hold with equality, their normals are linearly
//! independent, and the active inequalities have multipliers `≥ 0`. Each step raises the dual
//! objective, so the method ends either at the optimum (no constraint is violated) or with the
//! paper's proof of infeasibility: a violated constraint whose normal lies in the span of the
//! active normals with no active inequality left to drop (no dual step can reach it).
//!
//! The factorisation is the paper's. With `P = L Lᵀ` and the active normals `N`,
//! `L⁻¹ N = Q [R; 0]` and `J = L⁻ᵀ Q = [J₁ J₂]`; for a constraint normal `n⁺`, `d = Jᵀ n⁺`
//! gives the primal step direction `z = J₂ d₂` and the change of the active multipliers
//! `r = R⁻¹ d₁`. `P` is diagonal, so `L = diag(√p)`, the initial `J = L⁻ᵀ = diag(1/√p)` is
//! diagonal and there is no Cholesky factorisation. Adding a constraint rotates the columns of
//! `J₂` with Givens rotations until `d₂ = (‖d₂‖, 0, …, 0)`, and the first `k + 1` entries of `d`
//! become the new column of `R`; dropping one removes a column of `R` and restores its triangular
//! form with Givens rotations on neighbouring rows, applied to the columns of `J` as well.
//!
//! # Our variant
//!
//! - Rows are `a x ≤ b` (the paper's normal is `−a`): the violation is `s = a x − b > 0`, the
//!   step is `x ← x − t z` with `z = J₂ J₂ᵀ a`, and the multipliers follow the sign convention
//!   of [`QpSolution`]: `P x + q + A_eqᵀ y_eq + A_inᵀ y_in = 0`, `y_in ≥ 0`.
//! - Equalities go in first and are never dropped; their multipliers have any sign. They are
//!   entered into the factorisation directly and `x` is then the closed-form minimiser on their
//!   affine set, `x = x₀ − J₁ R⁻ᵀ (Nᵀx₀ − b)`, `u = R⁻¹ R⁻ᵀ (Nᵀx₀ − b)` (the point the paper's
//!   full steps reach one constraint at a time). A linearly dependent equality is skipped when
//!   it is consistent and reported [`QpStatus::Infeasible`] when it is not.
//! - Step 1, "multiple pricing": a full scan ranks the violated inequalities by *normalised*
//!   violation `s_i / ‖a_i‖₂` (the distance of `x` from the hyperplane, insensitive to row
//!   scaling) and keeps the 8 most violated; the next iterations take the most violated of
//!   those that still are, and only when none is left does a new full scan run. Optimality is
//!   declared only by a full scan that finds no violated row. (The strict "most violated"
//!   rule costs a full scan per iteration for no fewer iterations on the Chebyshev QP.)
//! - Constraint values and `d = Jᵀ a` use the sparse rows directly (the inequality rows are
//!   also copied, once per solve, into a fixed-width padded layout for the scans).
//! - The final point is recomputed in closed form for the final active set (removing the drift
//!   of the incremental updates) by the same Schur-complement solve as the warm start below, so
//!   that a warm start from a solve's own active set reproduces it bit for bit; if that solve
//!   fails its check, from the G-I factors, `x = x₀ − J₁ R⁻ᵀ (Nᵀx₀ − b)`.
//! - Warm start, in three tries, each accepted only by a full KKT check (every row feasible
//!   within the feasibility tolerance, the guessed rows tight, their multipliers `≥ −tol`; a
//!   convex QP's KKT point is its optimum, so this certifies the answer):
//!   1. the guessed set, with the equalities, as it is: the equality-constrained problem
//!      through the Schur complement `A_W P⁻¹ A_Wᵀ u = A_W x₀ − b_W` (a bordered Cholesky
//!      factorisation, cheap with a diagonal `P` and sparse rows, plus one step of iterative
//!      refinement);
//!   2. if the guess is at most three changes off (negative multipliers plus violated rows),
//!      as many repairs: drop the most negative multiplier's row, else add the most violated
//!      row, and solve again;
//!   3. otherwise the G-I solve *seeded* with the (repaired) guess: its rows are entered into
//!      the factorisation like equalities, rows with negative multipliers are dropped one at a
//!      time (most negative first, `x` recomputed in closed form each time), which yields a
//!      valid S-pair, and the ordinary G-I iterations continue from there.
//!
//!   Out-of-range and repeated indices are ignored. A wrong guess costs time, never
//!   correctness.
//!
//! # Tolerances (see [`ActiveSetSettings`])
//!
//! - A row is violated when `a x − b > feasibility_tol · max(1, |b|)`: roundoff in `a x` stays
//!   far below `1e-10` for the Chebyshev QP's magnitudes, and weakly active constraints (zero
//!   multiplier, residual at roundoff level) are never added, so degenerate vertices with more
//!   tight constraints than variables end at the right point without cycling.
//! - A new normal is linearly dependent on the active ones when `‖d₂‖ ≤ dependence_tol · ‖d‖`,
//!   both measured in the `P⁻¹` metric (`‖d‖² = aᵀP⁻¹a`, `‖d₂‖` is the part outside the
//!   span of the active normals). `1e-10` keeps `R` far from singular while still treating
//!   exactly dependent rows, whose `‖d₂‖` is roundoff, as dependent.
//! - Multipliers that go negative by roundoff after a step are clamped to zero; guessed
//!   multipliers in `[−multiplier_tol · max(1, ‖u‖∞), 0)` are taken as zero.
//! - The warm-start Cholesky cannot resolve a pivot below about `1e-13` of the diagonal (the
//!   pivot is computed by subtraction), so there a row counts as dependent below
//!   `max(dependence_tol², 1e-13)` relative; a misjudged row only fails the KKT check.
//!
//! `iterations` counts the G-I steps that add or drop an inequality, the drops that make a
//! seeded guess an S-pair, and the repairs of a warm start; equalities and seeded rows entering
//! the factorisation do not count, and a correct warm start takes zero.

use super::problem::{QpProblem, QpSolution, QpSolver, QpStatus, SparseRows};

/// Relative size of the warm-start Cholesky pivot under which a row counts as dependent.
const WARM_PIVOT_FLOOR: f64 = 1e-13;

/// Settings of [`ActiveSetSolver`].
#[derive(Clone, Debug, PartialEq)]
pub struct ActiveSetSettings {
    /// Cap on the iterations (G-I steps adding or dropping an inequality, and warm-start
    /// repairs; see the module documentation). Default 200, several times what the Chebyshev
    /// QP needs cold (about 40 on the degenerate four-contact stance).
    pub max_iterations: usize,
    /// A row `a x ≤ b` (or `a x = b`) is satisfied when `a x − b ≤ feasibility_tol · max(1, |b|)`
    /// (`|a x − b|` for equalities). Default `1e-10`.
    pub feasibility_tol: f64,
    /// A constraint normal is linearly dependent on the active ones when its part outside their
    /// span satisfies `‖J₂ᵀa‖ ≤ dependence_tol · ‖Jᵀa‖` (in the `P⁻¹` metric). Default `1e-10`.
    pub dependence_tol: f64,
    /// Warm start: a guessed inequality's multiplier `≥ −multiplier_tol · max(1, ‖u‖∞)` is
    /// accepted (as zero). Default `1e-12`.
    pub multiplier_tol: f64,
}

impl Default for ActiveSetSettings {
    fn default() -> Self {
        Self {
            max_iterations: 200,
            feasibility_tol: 1e-10,
            dependence_tol: 1e-10,
            multiplier_tol: 1e-12,
        }
    }
}

impl ActiveSetSettings {
    /// Checks every field; [`ActiveSetSolver::solve`](QpSolver::solve) reports
    /// [`QpStatus::NumericalError`] for settings that fail it.
    pub fn validate(&self) -> Result<(), String> {
        if self.max_iterations == 0 {
            return Err("max_iterations must be at least 1".into());
        }
        if !in_unit_interval(self.feasibility_tol) {
            return Err(format!(
                "feasibility_tol must be in (0, 1), got {}",
                self.feasibility_tol
            ));
        }
        if !in_unit_interval(self.dependence_tol) {
            return Err(format!(
                "dependence_tol must be in (0, 1), got {}",
                self.dependence_tol
            ));
        }
        if !(self.multiplier_tol.is_finite() && (0.0..1.0).contains(&self.multiplier_tol)) {
            return Err(format!(
                "multiplier_tol must be in [0, 1), got {}",
                self.multiplier_tol
            ));
        }
        Ok(())
    }

    fn is_valid(&self) -> bool {
        self.max_iterations > 0
            && in_unit_interval(self.feasibility_tol)
            && in_unit_interval(self.dependence_tol)
            && self.multiplier_tol.is_finite()
            && (0.0..1.0).contains(&self.multiplier_tol)
    }
}

fn in_unit_interval(v: f64) -> bool {
    v.is_finite() && v > 0.0 && v < 1.0
}

/// The Goldfarb–Idnani dual active-set solver (see the module documentation). Keeps its
/// factorisation and scratch vectors between calls: once they have grown to a problem's size,
/// `solve` does not allocate.
#[derive(Debug, Default)]
pub struct ActiveSetSolver {
    pub settings: ActiveSetSettings,
    ws: Workspace,
}

impl ActiveSetSolver {
    pub fn new(settings: ActiveSetSettings) -> Self {
        Self {
            settings,
            ws: Workspace::default(),
        }
    }
}

impl QpSolver for ActiveSetSolver {
    fn solve(&mut self, problem: &QpProblem, warm_start: Option<&[usize]>, out: &mut QpSolution) {
        let mut iterations = 0;
        let status = if self.settings.is_valid() && problem_is_valid(problem) {
            self.ws
                .run(problem, &self.settings, warm_start, &mut iterations)
        } else {
            QpStatus::NumericalError
        };
        self.ws.write_output(problem, status, iterations, out);
    }

    fn name(&self) -> &'static str {
        "active-set"
    }
}

/// Every number finite, `p > 0`, lengths consistent, column indices in range.
fn problem_is_valid(problem: &QpProblem) -> bool {
    let n = problem.p_diag.len();
    problem.q.len() == n
        && problem.p_diag.iter().all(|p| p.is_finite() && *p > 0.0)
        && problem.q.iter().all(|q| q.is_finite())
        && rows_are_valid(&problem.eq, n)
        && rows_are_valid(&problem.ineq, n)
}

fn rows_are_valid(rows: &SparseRows, n: usize) -> bool {
    if rows.rhs.is_empty() {
        return rows.col.is_empty() && rows.val.is_empty();
    }
    rows.row_start.len() == rows.rhs.len() + 1
        && rows.row_start[0] == 0
        && rows.row_start.windows(2).all(|w| w[0] <= w[1])
        && rows.row_start[rows.rhs.len()] == rows.col.len()
        && rows.col.len() == rows.val.len()
        && rows.col.iter().all(|&c| c < n)
        && rows.val.iter().all(|v| v.is_finite())
        && rows.rhs.iter().all(|b| b.is_finite())
}

/// The tolerance a row's residual is compared with.
fn threshold(tol: f64, rhs: f64) -> f64 {
    tol * rhs.abs().max(1.0)
}

/// `√(a² + b²)`, with `hypot`'s care only when the fast form under- or overflows.
fn pythag(a: f64, b: f64) -> f64 {
    let h = (a * a + b * b).sqrt();
    if h > 0.0 && h.is_finite() {
        h
    } else {
        a.hypot(b)
    }
}

/// `Σ_k vals_k x[cols_k]`, with two accumulators (the rows are short: the latency of one long
/// chain of additions would dominate).
fn sparse_dot(cols: &[usize], vals: &[f64], x: &[f64]) -> f64 {
    let (mut s0, mut s1) = (0.0, 0.0);
    let pairs = cols.chunks_exact(2).zip(vals.chunks_exact(2));
    for (c, v) in pairs {
        s0 += v[0] * x[c[0]];
        s1 += v[1] * x[c[1]];
    }
    if cols.len() % 2 == 1 {
        let last = cols.len() - 1;
        s0 += vals[last] * x[cols[last]];
    }
    s0 + s1
}

/// Rotates columns `a < b` of the column-major `n × n` matrix `m`:
/// `(m_a, m_b) ← (c m_a + s m_b, c m_b − s m_a)`.
fn rotate_columns(m: &mut [f64], n: usize, a: usize, b: usize, c: f64, s: f64) {
    let (lo, hi) = m.split_at_mut(b * n);
    let col_a = &mut lo[a * n..a * n + n];
    let col_b = &mut hi[..n];
    for (xa, xb) in col_a.iter_mut().zip(col_b.iter_mut()) {
        let (va, vb) = (*xa, *xb);
        *xa = c * va + s * vb;
        *xb = c * vb - s * va;
    }
}

/// Applies the rotations `(k, j, c, s)` of `group` (`k < j`, increasing `j`, at most four) in
/// turn to columns `k` and `j` of the column-major `n × n` matrix `m`, in one pass over its rows.
fn rotate_fan(m: &mut [f64], n: usize, k: usize, group: &[(usize, f64, f64)]) {
    match *group {
        [] => {}
        [(j, c, s)] => rotate_columns(m, n, k, j, c, s),
        [(j1, c1, s1), (j2, c2, s2)] => {
            let (head, rest) = m.split_at_mut(j1 * n);
            let (b1, rest) = rest.split_at_mut((j2 - j1) * n);
            let ck = &mut head[k * n..k * n + n];
            let (b1, b2) = (&mut b1[..n], &mut rest[..n]);
            for ((a, x1), x2) in ck.iter_mut().zip(b1.iter_mut()).zip(b2.iter_mut()) {
                let (va, v1) = (*a, *x1);
                let a1 = c1 * va + s1 * v1;
                *x1 = c1 * v1 - s1 * va;
                let v2 = *x2;
                *a = c2 * a1 + s2 * v2;
                *x2 = c2 * v2 - s2 * a1;
            }
        }
        [g1, g2, g3] => {
            rotate_fan(m, n, k, &[g1, g2]);
            rotate_fan(m, n, k, &[g3]);
        }
        [(j1, c1, s1), (j2, c2, s2), (j3, c3, s3), (j4, c4, s4)] => {
            let (head, rest) = m.split_at_mut(j1 * n);
            let (b1, rest) = rest.split_at_mut((j2 - j1) * n);
            let (b2, rest) = rest.split_at_mut((j3 - j2) * n);
            let (b3, rest) = rest.split_at_mut((j4 - j3) * n);
            let ck = &mut head[k * n..k * n + n];
            let (b1, b2, b3, b4) = (&mut b1[..n], &mut b2[..n], &mut b3[..n], &mut rest[..n]);
            let cols = ck
                .iter_mut()
                .zip(b1.iter_mut())
                .zip(b2.iter_mut())
                .zip(b3.iter_mut())
                .zip(b4.iter_mut());
            for ((((a, x1), x2), x3), x4) in cols {
                let (va, v1) = (*a, *x1);
                let a1 = c1 * va + s1 * v1;
                *x1 = c1 * v1 - s1 * va;
                let v2 = *x2;
                let a2 = c2 * a1 + s2 * v2;
                *x2 = c2 * v2 - s2 * a1;
                let v3 = *x3;
                let a3 = c3 * a2 + s3 * v3;
                *x3 = c3 * v3 - s3 * a2;
                let v4 = *x4;
                *a = c4 * a3 + s4 * v4;
                *x4 = c4 * v4 - s4 * a3;
            }
        }
        _ => {
            for &(j, c, s) in group {
                rotate_columns(m, n, k, j, c, s);
            }
        }
    }
}

/// Solves `T v ← v` for the leading `k × k` block of a triangular `T` stored as `k` slices of
/// length `n` (`T`'s columns if upper, its rows if lower), given the reciprocals of its
/// diagonal: the column-oriented back substitution.
fn solve_back(t: &[f64], inv_diag: &[f64], n: usize, k: usize, v: &mut [f64]) {
    for j in (0..k).rev() {
        let vj = v[j] * inv_diag[j];
        v[j] = vj;
        for (vi, &tij) in v[..j].iter_mut().zip(&t[j * n..j * n + j]) {
            *vi -= vj * tij;
        }
    }
}

/// Solves `Tᵀ v ← v` for the same storage as [`solve_back`]: the dot-product forward
/// substitution.
fn solve_forward(t: &[f64], inv_diag: &[f64], n: usize, k: usize, v: &mut [f64]) {
    for j in 0..k {
        let s: f64 = t[j * n..j * n + j]
            .iter()
            .zip(&v[..j])
            .map(|(a, b)| a * b)
            .sum();
        v[j] = (v[j] - s) * inv_diag[j];
    }
}

/// Clears `v` and fills it with `len` zeros, reusing its allocation.
fn reset<T: Clone>(v: &mut Vec<T>, len: usize, value: T) {
    v.clear();
    v.resize(len, value);
}

/// The solver's state: the G-I factorisation, the S-pair and scratch vectors.
///
/// Constraints are named by one id: `id < m_eq` is equality row `id`, otherwise inequality row
/// `id − m_eq`. The active constraints `active[..k]` are in the order they were added, the
/// `k_eq` equalities first.
#[derive(Debug, Default)]
struct Workspace {
    n: usize,
    m_eq: usize,
    /// Number of active constraints.
    k: usize,
    /// Number of active equalities (the first `k_eq` of `active`).
    k_eq: usize,
    /// `J`, `n × n`, column-major.
    jm: Vec<f64>,
    /// `R`, `n × n`, column-major, upper triangle of its leading `k × k` block.
    rm: Vec<f64>,
    /// `1 / R_jj`.
    r_inv_diag: Vec<f64>,
    /// `schur_solve`: the lower Cholesky factor `L` of `A_W P⁻¹ A_Wᵀ`, `n × n`, column-major
    /// (entry `(r, i)` at `i·n + r`).
    chol: Vec<f64>,
    /// `1 / L_jj`.
    chol_inv_diag: Vec<f64>,
    /// `d = Jᵀ a` of the constraint being added.
    d: Vec<f64>,
    /// `r = R⁻¹ d₁` (also scratch in the warm start).
    rv: Vec<f64>,
    /// Scratch of length `n`.
    w: Vec<f64>,
    x: Vec<f64>,
    /// Unconstrained minimum `−P⁻¹q`.
    x0: Vec<f64>,
    inv_p: Vec<f64>,
    /// Multipliers of `active[..k]`.
    u: Vec<f64>,
    active: Vec<usize>,
    /// Per inequality: is it in `active[..k]`.
    in_active: Vec<bool>,
    /// Per inequality: `1 / ‖a_i‖₂` (1 for a zero row).
    inv_norm: Vec<f64>,
    /// Equalities skipped as linearly dependent.
    skipped_eq: Vec<usize>,
    /// The inequality rows padded to `pad_width` entries each (zeros at column 0), so that the
    /// scan of step 1 runs loops of one fixed length; `pad_width == 0` when rows are too long
    /// for padding to pay, and the scan reads the CSR rows.
    pad_width: usize,
    pad_col: Vec<usize>,
    pad_val: Vec<f64>,
    /// `feasibility_tol · max(1, |b_i|)` per inequality.
    in_threshold: Vec<f64>,
    /// Step 1's candidates: the most violated rows of the last full scan, best first.
    candidates: Vec<usize>,
    /// `schur_solve`: the accepted rows, column-major `n × n` (entry `(c, i)` at `c·n + i`).
    acc: Vec<f64>,
    /// `schur_solve`: the right-hand sides of the accepted rows.
    acc_rhs: Vec<f64>,
    /// The final active inequalities, handed to `schur_solve`.
    final_rows: Vec<usize>,
    /// The guessed rows being repaired by `repair_guess`.
    repair_rows: Vec<usize>,
}

/// Rows longer than this are scanned in CSR form rather than padded.
const MAX_PAD_WIDTH: usize = 12;

/// Step 1 keeps this many of the most violated rows of a full scan as the next candidates.
const CANDIDATES: usize = 8;

/// Warm start: changes tried on a wrong guess before the seeded G-I solve.
const MAX_REPAIRS: usize = 3;

impl Workspace {
    /// Sizes every vector for `problem` (growing allocations only when needed) and sets
    /// `x₀ = −P⁻¹q`.
    fn prepare(&mut self, problem: &QpProblem) {
        let n = problem.n();
        let m_eq = problem.eq.len();
        let m_in = problem.ineq.len();
        self.n = n;
        self.m_eq = m_eq;
        self.k = 0;
        self.k_eq = 0;
        self.jm.resize(n * n, 0.0);
        self.rm.resize(n * n, 0.0);
        self.chol.resize(n * n, 0.0);
        for v in [
            &mut self.d,
            &mut self.r_inv_diag,
            &mut self.chol_inv_diag,
            &mut self.rv,
            &mut self.w,
            &mut self.x,
            &mut self.x0,
            &mut self.inv_p,
            &mut self.u,
        ] {
            reset(v, n, 0.0);
        }
        reset(&mut self.active, n, 0);
        reset(&mut self.in_active, m_in, false);
        self.inv_norm.resize(m_in, 1.0);
        self.in_threshold.resize(m_in, 0.0);
        self.skipped_eq.clear();
        self.skipped_eq.reserve(m_eq);
        self.acc.resize(n * n, 0.0);
        self.acc_rhs.resize(n, 0.0);
        self.candidates.clear();
        self.candidates.reserve(CANDIDATES);
        self.final_rows.clear();
        self.final_rows.reserve(n);
        self.repair_rows.clear();
        self.repair_rows.reserve(n);
        for (k, (&p, &q)) in problem.p_diag.iter().zip(&problem.q).enumerate() {
            self.inv_p[k] = 1.0 / p;
            self.x0[k] = -q / p;
        }
    }

    /// `(columns, values, rhs)` of constraint `id`.
    fn row<'a>(&self, problem: &'a QpProblem, id: usize) -> (&'a [usize], &'a [f64], f64) {
        if id < self.m_eq {
            let (c, v) = problem.eq.row(id);
            (c, v, problem.eq.rhs[id])
        } else {
            let i = id - self.m_eq;
            let (c, v) = problem.ineq.row(i);
            (c, v, problem.ineq.rhs[i])
        }
    }

    /// The whole solve after validation; returns the status, leaves the S-pair in the
    /// workspace.
    fn run(
        &mut self,
        problem: &QpProblem,
        settings: &ActiveSetSettings,
        warm_start: Option<&[usize]>,
        iterations: &mut usize,
    ) -> QpStatus {
        self.prepare(problem);
        if self.n == 0 {
            return self.trivial_status(problem, settings.feasibility_tol);
        }
        self.prepare_scan(problem, settings.feasibility_tol);
        let Some(guess) = warm_start else {
            return self.goldfarb_idnani(problem, settings, &[], iterations);
        };
        if self.schur_solve(problem, settings, guess) {
            return QpStatus::Optimal;
        }
        // Repairs, then the G-I solve seeded with the repaired guess.
        let mut rows = std::mem::take(&mut self.repair_rows);
        let repaired = self.repair_guess(problem, settings, &mut rows, iterations);
        let status = if repaired {
            QpStatus::Optimal
        } else {
            self.goldfarb_idnani(problem, settings, &rows, iterations)
        };
        self.repair_rows = rows;
        status
    }

    /// Warm start, second try, after `schur_solve` failed on a guess with at most
    /// [`MAX_REPAIRS`] defects (negative multipliers and violated rows): as many changes of the
    /// guessed set, each followed by a new `schur_solve` — drop the guessed row with the most
    /// negative multiplier, or else add the most violated row. A neighbouring problem's active
    /// set is typically a change or two away. Success is the same KKT certificate as for the
    /// guess itself; on failure `rows` holds the last set tried, a better seed for the G-I solve
    /// than the original guess.
    fn repair_guess(
        &mut self,
        problem: &QpProblem,
        settings: &ActiveSetSettings,
        rows: &mut Vec<usize>,
        iterations: &mut usize,
    ) -> bool {
        let m_eq = self.m_eq;
        // Only when the guess is a few changes off: count its negative multipliers and
        // violated rows first.
        let u_scale = self.u[..self.k].iter().fold(1.0_f64, |m, u| m.max(u.abs()));
        let u_floor = -settings.multiplier_tol * u_scale;
        let mut defects = self.u[self.k_eq..self.k]
            .iter()
            .filter(|&&u| u < u_floor)
            .count();
        self.for_each_inequality(problem, |i, s| {
            defects += usize::from(!self.in_active[i] && s > self.in_threshold[i]);
        });
        if defects > MAX_REPAIRS {
            rows.clear();
            rows.extend(self.active[self.k_eq..self.k].iter().map(|&id| id - m_eq));
            return false;
        }
        for _ in 0..MAX_REPAIRS {
            // The rows that schur_solve kept, in their order.
            rows.clear();
            rows.extend(self.active[self.k_eq..self.k].iter().map(|&id| id - m_eq));
            if *iterations >= settings.max_iterations
                || !(self.x.iter().all(|v| v.is_finite()) && self.u.iter().all(|v| v.is_finite()))
            {
                return false;
            }
            let u_scale = self.u[..self.k].iter().fold(1.0_f64, |m, u| m.max(u.abs()));
            let mut worst = None;
            let mut worst_u = -settings.multiplier_tol * u_scale;
            for (j, &u) in self.u[self.k_eq..self.k].iter().enumerate() {
                if u < worst_u {
                    worst_u = u;
                    worst = Some(j);
                }
            }
            if let Some(j) = worst {
                rows.remove(j);
            } else {
                let mut best = 0.0;
                let mut arg = None;
                self.for_each_inequality(problem, |i, s| {
                    let score = s * self.inv_norm[i];
                    if !self.in_active[i] && s > self.in_threshold[i] && score > best {
                        best = score;
                        arg = Some(i);
                    }
                });
                match arg {
                    Some(i) if rows.len() < self.n => rows.push(i),
                    _ => return false, // the failure is elsewhere (an equality, a tight row)
                }
            }
            *iterations += 1;
            if self.schur_solve(problem, settings, rows) {
                return true;
            }
        }
        rows.clear();
        rows.extend(self.active[self.k_eq..self.k].iter().map(|&id| id - m_eq));
        false
    }

    /// A problem without variables: every row reads `0 (= or ≤) b`.
    fn trivial_status(&self, problem: &QpProblem, tol: f64) -> QpStatus {
        let eq_ok = problem.eq.rhs.iter().all(|&b| b.abs() <= threshold(tol, b));
        let in_ok = problem.ineq.rhs.iter().all(|&b| -b <= threshold(tol, b));
        if eq_ok && in_ok {
            QpStatus::Optimal
        } else {
            QpStatus::Infeasible
        }
    }

    /// Solves the problem with the equalities and the rows `guess` (indices into the
    /// inequalities; out-of-range and repeated ones ignored) all held as equalities, through
    /// the Schur complement `A_W P⁻¹ A_Wᵀ u = A_W x₀ − b_W` and one step of iterative
    /// refinement, and returns whether the result passes the KKT check. Rows dependent on the
    /// earlier ones are left out (and only checked). Leaves `x`, `u`, `active[..k]` (not a
    /// G-I factorisation: `J`, `R` are untouched).
    ///
    /// Used for the warm start's first try and for the final point of a G-I solve, so that a
    /// warm start from a solve's own active set reproduces that solve bit for bit.
    fn schur_solve(
        &mut self,
        problem: &QpProblem,
        settings: &ActiveSetSettings,
        guess: &[usize],
    ) -> bool {
        let n = self.n;
        let m_eq = self.m_eq;
        let m_in = problem.ineq.len();
        let pivot_tol = (settings.dependence_tol * settings.dependence_tol).max(WARM_PIVOT_FLOOR);
        // `acc`, column-major n × n: entry (c, i) is the value at column c of accepted row i,
        // so that `A_W P⁻¹ a` is a few contiguous axpys over a's non-zeros.
        self.acc.iter_mut().for_each(|v| *v = 0.0);
        self.in_active.iter_mut().for_each(|a| *a = false);
        let mut k = 0;
        let mut k_eq = 0;
        let candidates = (0..m_eq).chain(guess.iter().filter(|&&g| g < m_in).map(|&g| g + m_eq));
        for id in candidates {
            if k == n || (id >= m_eq && self.in_active[id - m_eq]) {
                continue; // dependent (n rows already), or a repeated guess
            }
            let (cols, vals, b) = self.row(problem, id);
            // s = A_W P⁻¹ a, S_jj = aᵀ P⁻¹ a.
            let s = &mut self.rv[..k];
            s.iter_mut().for_each(|v| *v = 0.0);
            let mut s_jj = 0.0;
            for (&c, &v) in cols.iter().zip(vals) {
                let g = v * self.inv_p[c];
                s_jj += g * v;
                for (si, &ai) in s.iter_mut().zip(&self.acc[c * n..c * n + k]) {
                    *si += g * ai;
                }
            }
            // L l = s by columns of L (column-major, entry (r, i) at i·n + r); the new pivot.
            let mut pivot = s_jj;
            for i in 0..k {
                let li = s[i] * self.chol_inv_diag[i];
                s[i] = li;
                pivot -= li * li;
                let col = &self.chol[i * n + i + 1..i * n + k];
                for (sr, &lri) in s[i + 1..].iter_mut().zip(col) {
                    *sr -= li * lri;
                }
            }
            let independent = pivot > pivot_tol * s_jj; // false for NaN too
            if !independent {
                continue; // dependent (or a zero row): checked below like any other row
            }
            for i in 0..k {
                self.chol[i * n + k] = self.rv[i];
            }
            let l_kk = pivot.sqrt();
            self.chol[k * n + k] = l_kk;
            self.chol_inv_diag[k] = 1.0 / l_kk;
            for (&c, &v) in cols.iter().zip(vals) {
                self.acc[c * n + k] += v;
            }
            self.acc_rhs[k] = b;
            self.active[k] = id;
            if id < m_eq {
                k_eq += 1;
            } else {
                self.in_active[id - m_eq] = true;
            }
            k += 1;
        }
        self.k = k;
        self.k_eq = k_eq;
        // L Lᵀ u = A_W x₀ − b_W, x = x₀ − P⁻¹ A_Wᵀ u; then one step of iterative refinement on
        // the rows' own residuals (the corrected semi-normal equations), which brings the
        // accuracy to that of an orthogonal factorisation: u ← u + δ with
        // L Lᵀ δ = A_W x − b_W, x ← x − P⁻¹ A_Wᵀ δ.
        self.x.copy_from_slice(&self.x0);
        self.u[..k].iter_mut().for_each(|v| *v = 0.0);
        for _ in 0..2 {
            self.residual_of_accepted(k);
            self.solve_chol(k);
            for (u, &du) in self.u[..k].iter_mut().zip(&self.rv[..k]) {
                *u += du;
            }
            for c in 0..n {
                let col = &self.acc[c * n..c * n + k];
                let dot: f64 = col.iter().zip(&self.rv[..k]).map(|(a, b)| a * b).sum();
                self.x[c] -= self.inv_p[c] * dot;
            }
        }
        // KKT check: dual feasibility, then primal feasibility and complementarity.
        let u_scale = self.u[..k].iter().fold(1.0_f64, |m, u| m.max(u.abs()));
        if !(u_scale.is_finite() && self.x.iter().all(|x| x.is_finite())) {
            return false;
        }
        let u_floor = -settings.multiplier_tol * u_scale;
        if self.u[k_eq..k].iter().any(|&u| u < u_floor) {
            return false;
        }
        let tol = settings.feasibility_tol;
        for i in 0..m_eq {
            let b = problem.eq.rhs[i];
            if (problem.eq.dot(i, &self.x) - b).abs() > threshold(tol, b) {
                return false;
            }
        }
        if !self.inequalities_hold(problem) {
            return false;
        }
        for u in &mut self.u[k_eq..k] {
            *u = u.max(0.0);
        }
        true
    }

    /// `rv[..k] = A_W x − b_W` for the accepted rows of [`Self::schur_solve`].
    fn residual_of_accepted(&mut self, k: usize) {
        let n = self.n;
        let e = &mut self.rv[..k];
        for (ei, &b) in e.iter_mut().zip(&self.acc_rhs[..k]) {
            *ei = -b;
        }
        for (c, &xc) in self.x.iter().enumerate() {
            for (ei, &a) in e.iter_mut().zip(&self.acc[c * n..c * n + k]) {
                *ei += a * xc;
            }
        }
    }

    /// `rv[..k] ← (L Lᵀ)⁻¹ rv[..k]` with the column-major Cholesky factor of `schur_solve`.
    fn solve_chol(&mut self, k: usize) {
        let n = self.n;
        let v = &mut self.rv[..k];
        for i in 0..k {
            let vi = v[i] * self.chol_inv_diag[i];
            v[i] = vi;
            for (vr, &l) in v[i + 1..]
                .iter_mut()
                .zip(&self.chol[i * n + i + 1..i * n + k])
            {
                *vr -= vi * l;
            }
        }
        for i in (0..k).rev() {
            let dot: f64 = self.chol[i * n + i + 1..i * n + k]
                .iter()
                .zip(&v[i + 1..])
                .map(|(l, w)| l * w)
                .sum();
            v[i] = (v[i] - dot) * self.chol_inv_diag[i];
        }
    }

    /// Every inequality holds within the tolerance at `x`, the active ones (`in_active`) with
    /// equality.
    fn inequalities_hold(&self, problem: &QpProblem) -> bool {
        let mut ok = true;
        self.for_each_inequality(problem, |i, s| {
            let thr = self.in_threshold[i];
            ok &= (s <= thr) & (!self.in_active[i] | (s >= -thr));
        });
        ok
    }

    /// Calls `f(i, a_i x − b_i)` for every inequality, on the padded rows when there are.
    fn for_each_inequality(&self, problem: &QpProblem, mut f: impl FnMut(usize, f64)) {
        let rows = &problem.ineq;
        let x = &self.x[..];
        let w = self.pad_width;
        if w > 0 {
            let rows_iter = self
                .pad_col
                .chunks_exact(w)
                .zip(self.pad_val.chunks_exact(w));
            for (i, ((cols, vals), &b)) in rows_iter.zip(&rows.rhs).enumerate() {
                f(i, sparse_dot(cols, vals, x) - b);
            }
        } else {
            let (cols, vals) = (&rows.col[..], &rows.val[..]);
            let mut start = 0;
            for (i, (&end, &b)) in rows.row_start[1..].iter().zip(&rows.rhs).enumerate() {
                f(i, sparse_dot(&cols[start..end], &vals[start..end], x) - b);
                start = end;
            }
        }
    }

    /// Resets `J` to `diag(1/√p)` with no active constraint.
    fn reset_factorisation(&mut self, m_in: usize) {
        let n = self.n;
        self.jm.iter_mut().for_each(|v| *v = 0.0);
        for (i, &ip) in self.inv_p.iter().enumerate() {
            self.jm[i * n + i] = ip.sqrt();
        }
        self.k = 0;
        self.k_eq = 0;
        reset(&mut self.in_active, m_in, false);
        self.skipped_eq.clear();
    }

    /// `d = Jᵀ a` from the sparse row, `d = Σ_c a_c J[c, ·]` (for each non-zero of the row, one
    /// pass over the columns of `J`); returns `‖d‖² = aᵀ P⁻¹ a`.
    fn compute_d(&mut self, cols: &[usize], vals: &[f64]) -> f64 {
        let n = self.n;
        self.d.iter_mut().for_each(|v| *v = 0.0);
        for (&c, &v) in cols.iter().zip(vals) {
            for (dj, col) in self.d.iter_mut().zip(self.jm.chunks_exact(n)) {
                *dj += v * col[c];
            }
        }
        self.d.iter().map(|v| v * v).sum()
    }

    /// Rotates the columns of `J₂` (Givens, pivot column `k`) until `d₂ = (h, 0, …, 0)` with
    /// `h = ‖d₂‖ ≥ 0`; returns `h` (0 when every column is active). Zero entries are skipped,
    /// which keeps the rotations few while `J` is still sparse.
    fn concentrate_d(&mut self) -> f64 {
        let (n, k) = (self.n, self.k);
        if k >= n {
            return 0.0;
        }
        // Rotations (k, j) in increasing j, up to four applied in one pass over the rows of J
        // (the same arithmetic as one at a time, in the same order).
        let mut group = [(0usize, 0.0f64, 0.0f64); 4];
        let mut len = 0;
        for j in k + 1..n {
            let dj = self.d[j];
            if dj == 0.0 {
                continue;
            }
            let dk = self.d[k];
            let h = pythag(dk, dj);
            group[len] = (j, dk / h, dj / h);
            len += 1;
            self.d[k] = h;
            self.d[j] = 0.0;
            if len == 4 {
                rotate_fan(&mut self.jm, n, k, &group);
                len = 0;
            }
        }
        rotate_fan(&mut self.jm, n, k, &group[..len]);
        if self.d[k] < 0.0 {
            self.d[k] = -self.d[k];
            self.jm[k * n..k * n + n].iter_mut().for_each(|v| *v = -*v);
        }
        self.d[k]
    }

    /// Appends constraint `id` with multiplier `mult`; `d` must have been concentrated.
    fn push_active(&mut self, id: usize, mult: f64) {
        let (n, k) = (self.n, self.k);
        self.rm[k * n..k * n + k + 1].copy_from_slice(&self.d[..k + 1]);
        self.r_inv_diag[k] = 1.0 / self.d[k];
        self.active[k] = id;
        self.u[k] = mult;
        if id >= self.m_eq {
            self.in_active[id - self.m_eq] = true;
        }
        self.k += 1;
    }

    /// Enters constraint `id` into the factorisation without moving `x` (equalities and seeded
    /// guesses); returns `false`, changing nothing but `J₂`'s basis, when it is dependent.
    fn add_forced(&mut self, problem: &QpProblem, id: usize, dependence_tol: f64) -> bool {
        let (cols, vals, _) = self.row(problem, id);
        let norm2 = self.compute_d(cols, vals);
        let h = self.concentrate_d();
        if h <= dependence_tol * norm2.sqrt() {
            return false;
        }
        self.push_active(id, 0.0);
        true
    }

    /// Drops the active constraint at position `pos` (never an equality): removes column `pos`
    /// of `R` and restores its triangular form by Givens rotations of rows `(j, j + 1)`,
    /// applied to columns `(j, j + 1)` of `J` and to `d`, which stays `Jᵀ a`.
    fn drop_active(&mut self, pos: usize) {
        let (n, k) = (self.n, self.k);
        debug_assert!(pos >= self.k_eq && pos < k);
        for j in pos..k - 1 {
            self.rm.copy_within((j + 1) * n..(j + 1) * n + j + 2, j * n);
        }
        for j in pos..k - 1 {
            let a = self.rm[j * n + j];
            let b = self.rm[j * n + j + 1];
            if b == 0.0 {
                continue;
            }
            let h = pythag(a, b);
            let (c, s) = (a / h, b / h);
            self.rm[j * n + j] = h;
            self.rm[j * n + j + 1] = 0.0;
            for col in j + 1..k - 1 {
                let base = col * n;
                let (va, vb) = (self.rm[base + j], self.rm[base + j + 1]);
                self.rm[base + j] = c * va + s * vb;
                self.rm[base + j + 1] = c * vb - s * va;
            }
            rotate_columns(&mut self.jm, n, j, j + 1, c, s);
            let (da, db) = (self.d[j], self.d[j + 1]);
            self.d[j] = c * da + s * db;
            self.d[j + 1] = c * db - s * da;
        }
        for j in pos..k - 1 {
            self.r_inv_diag[j] = 1.0 / self.rm[j * n + j];
        }
        let id = self.active[pos];
        if id >= self.m_eq {
            self.in_active[id - self.m_eq] = false;
        }
        self.active.copy_within(pos + 1..k, pos);
        self.u.copy_within(pos + 1..k, pos);
        self.k -= 1;
    }

    /// The S-pair of the current active set in closed form:
    /// `w = R⁻ᵀ (Nᵀx₀ − b)`, `x = x₀ − J₁ w`, `u = R⁻¹ w`. Returns `false` on a non-finite value.
    fn subproblem_solution(&mut self, problem: &QpProblem) -> bool {
        let (n, k) = (self.n, self.k);
        for pos in 0..k {
            let (c, v, b) = self.row(problem, self.active[pos]);
            self.w[pos] = sparse_dot(c, v, &self.x0) - b;
        }
        solve_forward(&self.rm, &self.r_inv_diag, n, k, &mut self.w);
        self.x.copy_from_slice(&self.x0);
        for (col, &wj) in self.jm.chunks_exact(n).zip(&self.w[..k]) {
            for (xi, &jij) in self.x.iter_mut().zip(col) {
                *xi -= wj * jij;
            }
        }
        self.u[..k].copy_from_slice(&self.w[..k]);
        solve_back(&self.rm, &self.r_inv_diag, n, k, &mut self.u);
        self.x.iter().all(|v| v.is_finite()) && self.u[..k].iter().all(|v| v.is_finite())
    }

    /// Step 1: a violated inequality ("multiple pricing"): the most violated, by normalised
    /// violation, among the few most violated rows of the last full scan if one of them still
    /// is, else the most violated of a new full scan (which also refills that list). `None`
    /// only after a full scan found no row violated.
    fn select_violated(&mut self, problem: &QpProblem) -> Option<usize> {
        let mut best = 0.0;
        let mut arg = usize::MAX;
        for &i in &self.candidates {
            if self.in_active[i] {
                continue;
            }
            let (cols, vals) = problem.ineq.row(i);
            let s = sparse_dot(cols, vals, &self.x) - problem.ineq.rhs[i];
            if s > self.in_threshold[i] && s * self.inv_norm[i] > best {
                best = s * self.inv_norm[i];
                arg = i;
            }
        }
        if arg != usize::MAX {
            return Some(arg);
        }
        // A full scan, keeping the CANDIDATES most violated rows, best first.
        let mut top = [(0.0_f64, usize::MAX); CANDIDATES];
        self.for_each_inequality(problem, |i, s| {
            let candidate = !self.in_active[i] & (s > self.in_threshold[i]);
            let score = if candidate { s * self.inv_norm[i] } else { 0.0 };
            if score > top[CANDIDATES - 1].0 {
                let mut j = CANDIDATES - 1;
                while j > 0 && top[j - 1].0 < score {
                    top[j] = top[j - 1];
                    j -= 1;
                }
                top[j] = (score, i);
            }
        });
        self.candidates.clear();
        self.candidates
            .extend(top.iter().filter(|t| t.1 != usize::MAX).map(|t| t.1));
        self.candidates.first().copied()
    }

    /// Per-solve data of step 1: row norms, thresholds and the padded rows (one pass over the
    /// CSR arrays; element loops rather than `copy_from_slice`, whose `memcpy` call would cost
    /// more than these short rows).
    fn prepare_scan(&mut self, problem: &QpProblem, tol: f64) {
        let rows = &problem.ineq;
        let m_in = rows.len();
        let starts = &rows.row_start[..];
        let width = if m_in == 0 {
            0
        } else {
            starts.windows(2).map(|w| w[1] - w[0]).max().unwrap_or(0)
        };
        self.pad_width = if width <= MAX_PAD_WIDTH { width } else { 0 };
        let w = self.pad_width;
        self.pad_col.resize(m_in * w, 0);
        self.pad_val.resize(m_in * w, 0.0);
        for i in 0..m_in {
            let (cols, vals) = (
                &rows.col[starts[i]..starts[i + 1]],
                &rows.val[starts[i]..starts[i + 1]],
            );
            let norm = vals.iter().map(|v| v * v).sum::<f64>().sqrt();
            self.inv_norm[i] = if norm > 0.0 { 1.0 / norm } else { 1.0 };
            self.in_threshold[i] = threshold(tol, rows.rhs[i]);
            if w > 0 {
                let pc = &mut self.pad_col[i * w..i * w + w];
                let pv = &mut self.pad_val[i * w..i * w + w];
                for (k, (c, v)) in pc.iter_mut().zip(pv.iter_mut()).enumerate() {
                    if k < cols.len() {
                        (*c, *v) = (cols[k], vals[k]);
                    } else {
                        (*c, *v) = (0, 0.0);
                    }
                }
            }
        }
    }

    /// The dual method from the equalities (and a seeded guess) to the optimum.
    fn goldfarb_idnani(
        &mut self,
        problem: &QpProblem,
        settings: &ActiveSetSettings,
        guess: &[usize],
        iterations: &mut usize,
    ) -> QpStatus {
        let m_eq = self.m_eq;
        let m_in = problem.ineq.len();
        let tol = settings.feasibility_tol;
        let dep = settings.dependence_tol;
        let max_it = settings.max_iterations;

        // Step 0: unconstrained minimum J = L⁻ᵀ, x = x₀; then the equalities, never dropped.
        self.reset_factorisation(m_in);
        for i in 0..m_eq {
            if !self.add_forced(problem, i, dep) {
                self.skipped_eq.push(i);
            }
        }
        self.k_eq = self.k;
        // A seeded warm start: the guessed rows enter like equalities.
        for &g in guess {
            if g < m_in && !self.in_active[g] && self.k < self.n {
                self.add_forced(problem, m_eq + g, dep);
            }
        }
        if !self.subproblem_solution(problem) {
            return QpStatus::NumericalError;
        }
        // A dependent equality is constant on the active equalities' affine set.
        for &i in &self.skipped_eq {
            let b = problem.eq.rhs[i];
            if (problem.eq.dot(i, &self.x) - b).abs() > threshold(tol, b) {
                return QpStatus::Infeasible;
            }
        }
        // Make the seeded point an S-pair: drop guessed rows with negative multipliers.
        loop {
            let (k_eq, k) = (self.k_eq, self.k);
            let u_scale = self.u[..k].iter().fold(1.0_f64, |m, u| m.max(u.abs()));
            let u_floor = -settings.multiplier_tol * u_scale;
            let mut worst = None;
            let mut worst_u = u_floor;
            for pos in k_eq..k {
                if self.u[pos] < worst_u {
                    worst_u = self.u[pos];
                    worst = Some(pos);
                }
            }
            let Some(pos) = worst else { break };
            if *iterations >= max_it {
                return QpStatus::MaxIterations;
            }
            self.drop_active(pos);
            *iterations += 1;
            if !self.subproblem_solution(problem) {
                return QpStatus::NumericalError;
            }
        }
        for u in &mut self.u[self.k_eq..self.k] {
            *u = u.max(0.0);
        }

        // Step 1: choose a violated constraint; none left means x is optimal.
        self.candidates.clear();
        while let Some(p) = self.select_violated(problem) {
            let (cols, vals, b) = self.row(problem, m_eq + p);
            let mut u_plus = 0.0;
            let mut norm2 = self.compute_d(cols, vals);
            loop {
                if *iterations >= max_it {
                    return QpStatus::MaxIterations;
                }
                // Step 2(a): d = Jᵀ n⁺ (kept up to date through drops), z = J₂ d₂ = h J_k
                // after concentrating d₂, and r = R⁻¹ d₁.
                let h = self.concentrate_d();
                let (n, k) = (self.n, self.k);
                self.rv[..k].copy_from_slice(&self.d[..k]);
                solve_back(&self.rm, &self.r_inv_diag, n, k, &mut self.rv);
                // Step 2(b): partial step t₁ (the first active inequality whose multiplier
                // reaches zero) and full step t₂ (the step that makes constraint p tight).
                let mut t1 = f64::INFINITY;
                let mut drop_pos = None;
                for pos in self.k_eq..k {
                    let r = self.rv[pos];
                    if r > 0.0 {
                        let t = self.u[pos] / r;
                        if t < t1 {
                            t1 = t;
                            drop_pos = Some(pos);
                        }
                    }
                }
                if !(h.is_finite() && norm2.is_finite()) {
                    return QpStatus::NumericalError;
                }
                let dependent = h <= dep * norm2.sqrt();
                if dependent {
                    // Step 2(c), z = 0: no primal step. Without a multiplier to drop, no dual
                    // step reaches the violated constraint: the problem is infeasible.
                    let Some(l) = drop_pos else {
                        return QpStatus::Infeasible;
                    };
                    // Otherwise a dual step of length t₁ and drop the blocking constraint.
                    self.step_multipliers(t1, l);
                    u_plus += t1;
                    self.drop_active(l);
                    *iterations += 1;
                    continue;
                }
                let s = sparse_dot(cols, vals, &self.x) - b;
                let t2 = (s / h) / h;
                let t = t1.min(t2);
                if !t.is_finite() {
                    return QpStatus::NumericalError;
                }
                // Step 2(c): primal and dual step, x ← x − t z, u ← u − t r, u⁺ ← u⁺ + t.
                let th = t * h;
                for (xi, &jik) in self.x.iter_mut().zip(&self.jm[k * n..k * n + n]) {
                    *xi -= th * jik;
                }
                u_plus += t;
                if t2 <= t1 {
                    // Full step: constraint p becomes active.
                    self.step_multipliers(t, usize::MAX);
                    self.push_active(m_eq + p, u_plus);
                    *iterations += 1;
                    break;
                }
                // Partial step: drop the blocking constraint and go back to step 2(a) with
                // the same p.
                let l = drop_pos.expect("t1 < t2 is finite");
                self.step_multipliers(t, l);
                self.drop_active(l);
                *iterations += 1;
                // d = Jᵀ a_p has been rotated along; refresh its norm against drift.
                norm2 = self.d.iter().map(|v| v * v).sum();
            }
        }
        // Optimal. The final point in closed form, by the Schur-complement solve of a warm start
        // (so that a warm start from this active set reproduces it bit for bit), or from J and
        // R should that one fail its check.
        let mut rows = std::mem::take(&mut self.final_rows);
        rows.clear();
        rows.extend(self.active[self.k_eq..self.k].iter().map(|&id| id - m_eq));
        let polished = self.schur_solve(problem, settings, &rows);
        if !polished {
            self.in_active.iter_mut().for_each(|a| *a = false);
            self.k = 0;
            for i in 0..m_eq {
                if !self.skipped_eq.contains(&i) {
                    self.active[self.k] = i;
                    self.k += 1;
                }
            }
            self.k_eq = self.k;
            for &r in &rows {
                self.active[self.k] = m_eq + r;
                self.in_active[r] = true;
                self.k += 1;
            }
        }
        self.final_rows = rows;
        if !polished {
            if !self.subproblem_solution(problem) {
                return QpStatus::NumericalError;
            }
            for u in &mut self.u[self.k_eq..self.k] {
                *u = u.max(0.0);
            }
        }
        QpStatus::Optimal
    }

    /// `u ← u − t r` over the active set, the blocking position `l` set to exactly zero and
    /// roundoff-negative inequality multipliers clamped to zero.
    fn step_multipliers(&mut self, t: f64, l: usize) {
        let (k_eq, k) = (self.k_eq, self.k);
        for (u, &r) in self.u[..k].iter_mut().zip(&self.rv[..k]) {
            *u -= t * r;
        }
        for u in &mut self.u[k_eq..k] {
            *u = u.max(0.0);
        }
        if l < k {
            self.u[l] = 0.0;
        }
    }

    /// Writes the S-pair (or zeros after a numerical error) into `out`, reusing its vectors.
    fn write_output(
        &self,
        problem: &QpProblem,
        status: QpStatus,
        iterations: usize,
        out: &mut QpSolution,
    ) {
        let n = problem.p_diag.len();
        let m_eq = problem.eq.len();
        let m_in = problem.ineq.len();
        reset(&mut out.x, n, 0.0);
        reset(&mut out.y_eq, m_eq, 0.0);
        reset(&mut out.y_in, m_in, 0.0);
        out.active_set.clear();
        // Room for every inequality at once: a caller solving the same problem every cycle
        // allocates only when the problem grows, not when its active set does.
        out.active_set.reserve(m_in);
        out.iterations = iterations;
        let mut status = status;
        if status != QpStatus::NumericalError {
            out.x.copy_from_slice(&self.x[..n]);
            for pos in 0..self.k {
                let id = self.active[pos];
                if id < m_eq {
                    out.y_eq[id] = self.u[pos];
                } else {
                    out.y_in[id - m_eq] = self.u[pos].max(0.0);
                    out.active_set.push(id - m_eq);
                }
            }
            let finite = out.x.iter().all(|v| v.is_finite())
                && out.y_eq.iter().all(|v| v.is_finite())
                && out.y_in.iter().all(|v| v.is_finite());
            if !finite {
                status = QpStatus::NumericalError;
                out.x.iter_mut().for_each(|v| *v = 0.0);
                out.y_eq.iter_mut().for_each(|v| *v = 0.0);
                out.y_in.iter_mut().for_each(|v| *v = 0.0);
                out.active_set.clear();
            }
        }
        out.status = Some(status);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{DMatrix, DVector};

    /// xorshift64*: deterministic, dependency-free.
    struct Rng(u64);

    impl Rng {
        fn new(seed: u64) -> Self {
            Self(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
        }
        fn next_u64(&mut self) -> u64 {
            self.0 ^= self.0 >> 12;
            self.0 ^= self.0 << 25;
            self.0 ^= self.0 >> 27;
            self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
        }
        /// Uniform in `[0, 1)`.
        fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
        fn below(&mut self, n: usize) -> usize {
            (self.next_u64() % n as u64) as usize
        }
        fn chance(&mut self, p: f64) -> bool {
            self.unit() < p
        }
        /// Each column of `cols` with probability `density`, with a value in `[−1, 1)`.
        fn sparse_entries(
            &mut self,
            cols: std::ops::Range<usize>,
            density: f64,
        ) -> Vec<(usize, f64)> {
            let mut row = Vec::new();
            for c in cols {
                if self.chance(density) {
                    row.push((c, self.range(-1.0, 1.0)));
                }
            }
            row
        }
    }

    type Row<'a> = (&'a [(usize, f64)], f64);

    fn rows(list: &[Row]) -> SparseRows {
        let mut r = SparseRows::new();
        for (entries, rhs) in list {
            r.push(entries.iter().copied(), *rhs);
        }
        r
    }

    fn qp(p: &[f64], q: &[f64], eq: &[Row], ineq: &[Row]) -> QpProblem {
        QpProblem {
            p_diag: p.to_vec(),
            q: q.to_vec(),
            eq: rows(eq),
            ineq: rows(ineq),
        }
    }

    fn solve_with(
        solver: &mut ActiveSetSolver,
        prob: &QpProblem,
        warm: Option<&[usize]>,
    ) -> QpSolution {
        let mut out = QpSolution::default();
        solver.solve(prob, warm, &mut out);
        out
    }

    fn solve(prob: &QpProblem, warm: Option<&[usize]>) -> QpSolution {
        solve_with(&mut ActiveSetSolver::default(), prob, warm)
    }

    fn assert_close(a: &[f64], b: &[f64], tol: f64, what: &str) {
        assert_eq!(a.len(), b.len(), "{what}: lengths");
        for (i, (x, y)) in a.iter().zip(b).enumerate() {
            assert!(
                (x - y).abs() <= tol,
                "{what}[{i}]: {x} vs {y} (tol {tol})\n{a:?}\n{b:?}"
            );
        }
    }

    /// Worst KKT residuals: stationarity, equality residual, inequality violation,
    /// complementarity (largest |slack| of a row with a positive multiplier), most negative
    /// inequality multiplier.
    struct Kkt {
        stationarity: f64,
        eq: f64,
        ineq: f64,
        complementarity: f64,
        min_y: f64,
    }

    fn kkt(prob: &QpProblem, sol: &QpSolution) -> Kkt {
        let n = prob.n();
        let mut g: Vec<f64> = (0..n)
            .map(|k| prob.p_diag[k] * sol.x[k] + prob.q[k])
            .collect();
        for (rows, y) in [(&prob.eq, &sol.y_eq), (&prob.ineq, &sol.y_in)] {
            for (i, &yi) in y.iter().enumerate() {
                let (c, v) = rows.row(i);
                for (&c, &v) in c.iter().zip(v) {
                    g[c] += yi * v;
                }
            }
        }
        let eq = (0..prob.eq.len())
            .map(|i| (prob.eq.dot(i, &sol.x) - prob.eq.rhs[i]).abs())
            .fold(0.0, f64::max);
        let slack: Vec<f64> = (0..prob.ineq.len())
            .map(|i| prob.ineq.dot(i, &sol.x) - prob.ineq.rhs[i])
            .collect();
        Kkt {
            stationarity: g.iter().fold(0.0, |m, v| m.max(v.abs())),
            eq,
            ineq: slack.iter().fold(0.0, |m, &v| m.max(v)),
            complementarity: slack
                .iter()
                .zip(&sol.y_in)
                .filter(|(_, &y)| y > 0.0)
                .fold(0.0, |m, (s, _)| m.max(s.abs())),
            min_y: sol.y_in.iter().fold(0.0, |m, &v| m.min(v)),
        }
    }

    fn assert_kkt(prob: &QpProblem, sol: &QpSolution, tol_stat: f64, tol_prim: f64) {
        assert_eq!(sol.status, Some(QpStatus::Optimal));
        let r = kkt(prob, sol);
        assert!(
            r.stationarity <= tol_stat,
            "stationarity {}",
            r.stationarity
        );
        assert!(r.eq <= tol_prim, "equality residual {}", r.eq);
        assert!(r.ineq <= tol_prim, "inequality violation {}", r.ineq);
        assert!(
            r.complementarity <= tol_prim,
            "complementarity {}: y {:?} slack {:?} x {:?}",
            r.complementarity,
            sol.y_in,
            (0..prob.ineq.len())
                .map(|i| prob.ineq.dot(i, &sol.x) - prob.ineq.rhs[i])
                .collect::<Vec<_>>(),
            sol.x
        );
        assert!(r.min_y >= 0.0, "negative multiplier {}", r.min_y);
        // Multipliers only on the reported active rows, which are tight.
        for i in 0..prob.ineq.len() {
            if !sol.active_set.contains(&i) {
                assert_eq!(sol.y_in[i], 0.0, "multiplier on inactive row {i}");
            }
        }
        for &i in &sol.active_set {
            let s = prob.ineq.dot(i, &sol.x) - prob.ineq.rhs[i];
            assert!(s.abs() <= tol_prim, "active row {i} has slack {s}");
        }
    }

    /// Brute force: every subset of inequalities as the active set, KKT system by nalgebra's
    /// LU; the primal- and dual-feasible one is the optimum (unique x, strictly convex cost).
    fn brute_force(prob: &QpProblem) -> Option<Vec<f64>> {
        let n = prob.n();
        let m_eq = prob.eq.len();
        let m_in = prob.ineq.len();
        for mask in 0u32..(1 << m_in) {
            let set: Vec<usize> = (0..m_in).filter(|i| mask & (1 << i) != 0).collect();
            let m = m_eq + set.len();
            if m > n {
                continue;
            }
            let mut kkt = DMatrix::<f64>::zeros(n + m, n + m);
            let mut rhs = DVector::<f64>::zeros(n + m);
            for k in 0..n {
                kkt[(k, k)] = prob.p_diag[k];
                rhs[k] = -prob.q[k];
            }
            let mut put = |r: usize, cols: &[usize], vals: &[f64], b: f64| {
                for (&c, &v) in cols.iter().zip(vals) {
                    kkt[(n + r, c)] = v;
                    kkt[(c, n + r)] = v;
                }
                rhs[n + r] = b;
            };
            for i in 0..m_eq {
                let (c, v) = prob.eq.row(i);
                put(i, c, v, prob.eq.rhs[i]);
            }
            for (j, &i) in set.iter().enumerate() {
                let (c, v) = prob.ineq.row(i);
                put(m_eq + j, c, v, prob.ineq.rhs[i]);
            }
            let lu = kkt.clone().lu();
            let Some(mut sol) = lu.solve(&rhs) else {
                continue;
            };
            // Two steps of iterative refinement: near-degenerate vertices have multipliers of
            // 1e4 and more, and the plain LU answer is then off by 1e-8.
            for _ in 0..2 {
                let residual = &rhs - &kkt * &sol;
                match lu.solve(&residual) {
                    Some(delta) => sol += delta,
                    None => break,
                }
            }
            if !sol.iter().all(|v| v.is_finite()) {
                continue;
            }
            let x: Vec<f64> = sol.iter().take(n).copied().collect();
            let dual_ok = (0..set.len()).all(|j| sol[n + m_eq + j] >= -1e-9);
            let eq_ok = (0..m_eq).all(|i| (prob.eq.dot(i, &x) - prob.eq.rhs[i]).abs() <= 1e-9);
            let in_ok = (0..m_in).all(|i| prob.ineq.dot(i, &x) - prob.ineq.rhs[i] <= 1e-9);
            if dual_ok && eq_ok && in_ok {
                return Some(x);
            }
        }
        None
    }

    fn random_small(rng: &mut Rng) -> QpProblem {
        let n = 1 + rng.below(5);
        let m_eq = rng.below(n.min(2) + 1);
        let m_in = rng.below(8);
        let feasible_by_construction = rng.chance(0.6);
        let x_f: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        let random_row = |rng: &mut Rng| -> Vec<(usize, f64)> {
            loop {
                let row = rng.sparse_entries(0..n, 0.75);
                if !row.is_empty() {
                    return row;
                }
            }
        };
        let mut prob = QpProblem {
            p_diag: (0..n)
                .map(|_| {
                    if rng.chance(0.2) {
                        1e-3
                    } else {
                        rng.range(0.1, 2.0)
                    }
                })
                .collect(),
            q: (0..n).map(|_| rng.range(-2.0, 2.0)).collect(),
            eq: SparseRows::new(),
            ineq: SparseRows::new(),
        };
        // Independent equality rows (the brute force needs a regular KKT matrix; redundant
        // equalities have their own test).
        loop {
            prob.eq.clear();
            let mut dense = DMatrix::<f64>::zeros(m_eq, n);
            for r in 0..m_eq {
                let row = random_row(rng);
                row.iter().for_each(|&(c, v)| dense[(r, c)] = v);
                let b: f64 = row.iter().map(|&(c, v)| v * x_f[c]).sum();
                prob.eq.push(row, b);
            }
            if m_eq == 0 || dense.singular_values().min() > 1e-2 {
                break;
            }
        }
        for _ in 0..m_in {
            let row = random_row(rng);
            let b = if feasible_by_construction {
                let slack = if rng.chance(0.3) {
                    0.0
                } else {
                    rng.range(0.0, 0.5)
                };
                row.iter().map(|&(c, v)| v * x_f[c]).sum::<f64>() + slack
            } else {
                rng.range(-1.0, 0.5)
            };
            prob.ineq.push(row, b);
        }
        prob
    }

    /// Chebyshev-QP-like: CoM (3), `contacts` × 6 wrench variables, a radius `r` (last) with
    /// `p = 1e-3`, `q = −1` (so the unconstrained `r` is 1000); dense-ish equality rows; rows
    /// `G x + ‖G‖ r ≤ h` that touch one contact plus `r`, tight at a random point for 20% of
    /// them, and `−r ≤ 0` (`m_in − 1` contact rows plus that one). The other variables are
    /// pulled towards targets far outside, so that ~15–25 rows end up active.
    fn chebyshev_like(rng: &mut Rng, contacts: usize, m_eq: usize, m_in: usize) -> QpProblem {
        let n = 3 + 6 * contacts + 1;
        let radius = n - 1;
        let mut x_f: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
        x_f[radius] = 0.1;
        let p_diag: Vec<f64> = (0..n)
            .map(|k| {
                if k == radius || rng.chance(0.3) {
                    1e-3
                } else {
                    rng.range(0.01, 1.0)
                }
            })
            .collect();
        let q = (0..n)
            .map(|k| {
                let target = if rng.chance(0.5) { 1.0 } else { -1.0 } * rng.range(1.0, 5.0);
                if k == radius {
                    -1.0
                } else {
                    -p_diag[k] * (x_f[k] + target)
                }
            })
            .collect();
        let mut prob = QpProblem {
            p_diag,
            q,
            eq: SparseRows::new(),
            ineq: SparseRows::new(),
        };
        for _ in 0..m_eq {
            let mut row: Vec<(usize, f64)> = (0..3).map(|c| (c, rng.range(-1.0, 1.0))).collect();
            for c in 3..radius {
                if rng.chance(0.66) {
                    row.push((c, rng.range(-1.0, 1.0)));
                }
            }
            let b = row.iter().map(|&(c, v)| v * x_f[c]).sum();
            prob.eq.push(row, b);
        }
        for i in 0..m_in - 1 {
            let contact = i * contacts / (m_in - 1);
            let first = 3 + 6 * contact;
            let mut row = rng.sparse_entries(first..first + 6, 0.8);
            let norm = row.iter().map(|(_, v)| v * v).sum::<f64>().sqrt();
            row.push((radius, norm.max(0.1)));
            let slack = if rng.chance(0.2) {
                0.0
            } else {
                rng.range(0.0, 1.0)
            };
            let b = row.iter().map(|&(c, v)| v * x_f[c]).sum::<f64>() + slack;
            prob.ineq.push(row, b);
        }
        prob.ineq.push([(radius, -1.0)], 0.0);
        prob
    }

    #[test]
    fn settings_validate() {
        assert!(ActiveSetSettings::default().validate().is_ok());
        let bad = [
            ActiveSetSettings {
                max_iterations: 0,
                ..Default::default()
            },
            ActiveSetSettings {
                feasibility_tol: 0.0,
                ..Default::default()
            },
            ActiveSetSettings {
                feasibility_tol: f64::NAN,
                ..Default::default()
            },
            ActiveSetSettings {
                dependence_tol: 1.0,
                ..Default::default()
            },
            ActiveSetSettings {
                multiplier_tol: -1e-3,
                ..Default::default()
            },
        ];
        let prob = qp(&[1.0], &[-1.0], &[], &[]);
        for s in bad {
            assert!(s.validate().is_err(), "{s:?}");
            let mut solver = ActiveSetSolver::new(s);
            let out = solve_with(&mut solver, &prob, None);
            assert_eq!(out.status, Some(QpStatus::NumericalError));
        }
        assert_eq!(ActiveSetSolver::default().name(), "active-set");
    }

    #[test]
    fn unconstrained_minimum() {
        let prob = qp(&[2.0, 0.5], &[-2.0, 1.0], &[], &[]);
        let out = solve(&prob, None);
        assert_eq!(out.status, Some(QpStatus::Optimal));
        assert_close(&out.x, &[1.0, -2.0], 1e-15, "x");
        assert_eq!(out.iterations, 0);
    }

    #[test]
    fn only_equalities() {
        // min ½x₁² + 3/2 x₂²  s.t. x₁ + x₂ = 1  →  x = (3/4, 1/4), y = −3/4.
        let prob = qp(
            &[1.0, 3.0],
            &[0.0, 0.0],
            &[(&[(0, 1.0), (1, 1.0)], 1.0)],
            &[],
        );
        let out = solve(&prob, None);
        assert_eq!(out.status, Some(QpStatus::Optimal));
        assert_close(&out.x, &[0.75, 0.25], 1e-15, "x");
        assert_close(&out.y_eq, &[-0.75], 1e-15, "y_eq");
        // Two equalities in 3-D: min ½‖x‖² s.t. x₁ + x₂ + x₃ = 3, x₁ − x₃ = 1.
        let prob = qp(
            &[1.0; 3],
            &[0.0; 3],
            &[
                (&[(0, 1.0), (1, 1.0), (2, 1.0)], 3.0),
                (&[(0, 1.0), (2, -1.0)], 1.0),
            ],
            &[],
        );
        let out = solve(&prob, None);
        assert_close(&out.x, &[1.5, 1.0, 0.5], 1e-14, "x");
        assert_close(&out.y_eq, &[-1.0, -0.5], 1e-14, "y_eq");
    }

    #[test]
    fn only_inequalities() {
        // min ½(x − 3)²  s.t. x ≤ 1  →  x = 1, y = 2.
        let out = solve(&qp(&[1.0], &[-3.0], &[], &[(&[(0, 1.0)], 1.0)]), None);
        assert_eq!(out.status, Some(QpStatus::Optimal));
        assert_close(&out.x, &[1.0], 1e-15, "x");
        assert_close(&out.y_in, &[2.0], 1e-15, "y");
        assert_eq!(out.active_set, vec![0]);
        // min ½‖x − (2, 2)‖²  s.t. x₁ ≤ 1, x₂ ≤ 1.5, x₁ + x₂ ≤ 10 (inactive).
        let prob = qp(
            &[1.0, 1.0],
            &[-2.0, -2.0],
            &[],
            &[
                (&[(0, 1.0)], 1.0),
                (&[(1, 1.0)], 1.5),
                (&[(0, 1.0), (1, 1.0)], 10.0),
            ],
        );
        let out = solve(&prob, None);
        assert_close(&out.x, &[1.0, 1.5], 1e-15, "x");
        assert_close(&out.y_in, &[1.0, 0.5, 0.0], 1e-15, "y");
        assert_eq!(out.active_set, vec![0, 1]);
        assert_eq!(out.iterations, 2);
    }

    #[test]
    fn inactive_constraint() {
        let out = solve(&qp(&[1.0], &[-3.0], &[], &[(&[(0, 1.0)], 5.0)]), None);
        assert_eq!(out.status, Some(QpStatus::Optimal));
        assert_close(&out.x, &[3.0], 1e-15, "x");
        assert_eq!(out.y_in, vec![0.0]);
        assert!(out.active_set.is_empty());
        assert_eq!(out.iterations, 0);
    }

    #[test]
    fn mixed_equality_and_inequality() {
        // min ½‖x‖² − x₁ − x₂ − x₃  s.t. x₁ + x₂ + x₃ = 1, x₁ ≥ 0.5 (−x₁ ≤ −0.5)  →
        // with x₁ free the optimum is (1/3, 1/3, 1/3); the bound gives (0.5, 0.25, 0.25).
        let prob = qp(
            &[1.0; 3],
            &[-1.0; 3],
            &[(&[(0, 1.0), (1, 1.0), (2, 1.0)], 1.0)],
            &[(&[(0, -1.0)], -0.5)],
        );
        let out = solve(&prob, None);
        assert_close(&out.x, &[0.5, 0.25, 0.25], 1e-15, "x");
        // Stationarity: x − 1 + y_eq − y_in e₁ = 0 → y_eq = 0.75, y_in = 0.25.
        assert_close(&out.y_eq, &[0.75], 1e-15, "y_eq");
        assert_close(&out.y_in, &[0.25], 1e-15, "y_in");
    }

    #[test]
    fn degenerate_vertex_three_active_in_2d() {
        // x₁ ≤ 1, x₂ ≤ 1, x₁ + x₂ ≤ 2 all pass through (1, 1); the optimum is there for
        // several unconstrained minima, each reaching it through a different sequence.
        let ineq: [Row; 3] = [
            (&[(0, 1.0)], 1.0),
            (&[(1, 1.0)], 1.0),
            (&[(0, 1.0), (1, 1.0)], 2.0),
        ];
        for x0 in [[2.0, 2.0], [3.0, 1.5], [1.2, 5.0], [1.0 + 1e-9, 1.0 + 1e-9]] {
            let prob = qp(&[1.0, 1.0], &[-x0[0], -x0[1]], &[], &ineq);
            let out = solve(&prob, None);
            assert_close(&out.x, &[1.0, 1.0], 1e-14, "x");
            assert_kkt(&prob, &out, 1e-14, 1e-14);
            assert!(out.active_set.len() <= 2);
        }
        // A violated constraint dependent on the two active ones: x₁ ≤ 0, x₂ ≤ 0 are added
        // first, then x₁ − x₂ ≤ −1 forces a dual step that drops x₁ ≤ 0 (step 2(c), z = 0).
        let prob = qp(
            &[1.0, 1.0],
            &[-5.0, -5.0],
            &[],
            &[
                (&[(0, 1.0)], 0.0),
                (&[(1, 1.0)], 0.0),
                (&[(0, 1.0), (1, -1.0)], -1.0),
            ],
        );
        let out = solve(&prob, None);
        assert_close(&out.x, &[-1.0, 0.0], 1e-14, "x");
        assert_close(&out.y_in, &[0.0, 11.0, 6.0], 1e-13, "y");
        assert_eq!(out.active_set, vec![1, 2]);
        assert_eq!(out.iterations, 4, "add, add, drop, add");
    }

    #[test]
    fn single_point_feasible_sets() {
        // x ≤ 1 and x ≥ 1, approached from both sides.
        for q in [-3.0, 3.0, -1.0] {
            let prob = qp(
                &[1.0],
                &[q],
                &[],
                &[(&[(0, 1.0)], 1.0), (&[(0, -1.0)], -1.0)],
            );
            let out = solve(&prob, None);
            assert_close(&out.x, &[1.0], 1e-15, "x");
            assert_kkt(&prob, &out, 1e-14, 1e-14);
        }
        // Random: a_i x ≤ a_i x* (i < n) and −(Σ a_i) x ≤ −(Σ a_i) x* leave only x*.
        let mut rng = Rng::new(7);
        for _ in 0..200 {
            let n = 1 + rng.below(5);
            let x_star: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            let mut sum = vec![0.0; n];
            let mut ineq = SparseRows::new();
            for _ in 0..n {
                let a: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
                sum.iter_mut().zip(&a).for_each(|(s, v)| *s += v);
                let b = a.iter().zip(&x_star).map(|(a, x)| a * x).sum();
                ineq.push(a.into_iter().enumerate(), b);
            }
            let b = -sum.iter().zip(&x_star).map(|(a, x)| a * x).sum::<f64>();
            ineq.push(sum.iter().map(|v| -v).enumerate(), b);
            let prob = QpProblem {
                p_diag: (0..n).map(|_| rng.range(0.01, 1.0)).collect(),
                q: (0..n).map(|_| rng.range(-3.0, 3.0)).collect(),
                eq: SparseRows::new(),
                ineq,
            };
            let out = solve(&prob, None);
            assert_eq!(out.status, Some(QpStatus::Optimal));
            assert_close(&out.x, &x_star, 1e-8, "x");
        }
    }

    #[test]
    fn many_weakly_active_constraints() {
        // KKT point x* with a few strongly active rows (positive multipliers) and many rows
        // through x* with zero multiplier, in random directions, plus slack rows.
        let mut rng = Rng::new(11);
        for trial in 0..200 {
            let n = 2 + rng.below(6);
            let x_star: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
            let p: Vec<f64> = (0..n).map(|_| rng.range(0.001, 1.0)).collect();
            let mut g: Vec<f64> = (0..n).map(|k| -p[k] * x_star[k]).collect();
            let mut ineq = SparseRows::new();
            let strong = rng.below(n);
            for i in 0..strong + 2 * n + 4 {
                let a: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
                let mut b: f64 = a.iter().zip(&x_star).map(|(a, x)| a * x).sum();
                if i < strong {
                    let y = rng.range(0.1, 2.0);
                    g.iter_mut().zip(&a).for_each(|(g, a)| *g -= y * a);
                } else if i >= strong + 2 * n {
                    b += rng.range(0.1, 1.0);
                }
                ineq.push(a.into_iter().enumerate(), b);
            }
            // q = −P x* − Σ y a over the strong rows: x* is a KKT point with zero multipliers
            // on the weak rows (tight at x*), so it is the unique optimum.
            let prob = QpProblem {
                p_diag: p,
                q: g,
                eq: SparseRows::new(),
                ineq,
            };
            let out = solve(&prob, None);
            assert_eq!(out.status, Some(QpStatus::Optimal), "trial {trial}");
            assert_close(&out.x, &x_star, 1e-8, "x");
            assert_kkt(&prob, &out, 1e-9, 1e-9);
        }
    }

    #[test]
    fn redundant_equalities_are_skipped() {
        // x₁ + x₂ = 2 three times (scaled), and x₁ − x₂ = 0: x = (1, 1).
        let prob = qp(
            &[1.0, 2.0],
            &[-3.0, 1.0],
            &[
                (&[(0, 1.0), (1, 1.0)], 2.0),
                (&[(0, 2.0), (1, 2.0)], 4.0),
                (&[(0, 1.0), (1, -1.0)], 0.0),
                (&[(0, -0.5), (1, -0.5)], -1.0),
            ],
            &[(&[(0, 1.0)], 5.0)],
        );
        for warm in [None, Some(&[0usize][..])] {
            let out = solve(&prob, warm);
            assert_eq!(out.status, Some(QpStatus::Optimal));
            assert_close(&out.x, &[1.0, 1.0], 1e-14, "x");
            assert_kkt(&prob, &out, 1e-13, 1e-13);
            assert_eq!(out.y_eq[1], 0.0);
            assert_eq!(out.y_eq[3], 0.0);
        }
        // More equalities than variables, consistent.
        let prob = qp(
            &[1.0],
            &[0.0],
            &[(&[(0, 1.0)], 2.0), (&[(0, 3.0)], 6.0), (&[(0, -1.0)], -2.0)],
            &[],
        );
        assert_close(&solve(&prob, None).x, &[2.0], 1e-15, "x");
    }

    #[test]
    fn inconsistent_equalities_are_infeasible() {
        let prob = qp(
            &[1.0, 1.0],
            &[0.0, 0.0],
            &[(&[(0, 1.0), (1, 1.0)], 1.0), (&[(0, 2.0), (1, 2.0)], 3.0)],
            &[],
        );
        for warm in [None, Some(&[][..])] {
            let out = solve(&prob, warm);
            assert_eq!(out.status, Some(QpStatus::Infeasible));
            assert!(out.x.iter().all(|v| v.is_finite()));
        }
        // 0 = 1.
        let prob = qp(&[1.0], &[0.0], &[(&[], 1.0)], &[]);
        assert_eq!(solve(&prob, None).status, Some(QpStatus::Infeasible));
    }

    #[test]
    fn contradicting_bounds_are_infeasible() {
        // x ≤ −1 and x ≥ 1.
        let prob = qp(
            &[1.0],
            &[0.0],
            &[],
            &[(&[(0, 1.0)], -1.0), (&[(0, -1.0)], -1.0)],
        );
        for warm in [None, Some(&[0usize, 1][..]), Some(&[1usize][..])] {
            let out = solve(&prob, warm);
            assert_eq!(out.status, Some(QpStatus::Infeasible), "{warm:?}");
            assert!(out.x.iter().all(|v| v.is_finite()));
        }
        // An equality against a bound: x₁ + x₂ = 2, x₁ ≤ 0, x₂ ≤ 0.
        let prob = qp(
            &[1.0, 0.01],
            &[1.0, -1.0],
            &[(&[(0, 1.0), (1, 1.0)], 2.0)],
            &[(&[(0, 1.0)], 0.0), (&[(1, 1.0)], 0.0)],
        );
        assert_eq!(solve(&prob, None).status, Some(QpStatus::Infeasible));
        // A zero row 0 ≤ −1.
        let prob = qp(&[1.0], &[0.0], &[], &[(&[], -1.0)]);
        assert_eq!(solve(&prob, None).status, Some(QpStatus::Infeasible));
        // No variables at all.
        let prob = qp(&[], &[], &[], &[(&[], -1.0)]);
        assert_eq!(solve(&prob, None).status, Some(QpStatus::Infeasible));
        let prob = qp(&[], &[], &[(&[], 0.0)], &[(&[], 1.0)]);
        assert_eq!(solve(&prob, None).status, Some(QpStatus::Optimal));
    }

    #[test]
    fn matches_brute_force_on_random_small_problems() {
        let mut rng = Rng::new(2021);
        let mut solver = ActiveSetSolver::default();
        let (mut feasible, mut infeasible) = (0, 0);
        for trial in 0..3000 {
            let prob = random_small(&mut rng);
            let reference = brute_force(&prob);
            let out = solve_with(&mut solver, &prob, None);
            match reference {
                Some(x_ref) => {
                    feasible += 1;
                    assert_eq!(
                        out.status,
                        Some(QpStatus::Optimal),
                        "trial {trial}: {prob:?}"
                    );
                    assert_close(&out.x, &x_ref, 1e-8, &format!("trial {trial} x"));
                    let (f, f_ref) = (prob.objective(&out.x), prob.objective(&x_ref));
                    assert!(
                        (f - f_ref).abs() <= 1e-8 * (1.0 + f_ref.abs()),
                        "trial {trial}"
                    );
                    assert_kkt(&prob, &out, 1e-9, 1e-9);
                    // Warm: own active set, and a random guess.
                    let own = out.active_set.clone();
                    let warm = solve_with(&mut solver, &prob, Some(&own));
                    assert_close(&warm.x, &out.x, 1e-12, &format!("trial {trial} warm x"));
                    assert_eq!(warm.iterations, 0, "trial {trial}");
                    let guess: Vec<usize> = (0..rng.below(5)).map(|_| rng.below(9)).collect();
                    let warm = solve_with(&mut solver, &prob, Some(&guess));
                    assert_eq!(
                        warm.status,
                        Some(QpStatus::Optimal),
                        "trial {trial} {guess:?}"
                    );
                    assert_close(&warm.x, &x_ref, 1e-8, &format!("trial {trial} guess x"));
                }
                None => {
                    infeasible += 1;
                    assert_eq!(
                        out.status,
                        Some(QpStatus::Infeasible),
                        "trial {trial}: {prob:?}"
                    );
                    assert!(out.x.iter().all(|v| v.is_finite()));
                    let guess: Vec<usize> = (0..rng.below(5)).map(|_| rng.below(9)).collect();
                    let warm = solve_with(&mut solver, &prob, Some(&guess));
                    assert_eq!(warm.status, Some(QpStatus::Infeasible), "trial {trial}");
                }
            }
        }
        assert!(
            feasible > 1000 && infeasible > 200,
            "{feasible} / {infeasible}"
        );
    }

    #[test]
    fn constructed_infeasible_random_problems() {
        let mut rng = Rng::new(99);
        for trial in 0..300 {
            let mut prob = random_small(&mut rng);
            let n = prob.n();
            // a x ≤ −1 and −a x ≤ −1 (a x ≥ 1), plus whatever random rows there were.
            let a: Vec<(usize, f64)> = (0..n).map(|c| (c, rng.range(-1.0, 1.0))).collect();
            prob.ineq.push(a.iter().copied(), -1.0);
            prob.ineq.push(a.iter().map(|&(c, v)| (c, -v)), -1.0);
            assert!(brute_force(&prob).is_none(), "trial {trial}");
            let out = solve(&prob, None);
            assert_eq!(out.status, Some(QpStatus::Infeasible), "trial {trial}");
            assert!(out.x.iter().all(|v| v.is_finite()));
        }
    }

    #[test]
    fn kkt_on_chebyshev_like_problems() {
        let mut rng = Rng::new(5);
        let mut solver = ActiveSetSolver::default();
        let mut active_total = 0;
        for trial in 0..100 {
            let prob = chebyshev_like(&mut rng, 4, 6, 73);
            assert_eq!((prob.n(), prob.ineq.len()), (28, 73));
            let out = solve_with(&mut solver, &prob, None);
            assert_eq!(out.status, Some(QpStatus::Optimal), "trial {trial}");
            assert_kkt(&prob, &out, 1e-8, 1e-9);
            active_total += out.active_set.len();
        }
        // The generator's optima have a Chebyshev-like number of active rows.
        assert!(active_total >= 100 * 8, "{active_total}");
    }

    #[test]
    fn warm_start_with_own_active_set() {
        let mut rng = Rng::new(17);
        let mut solver = ActiveSetSolver::default();
        for trial in 0..50 {
            let prob = chebyshev_like(&mut rng, 4, 6, 73);
            let cold = solve_with(&mut solver, &prob, None);
            assert_eq!(cold.status, Some(QpStatus::Optimal));
            let warm = solve_with(&mut solver, &prob, Some(&cold.active_set));
            assert_eq!(warm.status, Some(QpStatus::Optimal));
            assert_close(&warm.x, &cold.x, 1e-12, &format!("trial {trial}"));
            assert!(warm.iterations < cold.iterations, "trial {trial}");
            assert_eq!(warm.iterations, 0);
            assert_kkt(&prob, &warm, 1e-8, 1e-9);
            let mut sorted_cold = cold.active_set.clone();
            let mut sorted_warm = warm.active_set.clone();
            sorted_cold.sort_unstable();
            sorted_warm.sort_unstable();
            assert_eq!(sorted_cold, sorted_warm);
        }
    }

    #[test]
    fn warm_start_with_wrong_guesses() {
        let mut rng = Rng::new(23);
        let mut solver = ActiveSetSolver::default();
        let (mut stale_iterations, mut cold_iterations) = (0, 0);
        for trial in 0..50 {
            let prob = chebyshev_like(&mut rng, 4, 6, 73);
            let cold = solve_with(&mut solver, &prob, None);
            assert_eq!(cold.status, Some(QpStatus::Optimal));
            let m_in = prob.ineq.len();
            let mut guesses: Vec<Vec<usize>> = vec![
                vec![],
                (0..m_in).collect(),
                vec![m_in, m_in + 5, usize::MAX],
                (0..30).map(|_| rng.below(m_in)).collect(),
                (0..10).map(|_| rng.below(2 * m_in)).collect(),
            ];
            // Own set with some rows removed, some wrong rows added, and duplicates.
            let mut partial = cold.active_set.clone();
            partial.truncate(partial.len() / 2);
            partial.extend((0..5).map(|_| rng.below(m_in)));
            partial.extend_from_slice(&cold.active_set[..2.min(cold.active_set.len())]);
            guesses.push(partial);
            for guess in &guesses {
                let warm = solve_with(&mut solver, &prob, Some(guess));
                assert_eq!(
                    warm.status,
                    Some(QpStatus::Optimal),
                    "trial {trial} {guess:?}"
                );
                assert_close(&warm.x, &cold.x, 1e-9, &format!("trial {trial} {guess:?}"));
                assert_kkt(&prob, &warm, 1e-8, 1e-9);
            }
            // Stale: the active set of a slightly different problem.
            let mut moved = prob.clone();
            moved
                .ineq
                .rhs
                .iter_mut()
                .for_each(|b| *b += rng.range(0.0, 0.05));
            moved
                .q
                .iter_mut()
                .for_each(|q| *q += rng.range(-0.05, 0.05));
            let reference = solve_with(&mut ActiveSetSolver::default(), &moved, None);
            let warm = solve_with(&mut solver, &moved, Some(&cold.active_set));
            assert_eq!(warm.status, Some(QpStatus::Optimal));
            assert_close(&warm.x, &reference.x, 1e-9, &format!("trial {trial} stale"));
            assert_kkt(&moved, &warm, 1e-8, 1e-9);
            stale_iterations += warm.iterations;
            cold_iterations += reference.iterations;
        }
        // On average a stale active set is still a good start.
        assert!(
            2 * stale_iterations < cold_iterations,
            "{stale_iterations} vs {cold_iterations}"
        );
    }

    #[test]
    fn warm_start_one_change_off_is_repaired() {
        // Bounds x_k ≤ u_k pulled against by the cost, plus slack coupling rows: the optimum's
        // active set is the set of bounds below their targets. A guess one bound short, or
        // with one bound too many, is one repair away.
        let mut rng = Rng::new(29);
        let mut solver = ActiveSetSolver::default();
        for trial in 0..40 {
            let n = 6 + rng.below(10);
            let p_diag: Vec<f64> = (0..n).map(|_| rng.range(0.01, 1.0)).collect();
            let target: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
            let q: Vec<f64> = (0..n).map(|k| -p_diag[k] * target[k]).collect();
            let mut ineq = SparseRows::new();
            for k in 0..n {
                ineq.push([(k, 1.0)], rng.range(-1.0, 1.0));
            }
            for _ in 0..5 {
                ineq.push(rng.sparse_entries(0..n, 0.5), 100.0);
            }
            let prob = QpProblem {
                p_diag,
                q,
                eq: SparseRows::new(),
                ineq,
            };
            let cold = solve_with(&mut solver, &prob, None);
            assert_eq!(cold.status, Some(QpStatus::Optimal));
            let active: Vec<usize> = (0..n).filter(|&k| target[k] > prob.ineq.rhs[k]).collect();
            let mut sorted = cold.active_set.clone();
            sorted.sort_unstable();
            assert_eq!(sorted, active, "trial {trial}");
            let inactive: Vec<usize> = (0..n).filter(|k| !active.contains(k)).collect();
            let mut guesses = Vec::new();
            if !active.is_empty() {
                let mut minus = active.clone();
                minus.remove(rng.below(minus.len()));
                guesses.push(minus);
            }
            if !inactive.is_empty() {
                let mut plus = active.clone();
                plus.push(inactive[rng.below(inactive.len())]);
                guesses.push(plus);
            }
            for guess in guesses {
                let warm = solve_with(&mut solver, &prob, Some(&guess));
                assert_eq!(warm.status, Some(QpStatus::Optimal), "trial {trial}");
                assert_close(&warm.x, &cold.x, 1e-12, &format!("trial {trial} {guess:?}"));
                assert_eq!(warm.iterations, 1, "trial {trial}: {guess:?}");
            }
        }
    }

    #[test]
    fn non_finite_or_malformed_input_is_a_numerical_error() {
        let base = qp(
            &[1.0, 2.0],
            &[-1.0, 1.0],
            &[(&[(0, 1.0), (1, 1.0)], 1.0)],
            &[(&[(0, 1.0)], 0.5), (&[(1, -1.0)], 0.0)],
        );
        assert_eq!(solve(&base, None).status, Some(QpStatus::Optimal));
        let mut cases = Vec::new();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let mut p = base.clone();
            p.q[1] = bad;
            cases.push(p);
            let mut p = base.clone();
            p.p_diag[0] = bad;
            cases.push(p);
            let mut p = base.clone();
            p.eq.val[1] = bad;
            cases.push(p);
            let mut p = base.clone();
            p.ineq.rhs[0] = bad;
            cases.push(p);
            let mut p = base.clone();
            p.ineq.val[1] = bad;
            cases.push(p);
        }
        let mut p = base.clone();
        p.p_diag[1] = 0.0;
        cases.push(p);
        let mut p = base.clone();
        p.p_diag[1] = -1.0;
        cases.push(p);
        let mut p = base.clone();
        p.ineq.col[0] = 2; // column out of range
        cases.push(p);
        let mut p = base.clone();
        p.q.pop();
        cases.push(p);
        let mut p = base.clone();
        p.eq.row_start.pop();
        cases.push(p);
        let mut solver = ActiveSetSolver::default();
        for (i, prob) in cases.iter().enumerate() {
            for warm in [None, Some(&[0usize, 1][..])] {
                let out = solve_with(&mut solver, prob, warm);
                assert_eq!(out.status, Some(QpStatus::NumericalError), "case {i}");
                assert!(out.x.iter().all(|v| v.is_finite()), "case {i}");
                assert!(out.y_in.iter().chain(&out.y_eq).all(|v| v.is_finite()));
            }
        }
        // The solver is still fine afterwards.
        assert_eq!(
            solve_with(&mut solver, &base, None).status,
            Some(QpStatus::Optimal)
        );
    }

    #[test]
    fn iteration_cap_is_reported() {
        let mut rng = Rng::new(3);
        let prob = chebyshev_like(&mut rng, 4, 6, 73);
        let cold = solve(&prob, None);
        assert!(cold.iterations > 3);
        let mut solver = ActiveSetSolver::new(ActiveSetSettings {
            max_iterations: 3,
            ..Default::default()
        });
        let out = solve_with(&mut solver, &prob, None);
        assert_eq!(out.status, Some(QpStatus::MaxIterations));
        assert_eq!(out.iterations, 3);
        assert!(out.x.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn buffers_are_reused() {
        let mut rng = Rng::new(41);
        let prob = chebyshev_like(&mut rng, 4, 6, 73);
        let mut solver = ActiveSetSolver::default();
        let mut out = QpSolution::default();
        solver.solve(&prob, None, &mut out);
        let guess = out.active_set.clone();
        solver.solve(&prob, Some(&guess), &mut out);
        let ptrs = |out: &QpSolution, ws: &Workspace| {
            [
                out.x.as_ptr() as usize,
                out.y_eq.as_ptr() as usize,
                out.y_in.as_ptr() as usize,
                out.active_set.as_ptr() as usize,
                ws.jm.as_ptr() as usize,
                ws.rm.as_ptr() as usize,
                ws.chol.as_ptr() as usize,
                ws.d.as_ptr() as usize,
                ws.u.as_ptr() as usize,
                ws.active.as_ptr() as usize,
                ws.in_active.as_ptr() as usize,
                ws.inv_norm.as_ptr() as usize,
                ws.skipped_eq.as_ptr() as usize,
                ws.candidates.as_ptr() as usize,
                ws.final_rows.as_ptr() as usize,
                ws.repair_rows.as_ptr() as usize,
                ws.pad_col.as_ptr() as usize,
                ws.acc.as_ptr() as usize,
            ]
        };
        let before = ptrs(&out, &solver.ws);
        let other = chebyshev_like(&mut rng, 4, 6, 73);
        let mut stale = prob.clone();
        stale.ineq.rhs.iter_mut().for_each(|b| *b += 0.01);
        let mut one_off = guess.clone();
        one_off.pop();
        for _ in 0..3 {
            solver.solve(&other, None, &mut out);
            solver.solve(&other, Some(&[3, 1, 4, 1, 5, 900]), &mut out);
            solver.solve(&prob, Some(&guess), &mut out);
            solver.solve(&prob, Some(&one_off), &mut out);
            solver.solve(&stale, Some(&guess), &mut out);
            // A smaller problem keeps the allocations too.
            solver.solve(&chebyshev_like(&mut rng, 2, 4, 30), None, &mut out);
        }
        solver.solve(&prob, None, &mut out);
        assert_eq!(out.status, Some(QpStatus::Optimal));
        assert_eq!(ptrs(&out, &solver.ws), before);
    }
}
