//! Builds a [`RobotModel`] from a URDF (parsed by urdf-rs) without ever panicking on bad input.

use std::collections::HashMap;
use std::fmt;
use std::path::{Path, PathBuf};

use nalgebra::{Isometry3, Matrix3, SymmetricEigen, Translation3, UnitQuaternion, Vector3};

use super::collision::convex_hull_vertices;
use super::error::RobotError;
use super::mesh::{read_mesh_vertices, resolve_mesh_path, MeshError};
use super::model::{
    Body, CollisionShape, Frame, FrameKind, Geometry, Joint, JointLimits, JointType, Mimic,
    RobotModel,
};
use super::spatial::Inertia;

/// How the root link is attached to the world.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum BaseType {
    /// Free-flying root (a humanoid): position + unit quaternion in `q`.
    #[default]
    Floating,
    /// Root welded to the world at the identity (an arm on a table).
    Fixed,
}

/// Options of the loader.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LoadOptions {
    pub base: BaseType,
}

/// Something odd but usable in the input (for example a link without inertial).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct LoadWarning {
    /// The URDF element concerned, e.g. ``link `head` ``.
    pub element: String,
    pub message: String,
    /// For a collision mesh that was not converted: the typed cause (also in `message`).
    pub mesh_error: Option<MeshError>,
}

impl LoadWarning {
    /// A warning without a typed cause.
    pub fn new(element: impl Into<String>, message: impl Into<String>) -> Self {
        Self {
            element: element.into(),
            message: message.into(),
            mesh_error: None,
        }
    }
}

impl fmt::Display for LoadWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.element, self.message)
    }
}

/// A model together with the warnings met while building it.
#[derive(Clone, Debug)]
pub struct LoadedModel {
    pub model: RobotModel,
    pub warnings: Vec<LoadWarning>,
}

/// Reads and builds the model of the URDF file at `path`.
pub fn load_urdf_file(path: &Path, options: &LoadOptions) -> Result<LoadedModel, RobotError> {
    let xml = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
        file: path.to_path_buf(),
        source,
    })?;
    load_urdf_str(&xml, path, options)
}

/// Builds the model of a URDF given as text; `file` names it in messages, and relative collision
/// mesh paths are resolved against its folder ([`crate::robot::mesh`]).
pub fn load_urdf_str(
    xml: &str,
    file: &Path,
    options: &LoadOptions,
) -> Result<LoadedModel, RobotError> {
    // urdf-rs reports bad XML as errors; the unwind guard is a second line of defence so that
    // no input can abort the caller through a parser bug.
    let parsed = std::panic::catch_unwind(|| urdf_rs::read_from_string(xml)).map_err(|_| {
        RobotError::UrdfSyntax {
            file: file.to_path_buf(),
            message: "the URDF parser failed on this input".into(),
        }
    })?;
    let robot = parsed.map_err(|e| RobotError::UrdfSyntax {
        file: file.to_path_buf(),
        message: e.to_string(),
    })?;
    model_from_urdf(&robot, file, options)
}

/// Builds the model of an already parsed URDF.
pub fn model_from_urdf(
    robot: &urdf_rs::Robot,
    file: &Path,
    options: &LoadOptions,
) -> Result<LoadedModel, RobotError> {
    Builder {
        robot,
        file: file.to_path_buf(),
        warnings: Vec::new(),
    }
    .build(options)
}

struct Builder<'a> {
    robot: &'a urdf_rs::Robot,
    file: PathBuf,
    warnings: Vec<LoadWarning>,
}

/// What the depth-first walk has to do when it reaches a link.
enum Visit {
    Root,
    /// A moving joint: start a new body under `parent_body`.
    Moving {
        parent_body: usize,
        pose_parent_joint: Isometry3<f64>,
        joint: usize,
    },
    /// A fixed joint: merge into `body` at `pose_body_link`.
    Fixed {
        body: usize,
        pose_body_link: Isometry3<f64>,
    },
}

impl<'a> Builder<'a> {
    fn err_invalid(&self, element: String, problem: impl Into<String>) -> RobotError {
        RobotError::Invalid {
            file: self.file.clone(),
            element,
            problem: problem.into(),
        }
    }

    fn finite(&self, element: &str, field: &'static str, values: &[f64]) -> Result<(), RobotError> {
        if values.iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(RobotError::NonFinite {
                file: self.file.clone(),
                element: element.to_string(),
                field,
            })
        }
    }

    fn pose(&self, element: &str, pose: &urdf_rs::Pose) -> Result<Isometry3<f64>, RobotError> {
        self.finite(element, "origin xyz", &pose.xyz.0)?;
        self.finite(element, "origin rpy", &pose.rpy.0)?;
        let [x, y, z] = pose.xyz.0;
        let [roll, pitch, yaw] = pose.rpy.0;
        // URDF: R = Rz(yaw) Ry(pitch) Rx(roll), which is nalgebra's from_euler_angles.
        Ok(Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(roll, pitch, yaw),
        ))
    }

    fn check_names(&self) -> Result<HashMap<&'a str, usize>, RobotError> {
        let mut links = HashMap::new();
        for (i, l) in self.robot.links.iter().enumerate() {
            if links.insert(l.name.as_str(), i).is_some() {
                return Err(RobotError::DuplicateName {
                    file: self.file.clone(),
                    kind: "link",
                    name: l.name.clone(),
                });
            }
        }
        let mut joints = HashMap::new();
        for j in &self.robot.joints {
            if joints.insert(j.name.as_str(), ()).is_some() {
                return Err(RobotError::DuplicateName {
                    file: self.file.clone(),
                    kind: "joint",
                    name: j.name.clone(),
                });
            }
        }
        Ok(links)
    }

    /// Parent joint of every link, after checking links exist and each has at most one parent.
    fn parent_joints(
        &self,
        link_index: &HashMap<&str, usize>,
    ) -> Result<Vec<Option<usize>>, RobotError> {
        let mut parent_joint: Vec<Option<usize>> = vec![None; self.robot.links.len()];
        for (ji, j) in self.robot.joints.iter().enumerate() {
            let missing = |role, link: &str| RobotError::MissingLink {
                file: self.file.clone(),
                joint: j.name.clone(),
                role,
                link: link.to_string(),
            };
            let _parent = *link_index
                .get(j.parent.link.as_str())
                .ok_or_else(|| missing("parent", &j.parent.link))?;
            let child = *link_index
                .get(j.child.link.as_str())
                .ok_or_else(|| missing("child", &j.child.link))?;
            if j.parent.link == j.child.link {
                return Err(RobotError::Cycle {
                    file: self.file.clone(),
                    link: j.child.link.clone(),
                    joint: j.name.clone(),
                });
            }
            if let Some(first) = parent_joint[child] {
                return Err(RobotError::TwoParents {
                    file: self.file.clone(),
                    link: j.child.link.clone(),
                    first_joint: self.robot.joints[first].name.clone(),
                    second_joint: j.name.clone(),
                });
            }
            parent_joint[child] = Some(ji);
        }
        Ok(parent_joint)
    }

    /// A link on a cycle, found by following parents from `start` (whose chain never reaches a root).
    fn cycle_error(
        &self,
        start: usize,
        parent_joint: &[Option<usize>],
        link_index: &HashMap<&str, usize>,
    ) -> RobotError {
        let mut seen = vec![false; parent_joint.len()];
        let mut link = start;
        while !seen[link] {
            seen[link] = true;
            match parent_joint[link] {
                Some(j) => {
                    link = link_index
                        .get(self.robot.joints[j].parent.link.as_str())
                        .copied()
                        .unwrap_or(link);
                }
                None => break,
            }
        }
        let joint = parent_joint[link]
            .map(|j| self.robot.joints[j].name.clone())
            .unwrap_or_default();
        RobotError::Cycle {
            file: self.file.clone(),
            link: self.robot.links[link].name.clone(),
            joint,
        }
    }

    /// Inertia of a link in its own frame. `starts_body`: the link is the root or the child of a moving
    /// joint; a massless link merged through a fixed joint is a plain frame and raises no warning.
    fn link_inertia(
        &mut self,
        link: &urdf_rs::Link,
        starts_body: bool,
    ) -> Result<Inertia, RobotError> {
        let element = format!("link `{}` inertial", link.name);
        let inertial = &link.inertial;
        let m = inertial.mass.value;
        let i = &inertial.inertia;
        self.finite(&element, "mass", &[m])?;
        self.finite(
            &element,
            "inertia",
            &[i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz],
        )?;
        let pose = self.pose(&element, &inertial.origin)?;
        if m < 0.0 {
            return Err(self.err_invalid(element, format!("negative mass {m} kg")));
        }
        let rotational_principal = Matrix3::new(
            i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
        );
        if m == 0.0 {
            if rotational_principal.norm() > 0.0 {
                self.warnings.push(LoadWarning::new(
                    element,
                    "zero mass with a non-zero inertia: the inertia is ignored",
                ));
            } else if starts_body {
                self.warnings.push(LoadWarning::new(
                    format!("link `{}`", link.name),
                    "no inertial (or zero mass): treated as a massless body",
                ));
            }
            return Ok(Inertia::ZERO);
        }
        let eig = SymmetricEigen::new(rotational_principal).eigenvalues;
        let scale = eig.amax().max(f64::MIN_POSITIVE);
        if eig.iter().any(|&e| e < -1e-12 * scale) {
            return Err(self.err_invalid(
                element,
                format!("inertia matrix is not positive semi-definite (eigenvalues {eig:?})"),
            ));
        }
        let (a, b, c) = (eig[0], eig[1], eig[2]);
        let tol = 1e-9 * scale;
        if a + b < c - tol || a + c < b - tol || b + c < a - tol {
            self.warnings.push(LoadWarning::new(
                element.clone(),
                format!("principal moments {eig:?} violate the triangle inequality"),
            ));
        }
        let rot = *pose.rotation.to_rotation_matrix().matrix();
        Ok(Inertia::from_com(
            m,
            pose.translation.vector,
            rot * rotational_principal * rot.transpose(),
        ))
    }

    /// A URDF geometry as ours; a mesh is returned unconverted ([`Geometry::Mesh`]).
    fn geometry(&self, element: &str, g: &urdf_rs::Geometry) -> Result<Geometry, RobotError> {
        let positive = |field: &'static str, v: f64| -> Result<f64, RobotError> {
            self.finite(element, field, &[v])?;
            if v < 0.0 {
                return Err(self.err_invalid(element.to_string(), format!("negative {field} {v}")));
            }
            Ok(v)
        };
        Ok(match g {
            urdf_rs::Geometry::Box { size } => {
                for &s in size.0.iter() {
                    positive("box size", s)?;
                }
                Geometry::Box {
                    half_extents_m: Vector3::from(size.0) * 0.5,
                }
            }
            urdf_rs::Geometry::Cylinder { radius, length } => Geometry::Cylinder {
                radius_m: positive("radius", *radius)?,
                length_m: positive("length", *length)?,
            },
            urdf_rs::Geometry::Capsule { radius, length } => Geometry::Capsule {
                radius_m: positive("radius", *radius)?,
                length_m: positive("length", *length)?,
            },
            urdf_rs::Geometry::Sphere { radius } => Geometry::Sphere {
                radius_m: positive("radius", *radius)?,
            },
            urdf_rs::Geometry::Mesh { filename, scale } => {
                let scale = scale.map(|s| s.0).unwrap_or([1.0, 1.0, 1.0]);
                self.finite(element, "mesh scale", &scale)?;
                Geometry::Mesh {
                    path: filename.clone(),
                    scale: Vector3::from(scale),
                    needs_convex_hull: true,
                }
            }
        })
    }

    /// The convex hull of a mesh file named in the URDF (resolved against the URDF's folder, see
    /// [`crate::robot::mesh`]). On failure, the resolved path (when there is one) and the cause.
    fn mesh_hull(
        &self,
        filename: &str,
        scale: &Vector3<f64>,
    ) -> Result<Geometry, (Option<PathBuf>, MeshError)> {
        let path = resolve_mesh_path(filename, &self.file).map_err(|e| (None, e))?;
        let points = read_mesh_vertices(&path, scale).map_err(|e| (Some(path.clone()), e))?;
        let count = points.len();
        let vertices_m =
            convex_hull_vertices(&points).ok_or((Some(path), MeshError::Degenerate { count }))?;
        Ok(Geometry::ConvexHull {
            mesh: filename.to_string(),
            vertices_m,
        })
    }

    /// Fallback for a collision mesh that could not be read: the first of the link's visuals that is a
    /// valid primitive or a mesh that reads, at the visual's origin; its description for the warning.
    fn visual_fallback(&self, link: &urdf_rs::Link) -> Option<(Isometry3<f64>, Geometry, String)> {
        link.visual.iter().enumerate().find_map(|(k, v)| {
            let element = format!("link `{}` visual {}", link.name, k);
            let pose = self.pose(&element, &v.origin).ok()?;
            let geometry = match self.geometry(&element, &v.geometry).ok()? {
                Geometry::Mesh { path, scale, .. } => self.mesh_hull(&path, &scale).ok()?,
                primitive => primitive,
            };
            let kind = match &geometry {
                Geometry::Box { .. } => "box",
                Geometry::Cylinder { .. } => "cylinder",
                Geometry::Sphere { .. } => "sphere",
                Geometry::Capsule { .. } => "capsule",
                Geometry::ConvexHull { .. } | Geometry::Mesh { .. } => "mesh's convex hull",
            };
            Some((pose, geometry, format!("visual {k} ({kind})")))
        })
    }

    /// Collision shapes of a link in the body frame. A mesh becomes its convex hull; a mesh that
    /// cannot be read gives a warning and the visual fallback, or stays an unconverted
    /// [`Geometry::Mesh`] (no collision shape) when there is none.
    fn link_collisions(
        &mut self,
        link: &urdf_rs::Link,
        pose_body_link: &Isometry3<f64>,
    ) -> Result<Vec<CollisionShape>, RobotError> {
        let mut shapes = Vec::with_capacity(link.collision.len());
        for (k, c) in link.collision.iter().enumerate() {
            let element = format!("link `{}` collision {}", link.name, k);
            let mut pose = self.pose(&element, &c.origin)?;
            let mut geometry = self.geometry(&element, &c.geometry)?;
            if let Geometry::Mesh { path, scale, .. } = &geometry {
                match self.mesh_hull(path, scale) {
                    Ok(hull) => geometry = hull,
                    Err((resolved, error)) => {
                        let resolved = resolved
                            .map(|p| format!(" ({})", p.display()))
                            .unwrap_or_default();
                        let mut message = format!("collision mesh `{path}`{resolved}: {error}; ");
                        match self.visual_fallback(link) {
                            Some((pose_visual, fallback, what)) => {
                                message.push_str(&format!("using the link's {what} instead"));
                                pose = pose_visual;
                                geometry = fallback;
                            }
                            None => message.push_str(
                                "no usable visual: the link has no collision shape from it",
                            ),
                        }
                        self.warnings.push(LoadWarning {
                            element: element.clone(),
                            message,
                            mesh_error: Some(error),
                        });
                    }
                }
            }
            shapes.push(CollisionShape {
                link: link.name.clone(),
                pose_body_shape: pose_body_link * pose,
                geometry,
            });
        }
        Ok(shapes)
    }

    fn joint_model(&mut self, j: &urdf_rs::Joint) -> Result<Joint, RobotError> {
        let element = format!("joint `{}`", j.name);
        let joint_type = match j.joint_type {
            urdf_rs::JointType::Revolute => JointType::Revolute,
            urdf_rs::JointType::Continuous => JointType::Continuous,
            urdf_rs::JointType::Prismatic => JointType::Prismatic,
            urdf_rs::JointType::Fixed => JointType::Fixed,
            urdf_rs::JointType::Floating
            | urdf_rs::JointType::Planar
            | urdf_rs::JointType::Spherical => {
                return Err(self.err_invalid(
                    element,
                    format!(
                        "joint type {:?} is not supported below the root",
                        j.joint_type
                    ),
                ))
            }
        };
        self.finite(&element, "axis", &j.axis.xyz.0)?;
        let axis = Vector3::from(j.axis.xyz.0);
        let norm = axis.norm();
        if joint_type != JointType::Fixed && norm < 1e-9 {
            return Err(self.err_invalid(element, "zero joint axis"));
        }
        let l = &j.limit;
        self.finite(&element, "limit lower/upper", &[l.lower, l.upper])?;
        if l.velocity.is_nan() || l.effort.is_nan() {
            return Err(RobotError::NonFinite {
                file: self.file.clone(),
                element,
                field: "limit velocity/effort",
            });
        }
        let mut limits = JointLimits::NONE;
        if matches!(joint_type, JointType::Revolute | JointType::Prismatic) {
            if l.lower > l.upper {
                return Err(self.err_invalid(
                    element,
                    format!("limit lower {} > upper {}", l.lower, l.upper),
                ));
            }
            limits.lower = l.lower;
            limits.upper = l.upper;
        }
        if joint_type != JointType::Fixed {
            if l.velocity > 0.0 {
                limits.velocity = l.velocity;
            } else {
                self.warnings.push(LoadWarning::new(
                    element.clone(),
                    "no positive velocity limit: treated as unlimited",
                ));
            }
            if l.effort > 0.0 {
                limits.effort = l.effort;
            }
        }
        let mimic = match &j.mimic {
            None => None,
            Some(m) => {
                let multiplier = m.multiplier.unwrap_or(1.0);
                let offset = m.offset.unwrap_or(0.0);
                self.finite(&element, "mimic multiplier/offset", &[multiplier, offset])?;
                // The master's body is resolved once all bodies exist.
                Some(Mimic {
                    master_body: usize::MAX,
                    multiplier,
                    offset,
                })
            }
        };
        Ok(Joint {
            name: j.name.clone(),
            joint_type,
            axis: if norm > 0.0 { axis / norm } else { axis },
            idx_q: 0,
            idx_v: 0,
            nq: 0,
            nv: 0,
            scale: 1.0,
            offset: 0.0,
            mimic,
            limits,
        })
    }

    fn build(mut self, options: &LoadOptions) -> Result<LoadedModel, RobotError> {
        let robot = self.robot;
        if robot.links.is_empty() {
            return Err(RobotError::Empty { file: self.file });
        }
        let link_index = self.check_names()?;
        let parent_joint = self.parent_joints(&link_index)?;
        let roots: Vec<usize> = (0..robot.links.len())
            .filter(|&l| parent_joint[l].is_none())
            .collect();
        if roots.len() > 1 {
            return Err(RobotError::MultipleRoots {
                file: self.file,
                roots: roots.iter().map(|&l| robot.links[l].name.clone()).collect(),
            });
        }
        let Some(&root) = roots.first() else {
            return Err(self.cycle_error(0, &parent_joint, &link_index));
        };
        let mut children: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
        for (ji, j) in robot.joints.iter().enumerate() {
            if let Some(&p) = link_index.get(j.parent.link.as_str()) {
                children[p].push(ji);
            }
        }

        let mut bodies: Vec<Body> = Vec::new();
        let mut frames: Vec<Frame> = Vec::new();
        let mut visited = vec![false; robot.links.len()];
        let mut stack: Vec<(usize, Visit)> = vec![(root, Visit::Root)];
        while let Some((link_i, visit)) = stack.pop() {
            visited[link_i] = true;
            let link = &robot.links[link_i];
            let starts_body = !matches!(visit, Visit::Fixed { .. });
            let (body, pose_body_link) = match visit {
                Visit::Root => {
                    let joint_type = match options.base {
                        BaseType::Floating => JointType::Floating,
                        BaseType::Fixed => JointType::Fixed,
                    };
                    bodies.push(Body {
                        name: link.name.clone(),
                        parent: None,
                        pose_parent_joint: Isometry3::identity(),
                        joint: Joint {
                            name: "root".into(),
                            joint_type,
                            axis: Vector3::zeros(),
                            idx_q: 0,
                            idx_v: 0,
                            nq: 0,
                            nv: 0,
                            scale: 1.0,
                            offset: 0.0,
                            mimic: None,
                            limits: JointLimits::NONE,
                        },
                        inertia: Inertia::ZERO,
                        collisions: Vec::new(),
                    });
                    (0, Isometry3::identity())
                }
                Visit::Moving {
                    parent_body,
                    pose_parent_joint,
                    joint,
                } => {
                    let joint = self.joint_model(&robot.joints[joint])?;
                    bodies.push(Body {
                        name: link.name.clone(),
                        parent: Some(parent_body),
                        pose_parent_joint,
                        joint,
                        inertia: Inertia::ZERO,
                        collisions: Vec::new(),
                    });
                    (bodies.len() - 1, Isometry3::identity())
                }
                Visit::Fixed {
                    body,
                    pose_body_link,
                } => (body, pose_body_link),
            };
            let inertia = self.link_inertia(link, starts_body)?;
            let rot = *pose_body_link.rotation.to_rotation_matrix().matrix();
            let inertia_body = inertia.to_parent(&rot, &pose_body_link.translation.vector);
            let collisions = self.link_collisions(link, &pose_body_link)?;
            let b = &mut bodies[body];
            b.inertia = b.inertia.add(&inertia_body);
            b.collisions.extend(collisions);
            frames.push(Frame {
                name: link.name.clone(),
                body,
                pose_body_frame: pose_body_link,
                kind: if pose_body_link == Isometry3::identity() && bodies[body].name == link.name {
                    FrameKind::Body
                } else {
                    FrameKind::FixedLink
                },
            });
            // Reverse so that children are numbered in the order of the URDF's joints.
            for &ji in children[link_i].iter().rev() {
                let j = &robot.joints[ji];
                let element = format!("joint `{}`", j.name);
                let origin = self.pose(&element, &j.origin)?;
                let Some(&child) = link_index.get(j.child.link.as_str()) else {
                    continue;
                };
                if visited[child] {
                    return Err(self.cycle_error(child, &parent_joint, &link_index));
                }
                let visit = if j.joint_type == urdf_rs::JointType::Fixed {
                    Visit::Fixed {
                        body,
                        pose_body_link: pose_body_link * origin,
                    }
                } else {
                    Visit::Moving {
                        parent_body: body,
                        pose_parent_joint: pose_body_link * origin,
                        joint: ji,
                    }
                };
                stack.push((child, visit));
            }
        }
        if let Some(unreached) = visited.iter().position(|v| !v) {
            return Err(self.cycle_error(unreached, &parent_joint, &link_index));
        }
        let (nq, nv) = self.assign_coordinates(&mut bodies)?;
        let name = robot.name.clone();
        Ok(LoadedModel {
            model: RobotModel::new(name, self.file, bodies, frames, nq, nv),
            warnings: self.warnings,
        })
    }

    /// Gives every non-mimic joint its slots in `q` and `v`, then points mimic joints at their masters.
    fn assign_coordinates(&self, bodies: &mut [Body]) -> Result<(usize, usize), RobotError> {
        let (mut nq, mut nv) = (0, 0);
        for b in bodies.iter_mut() {
            let j = &mut b.joint;
            match j.joint_type {
                JointType::Floating => {
                    (j.idx_q, j.idx_v, j.nq, j.nv) = (nq, nv, 7, 6);
                    nq += 7;
                    nv += 6;
                }
                JointType::Fixed => {}
                _ if j.mimic.is_none() => {
                    (j.idx_q, j.idx_v, j.nq, j.nv) = (nq, nv, 1, 1);
                    nq += 1;
                    nv += 1;
                }
                _ => {}
            }
        }
        for i in 0..bodies.len() {
            let Some(mimic) = bodies[i].joint.mimic.clone() else {
                continue;
            };
            let element = format!("joint `{}` mimic", bodies[i].joint.name);
            let master_name = self
                .robot
                .joints
                .iter()
                .find(|j| j.name == bodies[i].joint.name)
                .and_then(|j| j.mimic.as_ref())
                .map(|m| m.joint.clone())
                .unwrap_or_default();
            let Some(master) = bodies.iter().position(|b| b.joint.name == master_name) else {
                return Err(self.err_invalid(
                    element,
                    format!("master joint `{master_name}` is not a moving joint of this robot"),
                ));
            };
            let mj = &bodies[master].joint;
            if mj.mimic.is_some() || !mj.is_one_dof() {
                return Err(self.err_invalid(
                    element,
                    format!("master joint `{master_name}` must be a one-DoF joint that is not itself a mimic"),
                ));
            }
            let (idx_q, idx_v) = (mj.idx_q, mj.idx_v);
            let j = &mut bodies[i].joint;
            j.idx_q = idx_q;
            j.idx_v = idx_v;
            j.scale = mimic.multiplier;
            j.offset = mimic.offset;
            j.mimic = Some(Mimic {
                master_body: master,
                ..mimic
            });
        }
        Ok((nq, nv))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::configuration::neutral;
    use crate::robot::data::RobotData;
    use crate::robot::fk::forward_kinematics;
    use crate::robot::test_util::hrp4_description_path;

    fn hrp4_urdf() -> PathBuf {
        hrp4_description_path().with_file_name("hrp4.urdf")
    }

    fn load(xml: &str) -> Result<LoadedModel, RobotError> {
        load_urdf_str(xml, Path::new("test.urdf"), &LoadOptions::default())
    }

    const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

    fn two_links(joint: &str) -> String {
        format!(
            r#"<robot name="t"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>{joint}</robot>"#
        )
    }

    #[test]
    fn shipped_model_has_34_dof_and_39_kg() {
        let loaded = load_urdf_file(&hrp4_urdf(), &LoadOptions::default()).expect("loads");
        let model = &loaded.model;
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        assert_eq!(model.actuated_joints().count(), 34);
        assert_eq!((model.nq(), model.nv()), (7 + 34, 6 + 34));
        assert!((model.total_mass_kg() - 39.0).abs() < 1e-9);
        assert!(!model.has_mesh_collisions());
        let (_, mimic) = model.joint("R_HAND_J1_DIST").expect("mimic joint");
        assert_eq!(mimic.scale, 0.8);
        assert_eq!(
            mimic.idx_v,
            model.joint("R_HAND_J1").expect("master").1.idx_v
        );
    }

    #[test]
    fn shipped_model_stands_1_51_m_tall() {
        let model = load_urdf_file(&hrp4_urdf(), &LoadOptions::default())
            .expect("loads")
            .model;
        let mut data = RobotData::new(&model);
        forward_kinematics(&model, &mut data, &neutral(&model));
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (i, body) in model.bodies().iter().enumerate() {
            for shape in &body.collisions {
                let pose = data.pose_world_body[i] * shape.pose_body_shape;
                let c = pose.translation.vector;
                let rot = pose.rotation.to_rotation_matrix();
                // Half-height of the shape along world z.
                let half_z = match &shape.geometry {
                    Geometry::Box { half_extents_m } => (0..3)
                        .map(|k| (rot[(2, k)] * half_extents_m[k]).abs())
                        .sum(),
                    Geometry::Sphere { radius_m } => *radius_m,
                    Geometry::Cylinder { radius_m, length_m } => {
                        let az = rot[(2, 2)].abs();
                        az * length_m / 2.0 + (1.0 - az * az).max(0.0).sqrt() * radius_m
                    }
                    other => panic!("unexpected shape {other:?}"),
                };
                lo = lo.min(c.z - half_z);
                hi = hi.max(c.z + half_z);
            }
        }
        let height = hi - lo;
        assert!((height - 1.51).abs() < 1e-9, "height {height}");
        // The sole is the lowest point.
        let sole = data.pose_world_frame(model.frame_id("r_sole").expect("sole"));
        assert!((sole.translation.z - lo).abs() < 1e-12);
    }

    /// Truncated and corrupted copies of the shipped URDF: an error or a model, never a panic.
    #[test]
    fn mangled_urdfs_never_panic() {
        let text = std::fs::read_to_string(hrp4_urdf()).expect("shipped URDF");
        let mut rng = crate::robot::test_util::Rng::new(7);
        for _ in 0..40 {
            let cut = (rng.next_u64() as usize) % text.len();
            let truncated: String = text.chars().take(cut).collect();
            let _ = load(&truncated);
            // Replace a number or a name by garbage.
            let at = (rng.next_u64() as usize) % text.len();
            let mut mangled: String = text.chars().take(at).collect();
            mangled.push_str(["nan", "-1e400", "x", "\"", "0 0 0", "<", "/>"][at % 7]);
            mangled.extend(text.chars().skip(at + 3));
            let _ = load(&mangled);
        }
    }

    #[test]
    fn broken_xml_is_a_syntax_error() {
        let e = load(r#"<robot name="t"><link name="a"></robot>"#).unwrap_err();
        assert!(matches!(e, RobotError::UrdfSyntax { .. }), "{e}");
        assert!(e.to_string().starts_with("test.urdf: "), "{e}");
        let e = load("not xml at all").unwrap_err();
        assert!(matches!(e, RobotError::UrdfSyntax { .. }), "{e}");
    }

    #[test]
    fn joint_naming_a_missing_link_is_named() {
        let e = load(&two_links(
            r#"<joint name="j" type="fixed"><parent link="a"/><child link="ghost"/></joint>"#,
        ))
        .unwrap_err();
        match &e {
            RobotError::MissingLink {
                joint, link, role, ..
            } => {
                assert_eq!(
                    (joint.as_str(), link.as_str(), *role),
                    ("j", "ghost", "child")
                );
            }
            other => panic!("{other}"),
        }
        assert!(e.to_string().contains("`ghost`") && e.to_string().contains("`j`"));
    }

    #[test]
    fn cycle_is_detected() {
        let xml = two_links(
            r#"<joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
               <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint>"#,
        );
        let e = load(&xml).unwrap_err();
        assert!(matches!(e, RobotError::Cycle { .. }), "{e}");
        // A cycle beside a proper root.
        let xml = r#"<robot name="t"><link name="root"/><link name="a"/><link name="b"/>
               <joint name="ab" type="fixed"><parent link="a"/><child link="b"/></joint>
               <joint name="ba" type="fixed"><parent link="b"/><child link="a"/></joint></robot>"#;
        match load(xml).unwrap_err() {
            RobotError::Cycle { link, .. } => assert!(link == "a" || link == "b"),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn two_parents_and_two_roots_are_rejected() {
        let xml = r#"<robot name="t"><link name="a"/><link name="b"/><link name="c"/>
               <joint name="ac" type="fixed"><parent link="a"/><child link="c"/></joint>
               <joint name="bc" type="fixed"><parent link="b"/><child link="c"/></joint></robot>"#;
        match load(xml).unwrap_err() {
            RobotError::TwoParents {
                link,
                first_joint,
                second_joint,
                ..
            } => {
                assert_eq!(
                    (link.as_str(), first_joint.as_str(), second_joint.as_str()),
                    ("c", "ac", "bc")
                );
            }
            other => panic!("{other}"),
        }
        let xml = r#"<robot name="t"><link name="a"/><link name="b"/></robot>"#;
        assert!(matches!(
            load(xml).unwrap_err(),
            RobotError::MultipleRoots { .. }
        ));
        let xml = r#"<robot name="t"></robot>"#;
        assert!(matches!(load(xml).unwrap_err(), RobotError::Empty { .. }));
    }

    #[test]
    fn nan_values_are_rejected_with_their_element() {
        let xml = two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
               <origin xyz="0 nan 0"/><axis xyz="0 0 1"/>
               <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        );
        match load(&xml).unwrap_err() {
            RobotError::NonFinite { element, field, .. } => {
                assert_eq!((element.as_str(), field), ("joint `j`", "origin xyz"));
            }
            other => panic!("{other}"),
        }
        let xml = r#"<robot name="t"><link name="a"><inertial><mass value="NaN"/>
            <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#;
        match load(xml).unwrap_err() {
            RobotError::NonFinite { element, .. } => assert_eq!(element, "link `a` inertial"),
            other => panic!("{other}"),
        }
    }

    #[test]
    fn bad_values_are_invalid() {
        let zero_axis = two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
               <axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#,
        );
        assert!(
            matches!(load(&zero_axis).unwrap_err(), RobotError::Invalid { element, .. } if element == "joint `j`")
        );
        let bad_mimic = two_links(
            r#"<joint name="j" type="revolute"><parent link="a"/><child link="b"/>
               <axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>
               <mimic joint="nobody"/></joint>"#,
        );
        assert!(matches!(
            load(&bad_mimic).unwrap_err(),
            RobotError::Invalid { .. }
        ));
        let negative_eig = r#"<robot name="t"><link name="a"><inertial><mass value="1"/>
            <inertia ixx="1" ixy="2" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link></robot>"#;
        assert!(matches!(
            load(negative_eig).unwrap_err(),
            RobotError::Invalid { .. }
        ));
    }

    #[test]
    fn missing_inertial_warns_and_mesh_is_kept() {
        let xml = r#"<robot name="t"><link name="a">
              <collision><geometry><mesh filename="package://x/a.stl" scale="2 2 2"/></geometry></collision>
            </link></robot>"#;
        let loaded = load(xml).expect("loads");
        assert_eq!(loaded.model.total_mass_kg(), 0.0);
        // One for the inertial, one for the mesh file that is not there.
        assert_eq!(loaded.warnings.len(), 2, "{:?}", loaded.warnings);
        assert!(loaded.warnings[1]
            .to_string()
            .contains("package `x` not found"));
        assert_eq!(loaded.warnings[0].element, "link `a`");
        assert!(loaded.model.has_mesh_collisions());
        match &loaded.model.bodies()[0].collisions[0].geometry {
            Geometry::Mesh {
                path,
                scale,
                needs_convex_hull,
            } => {
                assert_eq!(path, "package://x/a.stl");
                assert_eq!(scale.x, 2.0);
                assert!(needs_convex_hull);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn fixed_links_merge_into_their_body() {
        let xml = format!(
            r#"<robot name="t"><link name="a">{INERTIAL}</link><link name="b">{INERTIAL}</link>
               <joint name="j" type="fixed"><parent link="a"/><child link="b"/><origin xyz="0 0 1"/></joint></robot>"#
        );
        let fixed_base = LoadOptions {
            base: BaseType::Fixed,
        };
        let model = load_urdf_str(&xml, Path::new("t"), &fixed_base)
            .expect("loads")
            .model;
        assert_eq!(model.bodies().len(), 1);
        assert_eq!((model.nq(), model.nv()), (0, 0));
        let b = model.frame(model.frame_id("b").expect("frame b"));
        assert_eq!(b.body, 0);
        assert_eq!(b.pose_body_frame.translation.z, 1.0);
        let inertia = model.bodies()[0].inertia;
        assert_eq!(inertia.mass_kg, 2.0);
        assert!((inertia.com().expect("massive").z - 0.5).abs() < 1e-15);
    }
}
