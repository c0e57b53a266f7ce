//! Jerk-limited timing of a path along its arc length with ruckig, and its sampling into the
//! plan's timed waypoints.
//!
//! The 1-D parameter `s` goes rest-to-rest from 0 to `L` (ruckig: Berscheid & Kröger, "Jerk-limited
//! Real-time Trajectory Generation with Arbitrary Target States", RSS 2021, time-optimal for
//! 1 DoF) under the arc-length limits of [`super::limits`]. A path with a final approach part
//! (a swing) gets two profiles: the travel ends at rest where the approach begins, then the
//! approach runs rest-to-rest at no more than the approach speed. Ending the travel at rest is
//! the choice here: the approach then starts from a known, still pre-contact pose, as the
//! paper's approach "at 5 cm/s along the normal until 10 N" (Samadi 2021, §V) does from its
//! pre-contact target, and no profile has to meet a moving state at the junction. The travel
//! also stops at every corner of the path ([`ArcLengthPath::rest_points_m`]), each piece
//! between two stops timed rest-to-rest.
//!
//! Every timing is checked afterwards on 1024 samples per profile against the Cartesian limits
//! (chain rule, exact derivatives); if the check fails (a curvature bound a little low), all
//! arc-length limits are reduced by 10 % and the path timed again, up to 8 times.
//!
//! Sampling ([`TimedPath::to_trajectory`]) uses a uniform grid `dt = T/n ≤ period` with the first
//! waypoint at 0 and the last at exactly `T`. On a uniform grid the validator's finite
//! differences (chord velocities, their differences over the midpoint spacing, and again for the
//! jerk) are averages of the true derivative with non-negative B-spline weights of unit mass, so
//! their norms cannot exceed the true maxima: a motion within the limits passes `planner
//! validate`. (On a grid with a shorter last step the jerk difference is not such an average.)

use std::f64::consts::TAU;

use nalgebra::{Isometry3, Translation3, Vector3};
use rsruckig::prelude::{
    InputParameter, Ruckig, RuckigResult, ThrowErrorHandler, Trajectory as RuckigTrajectory,
};

use super::error::{finite, positive, TimingError};
use super::limits::{arc_length_limit_candidates, check_motion_limits, ArcLengthLimits};
use super::path::ArcLengthPath;
use crate::plan::{MotionLimits, Trajectory, Waypoint};

/// Paths shorter than this have nothing to time (m).
pub const MIN_PATH_LENGTH_M: f64 = 1e-9;
/// Samples per profile of the Cartesian check.
const CHECK_SAMPLES: usize = 1024;
/// Slow-downs tried when the Cartesian check fails, and the factor of each.
const MAX_SLOWDOWNS: usize = 8;
const SLOWDOWN: f64 = 0.9;
/// Relative slack of the Cartesian check (floating point of ruckig's profiles).
const CHECK_SLACK: f64 = 1e-9;

/// How long the motion should take.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub enum DurationGoal {
    /// The time-optimal motion within the limits.
    #[default]
    Fastest,
    /// At least this long (s): slower than time-optimal when shorter is possible.
    AtLeast(f64),
    /// Exactly this long (s), e.g. "one circle in 12 s"; an error when the limits do not allow it.
    Exactly(f64),
}

/// Options of [`time_path`].
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct TimingOptions {
    pub duration: DurationGoal,
    /// Speed limit of the path's final approach part (m/s), e.g. 0.05 or 0.03 in the paper;
    /// `None`: the approach part is still timed on its own, at the velocity limit.
    pub approach_speed_mps: Option<f64>,
}

/// The state of the arc-length parameter at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArcLengthState {
    pub s_m: f64,
    pub velocity_mps: f64,
    pub acceleration_mps2: f64,
    pub jerk_mps3: f64,
}

/// The patch centre's Cartesian motion at one instant (world).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CartesianState {
    pub position_world_m: Vector3<f64>,
    pub velocity_world_mps: Vector3<f64>,
    pub acceleration_world_mps2: Vector3<f64>,
    pub jerk_world_mps3: Vector3<f64>,
}

/// One ruckig profile over a stretch `[s_start, s_start + distance]` of the path.
#[derive(Clone, Debug)]
struct Profile {
    s_start_m: f64,
    t_start_s: f64,
    trajectory: RuckigTrajectory<1>,
}

/// A path with its timing.
#[derive(Clone, Debug)]
pub struct TimedPath<P> {
    path: P,
    limits: MotionLimits,
    /// One profile, or two (travel, then approach), back to back.
    profiles: Vec<Profile>,
    duration_s: f64,
}

/// Times `path` rest-to-rest within the Cartesian `limits` of its centre (see the module docs).
pub fn time_path<P: ArcLengthPath + Clone>(
    path: &P,
    limits: &MotionLimits,
    options: &TimingOptions,
) -> Result<TimedPath<P>, TimingError> {
    check_motion_limits(limits)?;
    let requested_s = match options.duration {
        DurationGoal::Fastest => None,
        DurationGoal::AtLeast(d) => Some(positive("minimum duration_s", d)?),
        DurationGoal::Exactly(d) => Some(positive("exact duration_s", d)?),
    };
    let length = finite("path length_m", path.length_m())?;
    if length < MIN_PATH_LENGTH_M {
        return Err(TimingError::ZeroLengthPath { length_m: length });
    }
    let approach_length = path.approach_length_m().clamp(0.0, length);
    let approach_cap = match options.approach_speed_mps {
        Some(v) if approach_length < MIN_PATH_LENGTH_M => {
            return Err(TimingError::NoApproachPart {
                approach_speed_mps: v,
            })
        }
        Some(v) => positive("approach_speed_mps", v)?,
        None => f64::INFINITY,
    };
    // The stretches [from, to] timed one after the other, with their speed cap: the travel
    // split at the path's rest points (corners), then the approach.
    let travel_end = length - approach_length;
    let mut stretches: Vec<(f64, f64, f64, &'static str)> = Vec::with_capacity(2);
    let mut from = 0.0;
    for rest in path.rest_points_m() {
        if rest - from >= MIN_PATH_LENGTH_M && travel_end - rest >= MIN_PATH_LENGTH_M {
            stretches.push((from, rest, f64::INFINITY, "travel"));
            from = rest;
        }
    }
    if travel_end - from >= MIN_PATH_LENGTH_M {
        stretches.push((from, travel_end, f64::INFINITY, "travel"));
    }
    if approach_length >= MIN_PATH_LENGTH_M {
        stretches.push((travel_end, length, approach_cap, "approach"));
    }
    // One generator for every profile (ruckig's calculator keeps no state between `calculate`s).
    let mut otg = Ruckig::<1, ThrowErrorHandler>::new(None, 0.01);
    let mut last_violation = None;
    for attempt in 0..=MAX_SLOWDOWNS {
        let scale = SLOWDOWN.powi(attempt as i32);
        // Per stretch, the candidate limits whose time-optimal profile is the shortest.
        let mut stretch_limits = Vec::with_capacity(stretches.len());
        let mut trajectories = Vec::with_capacity(stretches.len());
        for &(from, to, cap, part) in &stretches {
            let bounds = path.curvature_bounds(from, to);
            let mut best: Option<(ArcLengthLimits, RuckigTrajectory<1>)> = None;
            for l in arc_length_limit_candidates(limits, &bounds, cap) {
                let l = ArcLengthLimits {
                    velocity_mps: l.velocity_mps * scale,
                    acceleration_mps2: l.acceleration_mps2 * scale,
                    jerk_mps3: l.jerk_mps3 * scale,
                };
                let t = rest_to_rest(&mut otg, to - from, &l, None, part)?;
                if best
                    .as_ref()
                    .is_none_or(|(_, b)| t.get_duration() < b.get_duration())
                {
                    best = Some((l, t));
                }
            }
            let Some((l, t)) = best else {
                return Err(TimingError::Ruckig {
                    part,
                    message: format!("no positive arc-length limits fit the curvature {bounds:?}"),
                });
            };
            stretch_limits.push(l);
            trajectories.push(t);
        }
        let fastest_s: f64 = trajectories.iter().map(|t| t.get_duration()).sum();
        if let Some(requested) = requested_s {
            if matches!(options.duration, DurationGoal::Exactly(_))
                && fastest_s > requested * (1.0 + 1e-12)
            {
                return Err(TimingError::DurationImpossible {
                    requested_s: requested,
                    fastest_s,
                });
            }
            // The extra time goes to the first stretch (the approach keeps its speed).
            let extra = requested - fastest_s;
            if extra > 0.0 {
                let (from, to, _, part) = stretches[0];
                let minimum = trajectories[0].get_duration() + extra;
                trajectories[0] =
                    rest_to_rest(&mut otg, to - from, &stretch_limits[0], Some(minimum), part)?;
            }
        }
        let mut profiles = Vec::with_capacity(trajectories.len());
        let mut t = 0.0;
        for (trajectory, &(from, ..)) in trajectories.into_iter().zip(&stretches) {
            let d = trajectory.get_duration();
            profiles.push(Profile {
                s_start_m: from,
                t_start_s: t,
                trajectory,
            });
            t += d;
        }
        let timed = TimedPath {
            path: path.clone(),
            limits: *limits,
            profiles,
            duration_s: t,
        };
        match timed.first_violation() {
            None => return Ok(timed),
            Some(v) => last_violation = Some(v),
        }
    }
    let (quantity, value, limit) = last_violation.unwrap_or(("velocity", f64::NAN, f64::NAN));
    Err(TimingError::LimitsNotMet {
        quantity,
        value,
        limit,
        attempts: MAX_SLOWDOWNS,
    })
}

/// Ruckig's rest-to-rest profile of `s` over `distance_m`, at least `minimum_duration_s` long.
fn rest_to_rest(
    otg: &mut Ruckig<1, ThrowErrorHandler>,
    distance_m: f64,
    limits: &ArcLengthLimits,
    minimum_duration_s: Option<f64>,
    part: &'static str,
) -> Result<RuckigTrajectory<1>, TimingError> {
    let mut input = InputParameter::<1>::new(None);
    input.current_position[0] = 0.0;
    input.target_position[0] = distance_m;
    input.max_velocity[0] = limits.velocity_mps;
    input.max_acceleration[0] = limits.acceleration_mps2;
    input.max_jerk[0] = limits.jerk_mps3;
    input.minimum_duration = minimum_duration_s;
    let mut trajectory = RuckigTrajectory::<1>::new(None);
    match otg.calculate(&input, &mut trajectory) {
        Ok(RuckigResult::Working) => Ok(trajectory),
        Ok(status) => Err(TimingError::Ruckig {
            part,
            message: format!("status {status:?} for {distance_m} m within {limits:?}"),
        }),
        Err(e) => Err(TimingError::Ruckig {
            part,
            message: e.to_string(),
        }),
    }
}

impl<P: ArcLengthPath> TimedPath<P> {
    /// The duration of the whole motion (s).
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    pub fn path(&self) -> &P {
        &self.path
    }

    pub fn limits(&self) -> &MotionLimits {
        &self.limits
    }

    /// When the final approach starts (the travel ends at rest), if the path has one.
    pub fn approach_start_time_s(&self) -> Option<f64> {
        (self.path.approach_length_m() >= MIN_PATH_LENGTH_M)
            .then(|| self.profiles.last().map_or(0.0, |p| p.t_start_s))
    }

    /// The arc-length state at `t_s` (clamped into [0, duration]).
    pub fn state_at(&self, t_s: f64) -> ArcLengthState {
        let t = t_s.clamp(0.0, self.duration_s);
        let k = self
            .profiles
            .iter()
            .rposition(|p| p.t_start_s <= t)
            .unwrap_or(0);
        let profile = &self.profiles[k];
        let local_t = (t - profile.t_start_s).clamp(0.0, profile.trajectory.get_duration());
        let (mut p, mut v, mut a, mut j) = (
            rsruckig::prelude::DataArrayOrVec::<f64, 1>::new(None, 0.0),
            rsruckig::prelude::DataArrayOrVec::<f64, 1>::new(None, 0.0),
            rsruckig::prelude::DataArrayOrVec::<f64, 1>::new(None, 0.0),
            rsruckig::prelude::DataArrayOrVec::<f64, 1>::new(None, 0.0),
        );
        let mut section = None;
        profile.trajectory.at_time(
            local_t,
            &mut Some(&mut p),
            &mut Some(&mut v),
            &mut Some(&mut a),
            &mut Some(&mut j),
            &mut section,
        );
        ArcLengthState {
            s_m: profile.s_start_m + p[0],
            velocity_mps: v[0],
            acceleration_mps2: a[0],
            jerk_mps3: j[0],
        }
    }

    /// The patch pose (world) at `t_s`.
    pub fn pose_at(&self, t_s: f64) -> Isometry3<f64> {
        self.path.pose_at(self.state_at(t_s).s_m)
    }

    /// The centre's Cartesian motion at `t_s` by the chain rule (see [`super::PathPoint`]).
    pub fn cartesian_at(&self, t_s: f64) -> CartesianState {
        let st = self.state_at(t_s);
        let p = self.path.point_at(st.s_m);
        let (sd, sdd, sddd) = (st.velocity_mps, st.acceleration_mps2, st.jerk_mps3);
        CartesianState {
            position_world_m: p.position_world_m,
            velocity_world_mps: p.tangent_world * sd,
            acceleration_world_mps2: p.tangent_world * sdd + p.curvature_world_per_m * (sd * sd),
            jerk_world_mps3: p.tangent_world * sddd
                + p.curvature_world_per_m * (3.0 * sd * sdd)
                + p.third_derivative_world_per_m2 * sd.powi(3),
        }
    }

    /// The first sample (of [`CHECK_SAMPLES`] per profile) whose Cartesian velocity,
    /// acceleration or jerk exceeds the limits, or whose `ṡ` is negative (the path travelled
    /// backwards), as (quantity, value, limit).
    fn first_violation(&self) -> Option<(&'static str, f64, f64)> {
        let l = &self.limits;
        for profile in &self.profiles {
            let d = profile.trajectory.get_duration();
            for i in 0..=CHECK_SAMPLES {
                // Just inside each profile's ends, where ruckig's jerk is that of the profile.
                let t = profile.t_start_s
                    + d * (i as f64 / CHECK_SAMPLES as f64).clamp(1e-9, 1.0 - 1e-9);
                if self.state_at(t).velocity_mps < -1e-12 {
                    return Some((
                        "arc-length velocity sign",
                        self.state_at(t).velocity_mps,
                        0.0,
                    ));
                }
                let c = self.cartesian_at(t);
                for (quantity, value, limit) in [
                    ("velocity", c.velocity_world_mps.norm(), l.max_velocity_mps),
                    (
                        "acceleration",
                        c.acceleration_world_mps2.norm(),
                        l.max_acceleration_mps2,
                    ),
                    ("jerk", c.jerk_world_mps3.norm(), l.max_jerk_mps3),
                ] {
                    if value > limit * (1.0 + CHECK_SLACK) {
                        return Some((quantity, value, limit));
                    }
                }
            }
        }
        None
    }

    /// The motion sampled into the plan's waypoints of `contact`: a uniform grid of step
    /// `T/⌈T/sample_period_s⌉ ≤ sample_period_s`, first waypoint at 0, last exactly at `T`;
    /// orientations as `[roll, pitch, yaw]` with `R = Rz(yaw)·Ry(pitch)·Rx(roll)` (the
    /// convention of [`crate::plan::pose_from_file`]), unwrapped along the trajectory (no 2π
    /// jumps between waypoints). Near pitch = ±π/2 roll and yaw are ill-conditioned and may
    /// still change fast between waypoints (a limit of the plan's angle format).
    pub fn to_trajectory(
        &self,
        contact: &str,
        sample_period_s: f64,
    ) -> Result<Trajectory, TimingError> {
        positive("sample_period_s", sample_period_s)?;
        let intervals = ((self.duration_s / sample_period_s) * (1.0 - 1e-12))
            .ceil()
            .max(1.0);
        if intervals > 1e7 {
            return Err(TimingError::NotPositive {
                field: "sample_period_s (more than 10⁷ waypoints)",
                value: sample_period_s,
            });
        }
        let n = intervals as usize;
        let mut previous_rpy: Option<[f64; 3]> = None;
        let waypoints = (0..=n)
            .map(|k| {
                let time_s = if k == n {
                    self.duration_s
                } else {
                    self.duration_s * (k as f64 / n as f64)
                };
                let pose = self.pose_at(time_s);
                let (roll, pitch, yaw) = pose.rotation.euler_angles();
                let mut rpy = [roll, pitch, yaw];
                // Unwrapped: each angle within π of the previous waypoint's (the same rotation),
                // so that interpolating the angles between waypoints does not spin the patch.
                if let Some(prev) = previous_rpy {
                    for (angle, before) in rpy.iter_mut().zip(prev) {
                        *angle += TAU * ((before - *angle) / TAU).round();
                    }
                }
                previous_rpy = Some(rpy);
                let Translation3 { vector } = pose.translation;
                Waypoint {
                    time_s,
                    position_world_m: [vector.x, vector.y, vector.z],
                    rpy_world_rad: rpy,
                }
            })
            .collect();
        Ok(Trajectory {
            contact: contact.to_owned(),
            limits: self.limits,
            waypoints,
        })
    }
}
