//! Dense convex QPs with a diagonal cost: one problem type, two backends.
//!
//! - [`ActiveSetSolver`]: our Goldfarb–Idnani dual active-set method for the hot loop,
//!   warm-started from a previous active set.
//! - [`ClarabelSolver`]: the Clarabel interior-point solver, robust and certifying infeasibility.

mod active_set;
mod clarabel_backend;
mod problem;

pub use active_set::{ActiveSetSettings, ActiveSetSolver};
pub use clarabel_backend::{ClarabelSettings, ClarabelSolver};
pub use problem::{QpProblem, QpSolution, QpSolver, QpStatus, SparseRows};
