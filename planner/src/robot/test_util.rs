//! Helpers shared by the robot tests: the shipped HRP-4-class model and a small deterministic generator.

use std::path::PathBuf;

use nalgebra::{DVector, UnitQuaternion, Vector3};

use super::configuration::set_base_pose;
use super::description::{load_robot, LoadedRobot};
use super::loader::LoadOptions;
use super::model::RobotModel;

/// Path of the shipped HRP-4-class description file.
pub fn hrp4_description_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../environments/robots/hrp4/hrp4.robot.json")
}

pub fn hrp4() -> LoadedRobot {
    match load_robot(&hrp4_description_path(), &LoadOptions::default()) {
        Ok(robot) => robot,
        Err(e) => panic!("shipped robot does not load: {e}"),
    }
}

/// The crate's seeded generator (SplitMix64).
pub use crate::stance::SplitMix64 as Rng;

/// A random configuration: base anywhere near the origin with any orientation, joints in [−1, 1] rad.
pub fn random_configuration(model: &RobotModel, rng: &mut Rng) -> DVector<f64> {
    let mut q = DVector::from_fn(model.nq(), |_, _| rng.range(-1.0, 1.0));
    let axis = Vector3::new(
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
        rng.range(-1.0, 1.0),
    );
    let pose = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(q[0], q[1], q[2]),
        UnitQuaternion::from_scaled_axis(axis * 2.0),
    );
    set_base_pose(model, &mut q, &pose);
    q
}

pub fn random_vector(n: usize, rng: &mut Rng) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.range(-1.0, 1.0))
}
