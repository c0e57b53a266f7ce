//! Independent check of our kinematics: link poses and Jacobians agree with rapier3d's multibody.
//!
//! The shipped HRP-4-class URDF is read twice: by our loader (`planner::robot`) and by
//! `rapier3d-urdf`, inserted as one rapier `Multibody` with a free (floating) root. Both get the
//! same configuration (half-sitting and seeded random configurations within the joint limits,
//! base pose included), then every URDF link's world pose and every link's Jacobian are compared.
//!
//! Conventions bridged here (ours: `planner/src/robot/configuration.rs`, `jacobian.rs`;
//! rapier 0.36: `Multibody::update_body_jacobians`, `MultibodyJoint::jacobian`):
//! - rapier's body Jacobian of a link maps its generalized velocity to `[v; ω]` of the link's
//!   **centre of mass**, both in world axes; ours maps `v` to `[v; ω]` of a chosen point, world axes.
//!   We evaluate ours at the same point (rapier's link centre of mass).
//! - Root: rapier's free-root velocities are the root centre-of-mass velocity and the angular
//!   velocity, both in world axes; ours are the root *origin* velocity and the angular velocity,
//!   both in the root frame. So `ω_b = Rᵀ ω_w` and `v_lin = Rᵀ (v_c − ω_w × (c − o))`, i.e.
//!   `J_rapier[:, root] = J_ours[:, root] · T` with `T = ∂(v_lin, ω_b)/∂(v_c, ω_w)`.
//! - Joint columns: rapier orders its coordinates by its own link order (`assembly_id`); we map
//!   them by joint name, never by position.
//! - rapier-urdf ignores `<mimic>`: the mimic finger joints are free coordinates there. We set
//!   them to `multiplier · q_master + offset`, and their rapier column times the multiplier adds
//!   to the master's.
//!
//! Tolerance: rapier3d is built for `f32` (machine epsilon 1.2e-7). A link pose is a product of
//! up to ~12 transforms with lengths up to 1.5 m from a base up to 1 m from the origin, so rounding
//! accumulates to a few 1e-7..1e-6; we accept 1e-5 m (position), 1e-5 rad (orientation) and 1e-5
//! for Jacobian entries (m/rad and rad/rad), about two orders of magnitude above the f32 rounding
//! and far below any modelling error (an axis sign or a wrong offset shows as 1e-2 or more).

use std::collections::HashMap;
use std::path::PathBuf;

use nalgebra::{
    DVector, Isometry3, Matrix3, Matrix6, Matrix6xX, Quaternion, Translation3, UnitQuaternion,
    Vector3,
};
use planner::robot::configuration::{q_index, set_base_pose};
use planner::robot::{
    forward_kinematics, load_robot, point_jacobian, JointType, LoadOptions, LoadedRobot, RobotData,
    RobotModel,
};
use rapier3d::dynamics::{
    Multibody, MultibodyJointHandle, MultibodyJointSet, RigidBodyHandle, RigidBodySet,
};
use rapier3d::geometry::ColliderSet;
use rapier3d::math::{Pose, Rotation, Vector};
use rapier3d_urdf::{UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

/// See the module doc for why.
const TOL_POSITION_M: f64 = 1e-5;
const TOL_ANGLE_RAD: f64 = 1e-5;
const TOL_JACOBIAN: f64 = 1e-5;

fn robot_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../environments/robots/hrp4")
}

fn ours() -> LoadedRobot {
    match load_robot(
        &robot_dir().join("hrp4.robot.json"),
        &LoadOptions::default(),
    ) {
        Ok(robot) => robot,
        Err(e) => panic!("shipped robot does not load: {e}"),
    }
}

/// The crate's seeded generator (SplitMix64), so the configurations are the same on every run.
use planner::stance::SplitMix64 as Rng;

/// A configuration with every actuated joint uniform within its limits and a random base pose.
fn random_configuration(model: &RobotModel, rng: &mut Rng) -> DVector<f64> {
    let mut q = DVector::zeros(model.nq());
    for j in model.actuated_joints() {
        let (lo, hi) = (j.limits.lower.max(-3.0), j.limits.upper.min(3.0));
        q[j.idx_q] = rng.range(lo, hi);
    }
    let axis = Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    let base = Isometry3::from_parts(
        Translation3::new(
            rng.range(-1.0, 1.0),
            rng.range(-1.0, 1.0),
            rng.range(0.0, 1.0),
        ),
        UnitQuaternion::from_scaled_axis(axis * 1.5),
    );
    set_base_pose(model, &mut q, &base);
    q
}

fn to_rapier_pose(p: &Isometry3<f64>) -> Pose {
    let t = p.translation.vector;
    let c = p.rotation.coords; // x, y, z, w
    Pose::from_parts(
        Vector::new(t.x as f32, t.y as f32, t.z as f32),
        Rotation::from_xyzw(c.x as f32, c.y as f32, c.z as f32, c.w as f32).normalize(),
    )
}

fn from_rapier_vector(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x as f64, v.y as f64, v.z as f64)
}

fn from_rapier_pose(p: &Pose) -> Isometry3<f64> {
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::from(from_rapier_vector(p.translation)),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// Where a URDF joint's coordinate lives in both models.
struct JointMap {
    name: String,
    /// Our column in `v` (the master's for a mimic joint) and the factor of that column.
    idx_v: usize,
    scale: f64,
    offset: f64,
    idx_q: usize,
    /// rapier's offset in the multibody's generalized coordinates.
    rapier_dof: usize,
}

/// The rapier side: the sets, the multibody's index, and every URDF link's rigid body by name.
struct RapierRobot {
    bodies: RigidBodySet,
    joints: MultibodyJointSet,
    root: RigidBodyHandle,
    link_body: HashMap<String, RigidBodyHandle>,
    joint_handle: HashMap<String, MultibodyJointHandle>,
}

impl RapierRobot {
    fn load() -> Self {
        let options = UrdfLoaderOptions {
            // Keep every URDF link (sensor and sole frames too), so each has a rapier body to compare.
            squeeze_empty_fixed_links: false,
            create_colliders_from_collision_shapes: false,
            ..UrdfLoaderOptions::default()
        };
        let (robot, urdf) = match UrdfRobot::from_file(robot_dir().join("hrp4.urdf"), options, None)
        {
            Ok(loaded) => loaded,
            Err(e) => panic!("rapier3d-urdf does not read the URDF: {e}"),
        };
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let mut joints = MultibodyJointSet::new();
        // With squeezing off, rapier's links and joints follow the URDF's order one for one.
        assert_eq!(robot.links.len(), urdf.links.len());
        assert_eq!(robot.joints.len(), urdf.joints.len());
        let link_names: Vec<String> = robot
            .links
            .iter()
            .map(|l| urdf.links[l.urdf_link_index].name.clone())
            .collect();
        let joint_names: Vec<String> = robot
            .joints
            .iter()
            .map(|j| urdf.joints[j.urdf_joint_index].name.clone())
            .collect();
        let handles = robot.insert_using_multibody_joints(
            &mut bodies,
            &mut colliders,
            &mut joints,
            UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
        );
        // The URDF inertials become each body's mass properties only when they are recomputed
        // (rapier does it at the first step); do it now, so that the Jacobians are taken at the
        // true link centres of mass (off the link origins: a real test of the point shift).
        for (_, rb) in bodies.iter_mut() {
            rb.recompute_mass_properties_from_colliders(&colliders);
        }
        let link_body: HashMap<String, RigidBodyHandle> = link_names
            .into_iter()
            .zip(handles.links.iter().map(|l| l.body))
            .collect();
        let mut joint_handle = HashMap::new();
        for (name, h) in joint_names.into_iter().zip(&handles.joints) {
            match h.joint {
                Some(handle) => {
                    joint_handle.insert(name, handle);
                }
                None => panic!("rapier refused joint `{name}` in the multibody"),
            }
        }
        let Some(root_name) = urdf
            .links
            .iter()
            .map(|l| &l.name)
            .find(|name| !urdf.joints.iter().any(|j| &j.child.link == *name))
        else {
            panic!("the URDF has no root link");
        };
        let root = *link_body
            .get(root_name)
            .unwrap_or_else(|| panic!("no rapier body for the root link `{root_name}`"));
        let mut robot = Self {
            bodies,
            joints,
            root,
            link_body,
            joint_handle,
        };
        // The first forward kinematics turns the dynamic root's joint into a free joint (6 DoF
        // first): after it, every link's `assembly_id` is final.
        robot.forward_kinematics();
        robot
    }

    /// rapier's forward kinematics, the root pose read from the root rigid body.
    fn forward_kinematics(&mut self) {
        let Some(link) = self.joints.rigid_body_link(self.root).copied() else {
            panic!("the root is not in a multibody");
        };
        match self.joints.get_multibody_mut(link.multibody) {
            Some(mb) => mb.forward_kinematics(&self.bodies, true),
            None => panic!("no multibody"),
        }
    }

    fn multibody(&self) -> &Multibody {
        let Some(link) = self.joints.rigid_body_link(self.root) else {
            panic!("the root is not in a multibody");
        };
        match self.joints.get_multibody(link.multibody) {
            Some(mb) => mb,
            None => panic!("no multibody"),
        }
    }

    fn link_id(&self, body: RigidBodyHandle) -> usize {
        match self.joints.rigid_body_link(body) {
            Some(l) => l.id,
            None => panic!("body not in the multibody"),
        }
    }
}

/// The explicit joint-name mapping; panics if any moving joint of ours has no 1-DoF rapier twin.
fn joint_map(model: &RobotModel, rapier: &RapierRobot) -> Vec<JointMap> {
    let mut map = Vec::new();
    for body in model.bodies() {
        let j = &body.joint;
        if !j.is_one_dof() {
            continue;
        }
        let Some(&handle) = rapier.joint_handle.get(&j.name) else {
            panic!("joint `{}` has no rapier counterpart", j.name);
        };
        let Some((mb, link_id)) = rapier.joints.get(handle) else {
            panic!("stale rapier handle for `{}`", j.name);
        };
        let Some(link) = mb.link(link_id) else {
            panic!("no rapier link for `{}`", j.name);
        };
        assert_eq!(link.joint().ndofs(), 1, "joint `{}` in rapier", j.name);
        map.push(JointMap {
            name: j.name.clone(),
            idx_v: j.idx_v,
            scale: j.scale,
            offset: j.offset,
            idx_q: j.idx_q,
            rapier_dof: link.assembly_id(),
        });
    }
    map
}

/// Errors of one configuration: (max position error m, max angle error rad, max Jacobian error).
fn compare(
    robot: &LoadedRobot,
    rapier: &mut RapierRobot,
    map: &[JointMap],
    q: &DVector<f64>,
) -> (f64, f64, f64) {
    let model = &robot.model;
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, q);

    // rapier: joint coordinates are displacements from the neutral posture, the root pose is
    // read from the root rigid body.
    let base = planner::robot::configuration::base_pose(model, q);
    rapier.bodies[rapier.root].set_position(to_rapier_pose(&base), false);
    let ndofs = rapier.multibody().ndofs();
    let mut current = vec![0.0f32; ndofs];
    for link in rapier.multibody().links() {
        if link.joint().ndofs() == 1 {
            current[link.assembly_id()] = link.joint().coords()[3];
        }
    }
    let mut disp = vec![0.0f32; ndofs];
    for m in map {
        let angle = m.scale * q[m.idx_q] + m.offset;
        disp[m.rapier_dof] = angle as f32 - current[m.rapier_dof];
    }
    let Some(link) = rapier.joints.rigid_body_link(rapier.root).copied() else {
        panic!("the root is not in a multibody");
    };
    match rapier.joints.get_multibody_mut(link.multibody) {
        Some(mb) => mb.apply_displacements(&disp),
        None => panic!("no multibody"),
    }
    rapier.forward_kinematics();
    let mb = rapier.multibody();
    assert_eq!(
        mb.ndofs(),
        6 + map.len(),
        "rapier's coordinates are ours plus the mimics"
    );

    // Root velocity map T (module doc): rows (v_lin, ω_b), columns (v_c, ω_w).
    let root_id = rapier.link_id(rapier.root);
    let root_link = mb.link(root_id).unwrap_or_else(|| panic!("root link"));
    let pose_world_root = from_rapier_pose(root_link.local_to_world());
    let c_world = pose_world_root
        * nalgebra::Point3::from(from_rapier_vector(
            rapier.bodies[rapier.root].local_center_of_mass(),
        ));
    let rt: Matrix3<f64> = base.rotation.to_rotation_matrix().matrix().transpose();
    let r_oc = c_world.coords - base.translation.vector;
    let mut t = Matrix6::<f64>::zeros();
    t.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
    // −Rᵀ (ω × r) = Rᵀ (r × ω) = Rᵀ [r]× ω.
    t.fixed_view_mut::<3, 3>(0, 3)
        .copy_from(&(rt * r_oc.cross_matrix()));
    t.fixed_view_mut::<3, 3>(3, 3).copy_from(&rt);

    let (mut e_pos, mut e_ang, mut e_jac) = (0.0f64, 0.0f64, 0.0f64);
    let mut max_com_offset_m = 0.0f64;
    let mut jac = Matrix6xX::zeros(model.nv());
    for (name, &handle) in &rapier.link_body {
        let Some(frame) = model.frame_id(name) else {
            panic!("URDF link `{name}` is not one of our frames");
        };
        let link = mb
            .link(rapier.link_id(handle))
            .unwrap_or_else(|| panic!("link `{name}`"));
        let theirs = from_rapier_pose(link.local_to_world());
        let mine = data.pose_world_frame(frame);
        let dp = (theirs.translation.vector - mine.translation.vector).norm();
        let da = (theirs.rotation * mine.rotation.inverse()).angle();
        assert!(
            dp < TOL_POSITION_M && da < TOL_ANGLE_RAD,
            "link `{name}`: |Δp| = {dp:e} m, |Δθ| = {da:e} rad"
        );
        e_pos = e_pos.max(dp);
        e_ang = e_ang.max(da);

        // Jacobian at rapier's centre of mass of the link.
        let local_com = from_rapier_vector(rapier.bodies[handle].local_center_of_mass());
        max_com_offset_m = max_com_offset_m.max(local_com.norm());
        let com_world = theirs * nalgebra::Point3::from(local_com);
        let body = model.frame(frame).body;
        point_jacobian(model, &data, body, &com_world.coords, &mut jac);
        let jr = mb.body_jacobian(link.link_id());
        // Expected rapier columns from ours.
        let root_cols = jac.fixed_columns::<6>(0) * t;
        for r in 0..6 {
            for k in 0..6 {
                let err = (root_cols[(r, k)] - jr[(r, k)] as f64).abs();
                assert!(
                    err < TOL_JACOBIAN,
                    "link `{name}`, root column {k}, row {r}: {err:e}"
                );
                e_jac = e_jac.max(err);
            }
        }
        // A mimic joint's rapier column, scaled, adds to its master's: sum them per our column.
        let mut rapier_cols = Matrix6xX::<f64>::zeros(model.nv());
        for m in map {
            for r in 0..6 {
                rapier_cols[(r, m.idx_v)] += m.scale * jr[(r, m.rapier_dof)] as f64;
            }
        }
        for m in map.iter().filter(|m| m.scale == 1.0 && m.offset == 0.0) {
            for r in 0..6 {
                let err = (rapier_cols[(r, m.idx_v)] - jac[(r, m.idx_v)]).abs();
                assert!(
                    err < TOL_JACOBIAN,
                    "link `{name}`, joint `{}`, row {r}: {err:e}",
                    m.name
                );
                e_jac = e_jac.max(err);
            }
        }
    }
    // The inertials reached rapier: some link centres of mass are 0.17 m off their origins.
    assert!(max_com_offset_m > 0.1, "{max_com_offset_m}");
    (e_pos, e_ang, e_jac)
}

#[test]
fn link_poses_and_jacobians_agree_with_rapier_multibody() {
    let robot = ours();
    let model = &robot.model;
    assert!(model.has_floating_base());
    let mut rapier = RapierRobot::load();
    let map = joint_map(model, &rapier);

    // Every actuated joint and every mimic joint is mapped, each to its own rapier coordinate.
    let actuated = model.actuated_joints().count();
    let mimics = model
        .bodies()
        .iter()
        .filter(|b| b.joint.is_one_dof() && b.joint.mimic.is_some())
        .count();
    assert_eq!(actuated, 34);
    assert_eq!(map.len(), actuated + mimics);
    let mut dofs: Vec<usize> = map.iter().map(|m| m.rapier_dof).collect();
    dofs.sort_unstable();
    dofs.dedup();
    assert_eq!(dofs.len(), map.len());
    for j in model.actuated_joints() {
        assert!(q_index(model, &j.name).is_some(), "{}", j.name);
    }
    // Every URDF link (45, fixed ones included) is compared.
    assert_eq!(
        rapier.link_body.len(),
        model.frames().len() - robot.description.surfaces.len()
    );
    assert!(model.bodies().iter().all(
        |b| b.joint.joint_type == JointType::Floating || rapier.link_body.contains_key(&b.name)
    ));

    let mut configurations = vec![robot.description.half_sitting(model)];
    let mut rng = Rng::new(2026);
    configurations.extend((0..4).map(|_| random_configuration(model, &mut rng)));
    let (mut e_pos, mut e_ang, mut e_jac) = (0.0f64, 0.0f64, 0.0f64);
    for q in &configurations {
        let (p, a, j) = compare(&robot, &mut rapier, &map, q);
        e_pos = e_pos.max(p);
        e_ang = e_ang.max(a);
        e_jac = e_jac.max(j);
    }
    println!(
        "rapier agreement over {} configurations, {} links: max |Δp| = {e_pos:.2e} m, \
         max |Δθ| = {e_ang:.2e} rad, max |ΔJ| = {e_jac:.2e}",
        configurations.len(),
        rapier.link_body.len()
    );
}
