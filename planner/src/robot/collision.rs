//! Collision geometry of the robot and its queries: robot–environment and self distances.
//!
//! Every URDF collision primitive becomes a parry3d shape attached to its body ([`RobotShape`]);
//! a collision mesh the loader read becomes its convex hull ([`Geometry::ConvexHull`]); a mesh
//! it could not read (and had no fallback for) is skipped with a warning. Distances are signed (penetration negative) and come with the
//! witness points and the normal, so a caller can linearise them
//! (`ḋ = n · (v_b(p_b) − v_a(p_a))`).
//!
//! Self-collision skips: shapes of one body (a body and its merged fixed links), parent–child
//! bodies, and the description's `collision_ignore` pairs. A name in that list matches a shape
//! when it is the shape's URDF link or the name of the body the shape belongs to.
//!
//! Broad phase: a bounding sphere per shape; a pair is queried only when the spheres are within
//! the range asked for (or could beat the best distance found so far).

mod environment;
mod geometry;
mod glam_convert;
mod separation;

pub use environment::{Environment, Obstacle};
pub(crate) use geometry::convex_hull_vertices;
pub use geometry::{CollisionGeometry, ShapeKind};
pub use separation::{separation, Separation};

use nalgebra::Isometry3;

use super::data::RobotData;
use super::loader::LoadWarning;
use super::model::{Geometry, RobotModel};

/// One collision shape of the robot.
#[derive(Clone, Debug)]
pub struct RobotShape {
    /// Body the shape moves with.
    pub body: usize,
    /// URDF link that declared it (a merged fixed link keeps its own name).
    pub link: String,
    pub pose_body_shape: Isometry3<f64>,
    pub geometry: CollisionGeometry,
}

/// What the other side of a [`Proximity`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Other {
    /// Another robot shape (index in [`RobotCollision::shapes`]).
    Shape(usize),
    /// An obstacle (index in [`Environment::obstacles`]).
    Obstacle(usize),
}

/// A robot shape `shape` near `other`; the separation's `a` is `shape`, `b` is `other`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Proximity {
    pub shape: usize,
    pub other: Other,
    pub separation: Separation,
}

/// A closest pair, by name, for reports.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosestPair {
    /// URDF link of the robot shape.
    pub link_a: String,
    /// URDF link of the other robot shape, or the obstacle's name.
    pub name_b: String,
    /// Signed distance, m (negative: penetration depth).
    pub distance_m: f64,
}

impl std::fmt::Display for ClosestPair {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} – {}: {:+.1} mm",
            self.link_a,
            self.name_b,
            self.distance_m * 1e3
        )
    }
}

/// The robot's collision shapes and the self-collision pairs to check (immutable, built once).
#[derive(Clone, Debug)]
pub struct RobotCollision {
    shapes: Vec<RobotShape>,
    self_pairs: Vec<(usize, usize)>,
}

impl RobotCollision {
    /// Shapes from the model's collision primitives; `ignore` holds the description's
    /// `collision_ignore` pairs. Returns the warnings for skipped (mesh) primitives.
    pub fn new(model: &RobotModel, ignore: &[[String; 2]]) -> (Self, Vec<LoadWarning>) {
        let mut shapes = Vec::new();
        let mut warnings = Vec::new();
        for (b, body) in model.bodies().iter().enumerate() {
            for c in &body.collisions {
                let Some(kind) = ShapeKind::from_geometry(&c.geometry) else {
                    let path = match &c.geometry {
                        Geometry::Mesh { path, .. } => path.as_str(),
                        _ => "",
                    };
                    warnings.push(LoadWarning::new(
                        format!("link `{}`", c.link),
                        format!(
                            "collision mesh `{path}` was not converted (see the loader's warning): the link has no collision shape from it"
                        ),
                    ));
                    continue;
                };
                match CollisionGeometry::new(kind) {
                    Ok(geometry) => shapes.push(RobotShape {
                        body: b,
                        link: c.link.clone(),
                        pose_body_shape: c.pose_body_shape,
                        geometry,
                    }),
                    Err(message) => warnings.push(LoadWarning::new(
                        format!("link `{}`", c.link),
                        format!("collision shape skipped: {message}"),
                    )),
                }
            }
        }
        let bodies = model.bodies();
        let matches = |s: &RobotShape, name: &str| s.link == name || bodies[s.body].name == name;
        let mut self_pairs = Vec::new();
        for i in 0..shapes.len() {
            for j in i + 1..shapes.len() {
                let (a, b) = (&shapes[i], &shapes[j]);
                let adjacent = a.body == b.body
                    || bodies[a.body].parent == Some(b.body)
                    || bodies[b.body].parent == Some(a.body);
                let ignored = ignore.iter().any(|[x, y]| {
                    (matches(a, x) && matches(b, y)) || (matches(a, y) && matches(b, x))
                });
                if !adjacent && !ignored {
                    self_pairs.push((i, j));
                }
            }
        }
        (Self { shapes, self_pairs }, warnings)
    }

    pub fn shapes(&self) -> &[RobotShape] {
        &self.shapes
    }

    /// Shape pairs the self-collision queries check.
    pub fn self_pairs(&self) -> &[(usize, usize)] {
        &self.self_pairs
    }

    /// World pose of shape `i`, as of the last forward kinematics in `data`.
    pub fn pose_world_shape(&self, data: &RobotData, i: usize) -> Isometry3<f64> {
        let s = &self.shapes[i];
        data.pose_world_body[s.body] * s.pose_body_shape
    }

    /// [`Self::pose_world_shape`] of every shape, computed once for the pair loops.
    fn poses_world_shape(&self, data: &RobotData) -> Vec<Isometry3<f64>> {
        (0..self.shapes.len())
            .map(|i| self.pose_world_shape(data, i))
            .collect()
    }

    /// Lower bound of the distance of two shapes from their bounding spheres.
    fn sphere_gap(
        a: &CollisionGeometry,
        pose_a: &Isometry3<f64>,
        b: &CollisionGeometry,
        pose_b: &Isometry3<f64>,
    ) -> f64 {
        (pose_a.translation.vector - pose_b.translation.vector).norm()
            - a.bounding_radius_m
            - b.bounding_radius_m
    }

    /// The separation of two shapes when it is below `bound` (signed distance), pruned first by
    /// their bounding spheres.
    fn separation_below(
        a: &CollisionGeometry,
        pose_a: &Isometry3<f64>,
        b: &CollisionGeometry,
        pose_b: &Isometry3<f64>,
        bound: f64,
    ) -> Option<Separation> {
        let gap = Self::sphere_gap(a, pose_a, b, pose_b);
        if gap >= bound {
            return None;
        }
        // The bounding-sphere gap plus their diameters bounds the true distance from above.
        let range = gap + 2.0 * (a.bounding_radius_m + b.bounding_radius_m) + 1e-3;
        separation(a, pose_a, b, pose_b, range.min(bound)).filter(|s| s.distance_m < bound)
    }

    /// Calls `f` for every checked self pair closer than `within_m` (signed distance).
    pub fn for_each_self_proximity(
        &self,
        data: &RobotData,
        within_m: f64,
        mut f: impl FnMut(Proximity),
    ) {
        let poses = self.poses_world_shape(data);
        for &(i, j) in &self.self_pairs {
            let (pa, pb) = (poses[i], poses[j]);
            let (a, b) = (&self.shapes[i].geometry, &self.shapes[j].geometry);
            if Self::sphere_gap(a, &pa, b, &pb) > within_m {
                continue;
            }
            if let Some(s) = separation(a, &pa, b, &pb, within_m) {
                if s.distance_m <= within_m {
                    f(Proximity {
                        shape: i,
                        other: Other::Shape(j),
                        separation: s,
                    });
                }
            }
        }
    }

    /// Calls `f` for every (robot shape, obstacle) pair closer than `within_m`, skipping the
    /// robot shapes for which `skip(shape)` is true.
    pub fn for_each_environment_proximity(
        &self,
        data: &RobotData,
        environment: &Environment,
        within_m: f64,
        skip: impl Fn(usize) -> bool,
        mut f: impl FnMut(Proximity),
    ) {
        for i in 0..self.shapes.len() {
            if skip(i) {
                continue;
            }
            let pa = self.pose_world_shape(data, i);
            let a = &self.shapes[i].geometry;
            for (k, o) in environment.obstacles.iter().enumerate() {
                let pb = &o.pose_world_obstacle;
                if Self::sphere_gap(a, &pa, &o.geometry, pb) > within_m {
                    continue;
                }
                if let Some(s) = separation(a, &pa, &o.geometry, pb, within_m) {
                    if s.distance_m <= within_m {
                        f(Proximity {
                            shape: i,
                            other: Other::Obstacle(k),
                            separation: s,
                        });
                    }
                }
            }
        }
    }

    /// The closest checked self pair (`None` for a robot with fewer than two shapes).
    pub fn closest_self(&self, data: &RobotData) -> Option<Proximity> {
        let mut best: Option<Proximity> = None;
        let poses = self.poses_world_shape(data);
        for &(i, j) in &self.self_pairs {
            let (pa, pb) = (poses[i], poses[j]);
            let (a, b) = (&self.shapes[i].geometry, &self.shapes[j].geometry);
            let bound = best.map_or(f64::INFINITY, |p| p.separation.distance_m);
            if let Some(s) = Self::separation_below(a, &pa, b, &pb, bound) {
                best = Some(Proximity {
                    shape: i,
                    other: Other::Shape(j),
                    separation: s,
                });
            }
        }
        best
    }

    /// The closest (robot shape, obstacle) pair, skipping shapes for which `skip` is true.
    pub fn closest_environment(
        &self,
        data: &RobotData,
        environment: &Environment,
        skip: impl Fn(usize) -> bool,
    ) -> Option<Proximity> {
        let mut best: Option<Proximity> = None;
        for i in 0..self.shapes.len() {
            if skip(i) {
                continue;
            }
            let pa = self.pose_world_shape(data, i);
            let a = &self.shapes[i].geometry;
            for (k, o) in environment.obstacles.iter().enumerate() {
                let pb = &o.pose_world_obstacle;
                let bound = best.map_or(f64::INFINITY, |p| p.separation.distance_m);
                if let Some(s) = Self::separation_below(a, &pa, &o.geometry, pb, bound) {
                    best = Some(Proximity {
                        shape: i,
                        other: Other::Obstacle(k),
                        separation: s,
                    });
                }
            }
        }
        best
    }

    /// Names and distance of a proximity, for reports.
    pub fn describe(&self, p: &Proximity, environment: &Environment) -> ClosestPair {
        ClosestPair {
            link_a: self.shapes[p.shape].link.clone(),
            name_b: match p.other {
                Other::Shape(j) => self.shapes[j].link.clone(),
                Other::Obstacle(k) => environment.obstacles[k].name.clone(),
            },
            distance_m: p.separation.distance_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::configuration::{base_pose, q_index};
    use crate::robot::fk::forward_kinematics;
    use crate::robot::test_util::hrp4;
    use nalgebra::Vector3;

    fn setup() -> (crate::robot::LoadedRobot, RobotCollision, RobotData) {
        let robot = hrp4();
        let (collision, warnings) =
            RobotCollision::new(&robot.model, &robot.description.collision_ignore);
        assert!(warnings.is_empty(), "{warnings:?}");
        let data = RobotData::new(&robot.model);
        (robot, collision, data)
    }

    #[test]
    fn every_primitive_of_the_shipped_robot_is_a_shape() {
        let (robot, collision, _) = setup();
        let primitives: usize = robot
            .model
            .bodies()
            .iter()
            .map(|b| b.collisions.len())
            .sum();
        assert_eq!(collision.shapes().len(), primitives);
        // Ignored and adjacent pairs are out.
        let named = |i: usize| collision.shapes()[i].link.as_str();
        assert!(!collision
            .self_pairs()
            .iter()
            .any(|&(i, j)| (named(i), named(j)) == ("body", "R_HIP_R_LINK")));
        assert!(!collision
            .self_pairs()
            .iter()
            .any(|&(i, j)| (named(i), named(j)) == ("body", "R_HIP_Y_LINK")));
    }

    #[test]
    fn half_sitting_is_self_collision_free_and_the_soles_touch_a_floor_box() {
        let (robot, collision, mut data) = setup();
        let model = &robot.model;
        let mut q = robot.description.half_sitting(model);
        forward_kinematics(model, &mut data, &q);
        // Put the soles on z = 0.
        let sole_z = data
            .pose_world_frame(model.frame_id("RightFoot").expect("foot"))
            .translation
            .z;
        let mut base = base_pose(model, &q);
        base.translation.vector.z -= sole_z;
        crate::robot::configuration::set_base_pose(model, &mut q, &base);
        forward_kinematics(model, &mut data, &q);
        let closest = collision.closest_self(&data).expect("pairs");
        let env = Environment::default();
        println!(
            "half-sitting closest self pair: {}",
            collision.describe(&closest, &env)
        );
        assert!(closest.separation.distance_m > 0.0);
        let floor = Obstacle::new_box(
            "floor",
            Isometry3::translation(0.0, 0.0, -0.05),
            Vector3::new(2.0, 2.0, 0.05),
        )
        .expect("box");
        let env = Environment::new(vec![floor]);
        let p = collision
            .closest_environment(&data, &env, |_| false)
            .expect("near");
        let pair = collision.describe(&p, &env);
        assert!(pair.distance_m.abs() < 1e-4, "{pair}");
        assert!(
            pair.link_a == "R_ANKLE_R_LINK" || pair.link_a == "L_ANKLE_R_LINK",
            "{pair}"
        );
        assert_eq!(pair.name_b, "floor");
        let mut near_floor = Vec::new();
        collision.for_each_environment_proximity(
            &data,
            &env,
            0.01,
            |_| false,
            |p| near_floor.push(collision.describe(&p, &env).link_a),
        );
        near_floor.sort();
        assert_eq!(near_floor, ["L_ANKLE_R_LINK", "R_ANKLE_R_LINK"]);
    }

    #[test]
    fn an_arm_pushed_into_the_torso_is_a_self_collision_naming_both_links() {
        let (robot, collision, mut data) = setup();
        let model = &robot.model;
        let mut q = robot.description.half_sitting(model);
        // Right shoulder roll inwards (positive roll moves the right arm towards +y) past the torso.
        q[q_index(model, "R_SHOULDER_R").expect("joint")] = 0.17;
        q[q_index(model, "R_SHOULDER_Y").expect("joint")] = 0.0;
        q[q_index(model, "R_ELBOW_P").expect("joint")] = -2.0;
        q[q_index(model, "R_SHOULDER_P").expect("joint")] = -0.5;
        forward_kinematics(model, &mut data, &q);
        let env = Environment::default();
        let mut hits = Vec::new();
        collision.for_each_self_proximity(&data, 0.0, |p| hits.push(collision.describe(&p, &env)));
        println!("{hits:?}");
        let closest = collision.closest_self(&data).expect("pairs");
        let pair = collision.describe(&closest, &env);
        assert!(pair.distance_m < 0.0, "{pair}");
        let names = [pair.link_a.as_str(), pair.name_b.as_str()];
        assert!(names.contains(&"torso"), "{pair}");
        assert!(names.iter().any(|n| n.starts_with("R_")), "{pair}");
    }

    #[test]
    fn a_mesh_primitive_is_skipped_with_a_warning() {
        let xml = r#"<robot name="r"><link name="a">
              <collision><geometry><mesh filename="package://x/a.stl"/></geometry></collision>
              <collision><geometry><sphere radius="0.1"/></geometry></collision>
            </link></robot>"#;
        let loaded = crate::robot::load_urdf_str(
            xml,
            std::path::Path::new("r.urdf"),
            &crate::robot::LoadOptions::default(),
        )
        .expect("valid URDF");
        let (collision, warnings) = RobotCollision::new(&loaded.model, &[]);
        assert_eq!(collision.shapes().len(), 1);
        assert_eq!(warnings.len(), 1);
        assert!(warnings[0].to_string().contains("a.stl"), "{}", warnings[0]);
    }
}
