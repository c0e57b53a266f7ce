//! Jerk-limited timing of contact-patch trajectories (swings, wiping circles, slides) with
//! ruckig along the arc length, and their sampling into the plan's timed waypoints.
//!
//! A path ([`ArcLengthPath`]: [`LinePath`], [`CirclePath`], [`TransferCurve`], or a
//! [`CompositePath`] of them such as a [`swing`] or a [`reach`]) gives the patch pose as a function of the arc
//! length of its centre; [`time_path`] times it within the Cartesian [`MotionLimits`] of the
//! centre (the limits on `s` are derived from the path's curvature in [`limits`]), and
//! [`TimedPath::to_trajectory`] writes the plan's [`Trajectory`], which `planner validate`
//! re-checks by finite differences.
//!
//! ```no_run
//! # use planner::timing::*;
//! # use planner::plan::MotionLimits;
//! # fn f(from: nalgebra::Isometry3<f64>, to: nalgebra::Isometry3<f64>) -> Result<(), TimingError> {
//! let limits = MotionLimits { max_velocity_mps: 0.1, max_acceleration_mps2: 0.2, max_jerk_mps3: 1.0 };
//! let path = swing(&from, &to, 0.05, 0.03)?;
//! let options = TimingOptions { duration: DurationGoal::AtLeast(3.0), approach_speed_mps: Some(0.05) };
//! let timed = time_path(&path, &limits, &options)?;
//! let trajectory = timed.to_trajectory("LeftFoot", 0.02)?;
//! # Ok(()) }
//! ```
//!
//! [`MotionLimits`]: crate::plan::MotionLimits
//! [`Trajectory`]: crate::plan::Trajectory

mod circle;
mod composite;
mod error;
pub mod limits;
mod line;
mod path;
mod swing;
mod timed_path;
mod transfer;

pub use circle::{CirclePath, Rotation};
pub use composite::{CompositePath, PathSegment, JOINT_TOLERANCE_M};
pub use error::TimingError;
pub use limits::ArcLengthLimits;
pub use line::LinePath;
pub use path::{ArcLengthPath, CurvatureBounds, OrientationBlend, PathPoint};
pub use swing::{reach, reach_from_standoff, swing};
pub use timed_path::{
    time_path, ArcLengthState, CartesianState, DurationGoal, TimedPath, TimingOptions,
    MIN_PATH_LENGTH_M,
};
pub use transfer::TransferCurve;

#[cfg(test)]
mod tests;
