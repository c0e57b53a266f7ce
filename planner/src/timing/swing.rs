//! A limb's swing between two placements: lift off along the start surface's normal, a smooth
//! transfer, and a straight approach along the target surface's normal.
//!
//! Choice of curve: the lift and the approach are straight segments along the normals, and the
//! transfer between them is a [`TransferCurve`] (quintic Hermite, zero second derivative at both
//! ends). The joints are therefore curvature-continuous (κ = 0 on both sides), so the Cartesian
//! acceleration `s̈·p′ + ṡ²·p″` stays continuous and the jerk finite while the patch moves
//! through them. Lines joined by circular arcs would make κ jump at every joint and the
//! Cartesian jerk unbounded at speed.
//!
//! [`reach`] is the variant from a free pose (a hand in the air): a straight line to the
//! approach start, then the same approach. The travel ends at rest where the approach begins
//! (see [`super::time_path`]), so the corner there costs no jerk.
//!
//! Placements are patch poses whose `z` axis is the surface normal, pointing out of the surface
//! (the side the limb comes from). The orientation is the start's during the lift, slerped
//! during the transfer, and the target's during the approach (the patch arrives parallel to
//! the surface).

use nalgebra::{Isometry3, Vector3};

use super::composite::{CompositePath, PathSegment};
use super::error::{finite_pose, positive, TimingError};
use super::line::LinePath;
use super::path::ArcLengthPath;
use super::transfer::TransferCurve;

/// The swing from `from_world_surface` to `to_world_surface` (patch poses on their surfaces,
/// `z` = outward normal): lift by `clearance_m` along the start normal, transfer, then approach
/// the target along its normal over the last `approach_distance_m`. The approach is the path's
/// final approach part ([`super::ArcLengthPath::approach_length_m`]).
pub fn swing(
    from_world_surface: &Isometry3<f64>,
    to_world_surface: &Isometry3<f64>,
    clearance_m: f64,
    approach_distance_m: f64,
) -> Result<CompositePath, TimingError> {
    finite_pose("swing start placement", from_world_surface)?;
    finite_pose("swing target placement", to_world_surface)?;
    positive("swing clearance_m", clearance_m)?;
    positive("swing approach_distance_m", approach_distance_m)?;
    let normal_from = from_world_surface.rotation * Vector3::z();
    let normal_to = to_world_surface.rotation * Vector3::z();
    let lift = LinePath::along(from_world_surface, &normal_from, clearance_m)?;
    let lifted = Isometry3::from_parts(
        (from_world_surface.translation.vector + normal_from * clearance_m).into(),
        from_world_surface.rotation,
    );
    let approach_start = Isometry3::from_parts(
        (to_world_surface.translation.vector + normal_to * approach_distance_m).into(),
        to_world_surface.rotation,
    );
    let transfer = TransferCurve::new(&lifted, &normal_from, &approach_start, &-normal_to)?;
    let approach = LinePath::new(&approach_start, to_world_surface)?;
    Ok(CompositePath::new(vec![
        PathSegment::Line(lift),
        PathSegment::Transfer(transfer),
        PathSegment::Line(approach),
    ])?
    .with_final_approach())
}

/// A limb's motion from a free pose `from_world` (not on a surface: no lift-off) to the
/// placement `to_world_surface`: a straight line to the point `approach_distance_m` above the
/// target along its normal (orientation slerped), then the approach along the normal (the final
/// approach part, target orientation).
pub fn reach(
    from_world: &Isometry3<f64>,
    to_world_surface: &Isometry3<f64>,
    approach_distance_m: f64,
) -> Result<CompositePath, TimingError> {
    reach_from_standoff(
        from_world,
        to_world_surface,
        approach_distance_m,
        approach_distance_m,
    )
}

/// A reach in three lines that keeps the limb on the target's side of its plane: first along
/// the target's normal to `standoff_m` (≥ `approach_distance_m`) from the target's plane
/// (turning to the target's orientation), then parallel to the plane to the point `standoff_m`
/// above the target, then down the normal, the last `approach_distance_m` as the final
/// approach. A hand resting below a tilted board thus rises past the board's plane before it
/// moves over the board (a straight line from the rest pose crosses the board's edge).
pub fn reach_from_standoff(
    from_world: &Isometry3<f64>,
    to_world_surface: &Isometry3<f64>,
    standoff_m: f64,
    approach_distance_m: f64,
) -> Result<CompositePath, TimingError> {
    finite_pose("reach start pose", from_world)?;
    finite_pose("reach target placement", to_world_surface)?;
    positive("reach approach_distance_m", approach_distance_m)?;
    if !(standoff_m.is_finite() && standoff_m >= approach_distance_m) {
        return Err(TimingError::Degenerate {
            what: "reach standoff_m",
            problem: format!(
                "must be finite and ≥ approach_distance_m ({approach_distance_m}), got {standoff_m}"
            ),
        });
    }
    let normal_to = to_world_surface.rotation * Vector3::z();
    let above = |d: f64| {
        Isometry3::from_parts(
            (to_world_surface.translation.vector + normal_to * d).into(),
            to_world_surface.rotation,
        )
    };
    let approach_start = above(approach_distance_m);
    let standoff = above(standoff_m);
    let height =
        normal_to.dot(&(from_world.translation.vector - to_world_surface.translation.vector));
    let risen = Isometry3::from_parts(
        (from_world.translation.vector + normal_to * (standoff_m - height)).into(),
        to_world_surface.rotation,
    );
    let mut segments = Vec::with_capacity(4);
    // Equal distances: the plain reach, straight to the approach start.
    let legs: &[(&Isometry3<f64>, &Isometry3<f64>)] = if standoff_m > approach_distance_m {
        &[
            (from_world, &risen),
            (&risen, &standoff),
            (&standoff, &approach_start),
        ]
    } else {
        &[(from_world, &approach_start)]
    };
    for &(a, b) in legs {
        let line = LinePath::new(a, b)?;
        if line.length_m() > 0.0 {
            segments.push(PathSegment::Line(line));
        }
    }
    segments.push(PathSegment::Line(LinePath::new(
        &approach_start,
        to_world_surface,
    )?));
    Ok(CompositePath::new(segments)?.with_final_approach())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    #[test]
    fn a_swing_lifts_transfers_and_approaches_along_the_normals() {
        let from = Isometry3::from_parts(
            Translation3::new(0.0, 0.09, 0.0),
            UnitQuaternion::identity(),
        );
        let to = Isometry3::from_parts(
            Translation3::new(0.017, 0.25, 0.10),
            UnitQuaternion::from_euler_angles(0.226, 0.0, 0.0),
        );
        let path = swing(&from, &to, 0.05, 0.03).unwrap();
        let l = path.length_m();
        assert!((path.approach_length_m() - 0.03).abs() < 1e-15);
        assert!((path.pose_at(0.0).translation.vector - from.translation.vector).norm() < 1e-15);
        assert!((path.pose_at(l).translation.vector - to.translation.vector).norm() < 1e-12);
        assert!(path.orientation_at(l).angle_to(&to.rotation) < 1e-12);
        assert!(path.orientation_at(0.04).angle_to(&from.rotation) < 1e-12);
        let n_to = to.rotation * Vector3::z();
        assert!((path.point_at(l - 0.01).tangent_world + n_to).norm() < 1e-12);
        // Curvature continuous across both joints: zero on the lines, O(distance) on the curve
        // (its peak is of order 10/m).
        let peak = path.curvature_bounds(0.0, l).max_curvature_per_m;
        assert!(peak > 1.0, "{peak}");
        for s in [0.05 - 1e-9, 0.05 + 1e-9, l - 0.03 - 1e-9, l - 0.03 + 1e-9] {
            let kappa = path.point_at(s).curvature_world_per_m.norm();
            assert!(kappa < 1e-4, "s = {s}: κ = {kappa}");
        }
    }

    #[test]
    fn a_reach_goes_straight_to_the_approach_start_then_along_the_normal() {
        let from = Isometry3::translation(0.2, -0.3, 1.0);
        let to = Isometry3::from_parts(
            Translation3::new(0.3, -0.35, 0.95),
            UnitQuaternion::from_euler_angles(0.0, -0.873, -0.4),
        );
        let path = reach(&from, &to, 0.03).unwrap();
        let n_to = to.rotation * Vector3::z();
        let a = to.translation.vector + n_to * 0.03;
        let l = path.length_m();
        assert!((l - (a - from.translation.vector).norm() - 0.03).abs() < 1e-12);
        assert!((path.point_at(l - 0.03).position_world_m - a).norm() < 1e-12);
        assert!((path.point_at(l - 0.01).tangent_world + n_to).norm() < 1e-12);
        assert!(path.orientation_at(l - 0.03).angle_to(&to.rotation) < 1e-12);
        assert_eq!(path.approach_length_m(), path.segments()[1].length_m());
    }

    #[test]
    fn a_reach_from_a_standoff_comes_down_the_normal_in_the_target_orientation() {
        let from = Isometry3::translation(0.2, -0.3, 0.7);
        let to = Isometry3::from_parts(
            Translation3::new(0.3, -0.35, 0.95),
            UnitQuaternion::from_euler_angles(0.0, -0.873, -0.4),
        );
        let path = reach_from_standoff(&from, &to, 0.10, 0.03).unwrap();
        let n_to = to.rotation * Vector3::z();
        let l = path.length_m();
        // Up the normal to the standoff plane, across it, down the normal: the lengths add up
        // (the first two are the legs of a right triangle from `from` to the standoff point).
        let d = to.translation.vector + n_to * 0.10 - from.translation.vector;
        let rise = n_to.dot(&d).abs();
        let across = (d - n_to * n_to.dot(&d)).norm();
        assert!((l - rise - across - 0.10).abs() < 1e-12, "{l}");
        // Never behind the standoff plane once risen.
        let mut s = rise;
        while s < l - 0.10 {
            let h = n_to.dot(&(path.point_at(s).position_world_m - to.translation.vector));
            assert!((h - 0.10).abs() < 1e-12, "s = {s}: h = {h}");
            s += 0.01;
        }
        // From the standoff on: on the normal line, in the target's orientation.
        for s in [l - 0.10, l - 0.07, l - 0.03, l - 0.01] {
            let p = path.point_at(s);
            let d = p.position_world_m - to.translation.vector;
            assert!((d - n_to * (l - s)).norm() < 1e-12, "s = {s}");
            assert!((p.tangent_world + n_to).norm() < 1e-12, "s = {s}");
            assert!(path.orientation_at(s).angle_to(&to.rotation) < 1e-12);
        }
        assert!((path.approach_length_m() - 0.03).abs() < 1e-12);
        let e = reach_from_standoff(&from, &to, 0.02, 0.03).unwrap_err();
        assert!(e.to_string().contains("standoff_m"), "{e}");
    }

    #[test]
    fn a_target_back_along_the_lift_direction_is_a_clear_error() {
        // Start right above the target: lifting and coming back down needs a cusp.
        let to = Isometry3::identity();
        let from = Isometry3::translation(0.0, 0.0, 0.1);
        let e = swing(&from, &to, 0.02, 0.03).unwrap_err();
        assert!(e.to_string().contains("cusp"), "{e}");
        assert!(reach(&from, &to, 0.03).is_ok());
    }

    #[test]
    fn bad_swing_parameters_are_errors() {
        let a = Isometry3::identity();
        let b = Isometry3::translation(0.2, 0.0, 0.0);
        let e = swing(&a, &b, 0.0, 0.02).unwrap_err();
        assert!(e.to_string().contains("clearance_m"), "{e}");
        let e = swing(&a, &b, 0.05, f64::INFINITY).unwrap_err();
        assert!(e.to_string().contains("approach_distance_m"), "{e}");
    }
}
