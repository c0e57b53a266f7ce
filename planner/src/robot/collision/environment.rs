//! The environment's geometry: named, posed convex obstacles (boxes and convex polyhedra).

use nalgebra::{Isometry3, Point3, Vector3};

use super::geometry::{CollisionGeometry, ShapeKind};

/// A fixed obstacle of the environment.
#[derive(Clone, Debug)]
pub struct Obstacle {
    pub name: String,
    pub pose_world_obstacle: Isometry3<f64>,
    pub geometry: CollisionGeometry,
}

impl Obstacle {
    /// A box of half-extents `half_extents_m` centred at the obstacle frame's origin.
    pub fn new_box(
        name: impl Into<String>,
        pose_world_obstacle: Isometry3<f64>,
        half_extents_m: Vector3<f64>,
    ) -> Result<Self, String> {
        Ok(Self {
            name: name.into(),
            pose_world_obstacle,
            geometry: CollisionGeometry::new(ShapeKind::Box { half_extents_m })?,
        })
    }

    /// The convex hull of `points_m` (obstacle frame).
    pub fn convex_polyhedron(
        name: impl Into<String>,
        pose_world_obstacle: Isometry3<f64>,
        points_m: Vec<Point3<f64>>,
    ) -> Result<Self, String> {
        Ok(Self {
            name: name.into(),
            pose_world_obstacle,
            geometry: CollisionGeometry::new(ShapeKind::ConvexPolyhedron { points_m })?,
        })
    }
}

/// Every obstacle of a scene.
#[derive(Clone, Debug, Default)]
pub struct Environment {
    pub obstacles: Vec<Obstacle>,
}

impl Environment {
    pub fn new(obstacles: Vec<Obstacle>) -> Self {
        Self { obstacles }
    }

    pub fn is_empty(&self) -> bool {
        self.obstacles.is_empty()
    }
}
