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

/// SplitMix64: deterministic, seedable, good enough for test configurations.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * ((self.next_u64() >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// A random configuration: base anywhere near the origin with any orientation, joints in [−1, 1] rad.
pub fn random_configuration(model: &RobotModel, rng: &mut Rng) -> DVector<f64> {
    let mut q = DVector::from_fn(model.nq(), |_, _| rng.uniform(-1.0, 1.0));
    let axis = Vector3::new(
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
        rng.uniform(-1.0, 1.0),
    );
    let pose = nalgebra::Isometry3::from_parts(
        nalgebra::Translation3::new(q[0], q[1], q[2]),
        UnitQuaternion::from_scaled_axis(axis * 2.0),
    );
    set_base_pose(model, &mut q, &pose);
    q
}

pub fn random_vector(n: usize, rng: &mut Rng) -> DVector<f64> {
    DVector::from_fn(n, |_, _| rng.uniform(-1.0, 1.0))
}
