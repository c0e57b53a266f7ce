//! When a state is done: time elapsed, a normal force reached within a tolerance.

use serde::{Deserialize, Serialize};

/// A completion condition of a state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, schemars::JsonSchema)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum Completion {
    /// The state's `duration_s` has elapsed.
    TimeElapsed,
    /// The measured normal force of `contact` is within `tolerance_n` of `target_n`; the state
    /// fails if this takes longer than `timeout_s`.
    NormalForceReached {
        contact: String,
        target_n: f64,
        tolerance_n: f64,
        timeout_s: f64,
    },
}
