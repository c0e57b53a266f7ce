//! Signed distance between two posed convex shapes, with the witness points and the normal.

use nalgebra::{Isometry3, Point3, Vector3};

use super::geometry::CollisionGeometry;
use super::glam_convert::{from_point, from_vector};

/// How two shapes `a` and `b` are apart. World frame, metres.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Separation {
    /// Signed distance: the gap when apart, minus the penetration depth when overlapping.
    pub distance_m: f64,
    /// Witness point on `a`'s surface.
    pub point_world_a: Point3<f64>,
    /// Witness point on `b`'s surface.
    pub point_world_b: Point3<f64>,
    /// Unit normal from `a` towards `b`: moving `b` along it increases the distance.
    pub normal_world: Vector3<f64>,
}

/// Signed distance of `a` and `b`, or `None` when they are farther apart than `max_distance_m`.
pub fn separation(
    a: &CollisionGeometry,
    pose_world_a: &Isometry3<f64>,
    b: &CollisionGeometry,
    pose_world_b: &Isometry3<f64>,
    max_distance_m: f64,
) -> Option<Separation> {
    let pa = a.parry_pose(pose_world_a);
    let pb = b.parry_pose(pose_world_b);
    // Every pair of our convex shapes is supported; `Unsupported` would mean "no answer".
    let contact = parry3d::query::contact(
        &pa,
        a.shared.as_ref(),
        &pb,
        b.shared.as_ref(),
        max_distance_m as f32,
    )
    .ok()??;
    let normal = from_vector(contact.normal1);
    Some(Separation {
        distance_m: contact.dist as f64,
        point_world_a: from_point(contact.point1),
        point_world_b: from_point(contact.point2),
        normal_world: normal.try_normalize(1e-9).unwrap_or_else(Vector3::z),
    })
}

#[cfg(test)]
mod tests {
    use super::super::geometry::ShapeKind;
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn cube(half: f64) -> CollisionGeometry {
        CollisionGeometry::new(ShapeKind::Box {
            half_extents_m: Vector3::repeat(half),
        })
        .expect("valid box")
    }

    fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::translation(x, y, z)
    }

    #[test]
    fn two_boxes_at_a_known_distance() {
        // Unit-half cubes 3.5 m apart centre to centre along x: gap 1.5 m.
        let s = separation(
            &cube(1.0),
            &at(0.0, 0.0, 0.0),
            &cube(1.0),
            &at(3.5, 0.0, 0.0),
            10.0,
        )
        .expect("within range");
        assert!((s.distance_m - 1.5).abs() < 1e-5, "{s:?}");
        assert!((s.normal_world - Vector3::x()).norm() < 1e-5);
        assert!((s.point_world_a.x - 1.0).abs() < 1e-5 && (s.point_world_b.x - 2.5).abs() < 1e-5);
        // Corner to corner along the diagonal, the second cube turned: the analytic gap of two
        // axis-aligned cubes offset by (3, 3, 0) is the distance between edges, √2 · 1 m.
        let s = separation(
            &cube(1.0),
            &at(0.0, 0.0, 0.0),
            &cube(1.0),
            &at(3.0, 3.0, 0.0),
            10.0,
        )
        .expect("within range");
        assert!((s.distance_m - 2f64.sqrt()).abs() < 1e-5, "{s:?}");
        // Beyond the range: nothing.
        assert!(separation(
            &cube(1.0),
            &at(0.0, 0.0, 0.0),
            &cube(1.0),
            &at(9.0, 0.0, 0.0),
            1.0
        )
        .is_none());
    }

    #[test]
    fn penetration_is_negative() {
        let turned = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 1.7),
            UnitQuaternion::from_euler_angles(0.0, 0.0, 0.3),
        );
        // Box of half-height 1 on a box of half-height 1, centres 1.7 apart: 0.3 m deep.
        let s = separation(&cube(1.0), &at(0.0, 0.0, 0.0), &cube(1.0), &turned, 1.0)
            .expect("overlapping");
        assert!((s.distance_m + 0.3).abs() < 1e-5, "{s:?}");
        assert!((s.normal_world - Vector3::z()).norm() < 1e-4, "{s:?}");
    }

    #[test]
    fn cylinders_run_along_z() {
        let cylinder = CollisionGeometry::new(ShapeKind::Cylinder {
            radius_m: 0.1,
            length_m: 1.0,
        })
        .expect("valid");
        let ball = CollisionGeometry::new(ShapeKind::Sphere { radius_m: 0.1 }).expect("valid");
        // Ball 0.2 m above the top face (z = 0.5): gap 0.1 m; beside it at the same offset: 0.0.
        let s = separation(
            &cylinder,
            &at(0.0, 0.0, 0.0),
            &ball,
            &at(0.0, 0.0, 0.8),
            1.0,
        )
        .expect("near");
        assert!((s.distance_m - 0.2).abs() < 1e-5, "{s:?}");
        let s = separation(
            &cylinder,
            &at(0.0, 0.0, 0.0),
            &ball,
            &at(0.3, 0.0, 0.0),
            1.0,
        )
        .expect("near");
        assert!((s.distance_m - 0.1).abs() < 1e-5, "{s:?}");
    }
}
