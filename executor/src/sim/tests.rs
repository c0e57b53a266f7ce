//! Physics checks of the simulator against analytic cases and the model's own numbers.
//!
//! Every check compares a simulated quantity with one computed without rapier: free fall with
//! `g`, a resting box's contact force with `m g`, a sliding box's deceleration with `μ g`, the
//! standing robot's foot forces with the model's weight. The robot tests run a few seconds of
//! physics; deps are built with opt-level 2 in debug, so they take seconds.

use std::path::PathBuf;

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use planner::robot::collision::Obstacle;
use planner::robot::configuration::set_base_pose;
use planner::robot::{forward_kinematics, load_robot, LoadOptions, LoadedRobot, RobotData};
use planner::stance::STANDARD_GRAVITY_MPS2;
use rapier3d::dynamics::RigidBodyBuilder;
use rapier3d::geometry::ColliderBuilder;
use rapier3d::math::Vector;
use rapier3d::prelude::CoefficientCombineRule;

use super::*;
use crate::backend::{JointTargets, Robot};

const G: f64 = STANDARD_GRAVITY_MPS2;

fn hrp4() -> LoadedRobot {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/robots/hrp4/hrp4.robot.json");
    match load_robot(&path, &LoadOptions::default()) {
        Ok(r) => r,
        Err(e) => panic!("shipped robot does not load: {e}"),
    }
}

fn empty_environment() -> SimEnvironment {
    SimEnvironment {
        surfaces: Vec::new(),
        obstacles: Vec::new(),
        gravity_world_mps2: Vector3::new(0.0, 0.0, -G),
    }
}

/// A dynamic box of half-extents `h` and mass `mass_kg` tracked as body 0, at `z_m`, with
/// initial velocity `v_mps` and friction 1 (Multiply, like the robot's colliders).
fn add_box(
    world: &mut SimWorld,
    h: [f32; 3],
    mass_kg: f32,
    z_m: f32,
    v_mps: [f32; 3],
) -> rapier3d::dynamics::RigidBodyHandle {
    world.track_bodies(1);
    let physics = &mut world.physics;
    let body = physics.bodies.insert(
        RigidBodyBuilder::dynamic()
            .translation(Vector::new(0.0, 0.0, z_m))
            .linvel(Vector::new(v_mps[0], v_mps[1], v_mps[2]))
            .can_sleep(false),
    );
    let volume = 8.0 * h[0] * h[1] * h[2];
    physics.colliders.insert_with_parent(
        ColliderBuilder::cuboid(h[0], h[1], h[2])
            .density(mass_kg / volume)
            .friction(1.0)
            .friction_combine_rule(CoefficientCombineRule::Multiply)
            .restitution(0.0)
            .user_data(ColliderTag::Robot(0).encode()),
        body,
        &mut physics.bodies,
    );
    body
}

#[test]
fn free_falling_box_accelerates_at_g() {
    let mut world = SimWorld::new(&empty_environment(), &SimOptions::default()).expect("world");
    let body = add_box(&mut world, [0.1, 0.1, 0.1], 2.0, 10.0, [0.0; 3]);
    let n = 500;
    for _ in 0..n {
        world.step();
    }
    let t = n as f64 * 1e-3;
    let rb = &world.physics.bodies[body];
    let vz = rb.linvel().z as f64;
    let z = rb.translation().z as f64;
    assert!((vz + G * t).abs() < 1e-3, "v_z = {vz}, expected {}", -G * t);
    // Symplectic Euler: z = z0 − g dt² n(n+1)/2, within half a step of ½ g t².
    let expected = 10.0 - 0.5 * G * t * t;
    assert!(
        (z - expected).abs() < G * 1e-3 * t,
        "z = {z}, expected {expected}"
    );
}

#[test]
fn resting_box_contact_impulses_sum_to_its_weight() {
    let mut world = SimWorld::new(
        &SimEnvironment::flat_floor(0.7, 2.0),
        &SimOptions::default(),
    )
    .expect("world");
    let (m, h) = (3.0f64, 0.1f32);
    add_box(&mut world, [h, h, h], m as f32, h + 0.002, [0.0; 3]);
    for _ in 0..300 {
        world.step();
    }
    let mut out = [ContactImpulse::default()];
    world.take_contact_impulses(&mut out);
    for _ in 0..500 {
        world.step();
    }
    let duration = world.take_contact_impulses(&mut out);
    assert!((duration - 0.5).abs() < 1e-6);
    let bottom = Vector3::new(0.0, 0.0, 0.0);
    let (f, moment) = out[0].mean_wrench_at(&bottom, duration);
    println!("resting box: force {f:?} N, moment at the bottom centre {moment:?} N·m");
    assert!(
        (f.z - m * G).abs() < 2e-3 * m * G,
        "f_z = {} vs m g = {}",
        f.z,
        m * G
    );
    assert!(f.xy().norm() < 1e-3 * m * G, "tangential {f:?}");
    // Centre of pressure at the face centre: no moment about it.
    assert!(moment.norm() < 1e-3 * m * G * h as f64, "{moment:?}");
}

/// Deceleration of a box launched at 2 m/s along x on `environment`, measured between 0.1 s
/// and 0.4 s (it stops after 2/(μ g) s), and the mean friction-to-normal force ratio of the
/// contact impulses over that span.
fn sliding_box(environment: &SimEnvironment, options: &SimOptions) -> (f64, f64) {
    let mut world = SimWorld::new(environment, options).expect("world");
    let h = 0.1f32;
    let body = add_box(&mut world, [h, h, h], 2.0, h + 1e-4, [2.0, 0.0, 0.0]);
    let mut out = [ContactImpulse::default()];
    for _ in 0..100 {
        world.step();
    }
    world.take_contact_impulses(&mut out);
    let v1 = world.physics.bodies[body].linvel().x as f64;
    for _ in 0..300 {
        world.step();
    }
    let v2 = world.physics.bodies[body].linvel().x as f64;
    let duration = world.take_contact_impulses(&mut out);
    assert!(v2 > 0.05, "the box stopped: v = {v2}");
    let (f, _) = out[0].mean_wrench_at(&Vector3::zeros(), duration);
    ((v1 - v2) / 0.3, -f.x / f.z)
}

/// rapier's per-point Coulomb friction for rigid bodies (its SIMD contact constraints, the ones
/// whose impulses we can read point by point) delivers less kinetic friction than μ N on a
/// sliding box: its capped 2×2 tangent solve tilts each point's friction off the slip direction
/// and the tilts cancel between points. (The robot's links are a multibody, whose generic
/// contact constraints give exactly μ g: `a_sliding_multibody_link_feels_the_surface_friction`.) Measured here: 0.936 μ g for this 0.2 m cube (0.944 for a foot-sized slab,
/// 0.86 for a 0.2 × 0.2 × 0.02 m plate), the same factor for every μ and solver setting we
/// tried; rapier's manifold-level `Simplified` model gives μ g to 1e-4 but no per-point
/// impulses. So the test checks what the simulation promises: friction proportional to the
/// surface's μ (the combine rule), within 10 % of μ g, and the friction read back from the
/// contact impulses equal to the box's actual deceleration.
const COULOMB_KINETIC_FACTOR_RANGE: (f64, f64) = (0.90, 1.0);

#[test]
fn sliding_box_decelerates_in_proportion_to_the_surface_friction() {
    let mut factors = Vec::new();
    for mu in [0.1, 0.25, 0.5] {
        let (decel, ratio) =
            sliding_box(&SimEnvironment::flat_floor(mu, 5.0), &SimOptions::default());
        let factor = decel / (mu * G);
        println!("μ = {mu}: deceleration {decel:.4} m/s² (μ g = {:.4}, factor {factor:.4}), |f_t|/f_n = {ratio:.4}", mu * G);
        assert!(
            factor > COULOMB_KINETIC_FACTOR_RANGE.0 && factor <= COULOMB_KINETIC_FACTOR_RANGE.1,
            "μ = {mu}: {decel} vs {}",
            mu * G
        );
        // The impulses read back (normal and reconstructed tangent) are the applied friction.
        assert!(
            (ratio * G - decel).abs() < 0.01 * decel,
            "μ = {mu}: ratio {ratio}, decel {decel}"
        );
        factors.push(factor);
    }
    // Multiply combine rule with robot μ = 1: friction ∝ the surface's μ.
    for f in &factors {
        assert!((f - factors[0]).abs() < 0.005, "{factors:?}");
    }
}

#[test]
fn friction_override_replaces_the_surface_friction() {
    let options = SimOptions {
        friction_override: [("floor".to_owned(), 0.1)].into(),
        ..SimOptions::default()
    };
    let (reference, _) = sliding_box(
        &SimEnvironment::flat_floor(0.25, 5.0),
        &SimOptions::default(),
    );
    let (decel, _) = sliding_box(&SimEnvironment::flat_floor(0.5, 5.0), &options);
    // The override (0.1) replaces the plan's 0.5: 0.1/0.25 of the μ = 0.25 deceleration.
    assert!(
        (decel / reference - 0.4).abs() < 0.005,
        "{decel} vs {reference}"
    );
    let bad = SimOptions {
        friction_override: [("flor".to_owned(), 0.1)].into(),
        ..SimOptions::default()
    };
    let e = SimWorld::new(&SimEnvironment::flat_floor(0.5, 5.0), &bad)
        .err()
        .expect("unknown surface")
        .to_string();
    assert!(
        e.contains("friction_override.flor") && e.contains("floor"),
        "{e}"
    );
}

#[test]
fn a_surface_on_an_obstacle_face_keeps_its_own_friction() {
    // The floor block's top face is the floor surface: contacts there take the surface's μ
    // (0.3), not the obstacle's (0.9), however rapier splits them between the two colliders.
    let mut env = SimEnvironment::flat_floor(0.3, 5.0);
    env.obstacles.push(
        Obstacle::new_box(
            "floor block",
            Isometry3::translation(0.0, 0.0, -0.25),
            Vector3::new(5.0, 5.0, 0.25),
        )
        .expect("box"),
    );
    let options = SimOptions {
        obstacle_friction: 0.9,
        ..SimOptions::default()
    };
    let (reference, _) = sliding_box(&SimEnvironment::flat_floor(0.3, 5.0), &options);
    let (decel, ratio) = sliding_box(&env, &options);
    println!(
        "surface on an obstacle: deceleration {decel:.4} (the surface alone {reference:.4}), ratio {ratio:.4}"
    );
    assert!(
        (decel - reference).abs() < 0.005 * reference,
        "{decel} vs {reference}"
    );
    // Off the surface patch the obstacle's friction applies.
    let mut small = env.clone();
    small.surfaces[0].vertices_local_m = vec![
        Vector2::new(-0.5, -0.5),
        Vector2::new(-0.3, -0.5),
        Vector2::new(-0.3, 0.5),
        Vector2::new(-0.5, 0.5),
    ];
    let mut world = SimWorld::new(&small, &options).expect("world");
    let body = add_box(
        &mut world,
        [0.1, 0.1, 0.1],
        2.0,
        0.1 + 1e-4,
        [1.0, 0.0, 0.0],
    );
    for _ in 0..50 {
        world.step();
    }
    let v1 = world.physics.bodies[body].linvel().x as f64;
    for _ in 0..50 {
        world.step();
    }
    let v2 = world.physics.bodies[body].linvel().x as f64;
    let decel = (v1 - v2) / 0.05;
    let factor = decel / (0.9 * G);
    assert!(
        factor > COULOMB_KINETIC_FACTOR_RANGE.0 && factor <= COULOMB_KINETIC_FACTOR_RANGE.1,
        "{decel}"
    );
}

#[test]
fn half_sitting_on_floor_puts_the_soles_at_zero_height() {
    let robot = hrp4();
    let q = half_sitting_on_floor(&robot);
    let mut data = RobotData::new(&robot.model);
    forward_kinematics(&robot.model, &mut data, &q);
    for foot in ["RightFoot", "LeftFoot"] {
        let id = robot.model.frame_id(foot).expect("foot");
        let pose = data.pose_world_frame(id);
        assert!(
            pose.translation.z.abs() < 1e-9,
            "{foot}: {}",
            pose.translation.z
        );
        assert!((pose.rotation * Vector3::z()).z > 1.0 - 1e-9);
    }
}

#[test]
fn free_falling_robot_reads_no_specific_force() {
    let robot = hrp4();
    let mut q = robot.description.half_sitting(&robot.model);
    set_base_pose(
        &robot.model,
        &mut q,
        &Isometry3::from_parts(
            Translation3::new(0.0, 0.0, 5.0),
            UnitQuaternion::from_euler_angles(0.1, -0.2, 0.3),
        ),
    );
    let mut sim =
        SimRobot::new(&robot, &empty_environment(), &q, SimOptions::default()).expect("robot");
    let targets = JointTargets {
        positions_rad: sim
            .read_sensors()
            .expect("sensors")
            .joint_positions_rad
            .clone(),
    };
    let mut worst_specific_force: f64 = 0.0;
    let (mut t0, mut v0) = (0.0, 0.0);
    for cycle in 0..40 {
        sim.write_targets(&targets).expect("step");
        let s = sim.read_sensors().expect("sensors");
        worst_specific_force = worst_specific_force.max(s.imu.linear_acceleration_imu_mps2.norm());
        assert!(s
            .force_sensors
            .iter()
            .all(|f| f.force_sensor_n.norm() == 0.0));
        if cycle == 0 {
            t0 = sim.ground_truth().time_s;
            v0 = sim.ground_truth().base_linear_velocity_world_mps.z;
        }
    }
    let truth = sim.ground_truth();
    let t = truth.time_s - t0;
    // The root origin falls at g (its rotation stays ~0: the posture is held, nothing pushes).
    let dv = truth.base_linear_velocity_world_mps.z - v0;
    println!(
        "free fall: Δv_z = {dv:.5} m/s over {t:.3} s vs −g t = {:.5}; max |specific force| \
         {worst_specific_force:.2e} m/s²",
        -G * t
    );
    assert!((dv + G * t).abs() < 1e-3, "{dv} vs {}", -G * t);
    assert!(worst_specific_force < 0.05, "{worst_specific_force}");
}

/// The robot standing at half-sitting on the floor for `seconds`, targets = initial posture.
struct Standing {
    robot: LoadedRobot,
    sim: SimRobot,
}

fn standing() -> Standing {
    let robot = hrp4();
    let q0 = half_sitting_on_floor(&robot);
    let sim = SimRobot::new(
        &robot,
        &SimEnvironment::flat_floor(0.5, 3.0),
        &q0,
        SimOptions::default(),
    )
    .expect("robot");
    Standing { robot, sim }
}

#[test]
fn standing_robot_holds_half_sitting_and_its_feet_carry_its_weight() {
    let Standing { robot, mut sim } = standing();
    let weight = robot.model.total_mass_kg() * G;
    let targets = JointTargets {
        positions_rad: robot
            .model
            .actuated_joints()
            .map(|j| half_sitting_on_floor(&robot)[j.idx_q])
            .collect(),
    };
    let (mut worst_force, mut worst_tracking, mut worst_truth) = (0.0f64, 0.0f64, 0.0f64);
    let (mut worst_lateral, mut worst_yaw) = (0.0f64, 0.0f64);
    let mut worst_acc: f64 = 0.0;
    let cycles = 400; // 2 s
    for cycle in 0..cycles {
        sim.write_targets(&targets).expect("step");
        let s = sim.read_sensors().expect("sensors").clone();
        let truth = sim.ground_truth().clone();
        assert!(
            truth.fall.is_none(),
            "fell at cycle {cycle}: {:?}",
            truth.fall
        );
        if cycle < 100 {
            continue; // the first 0.5 s: settling onto the contacts
        }
        // Each foot sensor's reading, moved to the world at the sole, equals the truth there.
        let mut fz = 0.0;
        for (sensor, surface, frame) in [
            ("RightFootForceSensor", "RightFoot", "rfsensor"),
            ("LeftFootForceSensor", "LeftFoot", "lfsensor"),
        ] {
            let reading = s.force_sensor(sensor).expect("sensor");
            let t = truth.contact(surface).expect("surface");
            if cycle >= cycles - 200 {
                worst_lateral = worst_lateral.max(t.force_local_n.xy().norm());
                worst_yaw = worst_yaw.max(t.torque_local_nm.z.abs());
            }
            let mut data = RobotData::new(&robot.model);
            forward_kinematics(&robot.model, &mut data, &truth.q);
            let pose_s = *data.pose_world_frame(robot.model.frame_id(frame).expect("frame"));
            let f_world = pose_s.rotation * reading.force_sensor_n;
            let m_world_sensor = pose_s.rotation * reading.torque_sensor_nm;
            let lever = pose_s.translation.vector - t.pose_world_surface.translation.vector;
            let m_world_sole = m_world_sensor + lever.cross(&f_world);
            worst_truth = worst_truth
                .max((f_world - t.force_world_n).norm())
                .max((m_world_sole - t.torque_world_nm).norm());
            fz += f_world.z;
            // The centre of pressure lies on the sole.
            let cop_x = -t.torque_local_nm.y / t.force_local_n.z;
            let cop_y = t.torque_local_nm.x / t.force_local_n.z;
            assert!(
                cop_x.abs() <= 0.12 + 1e-3 && cop_y.abs() <= 0.065 + 1e-3,
                "{surface} CoP ({cop_x}, {cop_y})"
            );
        }
        worst_force = worst_force.max((fz - weight).abs() / weight);
        for (k, (q, t)) in s
            .joint_positions_rad
            .iter()
            .zip(&targets.positions_rad)
            .enumerate()
        {
            if (q - t).abs() > worst_tracking && cycle == cycles - 1 {
                println!("{}: error {:.5}", sim.joint_names()[k], q - t);
            }
            worst_tracking = worst_tracking.max((q - t).abs());
        }
        worst_acc = worst_acc.max(
            (s.imu.orientation_world_imu * s.imu.linear_acceleration_imu_mps2
                - Vector3::new(0.0, 0.0, G))
            .norm(),
        );
    }
    println!(
        "standing 2 s: worst |Σ f_z − m g| / m g = {worst_force:.4}, worst joint tracking error {worst_tracking:.5} rad, \
         F/T vs truth {worst_truth:.2e}, IMU specific force off +g by ≤ {worst_acc:.3} m/s²"
    );
    println!(
        "standing, last second: internal (tangential) foot force ≤ {worst_lateral:.2} N, \
         yaw torque ≤ {worst_yaw:.2} N·m"
    );
    assert!(worst_force < 0.02, "{worst_force}");
    // Standing still, the feet carry no internal squeeze or twist beyond a few newtons.
    assert!(
        worst_lateral < 10.0 && worst_yaw < 3.0,
        "{worst_lateral} N, {worst_yaw} N·m"
    );
    assert!(worst_truth < 1e-6 * weight, "{worst_truth}");
    // Tracking: a joint's steady error is its gravity torque over its stiffness (≤ 0.02 rad at
    // full effort); measured here ~3e-3 rad at half-sitting.
    assert!(worst_tracking < 5e-3, "{worst_tracking}");
    assert!(worst_acc < 0.5, "{worst_acc}");
    let com = sim.ground_truth().com_world_m;
    let mut data = RobotData::new(&robot.model);
    forward_kinematics(&robot.model, &mut data, &sim.ground_truth().q);
    let com_model = planner::robot::center_of_mass(&robot.model, &mut data);
    assert!((com - com_model).norm() < 1e-4, "{com} vs {com_model}");
}

#[test]
fn bad_targets_are_errors_not_panics() {
    let Standing { mut sim, .. } = standing();
    let n = sim.joint_names().len();
    let e = sim
        .write_targets(&JointTargets {
            positions_rad: vec![0.0; n - 1],
        })
        .expect_err("short");
    assert!(e.to_string().contains(&format!("{n} joints")), "{e}");
    let mut nan = vec![0.0; n];
    nan[3] = f64::NAN;
    let e = sim
        .write_targets(&JointTargets { positions_rad: nan })
        .expect_err("nan");
    assert!(e.to_string().contains("positions_rad[3]"), "{e}");
    let robot = hrp4();
    let e = SimRobot::new(
        &robot,
        &empty_environment(),
        &DVector::zeros(3),
        SimOptions::default(),
    )
    .err()
    .expect("short q");
    assert!(e.to_string().contains("initial configuration"), "{e}");
}

#[test]
fn simulated_model_matches_the_planner_model() {
    // Independent of the sensors: the link poses of the multibody equal our FK, and the
    // bodies' masses sum to the model's.
    let Standing { robot, sim } = standing();
    let truth = sim.ground_truth();
    let mut data = RobotData::new(&robot.model);
    forward_kinematics(&robot.model, &mut data, &truth.q);
    let world = sim.world();
    let mut mass = 0.0;
    let mut worst: f64 = 0.0;
    for (b, &h) in sim.body_handles().iter().enumerate() {
        let rb = &world.physics.bodies[h];
        mass += rb.mass() as f64;
        let p = super::convert::from_pose(rb.position());
        let ours = data.pose_world_body[b];
        worst = worst.max((p.translation.vector - ours.translation.vector).norm());
        worst = worst.max(p.rotation.angle_to(&ours.rotation));
    }
    assert!((mass - robot.model.total_mass_kg()).abs() < 1e-3, "{mass}");
    assert!(worst < 1e-5, "{worst}");
}

#[test]
fn the_example_plan_environment_has_its_surfaces_and_friction() {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../planner/src/plan/testdata/example.plan.json");
    let plan = match planner::plan::load_plan_file(&path) {
        Ok(p) => p,
        Err(e) => panic!("{e}"),
    };
    let env = SimEnvironment::from_plan(&plan);
    let options = SimOptions {
        friction_override: [("board".to_owned(), 0.2)].into(),
        ..SimOptions::default()
    };
    let world = SimWorld::new(&env, &options).expect("world");
    let friction: Vec<(String, f64)> = world
        .surface_friction()
        .map(|(n, mu)| (n.to_owned(), mu))
        .collect();
    let expected: Vec<(String, f64)> = plan
        .surfaces
        .iter()
        .map(|s| {
            (
                s.name.clone(),
                if s.name == "board" { 0.2 } else { s.friction },
            )
        })
        .collect();
    assert_eq!(friction, expected);
    assert_eq!(
        world.physics.colliders.len(),
        plan.surfaces.len() + plan.obstacles.len()
    );
    // Every surface collider's top face is the surface plane, facing its normal.
    for (i, s) in plan.surfaces.iter().enumerate() {
        let tag = ColliderTag::Surface(i);
        let (_, c) = world
            .physics
            .colliders
            .iter()
            .find(|(_, c)| ColliderTag::decode(c.user_data) == Some(tag))
            .expect("surface collider");
        let centre = s.pose_world_surface.translation.vector;
        let n = s.pose_world_surface.rotation * Vector3::z();
        let above = super::convert::to_vector(&(centre + n * 1e-3));
        let below = super::convert::to_vector(&(centre - n * 1e-3));
        let pose = *c.position();
        assert!(!c.shape().contains_point(&pose, above), "{}", s.name);
        assert!(c.shape().contains_point(&pose, below), "{}", s.name);
        assert!((c.friction() as f64 - expected[i].1).abs() < 1e-6);
    }
}

#[test]
fn a_robot_pushed_over_falls_and_says_so() {
    // Half-sitting, but both ankles commanded 0.5 rad forward: the robot tips over.
    let Standing { robot, mut sim } = standing();
    let q0 = half_sitting_on_floor(&robot);
    let mut targets: Vec<f64> = robot.model.actuated_joints().map(|j| q0[j.idx_q]).collect();
    for (k, name) in sim.joint_names().to_vec().iter().enumerate() {
        if name.ends_with("ANKLE_P") {
            targets[k] += 0.5;
        }
    }
    let targets = JointTargets {
        positions_rad: targets,
    };
    let mut fell_at = None;
    for cycle in 0..600 {
        sim.write_targets(&targets).expect("step");
        if sim.ground_truth().fall.is_some() {
            fell_at = Some(cycle);
            break;
        }
    }
    let fall = sim.ground_truth().fall.clone();
    println!("pushed over: fall {fall:?} at cycle {fell_at:?}");
    assert!(fell_at.is_some(), "no fall detected in 3 s");
}

#[test]
fn joint_frames_and_mimic_fingers_match_the_model_in_any_posture() {
    // Weightless robot, every joint commanded to a seeded random angle within its limits: after
    // 1 s every rapier link pose equals our FK of the measured configuration (the joint axes,
    // placements and the mimic distal fingers at 0.8 × their master).
    let robot = hrp4();
    let model = &robot.model;
    let mut rng = planner::stance::SplitMix64::new(11);
    let mut q = robot.description.half_sitting(model);
    set_base_pose(model, &mut q, &Isometry3::translation(0.0, 0.0, 1.0));
    let weightless = SimEnvironment {
        gravity_world_mps2: Vector3::zeros(),
        ..empty_environment()
    };
    let mut sim = SimRobot::new(&robot, &weightless, &q, SimOptions::default()).expect("robot");
    let targets = JointTargets {
        positions_rad: model
            .actuated_joints()
            .map(|j| {
                let (lo, hi) = (j.limits.lower.max(-2.0), j.limits.upper.min(2.0));
                lo + 0.2 * (hi - lo) + 0.6 * (hi - lo) * rng.range(0.0, 1.0)
            })
            .collect(),
    };
    for _ in 0..200 {
        sim.write_targets(&targets).expect("step");
    }
    let s = sim.read_sensors().expect("sensors").clone();
    let mut worst_tracking: f64 = 0.0;
    for (q, t) in s.joint_positions_rad.iter().zip(&targets.positions_rad) {
        worst_tracking = worst_tracking.max((q - t).abs());
    }
    let worst_speed = s
        .joint_velocities_radps
        .iter()
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let truth = sim.ground_truth();
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &truth.q);
    let world = sim.world();
    let mut worst_pose: f64 = 0.0;
    for (b, &h) in sim.body_handles().iter().enumerate() {
        let p = super::convert::from_pose(world.physics.bodies[h].position());
        let ours = data.pose_world_body[b];
        worst_pose = worst_pose
            .max((p.translation.vector - ours.translation.vector).norm())
            .max(p.rotation.angle_to(&ours.rotation));
    }
    println!(
        "random posture: tracking {worst_tracking:.2e} rad, joint speed {worst_speed:.2e} rad/s, \
         link poses vs FK {worst_pose:.2e}"
    );
    assert!(worst_tracking < 1e-3, "{worst_tracking}");
    assert!(worst_speed < 1e-2, "{worst_speed}");
    assert!(worst_pose < 1e-3, "{worst_pose}");
}

#[test]
fn a_sliding_multibody_link_feels_the_surface_friction() {
    // The robot's contacts go through rapier's multibody (generic) contact constraints, not
    // the rigid-body SIMD ones of the box tests: a two-link multibody (a 0.24 × 0.13 × 0.04 m
    // sole with a motor-held block on top, the shape of a foot) launched on the floor
    // decelerates at exactly μ g (measured 1.0004 μ g): the robot feels the surface's μ.
    use rapier3d::dynamics::{GenericJointBuilder, JointAxesMask, JointAxis, MotorModel};
    for mu in [0.25, 0.5] {
        let mut world = SimWorld::new(&SimEnvironment::flat_floor(mu, 5.0), &SimOptions::default())
            .expect("world");
        world.track_bodies(2);
        let physics = &mut world.physics;
        let mut link = |z: f32, h: [f32; 3], tag: usize| {
            let body = physics.bodies.insert(
                RigidBodyBuilder::dynamic()
                    .translation(Vector::new(0.0, 0.0, z))
                    .linvel(Vector::new(1.5, 0.0, 0.0))
                    .can_sleep(false),
            );
            physics.colliders.insert_with_parent(
                ColliderBuilder::cuboid(h[0], h[1], h[2])
                    .density(1000.0)
                    .friction(1.0)
                    .friction_combine_rule(CoefficientCombineRule::Multiply)
                    .user_data(ColliderTag::Robot(tag).encode()),
                body,
                &mut physics.bodies,
            );
            body
        };
        let sole = link(0.0201, [0.12, 0.065, 0.02], 0);
        let block = link(0.09, [0.03, 0.03, 0.03], 1);
        let joint = GenericJointBuilder::new(JointAxesMask::LOCKED_REVOLUTE_AXES)
            .local_anchor1(Vector::new(0.0, 0.0, 0.07))
            .local_anchor2(Vector::ZERO)
            .motor_model(JointAxis::AngX, MotorModel::ForceBased)
            .motor_position(JointAxis::AngX, 0.0, 100.0, 5.0)
            .build();
        physics
            .multibody_joints
            .insert(sole, block, joint, true)
            .expect("multibody");
        // A multibody starts from its own generalized velocities (free root first: the root's
        // centre-of-mass velocity, world axes), not from the bodies' velocities.
        let link = *physics
            .multibody_joints
            .rigid_body_link(sole)
            .expect("link");
        let mb = physics
            .multibody_joints
            .get_multibody_mut(link.multibody)
            .expect("multibody");
        mb.forward_kinematics(&physics.bodies, true);
        mb.generalized_velocity_mut()[0] = 1.5;
        let mut out = [ContactImpulse::default(); 2];
        for _ in 0..50 {
            world.step();
        }
        world.take_contact_impulses(&mut out);
        let v1 = world.physics.bodies[sole].linvel().x as f64;
        for _ in 0..100 {
            world.step();
        }
        let v2 = world.physics.bodies[sole].linvel().x as f64;
        let duration = world.take_contact_impulses(&mut out);
        assert!(v2 > 0.05, "stopped: {v2}");
        let factor = (v1 - v2) / 0.1 / (mu * G);
        let (f, _) = out[0].mean_wrench_at(&Vector3::zeros(), duration);
        let ratio = -f.x / f.z;
        println!(
            "multibody sole, μ = {mu}: deceleration / μ g = {factor:.4}, impulses' |f_t|/f_n = {ratio:.4}"
        );
        assert!((factor - 1.0).abs() < 0.01, "{factor}");
        // The friction read from the generic constraints' impulses is μ too (the F/T path).
        assert!((ratio - mu).abs() < 0.01 * mu, "{ratio}");
    }
}

#[test]
fn the_robot_stands_on_the_paper_scenario_floor_surface() {
    // The floor surface lies on the floor block's top face: the feet must touch the surface
    // alone (μ 0.5), never the block nor the slope beside the left foot, and carry the weight.
    // (An earlier slope block overlapped the left foot's outer edge at the start; this test
    // caught it.)
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/scenarios/paper-experiment.scenario.json");
    let scenario = match planner::scenario::load_scenario_file(&path) {
        Ok(s) => s,
        Err(e) => panic!("{e}"),
    };
    let robot = hrp4();
    let q0 = half_sitting_on_floor(&robot);
    let env = SimEnvironment::from_scenario(&scenario);
    let mut sim = SimRobot::new(&robot, &env, &q0, SimOptions::default()).expect("robot");
    let targets = JointTargets {
        positions_rad: robot.model.actuated_joints().map(|j| q0[j.idx_q]).collect(),
    };
    let weight = robot.model.total_mass_kg() * G;
    for cycle in 0..200 {
        sim.write_targets(&targets).expect("step");
        let truth = sim.ground_truth();
        assert!(truth.fall.is_none(), "{:?}", truth.fall);
        if cycle < 100 {
            continue;
        }
        let mut fz = 0.0;
        for foot in ["RightFoot", "LeftFoot"] {
            let c = truth.contact(foot).expect("foot");
            assert_eq!(c.touching, vec!["floor".to_owned()], "{foot}");
            fz += c.force_world_n.z;
        }
        assert!((fz - weight).abs() < 0.02 * weight, "{fz} vs {weight}");
    }
    assert_eq!(sim.ground_truth().friction("slope"), Some(0.25));
}
