//! The immutable robot model: a tree of rigid bodies with their joints, inertias, frames and collision shapes.
//!
//! Definitions used throughout `robot/`:
//! - Bodies are numbered so that a parent comes before its children (Featherstone 2008, ch. 4: λ(i) < i).
//!   Body 0 is the root (the URDF root link, e.g. the pelvis `body`).
//! - Each body's frame is its joint's child frame: `pose_parent_body = pose_parent_joint · joint_motion(q)`.
//!   A URDF joint frame is the child link frame, so a body's frame is its URDF link frame.
//! - URDF fixed joints are merged: the child link's inertia and collision shapes move to the nearest moving
//!   ancestor body, and the link is kept as a [`Frame`] of that body.
//! - Mimic joints keep their own body, but have no coordinate: their angle is `multiplier · q[master] + offset`.
//! - The configuration layout is described in [`crate::robot::configuration`].

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Point3, Vector3};

use super::spatial::Inertia;

/// Kinds of joint a body can hang from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointType {
    /// Six-DoF free joint of a floating root: `nq = 7`, `nv = 6`.
    Floating,
    /// Root welded to the world: `nq = nv = 0`.
    Fixed,
    /// Rotation about `axis` within limits.
    Revolute,
    /// Rotation about `axis` without limits (kept as one angle, `nq = 1`).
    Continuous,
    /// Translation along `axis`.
    Prismatic,
}

/// Position, velocity and effort limits of a joint (SI units; ±∞ where there is none).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointLimits {
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    pub effort: f64,
}

impl JointLimits {
    pub const NONE: JointLimits = JointLimits {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        velocity: f64::INFINITY,
        effort: f64::INFINITY,
    };
}

/// A mimic relation: this joint's angle is `multiplier · q[master] + offset`.
#[derive(Clone, Debug, PartialEq)]
pub struct Mimic {
    /// Body index of the master joint.
    pub master_body: usize,
    pub multiplier: f64,
    pub offset: f64,
}

/// The joint between a body and its parent.
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// URDF joint name (`"root"` for the root's joint).
    pub name: String,
    pub joint_type: JointType,
    /// Unit axis in the body (= joint) frame; zero for floating and fixed.
    pub axis: Vector3<f64>,
    /// First index of the joint's coordinates in `q` (the master's for a mimic joint).
    pub idx_q: usize,
    /// First index in `v` (the master's for a mimic joint).
    pub idx_v: usize,
    /// Number of coordinates owned in `q` (0 for mimic and fixed joints).
    pub nq: usize,
    /// Number of coordinates owned in `v`.
    pub nv: usize,
    /// Factor from the coordinate to the joint's motion (1, or the mimic multiplier).
    pub scale: f64,
    /// Added to the coordinate (0, or the mimic offset).
    pub offset: f64,
    pub mimic: Option<Mimic>,
    pub limits: JointLimits,
}

impl Joint {
    /// Whether the joint moves (one motion axis, scaled from `q[idx_q]`).
    pub fn is_one_dof(&self) -> bool {
        matches!(
            self.joint_type,
            JointType::Revolute | JointType::Continuous | JointType::Prismatic
        )
    }
}

/// Collision geometry, in the body frame at `pose_body_shape`.
#[derive(Clone, Debug, PartialEq)]
pub enum Geometry {
    Box {
        half_extents_m: Vector3<f64>,
    },
    /// Cylinder along its local z axis.
    Cylinder {
        radius_m: f64,
        length_m: f64,
    },
    Sphere {
        radius_m: f64,
    },
    /// Capsule along its local z axis (`length_m` between the sphere centres).
    Capsule {
        radius_m: f64,
        length_m: f64,
    },
    /// The convex hull of a collision mesh file (see [`crate::robot::mesh`]): its vertices in the
    /// shape frame, the URDF `scale` applied. `mesh` is the URDF `filename`, as written.
    ConvexHull {
        mesh: String,
        vertices_m: Vec<Point3<f64>>,
    },
    /// A mesh file the loader could not read (missing, unsupported format, malformed: see its
    /// warning) and found no fallback for; kept as given, it has no collision shape.
    /// `needs_convex_hull` is always true for such a mesh.
    Mesh {
        path: String,
        scale: Vector3<f64>,
        needs_convex_hull: bool,
    },
}

/// One collision shape of a body.
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionShape {
    /// URDF link the shape was declared in (differs from the body's name for merged fixed links).
    pub link: String,
    pub pose_body_shape: Isometry3<f64>,
    pub geometry: Geometry,
}

/// A rigid body of the tree (one moving URDF link plus the fixed links merged into it).
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// URDF link name.
    pub name: String,
    /// Parent body index (`None` for the root).
    pub parent: Option<usize>,
    /// Placement of the joint frame in the parent body frame (Featherstone's `X_T`); for the root, identity.
    pub pose_parent_joint: Isometry3<f64>,
    pub joint: Joint,
    /// Inertia of the body and its merged fixed links, in the body frame.
    pub inertia: Inertia,
    pub collisions: Vec<CollisionShape>,
}

/// What a frame stands for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FrameKind {
    /// The frame of a body (a moving URDF link).
    Body,
    /// A URDF link attached by fixed joints and merged into its body.
    FixedLink,
    /// A contact surface from the description file (z axis: into the robot; see `description`).
    Surface,
}

/// A frame rigidly attached to a body.
#[derive(Clone, Debug, PartialEq)]
pub struct Frame {
    pub name: String,
    pub body: usize,
    pub pose_body_frame: Isometry3<f64>,
    pub kind: FrameKind,
}

/// Index of a frame in [`RobotModel::frames`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct FrameId(pub usize);

/// The immutable model. Build it with [`crate::robot::loader`]; pair it with a
/// [`crate::robot::RobotData`] workspace for the algorithms.
#[derive(Clone, Debug)]
pub struct RobotModel {
    pub(crate) name: String,
    pub(crate) source: PathBuf,
    pub(crate) bodies: Vec<Body>,
    pub(crate) frames: Vec<Frame>,
    pub(crate) frame_index: HashMap<String, usize>,
    pub(crate) nq: usize,
    pub(crate) nv: usize,
    pub(crate) gravity_world: Vector3<f64>,
}

/// Standard gravity, m/s², along −z of the world.
pub const STANDARD_GRAVITY_M_S2: f64 = 9.80665;

impl RobotModel {
    pub(crate) fn new(
        name: String,
        source: PathBuf,
        bodies: Vec<Body>,
        frames: Vec<Frame>,
        nq: usize,
        nv: usize,
    ) -> Self {
        let frame_index = frames
            .iter()
            .enumerate()
            .map(|(i, f)| (f.name.clone(), i))
            .collect();
        Self {
            name,
            source,
            bodies,
            frames,
            frame_index,
            nq,
            nv,
            gravity_world: Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_M_S2),
        }
    }

    /// Robot name from the URDF.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// File the model was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Size of the configuration vector `q`.
    pub fn nq(&self) -> usize {
        self.nq
    }

    /// Size of the velocity vector `v`.
    pub fn nv(&self) -> usize {
        self.nv
    }

    pub fn bodies(&self) -> &[Body] {
        &self.bodies
    }

    pub fn frames(&self) -> &[Frame] {
        &self.frames
    }

    /// Gravity acceleration in the world frame, m/s².
    pub fn gravity_world(&self) -> Vector3<f64> {
        self.gravity_world
    }

    /// Whether the root is a floating base (`q` starts with position and quaternion).
    pub fn has_floating_base(&self) -> bool {
        self.bodies
            .first()
            .is_some_and(|b| b.joint.joint_type == JointType::Floating)
    }

    pub fn frame_id(&self, name: &str) -> Option<FrameId> {
        self.frame_index.get(name).copied().map(FrameId)
    }

    pub fn frame(&self, id: FrameId) -> &Frame {
        &self.frames[id.0]
    }

    /// Body index of a moving URDF link.
    pub fn body_index(&self, link: &str) -> Option<usize> {
        self.bodies.iter().position(|b| b.name == link)
    }

    /// The joint named `name` with its body index.
    pub fn joint(&self, name: &str) -> Option<(usize, &Joint)> {
        self.bodies
            .iter()
            .enumerate()
            .find(|(_, b)| b.joint.name == name)
            .map(|(i, b)| (i, &b.joint))
    }

    /// Joints that own a coordinate (not mimic, not the root), in `v` order.
    pub fn actuated_joints(&self) -> impl Iterator<Item = &Joint> {
        self.bodies
            .iter()
            .map(|b| &b.joint)
            .filter(|j| j.is_one_dof() && j.mimic.is_none())
    }

    /// Total mass, kg.
    pub fn total_mass_kg(&self) -> f64 {
        self.bodies.iter().map(|b| b.inertia.mass_kg).sum()
    }

    /// Whether any collision shape is a mesh that could not be converted to a convex hull.
    pub fn has_mesh_collisions(&self) -> bool {
        self.bodies.iter().flat_map(|b| &b.collisions).any(|c| {
            matches!(
                c.geometry,
                Geometry::Mesh {
                    needs_convex_hull: true,
                    ..
                }
            )
        })
    }

    /// A copy of the model with more frames (for example contact surfaces). Names must be new.
    pub fn with_frames(&self, extra: Vec<Frame>) -> Result<RobotModel, String> {
        let mut frames = self.frames.clone();
        for f in extra {
            if self.frame_index.contains_key(&f.name) || frames.iter().any(|g| g.name == f.name) {
                return Err(format!("frame `{}` already exists", f.name));
            }
            if f.body >= self.bodies.len() {
                return Err(format!("frame `{}`: no body {}", f.name, f.body));
            }
            frames.push(f);
        }
        let mut model = RobotModel::new(
            self.name.clone(),
            self.source.clone(),
            self.bodies.clone(),
            frames,
            self.nq,
            self.nv,
        );
        model.gravity_world = self.gravity_world;
        Ok(model)
    }
}

impl Joint {
    /// Motion subspace column `k` in the body frame (Featherstone 2008, ch. 4, joint models), for the
    /// coordinate order of [`crate::robot::configuration`]: a floating joint's columns are the
    /// linear velocity (k = 0..3) then the angular velocity (k = 3..6), both in the body frame.
    #[inline]
    pub fn motion_subspace(&self, k: usize) -> super::spatial::Motion {
        use super::spatial::Motion;
        match self.joint_type {
            JointType::Revolute | JointType::Continuous => Motion::new(self.axis, Vector3::zeros()),
            JointType::Prismatic => Motion::new(Vector3::zeros(), self.axis),
            JointType::Floating => {
                let mut e = Vector3::zeros();
                e[k % 3] = 1.0;
                if k < 3 {
                    Motion::new(Vector3::zeros(), e)
                } else {
                    Motion::new(e, Vector3::zeros())
                }
            }
            JointType::Fixed => Motion::ZERO,
        }
    }

    /// Number of motion columns of the joint (6, 1 — also for a mimic joint — or 0).
    #[inline]
    pub fn motion_dim(&self) -> usize {
        match self.joint_type {
            JointType::Floating => 6,
            JointType::Fixed => 0,
            _ => 1,
        }
    }
}
