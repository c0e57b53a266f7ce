//! Jerk-limited timing of a contact's path (swing or slide) with Ruckig (rsruckig, the pure-Rust
//! port of Berscheid & Kröger, "Jerk-limited real-time trajectory generation with arbitrary
//! target states", RSS 2021): rest-to-rest along the path's arc length, sampled into waypoints.
//!
//! The path-parameter profile respects the limits along the path; the curvature adds normal
//! acceleration and jerk, so the sampled waypoints are checked against the Cartesian limits
//! (finite differences, the way `planner validate` reads them) and the profile is re-timed with
//! lower path limits until they hold.

use nalgebra::Isometry3;
use rsruckig::prelude::*;

use crate::plan::{MotionLimits, Trajectory, Waypoint};

/// Samples used to tabulate the arc length of a path.
const ARC_SAMPLES: usize = 400;
/// Each re-timing lowers the path limits by this factor.
const DERATE: f64 = 0.8;
const MAX_RETIMINGS: usize = 20;

/// A contact path: its patch pose at `u ∈ [0, 1]`.
pub type ContactPath<'p> = dyn Fn(f64) -> Isometry3<f64> + 'p;

/// Why a path could not be timed.
#[derive(Clone, Debug, PartialEq)]
pub struct TimingError(pub String);

/// Rpy of a pose, `[roll, pitch, yaw]` with `R = Rz·Ry·Rx`.
pub fn rpy_of(pose: &Isometry3<f64>) -> [f64; 3] {
    let (r, p, y) = pose.rotation.euler_angles();
    [r, p, y]
}

/// Times `path` rest-to-rest within `limits`, lasting at least `min_duration_s`, and samples it
/// every `sample_period_s` (the last waypoint at the end). A path that does not move (shorter
/// than 1 µm) is an error: nothing to time.
pub fn time_path(
    contact: &str,
    path: &ContactPath<'_>,
    limits: MotionLimits,
    min_duration_s: Option<f64>,
    sample_period_s: f64,
) -> Result<Trajectory, TimingError> {
    // Arc-length table s(u_k).
    let mut u_table = Vec::with_capacity(ARC_SAMPLES + 1);
    let mut s_table = Vec::with_capacity(ARC_SAMPLES + 1);
    let mut previous = path(0.0).translation.vector;
    let mut s = 0.0;
    for k in 0..=ARC_SAMPLES {
        let u = k as f64 / ARC_SAMPLES as f64;
        let p = path(u).translation.vector;
        s += (p - previous).norm();
        previous = p;
        u_table.push(u);
        s_table.push(s);
    }
    let length = s;
    if length < 1e-6 {
        return Err(TimingError(format!("{contact}: the path does not move")));
    }
    let u_of_s = |s: f64| -> f64 {
        let k = s_table.partition_point(|&x| x < s).clamp(1, ARC_SAMPLES);
        let (s0, s1) = (s_table[k - 1], s_table[k]);
        let f = if s1 > s0 {
            ((s - s0) / (s1 - s0)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        u_table[k - 1] + f * (u_table[k] - u_table[k - 1])
    };
    let mut scale = 1.0;
    for _ in 0..MAX_RETIMINGS {
        let mut otg = Ruckig::<1, ThrowErrorHandler>::new(None, sample_period_s);
        let mut input = InputParameter::new(None);
        input.current_position[0] = 0.0;
        input.target_position[0] = length;
        input.max_velocity[0] = limits.max_velocity_mps * scale;
        input.max_acceleration[0] = limits.max_acceleration_mps2 * scale;
        input.max_jerk[0] = limits.max_jerk_mps3 * scale;
        input.minimum_duration = min_duration_s;
        let mut profile = rsruckig::prelude::Trajectory::new(None);
        otg.calculate(&input, &mut profile)
            .map_err(|e| TimingError(format!("{contact}: Ruckig failed: {e}")))?;
        let duration = profile.get_duration();
        let steps = (duration / sample_period_s).ceil().max(2.0) as usize;
        let mut waypoints = Vec::with_capacity(steps + 1);
        for k in 0..=steps {
            let t = (k as f64 * sample_period_s).min(duration);
            let t = if k == steps { duration } else { t };
            let mut pos = DataArrayOrVec::<f64, 1>::new(None, 0.0);
            profile.at_time(
                t,
                &mut Some(&mut pos),
                &mut None,
                &mut None,
                &mut None,
                &mut None,
            );
            let pose = path(u_of_s(pos[0].clamp(0.0, length)));
            waypoints.push(Waypoint {
                time_s: t,
                position_world_m: pose.translation.vector.into(),
                rpy_world_rad: rpy_of(&pose),
            });
        }
        // The last regular sample may fall within a rounding of the end: drop it.
        if waypoints.len() >= 3 {
            let n = waypoints.len();
            if waypoints[n - 1].time_s - waypoints[n - 2].time_s < 1e-6 {
                waypoints.remove(n - 2);
            }
        }
        // Exact end points.
        let first = path(0.0);
        let last = path(1.0);
        waypoints[0].position_world_m = first.translation.vector.into();
        waypoints[0].rpy_world_rad = rpy_of(&first);
        let n = waypoints.len();
        waypoints[n - 1].position_world_m = last.translation.vector.into();
        waypoints[n - 1].rpy_world_rad = rpy_of(&last);
        let trajectory = Trajectory {
            contact: contact.to_owned(),
            limits,
            waypoints,
        };
        // The profile meets its limits exactly on its constant-jerk and cruise phases, and the
        // finite differences reproduce them to rounding: accept 1e-7 above (validate: 1e-6).
        if peak_fractions(&trajectory).iter().all(|&f| f <= 1.0 + 1e-7) {
            return Ok(trajectory);
        }
        scale *= DERATE;
    }
    Err(TimingError(format!(
        "{contact}: no timing within the limits after {MAX_RETIMINGS} re-timings"
    )))
}

/// Peak finite-difference velocity, acceleration and jerk of the waypoints as fractions of the
/// limits (segment velocities; their differences at segment midpoints; and theirs).
pub fn peak_fractions(t: &Trajectory) -> [f64; 3] {
    let w = &t.waypoints;
    let mut v = Vec::with_capacity(w.len());
    for k in 1..w.len() {
        let dt = w[k].time_s - w[k - 1].time_s;
        let d: [f64; 3] =
            [0, 1, 2].map(|i| (w[k].position_world_m[i] - w[k - 1].position_world_m[i]) / dt);
        v.push((0.5 * (w[k].time_s + w[k - 1].time_s), d));
    }
    let diff = |x: &[(f64, [f64; 3])]| -> Vec<(f64, [f64; 3])> {
        x.windows(2)
            .map(|p| {
                let dt = p[1].0 - p[0].0;
                (
                    0.5 * (p[0].0 + p[1].0),
                    [0, 1, 2].map(|i| (p[1].1[i] - p[0].1[i]) / dt),
                )
            })
            .collect()
    };
    let a = diff(&v);
    let j = diff(&a);
    let peak = |x: &[(f64, [f64; 3])]| {
        x.iter()
            .map(|(_, d)| (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt())
            .fold(0.0, f64::max)
    };
    [
        peak(&v) / t.limits.max_velocity_mps,
        peak(&a) / t.limits.max_acceleration_mps2,
        peak(&j) / t.limits.max_jerk_mps3,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion, Vector3};

    fn limits() -> MotionLimits {
        MotionLimits {
            max_velocity_mps: 0.1,
            max_acceleration_mps2: 0.2,
            max_jerk_mps3: 1.0,
        }
    }

    #[test]
    fn a_line_is_timed_rest_to_rest_within_its_limits() {
        let line = |u: f64| Isometry3::translation(0.3 * u, 0.0, 0.0);
        let t = time_path("foot", &line, limits(), None, 0.05).unwrap();
        let w = &t.waypoints;
        assert_eq!(w[0].position_world_m, [0.0, 0.0, 0.0]);
        assert!((w[w.len() - 1].position_world_m[0] - 0.3).abs() < 1e-12);
        let f = peak_fractions(&t);
        assert!(f.iter().all(|&x| x <= 1.0 + 1e-7), "{f:?}");
        // Time-optimal for a 0.3 m line at 0.1 m/s: cruising most of the way (≥ 3 s).
        let d = w[w.len() - 1].time_s;
        assert!(d > 3.0 && d < 4.5, "{d}");
        // The velocity reaches most of its limit (the profile is not needlessly slow).
        assert!(f[0] > 0.9, "{f:?}");
        // Rest-to-rest: the first and last segments are slow.
        let v0 =
            (w[1].position_world_m[0] - w[0].position_world_m[0]) / (w[1].time_s - w[0].time_s);
        assert!(v0 < 0.01, "{v0}");
    }

    #[test]
    fn a_circle_with_a_minimum_duration_lasts_it_and_keeps_its_radius() {
        let r = 0.1;
        let circle = |u: f64| {
            let a = std::f64::consts::TAU * u;
            Isometry3::from_parts(
                Translation3::new(r * a.cos(), r * a.sin(), 1.0),
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
            )
        };
        let t = time_path("hand", &circle, limits(), Some(12.0), 0.1).unwrap();
        let w = &t.waypoints;
        assert!((w[w.len() - 1].time_s - 12.0).abs() < 1e-6);
        for p in w {
            let d = p.position_world_m[0].hypot(p.position_world_m[1]);
            assert!((d - r).abs() < 1e-9);
            assert!((p.rpy_world_rad[2] - 0.3).abs() < 1e-12);
        }
        assert!(peak_fractions(&t).iter().all(|&x| x <= 1.0 + 1e-7));
    }

    #[test]
    fn a_tight_curve_is_retimed_until_its_cartesian_acceleration_holds() {
        // 1 cm radius: the centripetal acceleration v²/R exceeds the limit at full path speed.
        let circle = |u: f64| {
            let a = std::f64::consts::TAU * 3.0 * u;
            Isometry3::translation(0.01 * a.cos(), 0.01 * a.sin(), 0.0)
        };
        let t = time_path("hand", &circle, limits(), None, 0.02).unwrap();
        let f = peak_fractions(&t);
        assert!(f.iter().all(|&x| x <= 1.0 + 1e-7), "{f:?}");
        // It was re-timed: its path speed stays below the limit.
        assert!(f[0] < 0.95, "{f:?}");
    }
}
