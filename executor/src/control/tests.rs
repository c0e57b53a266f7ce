//! The controller on the kinematic test robot (no rapier): the example plan end to end, and
//! each task checked against what the robot did.

use super::test_robot::{KinematicRobot, SpringSurface};
use super::test_support::{example_plan, hrp4};
use super::*;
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
            pose_world_surface: tr.sample_at(0.0).pose_world_patch,
            mode: TargetMode::Fixed,
        });
    }
    let (collision, _) =
        planner::robot::RobotCollision::new(model, &robot.description.collision_ignore);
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

/// The kinematic robot at half-sitting, its right foot on the first state's (no hand contact).
fn half_sitting_on_the_feet(plan: &LoadedPlan) -> KinematicRobot {
    let robot = hrp4();
    let q = robot.description.half_sitting(&robot.model);
    let joints: Vec<f64> = robot.model.actuated_joints().map(|j| q[j.idx_q]).collect();
    let right = plan.plan.states[0].contacts[0].pose_world_surface();
    KinematicRobot::new(
        &robot,
        &joints,
        ("RightFoot", right),
        &["RightFoot", "LeftFoot"],
        &[],
        vec![],
        0.005,
    )
}

fn controller_for(plan: LoadedPlan, settings: ControllerSettings) -> Controller {
    let robot = hrp4();
    Controller::new(&robot.model, &robot.description, plan, settings).expect("controller")
}

/// Runs `plan` on `robot`, collecting every output.
fn run_collect(
    robot: &mut KinematicRobot,
    plan: LoadedPlan,
    settings: ControllerSettings,
) -> (RunSummary, Vec<CycleOutput>) {
    let mut controller = controller_for(plan, settings);
    let mut outputs = Vec::new();
    let summary = run(
        robot,
        &mut controller,
        &RunOptions {
            hold_after_end_s: 0.0,
            max_duration_s: 60.0,
            ..RunOptions::default()
        },
        |o, _, _| {
            outputs.push(o.clone());
            true
        },
    )
    .expect("run");
    (summary, outputs)
}

fn contact<'a>(o: &'a CycleOutput, name: &str) -> Option<&'a ContactReport> {
    o.contacts.iter().find(|c| c.name == name)
}

/// Outputs of the state named `state`, from `skip_s` after its start.
fn in_state<'a>(outputs: &'a [CycleOutput], state: &str, skip_s: f64) -> Vec<&'a CycleOutput> {
    outputs
        .iter()
        .filter(|o| o.state_name == state && o.time_in_state_s >= skip_s && !o.status.is_final())
        .collect()
}

fn rms(values: impl Iterator<Item = f64>) -> f64 {
    let (mut sum, mut n) = (0.0, 0usize);
    for v in values {
        sum += v * v;
        n += 1;
    }
    assert!(n > 0, "no samples");
    (sum / n as f64).sqrt()
}

#[test]
fn the_example_plan_completes_wiping_a_circle_at_its_normal_force() {
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let (summary, outputs) = run_collect(&mut robot, plan, ControllerSettings::default());
    assert_eq!(summary.status, CycleStatus::Completed, "{summary:?}");
    // Every state ran.
    for name in [
        "stand",
        "right_hand_to_board",
        "press_right_hand",
        "right_hand_to_sliding",
        "wipe_circle",
        "right_hand_to_fixed",
        "unload_right_hand",
        "release_right_hand",
    ] {
        assert!(outputs.iter().any(|o| o.state_name == name), "{name}");
    }
    let wipe = in_state(&outputs, "wipe_circle", 0.5);
    // Circle tracking: the patch centre against the trajectory, in the surface plane.
    let tracking = rms(wipe.iter().map(|o| {
        let h = contact(o, "RightHandPad").expect("hand");
        (h.patch_position_desired_world_m - h.patch_position_actual_world_m).norm()
    }));
    // Normal force at the 15 N target.
    let force = rms(wipe.iter().map(|o| {
        let h = contact(o, "RightHandPad").expect("hand");
        h.measured_force_local_n.expect("sensor").z - h.normal_force_target_n.expect("target")
    }));
    // The circle has a 5 cm radius: the hand really moved.
    let xs: Vec<f64> = wipe
        .iter()
        .map(|o| {
            contact(o, "RightHandPad")
                .expect("hand")
                .patch_position_actual_world_m
                .y
        })
        .collect();
    let span =
        xs.iter().cloned().fold(f64::MIN, f64::max) - xs.iter().cloned().fold(f64::MAX, f64::min);
    println!(
        "wipe: tracking RMS {:.2} mm, normal force RMS {force:.3} N, y span {span:.3} m",
        tracking * 1e3
    );
    assert!(tracking < 0.01, "circle tracking RMS {tracking} m");
    assert!(force < 0.5, "normal force RMS {force} N");
    assert!(span > 0.05, "{span}");
    // The Chebyshev QP stayed feasible, the whole-body QP optimal, the targets in the limits.
    let robot_model = hrp4().model;
    let limits: Vec<_> = robot_model.actuated_joints().map(|j| j.limits).collect();
    for o in &outputs {
        assert_eq!(o.whole_body_status, "optimal", "t = {}", o.time_s);
        assert!(
            o.balance.radius > 0.0,
            "t = {}: r = {}",
            o.time_s,
            o.balance.radius
        );
        for (q, l) in o.targets.positions_rad.iter().zip(&limits) {
            assert!(*q >= l.lower - 1e-12 && *q <= l.upper + 1e-12);
        }
    }
}

#[test]
fn a_released_contact_is_unloaded_before_it_lifts_off() {
    // The example without its unload state: the hand is released straight from its 15 N
    // press. Its force is regulated down (in step with the CoM, over at least
    // `release_unload_duration_s`) and the lift waits for ≤ 10 N.
    let mut plan = example_plan();
    plan.plan.states.retain(|s| s.name != "unload_right_hand");
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let settings = ControllerSettings::default();
    let max_n = settings.release_max_normal_force_n;
    let (summary, outputs) = run_collect(&mut robot, plan, settings);
    assert_eq!(summary.status, CycleStatus::Completed, "{summary:?}");
    let release: Vec<_> = outputs
        .iter()
        .filter(|o| o.state_name == "release_right_hand")
        .filter_map(|o| contact(o, "RightHandPad").map(|h| (o.time_s, h)))
        .collect();
    assert!(!release.is_empty());
    let start = release[0].1.patch_position_actual_world_m;
    // The first cycle the patch is 2 mm off where it was: the lift has begun.
    let lift = release
        .iter()
        .position(|(_, h)| (h.patch_position_actual_world_m - start).norm() > 0.002)
        .expect("the hand lifts off");
    let (t_lift, _) = release[lift];
    let before = &release[..lift];
    assert!(!before.is_empty(), "lifted at once");
    let last_force = before
        .last()
        .and_then(|(_, h)| h.measured_force_local_n)
        .map_or(0.0, |f| f.z);
    println!(
        "release: {} cycles unloading, force at lift-off {last_force:.2} N (t = {t_lift:.3} s)",
        before.len()
    );
    assert!(last_force <= max_n + 0.5, "{last_force} N at lift-off");
    let first_force = before[0].1.measured_force_local_n.map_or(0.0, |f| f.z);
    assert!(
        first_force > 12.0,
        "the hand started loaded: {first_force} N"
    );
    // Held down while it unloads, for at least the unload duration.
    let unload_s = t_lift - release[0].0;
    assert!(unload_s >= 2.0 - 0.01, "lifted after {unload_s} s");
    for (_, h) in before {
        assert_eq!(h.role, ContactRole::Released);
    }
}

#[test]
fn the_friction_estimate_converges_to_the_surface_within_2_percent_after_5_s_of_sliding() {
    let plan = example_plan();
    // The plan assumes μ = 1.0; the board's is 0.9. Start the filter from the plan's value.
    let mut robot = robot_for(&plan, vec![board(&plan, 0.9, 2e4)]);
    let settings = ControllerSettings {
        friction_seed_with_first_measurement: false,
        ..ControllerSettings::default()
    };
    let (summary, outputs) = run_collect(&mut robot, plan, settings);
    assert_eq!(summary.status, CycleStatus::Completed, "{summary:?}");
    let wipe = in_state(&outputs, "wipe_circle", 0.0);
    let start = wipe.first().expect("wiping").time_s;
    let after_5s: Vec<f64> = wipe
        .iter()
        .filter(|o| o.time_s >= start + 5.0)
        .map(|o| {
            contact(o, "RightHandPad")
                .and_then(|h| h.friction_estimate)
                .expect("estimate")
        })
        .collect();
    assert!(!after_5s.is_empty());
    let first = contact(wipe[0], "RightHandPad")
        .and_then(|h| h.friction_estimate)
        .expect("estimate");
    assert!(
        (first - 1.0).abs() < 0.02,
        "starts from the plan's μ: {first}"
    );
    for mu in &after_5s {
        assert!((mu - 0.9).abs() < 0.02 * 0.9, "μ = {mu}");
    }
    println!(
        "friction estimate after 5 s: {:.4} (surface 0.9)",
        after_5s[0]
    );
}

#[test]
fn admittance_holds_a_10_n_normal_force_on_a_stiffer_spring() {
    let mut plan = example_plan();
    // The press state holds 10 N for 3 s (no ramp) on a spring 2.5× stiffer.
    let k = plan
        .plan
        .states
        .iter()
        .position(|s| s.name == "press_right_hand")
        .unwrap();
    let state = &mut plan.plan.states[k];
    state.duration_s = 3.0;
    state.completion = vec![planner::plan::Completion::TimeElapsed];
    for c in &mut state.contacts {
        if let Some(nf) = &mut c.normal_force {
            nf.target_n = 10.0;
            nf.from_n = None;
            nf.ramp_duration_s = 0.0;
        }
    }
    // The next states then start from 10 N.
    for s in &mut plan.plan.states[k + 1..] {
        for c in &mut s.contacts {
            if let Some(nf) = &mut c.normal_force {
                if nf.from_n == Some(15.0) {
                    nf.from_n = Some(10.0);
                }
            }
        }
    }
    let plan = planner::plan::check_plan(plan.plan).expect("still a valid plan");
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 5e4)]);
    let (_, outputs) = run_collect(&mut robot, plan, ControllerSettings::default());
    let press = in_state(&outputs, "press_right_hand", 1.0);
    assert!(press.len() > 300);
    let error = rms(press.iter().map(|o| {
        contact(o, "RightHandPad")
            .unwrap()
            .measured_force_local_n
            .unwrap()
            .z
            - 10.0
    }));
    println!(
        "10 N hold: RMS error {error:.2e} N over {} cycles",
        press.len()
    );
    assert!(error < 0.5, "{error}");
    // CoP admittance: the tilt torques follow the Chebyshev QP's (paper §IV).
    let last = contact(press.last().unwrap(), "RightHandPad").unwrap();
    let tau = last.measured_torque_local_nm.unwrap();
    let tau_d = last.desired_torque_local_nm;
    println!(
        "CoP: measured τ {:.3?}, desired {:.3?}",
        tau.xy(),
        tau_d.xy()
    );
    assert!((tau.xy() - tau_d.xy()).norm() < 0.1, "{tau} vs {tau_d}");
}

#[test]
fn the_com_task_converges_to_the_chebyshev_com() {
    // Only the `stand` state, for 3 s, from half-sitting (CoM ~1 cm off the Chebyshev CoM).
    let mut plan = example_plan();
    plan.plan.states.truncate(1);
    plan.plan.states[0].duration_s = 3.0;
    let plan = planner::plan::check_plan(plan.plan).unwrap();
    let mut kinematic = half_sitting_on_the_feet(&plan);
    let (summary, outputs) = run_collect(&mut kinematic, plan, ControllerSettings::default());
    assert_eq!(summary.status, CycleStatus::Completed);
    let error = |o: &CycleOutput| (o.com_measured_world_m - o.com_target_world_m).norm();
    let first = error(&outputs[0]);
    let last = error(outputs.last().unwrap());
    // Independent check: the robot's own CoM (true kinematics) is where the estimate says.
    let mut data = planner::robot::RobotData::new(kinematic.model());
    planner::robot::forward_kinematics(kinematic.model(), &mut data, kinematic.q());
    let com_true = planner::robot::center_of_mass(kinematic.model(), &mut data);
    let com_target = outputs.last().unwrap().com_target_world_m;
    println!(
        "CoM error {first:.4} m → {last:.5} m (true {:.5} m)",
        (com_true - com_target).norm()
    );
    assert!(first > 0.005, "{first}");
    assert!((com_true - com_target).norm() < 1e-3);
    assert!(last < 1e-3, "{last}");
}

#[test]
fn a_surface_more_slippery_than_planned_ends_in_a_safety_stop_and_a_hold() {
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 0.6, 2e4)]);
    let mut controller = controller_for(plan, ControllerSettings::default());
    let mut outputs = Vec::new();
    let summary = run(
        &mut robot,
        &mut controller,
        &RunOptions {
            hold_after_end_s: 0.5,
            max_duration_s: 60.0,
            ..RunOptions::default()
        },
        |o, _, _| {
            outputs.push(o.clone());
            true
        },
    )
    .unwrap();
    match &summary.status {
        CycleStatus::SafetyStop(StopReason::FrictionBelowPlan {
            contact,
            estimated,
            planned,
        }) => {
            assert_eq!(contact, "RightHandPad");
            // The filter starts from the plan's μ = 1 and falls towards the board's 0.6: the
            // stop comes as it crosses 1 − 15 % (`friction_safety_fraction`).
            assert!(
                *estimated < 0.85 && *estimated > 0.6 && *planned == 1.0,
                "{estimated}"
            );
        }
        other => panic!("{other:?}"),
    }
    // Stopped while wiping, then the targets hold still.
    let stop = outputs.iter().position(|o| o.status.is_final()).unwrap();
    assert_eq!(outputs[stop].state_name, "wipe_circle");
    let held = &outputs[stop].targets;
    assert!(outputs[stop..].iter().all(|o| &o.targets == held));
    assert!(outputs.last().unwrap().time_s - outputs[stop].time_s >= 0.5 - 1e-9);
}

#[test]
fn an_unreachable_swing_saturates_at_the_joint_limits_and_times_out() {
    let mut plan = example_plan();
    // Move the board 0.6 m further away: the hand cannot reach it; `right_hand_to_board` must
    // time out (normal_force_reached, 5 s) with every target inside the joint limits.
    let shift = nalgebra::Vector3::new(0.6, -0.3, 0.0);
    let k = plan
        .plan
        .states
        .iter()
        .position(|s| s.name == "right_hand_to_board")
        .unwrap();
    for w in &mut plan.plan.states[k].trajectories[0].waypoints[1..] {
        for a in 0..3 {
            w.position_world_m[a] += shift[a];
        }
    }
    plan.plan.states.truncate(k + 1);
    for c in &mut plan.plan.states[k].contacts {
        if c.name == "RightHandPad" {
            for a in 0..3 {
                c.position_world_m[a] += shift[a];
            }
        }
    }
    let plan = planner::plan::check_plan(plan.plan).unwrap();
    let mut robot = robot_for(&plan, vec![]);
    let (summary, outputs) = run_collect(&mut robot, plan, ControllerSettings::default());
    match &summary.status {
        CycleStatus::Failed { state, reason } => {
            assert_eq!(state, "right_hand_to_board");
            assert!(reason.contains("timeout"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let model = hrp4().model;
    let limits: Vec<_> = model.actuated_joints().map(|j| j.limits).collect();
    let settings = ControllerSettings::default();
    let mut at_limit = 0;
    for pair in outputs.windows(2) {
        for (j, l) in limits.iter().enumerate() {
            let (a, b) = (
                pair[0].targets.positions_rad[j],
                pair[1].targets.positions_rad[j],
            );
            assert!(
                b >= l.lower && b <= l.upper,
                "joint {j}: {b} outside [{}, {}]",
                l.lower,
                l.upper
            );
            let speed = (b - a).abs() / settings.control_period_s;
            assert!(
                speed <= l.velocity * settings.velocity_limit_fraction + 1e-9,
                "joint {j}: {speed} rad/s"
            );
        }
    }
    let last = outputs.last().unwrap();
    for (q, l) in last.targets.positions_rad.iter().zip(&limits) {
        if (q - l.lower).abs() < settings.position_limit_margin_rad + 1e-6
            || (l.upper - q).abs() < settings.position_limit_margin_rad + 1e-6
        {
            at_limit += 1;
        }
    }
    println!("{at_limit} joints at a limit margin when the swing timed out");
    assert!(at_limit > 0, "the reach must be limited by joint limits");
}

#[test]
fn the_achieved_task_velocity_is_the_jacobian_times_the_qp_velocity() {
    // During the swing: the hand's displacement over one cycle (true kinematics of the test
    // robot, a finite difference) against J v dt with v the whole-body QP's velocity.
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let mut controller = controller_for(plan, ControllerSettings::default());
    let model = robot.model().clone();
    let hand = model.frame_id("RightHandPad").unwrap();
    let mut jac = nalgebra::Matrix6xX::zeros(model.nv());
    let mut worst: f64 = 0.0;
    let mut checked = 0;
    for _ in 0..700 {
        let sensors = crate::backend::Robot::read_sensors(&mut robot)
            .unwrap()
            .clone();
        let out = controller.cycle(&sensors).clone();
        let before = robot.data().pose_world_frame[hand.0];
        planner::robot::frame_jacobian(&model, controller.estimator().data(), hand, &mut jac);
        let v = controller.whole_body_velocity().clone();
        crate::backend::Robot::write_targets(&mut robot, &out.targets).unwrap();
        let after = robot.data().pose_world_frame[hand.0];
        if out.state_name == "right_hand_to_board" && out.time_in_state_s > 0.5 {
            let predicted = (&jac * &v).fixed_rows::<3>(0) * 0.005;
            let achieved = after.translation.vector - before.translation.vector;
            if predicted.norm() > 1e-5 {
                worst = worst.max((achieved - predicted).norm() / predicted.norm());
                checked += 1;
            }
        }
    }
    println!("J v dt vs achieved hand displacement: worst relative error {worst:.2e} over {checked} cycles");
    assert!(checked > 100);
    assert!(worst < 0.05, "{worst}");
}

#[test]
fn a_plan_contact_that_is_not_a_robot_surface_is_bad_input() {
    let mut plan = example_plan();
    plan.plan.states[0].contacts[0].name = "RightFootPad".into();
    let plan = planner::plan::check_plan(plan.plan).unwrap();
    let robot = hrp4();
    match Controller::new(
        &robot.model,
        &robot.description,
        plan,
        ControllerSettings::default(),
    ) {
        Err(ControlError::Invalid { field, problem }) => {
            assert_eq!(field, "states[0].contacts[0].name");
            assert!(
                problem.contains("RightFootPad") && problem.contains("RightFoot,"),
                "{problem}"
            );
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn measured_patch_forces_are_the_springs_and_a_tilted_imu_stops_the_motion() {
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let mut controller = controller_for(plan, ControllerSettings::default());
    let hand = robot.model().frame_id("RightHandPad").unwrap();
    let mut compared = 0;
    for _ in 0..1400 {
        let sensors = crate::backend::Robot::read_sensors(&mut robot)
            .unwrap()
            .clone();
        let out = controller.cycle(&sensors).clone();
        // The sensor reading moved to the patch (estimator) against the spring force the test
        // robot applied (world frame, its own kinematics).
        let truth_world = robot.patch_forces_world_n[0];
        if truth_world.norm() > 1.0 {
            let measured = contact(&out, "RightHandPad")
                .unwrap()
                .measured_force_local_n
                .unwrap();
            let rotation = robot.data().pose_world_frame[hand.0].rotation;
            assert!(
                (rotation * measured - truth_world).norm() < 1e-6 * truth_world.norm().max(1.0)
            );
            compared += 1;
        }
        crate::backend::Robot::write_targets(&mut robot, &out.targets).unwrap();
    }
    assert!(compared > 100, "{compared}");
    // The IMU suddenly reads 0.5 rad of extra pitch: falling.
    let mut sensors = crate::backend::Robot::read_sensors(&mut robot)
        .unwrap()
        .clone();
    sensors.imu.orientation_world_imu = nalgebra::UnitQuaternion::from_euler_angles(0.0, 0.5, 0.0)
        * sensors.imu.orientation_world_imu;
    let out = controller.cycle(&sensors).clone();
    match &out.status {
        CycleStatus::SafetyStop(StopReason::Falling { detail }) => {
            assert!(detail.contains("tilted"), "{detail}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn a_board_closer_than_planned_is_met_by_the_guarded_approach_within_its_force_bound() {
    // The board is 3 cm nearer than the plan says. The hand first moves to its swing's start
    // (10 cm in front of the planned board), then follows the plan's slow final approach: it
    // meets the board early, the 10 N completion ends the swing, and the force never comes
    // near the plan's 100 N bound; the admittance then regulates the nearer board as planned.
    // (Before the pre-move, the entry offset faded over the whole swing and the hand hit the
    // board fast enough to pass the bound; the force-bound stop itself is tested with a
    // silent sensor below.)
    let plan = example_plan();
    let mut surface = board(&plan, 1.0, 2e4);
    let normal = surface.pose_world_surface.rotation * nalgebra::Vector3::z();
    surface.pose_world_surface.translation.vector += normal * 0.03;
    let mut robot = robot_for(&plan, vec![surface]);
    let (summary, outputs) = run_collect(&mut robot, plan, ControllerSettings::default());
    assert!(
        matches!(summary.status, CycleStatus::Completed),
        "{:?}",
        summary.status
    );
    let peak = outputs
        .iter()
        .filter(|o| o.state_name == "right_hand_to_board")
        .flat_map(|o| o.contacts.iter())
        .filter(|c| c.name == "RightHandPad")
        .filter_map(|c| c.measured_force_local_n.map(|f| f.z))
        .fold(0.0, f64::max);
    assert!(peak > 1.0 && peak < 30.0, "peak landing force {peak} N");
}

#[test]
fn a_stance_that_cannot_balance_stops_before_it_moves() {
    // The wiping state with nearly frictionless feet: the hand's 15 N of sliding friction
    // cannot be balanced, the Chebyshev QP is infeasible as soon as the wipe starts.
    let mut plan = example_plan();
    let k = plan
        .plan
        .states
        .iter()
        .position(|s| s.name == "wipe_circle")
        .unwrap();
    for c in &mut plan.plan.states[k].contacts {
        if c.limb.ends_with("foot") {
            c.friction = 0.001;
        }
    }
    let plan = planner::plan::check_plan(plan.plan).unwrap();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let (summary, outputs) = run_collect(&mut robot, plan, ControllerSettings::default());
    match &summary.status {
        CycleStatus::SafetyStop(StopReason::BalanceInfeasible { detail }) => {
            assert!(detail.contains("wipe_circle"), "{detail}")
        }
        other => panic!("{other:?}"),
    }
    let stop = outputs.iter().position(|o| o.status.is_final()).unwrap();
    assert!(outputs[stop].balance.radius < 0.0);
    assert!(
        outputs[stop].time_in_state_s < 0.05,
        "{}",
        outputs[stop].time_in_state_s
    );
}

#[test]
fn a_sliding_contact_whose_sensor_goes_silent_stops_the_motion() {
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let mut controller = controller_for(plan, ControllerSettings::default());
    loop {
        let sensors = crate::backend::Robot::read_sensors(&mut robot)
            .unwrap()
            .clone();
        let out = controller.cycle(&sensors).clone();
        assert_eq!(out.status, CycleStatus::Running, "{:?}", out.status);
        crate::backend::Robot::write_targets(&mut robot, &out.targets).unwrap();
        if out.state_name == "wipe_circle" && out.time_in_state_s > 0.5 {
            break;
        }
    }
    let mut sensors = crate::backend::Robot::read_sensors(&mut robot)
        .unwrap()
        .clone();
    sensors
        .force_sensors
        .retain(|s| s.name != "RightHandForceSensor");
    match &controller.cycle(&sensors).status {
        CycleStatus::SafetyStop(StopReason::ForceOutOfBounds { contact, detail }) => {
            assert_eq!(contact, "RightHandPad");
            assert!(detail.contains("RightHandForceSensor"), "{detail}");
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_torso_task_keeps_the_chest_upright_while_the_hand_reaches_and_wipes() {
    // The example plan (the right hand to the board, pressed to 15 N, a 5 cm circle wiped) on
    // the kinematic robot, with and without the torso task. The torso's tilt (the angle of its
    // z axis from its start, from the robot's own kinematics, not the controller's estimate) is
    // taken every cycle: without the task the chest pitch, the CoM's and the reach's cheapest
    // joint, tilts the torso by 0.17 rad; with it the tilt stays under 0.05 rad (0.03 measured).
    // Both runs complete.
    let run_with = |torso_tilt_weight: f64| {
        let plan = example_plan();
        let mut kinematic = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
        let robot = hrp4();
        let model = &robot.model;
        let torso = model.frame_id("torso").expect("torso link");
        let mut data = planner::robot::RobotData::new(model);
        let mut tilt_of = |q: &nalgebra::DVector<f64>| {
            planner::robot::forward_kinematics(model, &mut data, q);
            data.pose_world_frame(torso).rotation * nalgebra::Vector3::z()
        };
        let z_start = tilt_of(kinematic.q());
        let settings = ControllerSettings {
            torso_tilt_weight,
            ..ControllerSettings::default()
        };
        let mut controller = controller_for(plan, settings);
        let mut max_tilt = 0.0_f64;
        let summary = run(
            &mut kinematic,
            &mut controller,
            &RunOptions {
                hold_after_end_s: 0.0,
                max_duration_s: 60.0,
                ..RunOptions::default()
            },
            |_, _, r| {
                max_tilt = max_tilt.max(tilt_of(r.q()).angle(&z_start));
                true
            },
        )
        .expect("run");
        assert_eq!(summary.status, CycleStatus::Completed, "{summary:?}");
        max_tilt
    };
    let held = run_with(ControllerSettings::default().torso_tilt_weight);
    let free = run_with(0.0);
    println!("largest torso tilt {held:.4} rad with the task, {free:.4} rad without");
    assert!(held < 0.05, "{held}");
    assert!(free > 3.0 * held, "{free}");
}

#[test]
fn the_com_follows_a_moving_reference_closer_with_its_velocity_fed_forward() {
    // The `stand` state made a 4 s force ramp unloading the left foot from 191 N to 38 N: the
    // Chebyshev CoM moves towards the right foot at about 1 cm/s. With the reference's
    // low-passed velocity fed forward the CoM trails it less (RMS over 2–4 s: 5.2 mm against
    // 7.2 mm; a time constant of 10⁶ s leaves no feed-forward). The kinematic robot tracks its
    // targets exactly; in simulation the corridor's largest lag fell from 41 mm to 15 mm.
    let run_with = |com_feedforward_time_constant_s: f64| {
        let mut plan = example_plan();
        plan.plan.states.truncate(1);
        let state = &mut plan.plan.states[0];
        state.kind = planner::plan::StateKind::ForceRamp;
        state.duration_s = 5.0;
        let left = state
            .contacts
            .iter_mut()
            .find(|c| c.name == "LeftFoot")
            .expect("left foot");
        left.normal_force = Some(planner::plan::NormalForceTarget {
            target_n: 38.0,
            from_n: Some(191.2297),
            ramp_duration_s: 4.0,
            tolerance_n: 5.0,
        });
        left.force_target_local_n = [0.0, 0.0, 38.0];
        let plan = planner::plan::check_plan(plan.plan).unwrap();
        let mut kinematic = half_sitting_on_the_feet(&plan);
        // The kinematic robot's feet do not share the load as the CoM moves: the force safety
        // is widened (the CoM's motion is what this test measures).
        let settings = ControllerSettings {
            com_feedforward_time_constant_s,
            force_error_margin_n: 1e3,
            ..ControllerSettings::default()
        };
        let (summary, outputs) = run_collect(&mut kinematic, plan, settings);
        assert_eq!(summary.status, CycleStatus::Completed, "{summary:?}");
        let ramp: Vec<&CycleOutput> = outputs
            .iter()
            .filter(|o| (2.0..4.0).contains(&o.time_in_state_s))
            .collect();
        assert!(!ramp.is_empty());
        let shift = (ramp.last().unwrap().com_target_world_m - ramp[0].com_target_world_m).norm();
        // Once the start's offset (half-sitting is 1 cm off the Chebyshev CoM) has decayed.
        let lag = rms(ramp
            .iter()
            .map(|o| (o.com_measured_world_m - o.com_target_world_m).norm()));
        (lag, shift)
    };
    let (lag_ff, shift_ff) =
        run_with(ControllerSettings::default().com_feedforward_time_constant_s);
    let (lag, shift) = run_with(1e6);
    println!("CoM lag {lag_ff:.4} m with the feed-forward, {lag:.4} m without (reference moved {shift_ff:.3} / {shift:.3} m)");
    assert!(shift_ff > 0.015 && shift > 0.015, "{shift_ff} {shift}");
    assert!(lag_ff < 0.85 * lag, "{lag_ff} vs {lag}");
}

#[test]
fn a_replay_of_the_same_sensors_is_identical_and_a_warm_cycle_allocates_nothing() {
    use crate::backend::Robot;
    use crate::control::clock::FrozenClock;
    // The example plan through its press, slide and wipe: three contacts, a sliding one.
    let plan = example_plan();
    let mut robot = robot_for(&plan, vec![board(&plan, 1.0, 2e4)]);
    let frozen = |plan: LoadedPlan| {
        controller_for(plan, ControllerSettings::default()).with_clock(Box::new(FrozenClock))
    };
    let mut live = frozen(plan.clone());
    let (mut sensors, mut outputs, mut allocations) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..4000 {
        let s = robot.read_sensors().expect("sensors").clone();
        let before = super::test_support::thread_allocations();
        let out = live.cycle(&s);
        allocations.push(super::test_support::thread_allocations() - before);
        robot.write_targets(&out.targets).expect("targets");
        outputs.push(out.clone());
        sensors.push(s);
        if out.status.is_final() {
            break;
        }
    }
    let states: std::collections::BTreeSet<&str> =
        outputs.iter().map(|o| o.state_name.as_str()).collect();
    assert!(states.contains("wipe_circle"), "{states:?}");
    // Replayed from the recorded sensors alone, every output is the same, bit for bit (the
    // Debug text prints every f64 exactly, NaN as NaN, which `==` would call different).
    let mut replay = frozen(plan);
    for (k, (s, expected)) in sensors.iter().zip(&outputs).enumerate() {
        let again = format!("{:?}", replay.cycle(s));
        assert!(
            again == format!("{expected:?}"),
            "cycle {k} differs on replay"
        );
    }
    // After the first cycle of each state (its buffers grow to the state's contacts), none
    // allocates.
    let allocating: Vec<(usize, &str, usize)> = outputs
        .iter()
        .zip(&allocations)
        .enumerate()
        .skip(1)
        .filter(|(k, (o, n))| **n > 0 && outputs[k - 1].state_name == o.state_name)
        .map(|(k, (o, n))| (k, o.state_name.as_str(), *n))
        .take(10)
        .collect();
    assert!(
        allocating.is_empty(),
        "cycles that allocate (cycle, state, count): {allocating:?}"
    );
}
