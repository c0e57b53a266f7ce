//! The controller on the kinematic test robot (no rapier): the example plan end to end, and
//! each task checked against what the robot did.

use nalgebra::Vector3;

use super::test_robot::{KinematicRobot, SpringSurface};
use super::test_support::{example_plan, hrp4};
use super::*;
use crate::backend::Robot;
use planner::plan::LoadedPlan;

/// The example plan's board, as a spring surface.
fn board(plan: &LoadedPlan, friction: f64, stiffness: f64) -> SpringSurface {
    let s = plan.surface("board").expect("board");
    SpringSurface {
        pose_world_surface: s.pose_world_surface,
        friction,
        half_extents_m: [0.25, 0.25],
        stiffness_n_per_m: stiffness,
    }
}

/// The posture of the first state with the right hand where the second state's swing starts
/// (the planner's IK, as a plan's previous state would leave the robot).
fn initial_joints(plan: &LoadedPlan) -> Vec<f64> {
    use planner::ik::{ContactTarget, IkSettings, IkTargets, TargetMode, WholeBodyIk};
    let robot = hrp4();
    let model = &robot.model;
    let first = &plan.plan.states[0];
    let mut targets = IkTargets {
        contacts: first
            .contacts
            .iter()
            .map(|c| ContactTarget {
                surface: c.name.clone(),
                pose_world_surface: c.pose_world_surface(),
                mode: TargetMode::Fixed,
            })
            .collect(),
        com_world: Some(nalgebra::Point3::from(first.com_target_world_m)),
    };
    if let Some(tr) = plan.plan.states.get(1).and_then(|s| s.trajectories.first()) {
        targets.contacts.push(ContactTarget {
            surface: tr.contact.clone(),
            pose_world_surface: super::fsm::sample_trajectory(tr, 0.0).pose_world_patch,
            mode: TargetMode::Fixed,
        });
    }
    let (collision, _) = planner::robot::RobotCollision::new(model, &robot.description.collision_ignore);
    let environment = planner::robot::Environment::new(vec![]);
    let mut ik = WholeBodyIk::new(model, IkSettings::default()).expect("ik");
    let posture = robot.description.half_sitting(model);
    let mut data = planner::robot::RobotData::new(model);
    let seed = planner::ik::seed_configuration(model, &mut data, &posture, &targets);
    let result = ik
        .solve(model, &collision, &environment, &targets, &seed, &posture)
        .expect("ik targets");
    assert!(result.is_reached(), "{:?}", result.status);
    model.actuated_joints().map(|j| result.q[j.idx_q]).collect()
}

fn robot_for(plan: &LoadedPlan, surfaces: Vec<SpringSurface>) -> KinematicRobot {
    let robot = hrp4();
    let joints = initial_joints(plan);
    let right = plan.plan.states[0]
        .contacts
        .iter()
        .find(|c| c.name == "RightFoot")
        .expect("right foot")
        .pose_world_surface();
    KinematicRobot::new(
        &robot,
        &joints,
        ("RightFoot", right),
        &["RightFoot", "LeftFoot"],
        &["RightHandPad"],
        surfaces,
        0.005,
    )
}

fn controller_for(plan: LoadedPlan) -> Controller {
    let robot = hrp4();
    Controller::new(&robot.model, &robot.description, plan, ControllerSettings::default())
        .expect("controller")
}

/// Runs `plan` on `robot`, collecting every output.
fn run_collect(robot: &mut KinematicRobot, plan: LoadedPlan) -> (RunSummary, Vec<CycleOutput>) {
    let mut controller = controller_for(plan);
    let mut outputs = Vec::new();
    let summary = run(
        robot,
        &mut controller,
        &RunOptions {
            hold_after_end_s: 0.0,
            max_duration_s: 60.0,
        },
        |o| outputs.push(o.clone()),
    )
    .expect("run");
    (summary, outputs)
}

fn contact<'a>(o: &'a CycleOutput, name: &str) -> Option<&'a ContactReport> {
    o.contacts.iter().find(|c| c.name == name)
}

#[test]
fn diagnostic_example_plan() {
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let (summary, outputs) = run_collect(&mut robot, plan);
    let mut last_state = String::new();
    let b = board(&example_plan(), 1.0, 2e4).pose_world_surface;
    for o in outputs.iter().step_by(20) {
        if let Some(h) = contact(o, "RightHandPad") {
            let local = b.inverse() * nalgebra::Point3::from(h.patch_position_actual_world_m);
            let dlocal = b.inverse() * nalgebra::Point3::from(h.patch_position_desired_world_m);
            println!("  t={:.2} hand local {:.4?} desired {:.4?} f={:.2?} tau={:.2?}", o.time_s, local.coords, dlocal.coords, h.measured_force_local_n, h.measured_torque_local_nm);
        }
        if o.state_name != last_state || o.cycle % 200 == 0 {
            last_state.clone_from(&o.state_name);
            let hand = contact(o, "RightHandPad");
            println!(
                "t={:.2} {} {:?} r={:.4} com_err={:.4} hand={:?} f_n={:?} target={:?} pos_err={:?} mu={:?} wbc={} tilt={:.3} res={:.4}",
                o.time_s,
                o.state_name,
                o.status,
                o.balance.radius,
                (o.com_measured_world_m - o.com_target_world_m).norm(),
                hand.map(|h| h.role),
                hand.and_then(|h| h.measured_force_local_n.map(|f| f.z)),
                hand.and_then(|h| h.normal_force_target_n),
                hand.map(|h| (h.patch_position_desired_world_m - h.patch_position_actual_world_m).norm()),
                hand.and_then(|h| h.friction_estimate),
                o.whole_body_status,
                o.base_tilt_rad,
                o.base_anchor_residual_m,
            );
        }
    }
    println!("{summary:?}");
}
