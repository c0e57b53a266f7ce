//! Tests of the whole-body IK on the shipped HRP-4-class robot and the paper's stance.

use std::path::PathBuf;

use nalgebra::{DVector, Isometry3, Translation3, Vector3};

use super::*;
use crate::balance::{ChebyshevQp, ChebyshevSettings};
use crate::qp::ActiveSetSolver;
use crate::robot::collision::{Environment, Obstacle, RobotCollision};
use crate::robot::{forward_kinematics, LoadedRobot, RobotData, RobotModel};
use crate::stance::load_stance_file;

fn robot() -> (LoadedRobot, RobotCollision) {
    let robot = crate::robot::test_util::hrp4();
    let (collision, _) = RobotCollision::new(&robot.model, &robot.description.collision_ignore);
    (robot, collision)
}

fn paper_targets() -> IkTargets {
    paper().0
}

/// The paper's four-contact stance: targets (CoM from the Chebyshev QP) and its obstacles
/// (floor, slope, board, wall).
fn paper() -> (IkTargets, Environment) {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/stances/paper-four-fixed.json");
    let (file, stance) = load_stance_file(&path).expect("shipped stance");
    let environment = Environment::new(file.obstacles().expect("valid obstacles"));
    let mut qp = ChebyshevQp::new(ChebyshevSettings::default()).expect("settings");
    let balance = qp.solve(&stance, &mut ActiveSetSolver::default(), None);
    let com = balance.solution.as_ref().expect("feasible").com_world_m;
    (IkTargets::from_stance(&stance, Some(com)), environment)
}

fn solve(
    robot: &LoadedRobot,
    collision: &RobotCollision,
    environment: &Environment,
    targets: &IkTargets,
) -> IkResult {
    let model = &robot.model;
    let posture = robot.description.half_sitting(model);
    let mut data = RobotData::new(model);
    let seed = seed_configuration(model, &mut data, &posture, targets);
    let mut ik = WholeBodyIk::new(model, IkSettings::default()).expect("settings");
    let result = ik
        .solve(model, collision, environment, targets, &seed, &posture)
        .expect("valid targets");
    assert_within_limits(model, &result.q);
    result
}

fn assert_within_limits(model: &RobotModel, q: &DVector<f64>) {
    for j in model.actuated_joints() {
        let x = q[j.idx_q];
        assert!(
            x >= j.limits.lower && x <= j.limits.upper,
            "{}: {x} outside [{}, {}]",
            j.name,
            j.limits.lower,
            j.limits.upper
        );
    }
}

#[test]
fn the_paper_four_contact_stance_is_reached_collision_free() {
    let (robot, collision) = robot();
    let (targets, environment) = paper();
    assert_eq!(environment.obstacles.len(), 4);
    let result = solve(&robot, &collision, &environment, &targets);
    println!(
        "paper-four-fixed: {:?} after {} iterations; CoM {:.3} mm; self {:?}; environment {:?}",
        result.status,
        result.iterations,
        result.com_error_m * 1e3,
        result.min_self,
        result.min_environment
    );
    for c in &result.contacts {
        println!(
            "  {:<14} {:.3} mm {:.5} rad",
            c.surface,
            c.position_error_m * 1e3,
            c.angle_error_rad
        );
    }
    assert_eq!(result.status, IkStatus::Reached);
    for c in &result.contacts {
        assert!(
            c.position_error_m <= 1e-3 && c.angle_error_rad <= 0.01,
            "{c:?}"
        );
    }
    assert!(result.com_error_m <= 1e-3);
    assert!(result.min_self.expect("pairs").distance_m > 0.0);
    assert!(result.min_environment.expect("obstacles").distance_m > 0.0);
}

#[test]
fn a_hand_half_a_metre_beyond_reach_is_reported_by_name() {
    let (robot, collision) = robot();
    let mut targets = paper_targets();
    let model = &robot.model;
    // The right arm's reach from the shoulder joint to the pad, arm straight: upper arm 0.281 m,
    // forearm 0.221 m, wrist to pad 0.18 m. The target goes 0.5 m beyond it, in the direction
    // of the paper's target from the shoulder at half-sitting.
    let reach_m = 0.1 + 0.18086 + 0.1 + 0.12046 + 0.18;
    let posture = robot.description.half_sitting(model);
    let mut data = RobotData::new(model);
    let seed = seed_configuration(model, &mut data, &posture, &targets);
    forward_kinematics(model, &mut data, &seed);
    let shoulder = data.pose_world_body[model.body_index("R_SHOULDER_P_LINK").expect("link")]
        .translation
        .vector;
    let hand = targets
        .contacts
        .iter_mut()
        .find(|c| c.surface == "RightHandPad")
        .expect("hand");
    let p = hand.pose_world_surface.translation.vector;
    let away = (p - shoulder).normalize();
    hand.pose_world_surface.translation.vector = shoulder + away * (reach_m + 0.5);
    let result = solve(&robot, &collision, &Environment::default(), &targets);
    println!("{:?} after {} iterations", result.status, result.iterations);
    let IkStatus::Unreachable(short) = &result.status else {
        panic!("expected unreachable, got {:?}", result.status);
    };
    assert_eq!(short[0].task, "RightHandPad", "{short:?}");
    assert!(short[0].distance_m > 0.2, "{short:?}");
    assert!(
        short[0].to_string().contains("RightHandPad: "),
        "{}",
        short[0]
    );
}

#[test]
fn a_sliding_hand_only_needs_to_be_on_its_plane() {
    let (robot, collision) = robot();
    let mut targets = paper_targets();
    // The right hand's target slides 0.3 m along the board, out of reach as a fixed target, yet
    // the plane itself is within reach.
    let hand = targets
        .contacts
        .iter_mut()
        .find(|c| c.surface == "RightHandPad")
        .expect("hand");
    hand.mode = TargetMode::Sliding;
    let shift = hand.pose_world_surface.rotation * Vector3::new(0.0, -0.3, 0.0);
    hand.pose_world_surface.translation.vector += shift;
    let result = solve(&robot, &collision, &Environment::default(), &targets);
    assert_eq!(result.status, IkStatus::Reached, "{:?}", result.contacts);
    let hand = &result.contacts[2];
    assert!(hand.position_error_m <= 1e-3 && hand.angle_error_rad <= 0.01);
}

#[test]
fn a_hand_target_inside_a_wall_is_a_collision() {
    let (robot, collision) = robot();
    let mut targets = paper_targets();
    // The wall x ≥ 0.45 m of the left hand's contact, 0.2 m thick; the target 3 cm inside it
    // (the wrist, 7 cm behind the block's face, stays out of the wall).
    let wall = Obstacle::new_box(
        "wall",
        Isometry3::from_parts(Translation3::new(0.55, 0.35, 1.0), Default::default()),
        Vector3::new(0.1, 0.5, 0.6),
    )
    .expect("box");
    let hand = targets
        .contacts
        .iter_mut()
        .find(|c| c.surface == "LeftHandBlock")
        .expect("hand");
    hand.pose_world_surface.translation.vector.x += 0.03;
    let env = Environment::new(vec![wall]);
    let result = solve(&robot, &collision, &env, &targets);
    let IkStatus::Colliding(pair) = &result.status else {
        panic!("expected a collision, got {:?}", result.status);
    };
    assert_eq!(pair.name_b, "wall", "{pair}");
    assert!(
        pair.link_a.starts_with("L") || pair.link_a.starts_with("l_"),
        "{pair}"
    );
    assert!(pair.distance_m < -0.02, "{pair}");
}

#[test]
fn bad_targets_are_errors_naming_the_contact() {
    let (robot, collision) = robot();
    let model = &robot.model;
    let mut targets = paper_targets();
    targets.contacts[1].surface = "Tail".into();
    let q = robot.description.half_sitting(model);
    let mut ik = WholeBodyIk::new(model, IkSettings::default()).expect("settings");
    let e = ik
        .solve(model, &collision, &Environment::default(), &targets, &q, &q)
        .unwrap_err();
    assert_eq!(e.field, "contacts[1].surface");
    assert!(e.problem.contains("Tail"));
}

/// Perturbed paper stances (contacts moved by up to 2 cm and turned by up to 0.05 rad per axis,
/// CoM from the Chebyshev QP): every returned posture is within the joint limits, and most are
/// reached. Pins the IK's robustness near the paper's stance.
#[test]
fn perturbed_paper_stances_are_mostly_reached() {
    use crate::stance::{perturb, PerturbationRanges, SplitMix64};
    let (robot, collision) = robot();
    let model = &robot.model;
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../environments/stances/paper-four-fixed.json");
    // Without the obstacles: they do not follow the perturbed contacts.
    let (_, base) = load_stance_file(&path).expect("shipped stance");
    let environment = Environment::default();
    let mut rng = SplitMix64::new(3);
    let mut qp = ChebyshevQp::new(ChebyshevSettings::default()).expect("settings");
    let posture = robot.description.half_sitting(model);
    let mut data = RobotData::new(model);
    let mut ik = WholeBodyIk::new(model, IkSettings::default()).expect("settings");
    let (mut tried, mut reached, mut iterations) = (0, 0, 0);
    for _ in 0..40 {
        let stance = perturb(&base, &PerturbationRanges::default(), &mut rng);
        let balance = qp.solve(&stance, &mut ActiveSetSolver::default(), None);
        let Some(solution) = balance
            .solution
            .filter(|_| balance.status == crate::balance::BalanceStatus::Feasible)
        else {
            continue;
        };
        let targets = IkTargets::from_stance(&stance, Some(solution.com_world_m));
        let seed = seed_configuration(model, &mut data, &posture, &targets);
        let result = ik
            .solve(model, &collision, &environment, &targets, &seed, &posture)
            .expect("valid");
        assert_within_limits(model, &result.q);
        tried += 1;
        if result.is_reached() {
            reached += 1;
            iterations += result.iterations;
        } else {
            println!("not reached: {:?}", result.status);
        }
    }
    println!(
        "reached {reached} of {tried}, {:.1} iterations on average",
        iterations as f64 / reached.max(1) as f64
    );
    assert!(
        tried >= 30 && reached * 10 >= tried * 9,
        "reached {reached} of {tried}"
    );
}
