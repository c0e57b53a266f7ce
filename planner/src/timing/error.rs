//! Errors of the timing of contact trajectories: each names the parameter and the problem.

/// Bad input to a path or to its timing, or a timing that cannot be found.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum TimingError {
    /// A limit or a geometric parameter that must be finite and positive is not.
    #[error("{field} = {value}: must be finite and > 0")]
    NotPositive { field: &'static str, value: f64 },
    /// A parameter that must be finite is not (a pose, an angle, a duration).
    #[error("{field}: must be finite, got {value}")]
    NotFinite { field: &'static str, value: f64 },
    /// The path has (almost) no length, so there is no motion to time.
    #[error("the path is {length_m} m long: zero-length path, nothing to time (a pure rotation is not timed)")]
    ZeroLengthPath { length_m: f64 },
    /// The geometry asked for cannot be built (e.g. a swing whose curve would have a cusp).
    #[error("{what}: {problem}")]
    Degenerate { what: &'static str, problem: String },
    /// An exact duration shorter than the fastest motion within the limits.
    #[error(
        "a duration of exactly {requested_s} s is impossible: the fastest motion within the limits takes {fastest_s} s"
    )]
    DurationImpossible { requested_s: f64, fastest_s: f64 },
    /// An approach speed was given but the path has no approach part.
    #[error("approach_speed_mps = {approach_speed_mps} given, but the path has no approach part")]
    NoApproachPart { approach_speed_mps: f64 },
    /// Ruckig rejected the input or found no profile.
    #[error("ruckig failed to time the {part}: {message}")]
    Ruckig { part: &'static str, message: String },
    /// The timed motion breaks the Cartesian limits even after slowing the path down.
    #[error("the timed motion exceeds the Cartesian {quantity} limit ({value} > {limit}) after {attempts} slow-downs")]
    LimitsNotMet {
        quantity: &'static str,
        value: f64,
        limit: f64,
        attempts: usize,
    },
}

/// `value` if finite and > 0, else [`TimingError::NotPositive`].
pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, TimingError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(TimingError::NotPositive { field, value })
    }
}

/// `value` if finite, else [`TimingError::NotFinite`].
pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, TimingError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(TimingError::NotFinite { field, value })
    }
}

/// Every coordinate of a pose finite, else [`TimingError::NotFinite`] naming `field`.
pub(crate) fn finite_pose(
    field: &'static str,
    pose: &nalgebra::Isometry3<f64>,
) -> Result<(), TimingError> {
    let coords = pose
        .translation
        .vector
        .iter()
        .chain(pose.rotation.coords.iter());
    for &c in coords {
        finite(field, c)?;
    }
    Ok(())
}
