//! The simulated robot: the planner's `RobotModel` as a rapier multibody with a free-floating
//! root and force-based PD position motors, in a [`SimWorld`]; the [`Robot`] backend on it.
//!
//! The multibody is built from the model itself, not from the URDF through rapier3d-urdf, so it
//! is the very model the controller uses: one rapier link per model body (URDF fixed links are
//! merged into their moving ancestor, with their inertia and collision shapes, as in the model),
//! the joint axes, limits and efforts of the model, each body's mass, centre of mass and inertia
//! tensor from the model's (merged) spatial inertia, and the model's collision shapes.
//!
//! Joints: a revolute (prismatic) joint rotates (slides) about its model axis `a` (body frame).
//! rapier's revolute joint turns about the x axis of its joint frames, so with `Q` a rotation
//! taking x to `a`, the child's frame is `Q` and the parent's `X_T · Q` (`X_T` the joint placement
//! in the parent): at angle θ the child sits at `X_T · Q · Rx(θ) · Q⁻¹ = X_T · R_a(θ)`, the
//! model's joint motion. Mimic joints (the fingers' distal joints) get their own motor, servoed
//! to `multiplier · target(master) + offset`: they are not rigidly coupled.
//!
//! Motors (rapier `MotorModel::ForceBased`, docs/sources.md §6: the acceleration-based model
//! collapsed a biped), per joint `i`, documented in [`SimOptions`]:
//! - stiffness `k_i = effort_i / saturation_error_rad` (N·m/rad): the motor reaches the URDF
//!   effort limit at a position error of 0.02 rad by default;
//! - damping `d_i = 2 ζ √(k_i M_ii)` (N·m·s/rad), `M_ii` the joint-space inertia of the joint
//!   (diagonal of our CRBA mass matrix at half-sitting: the joint's subtree about its axis),
//!   ζ = 1 by default (critical damping of the joint alone);
//! - torque clamped to the URDF effort limit (`motor_max_force`).
//!
//! rapier solves the PD law implicitly (`combine_coefficients`), so the stiff light finger joints
//! stay stable at 1 ms. Targets are clamped into the joint limits.
//!
//! Self-collisions are off (the planner keeps postures collision-free): the robot's colliders
//! are in a collision group that meets only the environment's. With rapier's multibody
//! self-contact flag alone, the overlapping shapes of neighbouring links still made contacts,
//! and the standing robot's feet carried ±80 N of internal lateral squeeze.

use nalgebra::{DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use planner::robot::configuration::{base_pose, set_base_pose};
use planner::robot::model::FrameKind;
use planner::robot::{crba, forward_kinematics, JointType, LoadedRobot, RobotData, RobotModel};
use rapier3d::dynamics::{
    GenericJointBuilder, JointAxesMask, JointAxis, MotorModel, MultibodyJointHandle,
    MultibodyJointSet, RigidBodyBuilder, RigidBodyHandle,
};
use rapier3d::geometry::{Group, InteractionGroups, InteractionTestMode};
use rapier3d::math::{Matrix, Vector};
use rapier3d::prelude::{CoefficientCombineRule, MassProperties};

use super::convert::{from_pose, from_vector, to_pose, to_vector};
use super::environment::{shape_collider, SimEnvironment};
use super::ground_truth::{FallReason, GroundTruth, SurfaceContactTruth};
use super::options::{SimError, SimOptions};
use super::tag::ColliderTag;
use super::world::{ContactImpulse, SimWorld};
use crate::backend::{BackendError, ForceSensorReading, ImuReading, JointTargets, Robot, Sensors};
use planner::robot::collision::ShapeKind;

/// Collision group of the robot's colliders.
const ROBOT_GROUP: Group = Group::GROUP_1;
/// Collision group of the environment's colliders (see `environment.rs`).
pub(crate) const ENVIRONMENT_GROUP: Group = Group::GROUP_2;

/// One position-controlled joint of the simulated robot (actuated or mimic).
#[derive(Clone, Debug)]
pub struct JointServo {
    /// The joint's name in the model.
    pub name: String,
    /// Model body the joint moves.
    pub body: usize,
    /// Revolute (angle, rad) or prismatic (displacement, m).
    pub axis: JointAxis,
    /// Joint limits (rad or m); targets are clamped into them.
    pub lower: f64,
    pub upper: f64,
    /// Motor stiffness, N·m/rad (N/m).
    pub stiffness: f64,
    /// Motor damping, N·m·s/rad (N·s/m).
    pub damping: f64,
    /// Effort limit, N·m (N).
    pub max_effort: f64,
    /// For a mimic joint: (index of the master among the actuated joints, multiplier, offset).
    pub mimic: Option<(usize, f64, f64)>,
    handle: MultibodyJointHandle,
    link_id: usize,
    /// Offset of the joint's coordinate in rapier's generalized velocity.
    dof: usize,
}

/// A force/torque sensor: the bodies whose contacts it measures and its frame.
#[derive(Clone, Debug)]
struct SensorSpec {
    name: String,
    body: usize,
    pose_body_sensor: Isometry3<f64>,
    /// The sensor's body and every body below it.
    subtree: Vec<usize>,
}

/// A robot contact surface, for the ground truth.
#[derive(Clone, Debug)]
struct SurfaceSpec {
    name: String,
    body: usize,
    pose_body_surface: Isometry3<f64>,
    subtree: Vec<usize>,
}

/// The robot simulated in its environment: a [`Robot`] backend.
pub struct SimRobot {
    world: SimWorld,
    model: RobotModel,
    options: SimOptions,
    bodies: Vec<RigidBodyHandle>,
    actuated: Vec<JointServo>,
    mimics: Vec<JointServo>,
    joint_names: Vec<String>,
    targets_rad: Vec<f64>,
    sensor_specs: Vec<SensorSpec>,
    surface_specs: Vec<SurfaceSpec>,
    /// Bodies that may touch the environment (surface bodies and the bodies they carry).
    contact_limb: Vec<bool>,
    impulses: Vec<ContactImpulse>,
    touched: Vec<Option<ColliderTag>>,
    previous_origin_velocity_world: Vector3<f64>,
    sensors: Sensors,
    truth: GroundTruth,
    cycle: u64,
}

/// The bodies of the subtree rooted at `root` (itself included), in body order.
fn subtree(model: &RobotModel, root: usize) -> Vec<usize> {
    (0..model.bodies().len())
        .filter(|&j| {
            let mut k = Some(j);
            while let Some(b) = k {
                if b == root {
                    return true;
                }
                k = model.bodies()[b].parent;
            }
            false
        })
        .collect()
}

fn model_error(element: impl Into<String>, problem: impl Into<String>) -> SimError {
    SimError::Model {
        element: element.into(),
        problem: problem.into(),
    }
}

/// Refuses a model with a body that has mass or a contact surface but no collision shape (a
/// mesh that could not be read): its collider would be missing and the robot would fall through
/// the floor, or stand on nothing, silently.
fn refuse_shape_gaps(model: &RobotModel) -> Result<(), SimError> {
    let gaps: Vec<_> = planner::robot::check_gaps::bodies_without_collision(model)
        .into_iter()
        .filter(|g| g.is_error())
        .collect();
    if gaps.is_empty() {
        return Ok(());
    }
    let list: Vec<String> = gaps.iter().map(|g| g.to_string()).collect();
    Err(model_error(
        format!("{} collision shapes", model.source().display()),
        format!(
            "{} bod{} would have no collider in the simulation: {} (see the loader's warnings and `planner robot check`)",
            gaps.len(),
            if gaps.len() == 1 { "y" } else { "ies" },
            list.join("; ")
        ),
    ))
}

/// Mass, centre of mass and inertia about it of a model body, from its spatial inertia.
fn mass_properties(model: &RobotModel, body: usize) -> Result<MassProperties, SimError> {
    let b = &model.bodies()[body];
    let m = b.inertia.mass_kg;
    if !(m.is_finite() && m > 0.0) {
        return Err(model_error(
            format!("link {}", b.name),
            format!("a simulated link needs a mass > 0 kg, got {m}"),
        ));
    }
    let c = b.inertia.first_moment / m;
    // Parallel-axis theorem: I_c = I_o − m (|c|² 1 − c cᵀ).
    let i_c: Matrix3<f64> =
        b.inertia.rotational_origin - m * (Matrix3::identity() * c.dot(&c) - c * c.transpose());
    let ok = i_c.iter().all(|v| v.is_finite()) && i_c.symmetric_eigenvalues().min() > 0.0;
    if !ok {
        return Err(model_error(
            format!("link {}", b.name),
            "inertia tensor about the centre of mass is not positive definite",
        ));
    }
    let cols =
        [0, 1, 2].map(|k| Vector::new(i_c[(0, k)] as f32, i_c[(1, k)] as f32, i_c[(2, k)] as f32));
    Ok(MassProperties::with_inertia_matrix(
        to_vector(&c),
        m as f32,
        Matrix::from_cols(cols[0], cols[1], cols[2]),
    ))
}

/// A rotation taking the x axis to `axis` (unit).
fn x_to(axis: &Vector3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::rotation_between(&Vector3::x(), axis).unwrap_or_else(|| {
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI)
    })
}

/// The configuration with the model's half-sitting posture whose lowest contact-surface corner
/// (the soles, at half-sitting) is at z = 0, base above the origin, upright.
pub fn half_sitting_on_floor(robot: &LoadedRobot) -> DVector<f64> {
    let model = &robot.model;
    let mut q = robot.description.half_sitting(model);
    set_base_pose(model, &mut q, &Isometry3::identity());
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &q);
    let mut lowest = f64::INFINITY;
    for s in &robot.description.surfaces {
        let Some(id) = model.frame_id(&s.name) else {
            continue;
        };
        let pose = data.pose_world_frame(id);
        let [hx, hy] = s.half_extents_m;
        for (x, y) in [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)] {
            lowest = lowest.min((pose * nalgebra::Point3::new(x, y, 0.0)).z);
        }
    }
    if lowest.is_finite() {
        set_base_pose(
            model,
            &mut q,
            &Isometry3::from_parts(
                Translation3::new(0.0, 0.0, -lowest),
                UnitQuaternion::identity(),
            ),
        );
    }
    q
}

impl SimRobot {
    /// The robot of `robot` (model and description) at configuration `q0` (planner layout:
    /// base pose then actuated joints), at rest, its joint targets = `q0`, in `environment`.
    ///
    /// Before the first sensors the simulation holds `q0` for one control period, so that the
    /// first reading (cycle 0, at `time_s` = one period) has real contact forces.
    pub fn new(
        robot: &LoadedRobot,
        environment: &SimEnvironment,
        q0: &DVector<f64>,
        options: SimOptions,
    ) -> Result<Self, SimError> {
        let model = &robot.model;
        if q0.len() != model.nq() {
            return Err(SimError::Configuration(format!(
                "{} coordinates, the model has {}",
                q0.len(),
                model.nq()
            )));
        }
        if let Some(k) = q0.iter().position(|v| !v.is_finite()) {
            return Err(SimError::Configuration(format!("q[{k}] is not finite")));
        }
        refuse_shape_gaps(model)?;
        let mut world = SimWorld::new(environment, &options)?;
        let nb = model.bodies().len();
        world.track_bodies(nb);

        // Bodies with the model's inertia, and colliders with the model's shapes.
        let mut bodies = Vec::with_capacity(nb);
        for (i, b) in model.bodies().iter().enumerate() {
            let builder = match b.joint.joint_type {
                JointType::Fixed if b.parent.is_none() => RigidBodyBuilder::fixed(),
                _ => RigidBodyBuilder::dynamic(),
            };
            let handle = world.physics.bodies.insert(
                builder
                    .additional_mass_properties(mass_properties(model, i)?)
                    .can_sleep(false)
                    .ccd_enabled(false),
            );
            for (k, shape) in b.collisions.iter().enumerate() {
                let Some(kind) = ShapeKind::from_geometry(&shape.geometry) else {
                    continue;
                };
                let (builder, pose_shape_rapier) = shape_collider(&kind).map_err(|problem| {
                    model_error(format!("link {} collision {k}", shape.link), problem)
                })?;
                let collider = builder
                    .position(to_pose(&(shape.pose_body_shape * pose_shape_rapier)))
                    .density(0.0)
                    .friction(options.robot_friction as f32)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .restitution(0.0)
                    // Robot links collide with the environment only (self-collisions off).
                    .collision_groups(InteractionGroups::new(
                        ROBOT_GROUP,
                        ENVIRONMENT_GROUP,
                        InteractionTestMode::And,
                    ))
                    .user_data(ColliderTag::Robot(i).encode());
                let physics = &mut world.physics;
                physics
                    .colliders
                    .insert_with_parent(collider, handle, &mut physics.bodies);
            }
            bodies.push(handle);
        }

        // Joint-space inertia at half-sitting, for the damping.
        let mut data = RobotData::new(model);
        let q_hs = robot.description.half_sitting(model);
        let mass_matrix = crba(model, &mut data, &q_hs).clone();

        // Joints and motors.
        let mut servos: Vec<(JointServo, bool)> = Vec::new();
        let actuated_index = |body: usize| {
            model
                .actuated_joints()
                .position(|j| model.joint(&j.name).map(|(b, _)| b) == Some(body))
        };
        for (i, b) in model.bodies().iter().enumerate() {
            let Some(parent) = b.parent else {
                continue;
            };
            let j = &b.joint;
            let (mask, axis) = match j.joint_type {
                JointType::Revolute | JointType::Continuous => {
                    (JointAxesMask::LOCKED_REVOLUTE_AXES, JointAxis::AngX)
                }
                JointType::Prismatic => (JointAxesMask::LOCKED_PRISMATIC_AXES, JointAxis::LinX),
                JointType::Fixed | JointType::Floating => {
                    return Err(model_error(
                        format!("joint {}", j.name),
                        "only the root may be fixed or floating",
                    ))
                }
            };
            let effort = j.limits.effort;
            if !(effort.is_finite() && effort > 0.0) {
                return Err(model_error(
                    format!("joint {}", j.name),
                    format!("a position-controlled joint needs an effort limit > 0, got {effort}"),
                ));
            }
            let q_of = |k: usize| q0[k];
            let target = j.scale * q_of(j.idx_q) + j.offset;
            let stiffness = effort / options.saturation_error_rad;
            let inertia = mass_matrix[(j.idx_v, j.idx_v)] * j.scale * j.scale;
            let damping = 2.0 * options.damping_ratio * (stiffness * inertia.max(0.0)).sqrt();
            let frame2 = Isometry3::from_parts(Translation3::identity(), x_to(&j.axis));
            let frame1 = b.pose_parent_joint * frame2;
            let mut builder = GenericJointBuilder::new(mask)
                .local_frame1(to_pose(&frame1))
                .local_frame2(to_pose(&frame2))
                .contacts_enabled(false)
                .motor_model(axis, MotorModel::ForceBased)
                .motor_position(axis, target as f32, stiffness as f32, damping as f32)
                .motor_max_force(axis, effort as f32);
            let (lower, upper) = (j.limits.lower, j.limits.upper);
            if j.joint_type != JointType::Continuous && lower.is_finite() && upper.is_finite() {
                builder = builder.limits(axis, [lower as f32, upper as f32]);
            }
            let physics = &mut world.physics;
            let Some(handle) =
                physics
                    .multibody_joints
                    .insert(bodies[parent], bodies[i], builder.build(), true)
            else {
                return Err(model_error(
                    format!("joint {}", j.name),
                    "rapier refused the joint in the multibody",
                ));
            };
            let mimic = match &j.mimic {
                Some(m) => {
                    let master = actuated_index(m.master_body).ok_or_else(|| {
                        model_error(
                            format!("joint {}", j.name),
                            "mimics a joint that is not actuated",
                        )
                    })?;
                    Some((master, m.multiplier, m.offset))
                }
                None => None,
            };
            servos.push((
                JointServo {
                    name: j.name.clone(),
                    body: i,
                    axis,
                    lower,
                    upper,
                    stiffness,
                    damping,
                    max_effort: effort,
                    mimic,
                    handle,
                    link_id: 0,
                    dof: 0,
                },
                j.mimic.is_none(),
            ));
        }
        let (actuated, mimics): (Vec<_>, Vec<_>) = servos.into_iter().partition(|(_, a)| *a);
        let actuated: Vec<JointServo> = actuated.into_iter().map(|(s, _)| s).collect();
        let mimics: Vec<JointServo> = mimics.into_iter().map(|(s, _)| s).collect();
        let joint_names: Vec<String> = model.actuated_joints().map(|j| j.name.clone()).collect();
        if joint_names.len() != actuated.len()
            || joint_names.iter().zip(&actuated).any(|(n, s)| n != &s.name)
        {
            return Err(model_error(
                "joints",
                "actuated joints are not in the model's order",
            ));
        }

        // Sensors and surfaces from the description.
        let mut sensor_specs = Vec::new();
        for (k, s) in robot.description.force_sensors.iter().enumerate() {
            let frame = model.frame_id(&s.frame).ok_or_else(|| {
                model_error(
                    format!("force_sensors[{k}].frame"),
                    format!("no frame `{}`", s.frame),
                )
            })?;
            let f = model.frame(frame);
            sensor_specs.push(SensorSpec {
                name: s.name.clone(),
                body: f.body,
                pose_body_sensor: f.pose_body_frame,
                subtree: subtree(model, f.body),
            });
        }
        let mut surface_specs = Vec::new();
        let mut contact_limb = vec![false; nb];
        for f in model
            .frames()
            .iter()
            .filter(|f| f.kind == FrameKind::Surface)
        {
            let sub = subtree(model, f.body);
            for &b in &sub {
                contact_limb[b] = true;
            }
            surface_specs.push(SurfaceSpec {
                name: f.name.clone(),
                body: f.body,
                pose_body_surface: f.pose_body_frame,
                subtree: sub,
            });
        }

        let targets_rad: Vec<f64> = model.actuated_joints().map(|j| q0[j.idx_q]).collect();
        let mut sim = Self {
            world,
            model: model.clone(),
            options,
            bodies,
            actuated,
            mimics,
            joint_names,
            targets_rad,
            sensor_specs,
            surface_specs,
            contact_limb,
            impulses: vec![ContactImpulse::default(); nb],
            touched: vec![None; nb],
            previous_origin_velocity_world: Vector3::zeros(),
            sensors: Sensors::empty(),
            truth: GroundTruth {
                time_s: 0.0,
                q: q0.clone(),
                pose_world_base: Isometry3::identity(),
                base_linear_velocity_world_mps: Vector3::zeros(),
                base_angular_velocity_world_radps: Vector3::zeros(),
                com_world_m: Vector3::zeros(),
                contacts: Vec::new(),
                surface_friction: Vec::new(),
                fall: None,
            },
            cycle: 0,
        };
        sim.place(q0)?;
        sim.advance()
            .map_err(|e| SimError::Configuration(format!("the first period fails: {e}")))?;
        Ok(sim)
    }

    /// Puts the multibody at `q` (planner layout), at rest.
    fn place(&mut self, q: &DVector<f64>) -> Result<(), SimError> {
        let root = self.bodies[0];
        let physics = &mut self.world.physics;
        physics.bodies[root].set_position(to_pose(&base_pose(&self.model, q)), true);
        let Some(link) = physics.multibody_joints.rigid_body_link(root).copied() else {
            return Err(model_error("root", "the root link is not in a multibody"));
        };
        let Some(mb) = physics.multibody_joints.get_multibody_mut(link.multibody) else {
            return Err(model_error("root", "no multibody"));
        };
        // The first forward kinematics makes the dynamic root's joint free: ndofs is final.
        mb.forward_kinematics(&physics.bodies, true);
        for s in self.actuated.iter_mut().chain(self.mimics.iter_mut()) {
            let Some(l) = physics
                .multibody_joints
                .rigid_body_link(self.bodies[s.body])
            else {
                return Err(model_error(
                    format!("joint {}", s.name),
                    "not in the multibody",
                ));
            };
            s.link_id = l.id;
        }
        let Some(mb) = physics.multibody_joints.get_multibody_mut(link.multibody) else {
            return Err(model_error("root", "no multibody"));
        };
        let mut disp = vec![0.0f32; mb.ndofs()];
        let actuated_q: Vec<f64> = self.model.actuated_joints().map(|j| q[j.idx_q]).collect();
        for s in self.actuated.iter_mut().chain(self.mimics.iter_mut()) {
            let Some(l) = mb.link(s.link_id) else {
                return Err(model_error(format!("joint {}", s.name), "no rapier link"));
            };
            s.dof = l.assembly_id();
            let joint = &self.model.bodies()[s.body].joint;
            let wanted = match s.mimic {
                Some((master, mult, off)) => mult * actuated_q[master] + off,
                None => joint.scale * q[joint.idx_q] + joint.offset,
            };
            let current = coordinate(l.joint().coords(), s.axis);
            if let Some(d) = disp.get_mut(s.dof) {
                *d = (wanted - current) as f32;
            }
        }
        mb.apply_displacements(&disp);
        mb.generalized_velocity_mut().fill(0.0);
        mb.forward_kinematics(&physics.bodies, true);
        mb.update_rigid_bodies(&mut physics.bodies, true);
        for &h in &self.bodies {
            let rb = &mut physics.bodies[h];
            rb.set_linvel(Vector::ZERO, true);
            rb.set_angvel(Vector::ZERO, true);
        }
        self.previous_origin_velocity_world = Vector3::zeros();
        Ok(())
    }

    /// The model the robot was built from.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// The simulation options.
    pub fn options(&self) -> &SimOptions {
        &self.options
    }

    /// The actuated joints' servos (gains, limits), in [`Robot::joint_names`] order.
    pub fn servos(&self) -> &[JointServo] {
        &self.actuated
    }

    /// Ground truth at the end of the last control period: for logging only, never for the
    /// controller.
    pub fn ground_truth(&self) -> &GroundTruth {
        &self.truth
    }

    /// The rapier body of each model body, in model order.
    #[cfg(test)]
    pub(crate) fn body_handles(&self) -> &[RigidBodyHandle] {
        &self.bodies
    }

    /// The physics world (for tests and tools; a controller has no business here).
    pub fn world(&self) -> &SimWorld {
        &self.world
    }

    /// Sets the motors to the current targets and runs one control period of physics, then
    /// reads sensors and ground truth.
    fn advance(&mut self) -> Result<(), BackendError> {
        let physics = &mut self.world.physics;
        for (s, &target) in self.actuated.iter().zip(&self.targets_rad) {
            set_motor_target(&mut physics.multibody_joints, s, target);
        }
        for s in &self.mimics {
            let target = match s.mimic {
                Some((master, mult, off)) => mult * self.targets_rad[master] + off,
                None => 0.0,
            };
            set_motor_target(&mut physics.multibody_joints, s, target);
        }
        for _ in 0..self.options.steps_per_period() {
            self.world.step();
        }
        self.measure()
    }

    fn measure(&mut self) -> Result<(), BackendError> {
        let period_s = self.world.take_contact_impulses(&mut self.impulses);
        self.world.take_touched(&mut self.touched);
        let physics = &self.world.physics;
        let bodies = &physics.bodies;
        let root = &bodies[self.bodies[0]];
        let pose_world_base = from_pose(root.position());
        if !pose_world_base
            .translation
            .vector
            .iter()
            .chain(pose_world_base.rotation.coords.iter())
            .all(|v| v.is_finite())
        {
            return Err(BackendError::Simulation(
                "the root link's pose is not finite".into(),
            ));
        }
        let pose_world_body = |b: usize| from_pose(bodies[self.bodies[b]].position());

        // Encoders.
        let Some(link) = physics.multibody_joints.rigid_body_link(self.bodies[0]) else {
            return Err(BackendError::Simulation("root not in a multibody".into()));
        };
        let Some(mb) = physics.multibody_joints.get_multibody(link.multibody) else {
            return Err(BackendError::Simulation("no multibody".into()));
        };
        let velocities = mb.generalized_velocity();
        self.sensors.joint_positions_rad.clear();
        self.sensors.joint_velocities_radps.clear();
        for s in &self.actuated {
            let q = mb
                .link(s.link_id)
                .map(|l| coordinate(l.joint().coords(), s.axis))
                .unwrap_or(f64::NAN);
            self.sensors.joint_positions_rad.push(q);
            self.sensors
                .joint_velocities_radps
                .push(velocities.get(s.dof).copied().unwrap_or(f32::NAN) as f64);
        }

        // IMU on the root link: its origin's velocity change over the period.
        let omega_world = from_vector(root.angvel());
        let com_world = from_vector(root.center_of_mass());
        let origin_velocity_world = from_vector(root.linvel())
            + omega_world.cross(&(pose_world_base.translation.vector - com_world));
        let g = from_vector(physics.gravity);
        let accel_world = (origin_velocity_world - self.previous_origin_velocity_world) / period_s;
        self.previous_origin_velocity_world = origin_velocity_world;
        let r_world_imu = pose_world_base.rotation;
        self.sensors.imu = ImuReading {
            orientation_world_imu: r_world_imu,
            angular_velocity_imu_radps: r_world_imu.inverse() * omega_world,
            linear_acceleration_imu_mps2: r_world_imu.inverse() * (accel_world - g),
        };

        // Force sensors: contact impulses on the sensor's links / period, at the sensor frame.
        // The readings are updated in place (no allocation per cycle).
        if self.sensors.force_sensors.len() != self.sensor_specs.len() {
            self.sensors.force_sensors = self
                .sensor_specs
                .iter()
                .map(|s| ForceSensorReading {
                    name: s.name.clone(),
                    force_sensor_n: Vector3::zeros(),
                    torque_sensor_nm: Vector3::zeros(),
                })
                .collect();
        }
        for (s, reading) in self
            .sensor_specs
            .iter()
            .zip(&mut self.sensors.force_sensors)
        {
            let mut sum = ContactImpulse::default();
            for &b in &s.subtree {
                sum.accumulate(&self.impulses[b]);
            }
            let pose_world_sensor = pose_world_body(s.body) * s.pose_body_sensor;
            let (f, m) = sum.mean_wrench_at(&pose_world_sensor.translation.vector, period_s);
            let r_inv = pose_world_sensor.rotation.inverse();
            reading.force_sensor_n = r_inv * f;
            reading.torque_sensor_nm = r_inv * m;
        }
        self.sensors.cycle = self.cycle;
        self.sensors.time_s = self.world.time_s();

        // Ground truth.
        set_base_pose(&self.model, &mut self.truth.q, &pose_world_base);
        for (j, &angle) in self
            .model
            .actuated_joints()
            .zip(&self.sensors.joint_positions_rad)
        {
            self.truth.q[j.idx_q] = angle;
        }
        let (mut mass, mut moment) = (0.0, Vector3::zeros());
        for &h in &self.bodies {
            let rb = &bodies[h];
            mass += rb.mass() as f64;
            moment += rb.mass() as f64 * from_vector(rb.center_of_mass());
        }
        if self.truth.contacts.len() != self.surface_specs.len() {
            self.truth.contacts = self
                .surface_specs
                .iter()
                .map(|s| SurfaceContactTruth {
                    name: s.name.clone(),
                    pose_world_surface: Isometry3::identity(),
                    force_world_n: Vector3::zeros(),
                    torque_world_nm: Vector3::zeros(),
                    force_local_n: Vector3::zeros(),
                    torque_local_nm: Vector3::zeros(),
                    touching: Vec::new(),
                })
                .collect();
        }
        for (s, truth) in self.surface_specs.iter().zip(&mut self.truth.contacts) {
            let mut sum = ContactImpulse::default();
            truth.touching.clear();
            for &b in &s.subtree {
                sum.accumulate(&self.impulses[b]);
                if let Some(t) = self.touched[b] {
                    let name = self.world.element_name(t);
                    if !truth.touching.iter().any(|n| n == name) {
                        truth.touching.push(name.to_owned());
                    }
                }
            }
            let pose_world_surface = pose_world_body(s.body) * s.pose_body_surface;
            let (f, m) = sum.mean_wrench_at(&pose_world_surface.translation.vector, period_s);
            let r_inv = pose_world_surface.rotation.inverse();
            truth.pose_world_surface = pose_world_surface;
            truth.force_world_n = f;
            truth.torque_world_nm = m;
            truth.force_local_n = r_inv * f;
            truth.torque_local_nm = r_inv * m;
        }
        if self.truth.fall.is_none() {
            let link_touch = self
                .touched
                .iter()
                .enumerate()
                .find(|(b, t)| t.is_some() && !self.contact_limb[*b]);
            self.truth.fall = if let Some((b, Some(t))) = link_touch {
                Some(FallReason::LinkTouched {
                    link: self.model.bodies()[b].name.clone(),
                    element: self.world.element_name(*t).to_owned(),
                })
            } else if pose_world_base.translation.z < self.options.fall_root_height_m {
                Some(FallReason::RootTooLow {
                    height_m: pose_world_base.translation.z,
                })
            } else {
                None
            };
        }
        self.truth.time_s = self.world.time_s();
        self.truth.pose_world_base = pose_world_base;
        self.truth.base_linear_velocity_world_mps = origin_velocity_world;
        self.truth.base_angular_velocity_world_radps = omega_world;
        self.truth.com_world_m = moment / mass;
        if self.truth.surface_friction.is_empty() {
            self.truth.surface_friction = self
                .world
                .surface_friction()
                .map(|(n, mu)| (n.to_owned(), mu))
                .collect();
        }
        Ok(())
    }
}

/// A 1-DoF joint's coordinate from rapier's joint coordinates (angle at index 3 + axis, or
/// displacement at index 0 + axis).
fn coordinate(coords: impl std::ops::Index<usize, Output = f32>, axis: JointAxis) -> f64 {
    coords[axis as usize] as f64
}

fn set_motor_target(joints: &mut MultibodyJointSet, s: &JointServo, target: f64) {
    let target = target.clamp(s.lower.min(s.upper), s.upper.max(s.lower));
    if let Some((mb, link_id)) = joints.get_mut(s.handle) {
        if let Some(link) = mb.link_mut(link_id) {
            link.joint.data.set_motor_position(
                s.axis,
                target as f32,
                s.stiffness as f32,
                s.damping as f32,
            );
        }
    }
}

impl Robot for SimRobot {
    fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    fn control_period_s(&self) -> f64 {
        self.options.control_period_s
    }

    fn read_sensors(&mut self) -> Result<&Sensors, BackendError> {
        Ok(&self.sensors)
    }

    fn write_targets(&mut self, targets: &JointTargets) -> Result<(), BackendError> {
        let n = self.joint_names.len();
        if targets.positions_rad.len() != n {
            return Err(BackendError::InvalidTargets(format!(
                "{} positions, the robot has {n} joints",
                targets.positions_rad.len()
            )));
        }
        if let Some(k) = targets.positions_rad.iter().position(|v| !v.is_finite()) {
            return Err(BackendError::InvalidTargets(format!(
                "positions_rad[{k}] ({}) is {}",
                self.joint_names[k], targets.positions_rad[k]
            )));
        }
        self.targets_rad.copy_from_slice(&targets.positions_rad);
        self.cycle += 1;
        self.advance()
    }
}
