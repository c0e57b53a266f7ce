//! Why a backend could not deliver sensors or take targets.

/// An error of a [`Robot`](super::Robot) backend.
#[derive(Debug, thiserror::Error)]
pub enum BackendError {
    /// The targets do not match the robot (length, non-finite value).
    #[error("joint targets: {0}")]
    InvalidTargets(String),
    /// The robot stopped answering (UDP link: no sensors for longer than the watchdog allows).
    #[error("robot silent: {0}")]
    Timeout(String),
    /// The link broke (socket error, protocol violation the link cannot recover from).
    #[error("robot link: {0}")]
    Link(String),
    /// The simulation cannot continue (e.g. its state turned non-finite).
    #[error("simulation: {0}")]
    Simulation(String),
}
