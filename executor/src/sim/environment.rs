//! The environment of a simulation: the plan's (or scenario's) contact surfaces and obstacles,
//! as fixed rapier colliders with their own friction.
//!
//! - A **surface** (flat convex patch, `planner::scenario::Surface`) becomes a convex prism whose
//!   top face is the patch (surface frame z = 0) and which extends [`SURFACE_THICKNESS_M`] below
//!   it, with the surface's friction μ (or its [`SimOptions::friction_override`]).
//! - An **obstacle** (box or convex polyhedron) becomes a collider with
//!   [`SimOptions::obstacle_friction`].
//! - A surface usually lies on an obstacle's face (the floor surface on the floor block, the
//!   wall surface on the wall). A robot link pressing there touches both colliders, and rapier
//!   would split the load between two friction coefficients. [`EnvironmentHooks`] removes the
//!   obstacle's solver contacts that lie on a surface patch (within [`ON_PATCH_TOLERANCE_M`] of
//!   its plane, inside its outline, normal within 30° of the surface normal), so the surface's
//!   own collider carries that contact alone, with exactly the surface's μ.
//!
//! Friction combination: every robot collider has μ = [`SimOptions::robot_friction`] (default 1)
//! and every environment collider its own μ, all with rapier's `Multiply` rule, so a contact's
//! coefficient is `robot_friction · μ_env` (checked by the sliding-box test in `sim/tests.rs`).

use nalgebra::{Isometry3, Point3, Vector2, Vector3};
use planner::plan::LoadedPlan;
use planner::robot::collision::{Obstacle, ShapeKind};
use planner::scenario::{Scenario, Surface};
use planner::stance::STANDARD_GRAVITY_MPS2;
use rapier3d::geometry::{
    ColliderBuilder, ColliderSet, Group, InteractionGroups, InteractionTestMode,
};
use rapier3d::math::Vector;
use rapier3d::pipeline::{ActiveHooks, ContactModificationContext, PhysicsHooks};
use rapier3d::prelude::CoefficientCombineRule;

use super::convert::{to_pose, to_vector};
use super::options::{SimError, SimOptions};
use super::tag::ColliderTag;

/// Depth of a surface's collider below its patch, m.
pub const SURFACE_THICKNESS_M: f64 = 0.05;
/// Distance from a surface's plane within which an obstacle contact counts as on the patch, m.
pub const ON_PATCH_TOLERANCE_M: f64 = 0.01;
/// An obstacle contact is on a patch only if its normal is within this angle of the surface
/// normal (cosine of 30°).
const ON_PATCH_MIN_COS: f64 = 0.866;

/// The surfaces and obstacles a robot is simulated among, and gravity.
#[derive(Clone, Debug)]
pub struct SimEnvironment {
    pub surfaces: Vec<Surface>,
    pub obstacles: Vec<Obstacle>,
    pub gravity_world_mps2: Vector3<f64>,
}

impl SimEnvironment {
    /// The environment of a plan: its `surfaces` and `obstacles`, and its gravity.
    pub fn from_plan(plan: &LoadedPlan) -> Self {
        Self {
            surfaces: plan.surfaces.clone(),
            obstacles: plan.obstacles.clone(),
            gravity_world_mps2: plan.gravity_world_mps2,
        }
    }

    /// The environment of a scenario: its surfaces, obstacles, and the start stance's gravity.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        Self {
            surfaces: scenario.surfaces.clone(),
            obstacles: scenario.obstacles.clone(),
            gravity_world_mps2: scenario.start.gravity_world_mps2(),
        }
    }

    /// A square floor surface named `floor` of half-side `half_side_m` at z = 0, friction `mu`,
    /// standard gravity, no obstacle.
    pub fn flat_floor(mu: f64, half_side_m: f64) -> Self {
        let h = half_side_m;
        Self {
            surfaces: vec![Surface {
                name: "floor".into(),
                pose_world_surface: Isometry3::identity(),
                vertices_local_m: vec![
                    Vector2::new(-h, -h),
                    Vector2::new(h, -h),
                    Vector2::new(h, h),
                    Vector2::new(-h, h),
                ],
                friction: mu,
                limbs: vec!["left_foot".into(), "right_foot".into()],
            }],
            obstacles: Vec::new(),
            gravity_world_mps2: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_MPS2),
        }
    }

    /// The friction each surface has in the simulation (override applied), in surface order;
    /// an override naming no surface is an error.
    pub fn effective_friction(&self, options: &SimOptions) -> Result<Vec<f64>, SimError> {
        for name in options.friction_override.keys() {
            if !self.surfaces.iter().any(|s| &s.name == name) {
                return Err(SimError::Option {
                    field: format!("friction_override.{name}"),
                    problem: format!(
                        "no surface named `{name}` (surfaces: {})",
                        self.surfaces
                            .iter()
                            .map(|s| s.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                });
            }
        }
        Ok(self
            .surfaces
            .iter()
            .map(|s| {
                options
                    .friction_override
                    .get(&s.name)
                    .copied()
                    .unwrap_or(s.friction)
            })
            .collect())
    }

    /// Inserts the environment's fixed colliders; returns the contact hooks that keep obstacle
    /// contacts off the surface patches.
    pub(crate) fn insert_colliders(
        &self,
        colliders: &mut ColliderSet,
        options: &SimOptions,
    ) -> Result<EnvironmentHooks, SimError> {
        let friction = self.effective_friction(options)?;
        let mut patches = Vec::with_capacity(self.surfaces.len());
        for (i, (s, mu)) in self.surfaces.iter().zip(&friction).enumerate() {
            let element = || format!("surfaces[{i}] ({})", s.name);
            if s.vertices_local_m.len() < 3 {
                return Err(SimError::Environment {
                    element: element(),
                    problem: "outline has fewer than 3 vertices".into(),
                });
            }
            let mut points = Vec::with_capacity(2 * s.vertices_local_m.len());
            for v in &s.vertices_local_m {
                points.push(Vector::new(v.x as f32, v.y as f32, 0.0));
                points.push(Vector::new(
                    v.x as f32,
                    v.y as f32,
                    -SURFACE_THICKNESS_M as f32,
                ));
            }
            let Some(builder) = ColliderBuilder::convex_hull(&points) else {
                return Err(SimError::Environment {
                    element: element(),
                    problem: "its outline spans no area".into(),
                });
            };
            colliders.insert(
                builder
                    .position(to_pose(&s.pose_world_surface))
                    .friction(*mu as f32)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .restitution(0.0)
                    .collision_groups(environment_groups())
                    .user_data(ColliderTag::Surface(i).encode()),
            );
            patches.push(Patch {
                pose_surface_world: s.pose_world_surface.inverse(),
                normal_world: s.pose_world_surface.rotation * Vector3::z(),
                vertices_local_m: s.vertices_local_m.clone(),
            });
        }
        for (i, o) in self.obstacles.iter().enumerate() {
            let builder =
                shape_collider(&o.geometry.kind).map_err(|problem| SimError::Environment {
                    element: format!("obstacles[{i}] ({})", o.name),
                    problem,
                })?;
            let pose = o.pose_world_obstacle * builder.1;
            colliders.insert(
                builder
                    .0
                    .position(to_pose(&pose))
                    .friction(options.obstacle_friction as f32)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .restitution(0.0)
                    .active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS)
                    .collision_groups(environment_groups())
                    .user_data(ColliderTag::Obstacle(i).encode()),
            );
        }
        Ok(EnvironmentHooks { patches })
    }
}

/// The environment is in its own group and meets everything (robot links and test bodies).
fn environment_groups() -> InteractionGroups {
    InteractionGroups::new(
        super::robot::ENVIRONMENT_GROUP,
        Group::ALL,
        InteractionTestMode::And,
    )
}

/// A rapier collider builder for one of our shapes, and the pose of rapier's shape in our shape
/// frame (rapier's cylinders run along y, ours along z).
pub(crate) fn shape_collider(
    kind: &ShapeKind,
) -> Result<(ColliderBuilder, Isometry3<f64>), String> {
    let positive = |field: &str, v: f64| {
        if v.is_finite() && v > 0.0 {
            Ok(v as f32)
        } else {
            Err(format!("{field} must be > 0, got {v}"))
        }
    };
    let along_z = Isometry3::rotation(Vector3::x() * std::f64::consts::FRAC_PI_2);
    Ok(match kind {
        ShapeKind::Box { half_extents_m: h } => (
            ColliderBuilder::cuboid(
                positive("half_extents_m[0]", h.x)?,
                positive("half_extents_m[1]", h.y)?,
                positive("half_extents_m[2]", h.z)?,
            ),
            Isometry3::identity(),
        ),
        ShapeKind::Cylinder { radius_m, length_m } => (
            ColliderBuilder::cylinder(
                positive("length_m", *length_m)? / 2.0,
                positive("radius_m", *radius_m)?,
            ),
            along_z,
        ),
        ShapeKind::Sphere { radius_m } => (
            ColliderBuilder::ball(positive("radius_m", *radius_m)?),
            Isometry3::identity(),
        ),
        ShapeKind::Capsule { radius_m, length_m } => (
            ColliderBuilder::capsule_z(
                positive("length_m", *length_m)? / 2.0,
                positive("radius_m", *radius_m)?,
            ),
            Isometry3::identity(),
        ),
        ShapeKind::ConvexPolyhedron { points_m } => {
            let points: Vec<Vector> = points_m.iter().map(|p| to_vector(&p.coords)).collect();
            let builder = ColliderBuilder::convex_hull(&points)
                .ok_or_else(|| "the points span no volume".to_owned())?;
            (builder, Isometry3::identity())
        }
    })
}

/// A surface patch in the form the contact hook tests points against.
#[derive(Clone, Debug)]
struct Patch {
    pose_surface_world: Isometry3<f64>,
    normal_world: Vector3<f64>,
    /// Counter-clockwise seen from the surface's +z.
    vertices_local_m: Vec<Vector2<f64>>,
}

impl Patch {
    /// Whether the world point lies on the patch (near its plane, inside its outline).
    fn holds(&self, p_world: &Point3<f64>) -> bool {
        let p = self.pose_surface_world * p_world;
        if p.z.abs() > ON_PATCH_TOLERANCE_M {
            return false;
        }
        let n = self.vertices_local_m.len();
        (0..n).all(|k| {
            let a = self.vertices_local_m[k];
            let b = self.vertices_local_m[(k + 1) % n];
            let e = b - a;
            e.x * (p.y - a.y) - e.y * (p.x - a.x) >= 0.0
        })
    }
}

/// rapier contact hooks of the environment: an obstacle's solver contacts that lie on a
/// surface patch are dropped (the surface's collider carries them, with the surface's μ).
#[derive(Clone, Debug, Default)]
pub struct EnvironmentHooks {
    patches: Vec<Patch>,
}

impl PhysicsHooks for EnvironmentHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let is_obstacle = |h| {
            context
                .colliders
                .get(h)
                .and_then(|c| ColliderTag::decode(c.user_data))
                .is_some_and(|t| matches!(t, ColliderTag::Obstacle(_)))
        };
        if !(is_obstacle(context.collider1) || is_obstacle(context.collider2)) {
            return;
        }
        let Some(manifold) = context.rigid_mut() else {
            return;
        };
        let n = super::convert::from_vector(*manifold.normal);
        let aligned: Vec<&Patch> = self
            .patches
            .iter()
            .filter(|p| p.normal_world.dot(&n).abs() >= ON_PATCH_MIN_COS)
            .collect();
        if aligned.is_empty() {
            return;
        }
        manifold.solver_contacts.retain(|c| {
            let mid = (c.anchor1 + c.anchor2) * 0.5;
            let p = Point3::new(mid.x as f64, mid.y as f64, mid.z as f64);
            !aligned.iter().any(|patch| patch.holds(&p))
        });
    }
}
