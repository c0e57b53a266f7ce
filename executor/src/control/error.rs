//! Why a controller could not be built or run: bad input (naming the field) or a backend failure.

use crate::backend::BackendError;

/// An error of [`Controller::new`](super::Controller::new) or [`run`](super::run).
#[derive(Debug, thiserror::Error)]
pub enum ControlError {
    /// A setting, the plan or the robot description breaks a rule: the field and the problem.
    #[error("{field}: {problem}")]
    Invalid { field: String, problem: String },
    /// The backend's joints are not the controller's.
    #[error("robot joints: {0}")]
    JointMismatch(String),
    /// The backend failed.
    #[error(transparent)]
    Backend(#[from] BackendError),
}

impl ControlError {
    pub(crate) fn invalid(field: impl Into<String>, problem: impl Into<String>) -> Self {
        ControlError::Invalid {
            field: field.into(),
            problem: problem.into(),
        }
    }
}

impl From<planner::InvalidValue> for ControlError {
    fn from(e: planner::InvalidValue) -> Self {
        ControlError::Invalid {
            field: e.field,
            problem: e.problem,
        }
    }
}
