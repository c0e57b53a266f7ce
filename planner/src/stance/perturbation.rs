//! Deterministic random perturbations of a stance: what a planner or a controller feeds the
//! balance core thousands of times, and what the tests and benchmarks sample.

use nalgebra::{Point3, Translation3, UnitQuaternion, Vector2, Vector3};

use super::stance_def::{ComConstraint, Stance};
use crate::contact::{ContactMode, FrictionCoefficient, SlidingMotion};

/// SplitMix64 (Steele, Lea, Flood, "Fast splittable pseudorandom number generators", OOPSLA
/// 2014): tiny, seedable, reproducible across platforms.
#[derive(Clone, Debug)]
pub struct SplitMix64(u64);

impl SplitMix64 {
    pub fn new(seed: u64) -> Self {
        Self(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }

    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }

    /// Uniform in `[-a, a)`.
    pub fn symmetric(&mut self, a: f64) -> f64 {
        (2.0 * self.uniform() - 1.0) * a
    }

    pub fn vector3(&mut self, a: f64) -> Vector3<f64> {
        Vector3::new(self.symmetric(a), self.symmetric(a), self.symmetric(a))
    }
}

/// How far [`perturb`] moves things.
#[derive(Clone, Debug, PartialEq)]
pub struct PerturbationRanges {
    /// Contact positions, each axis, m.
    pub position_m: f64,
    /// Contact orientations, each axis of a rotation vector, rad.
    pub rotation_rad: f64,
    /// Friction coefficients are multiplied by a factor in `[1 − f, 1 + f]`.
    pub friction_factor: f64,
    /// CoM target or fixed position, each axis, m.
    pub com_m: f64,
    /// Sliding velocities are turned by up to this angle, rad.
    pub sliding_turn_rad: f64,
}

impl Default for PerturbationRanges {
    fn default() -> Self {
        Self {
            position_m: 0.02,
            rotation_rad: 0.05,
            friction_factor: 0.2,
            com_m: 0.03,
            sliding_turn_rad: std::f64::consts::PI,
        }
    }
}

/// A copy of `stance` with every contact pose, friction coefficient, sliding direction and the
/// CoM target moved at random within `ranges`.
pub fn perturb(stance: &Stance, ranges: &PerturbationRanges, rng: &mut SplitMix64) -> Stance {
    let contacts = stance
        .contacts()
        .iter()
        .map(|c| {
            let mut c = c.clone();
            let dp = rng.vector3(ranges.position_m);
            let dr = UnitQuaternion::from_scaled_axis(rng.vector3(ranges.rotation_rad));
            c.pose_world_surface.translation =
                Translation3::from(c.pose_world_surface.translation.vector + dp);
            c.pose_world_surface.rotation = dr * c.pose_world_surface.rotation;
            let mu = c.friction.get() * (1.0 + rng.symmetric(ranges.friction_factor));
            c.friction = FrictionCoefficient::new(mu.max(0.0)).unwrap_or(c.friction);
            if let ContactMode::Sliding(s) = c.mode {
                let turn = rng.symmetric(ranges.sliding_turn_rad);
                let v = s.velocity_local_mps();
                let (sin, cos) = turn.sin_cos();
                let turned = Vector2::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y);
                if let Ok(m) = SlidingMotion::new(turned, s.normal_force_n()) {
                    c.mode = ContactMode::Sliding(m);
                }
            }
            c
        })
        .collect();
    let shift = rng.vector3(ranges.com_m);
    let com = match *stance.com() {
        ComConstraint::Free { target_world } => ComConstraint::Free {
            target_world: target_world + shift,
        },
        ComConstraint::Box {
            min_world,
            max_world,
            target_world,
        } => ComConstraint::Box {
            min_world: min_world + shift,
            max_world: max_world + shift,
            target_world: target_world + shift,
        },
        ComConstraint::Fixed { position_world } => ComConstraint::Fixed {
            position_world: Point3::from(position_world.coords + shift),
        },
    };
    // Perturbing valid values within these ranges keeps them valid; fall back to the original
    // stance if a caller's ranges ever break that.
    Stance::new(stance.mass_kg(), stance.gravity_world_mps2(), contacts, com)
        .unwrap_or_else(|_| stance.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn splitmix_is_reproducible_and_uniform() {
        let mut a = SplitMix64::new(7);
        let mut b = SplitMix64::new(7);
        let xs: Vec<f64> = (0..10_000).map(|_| a.uniform()).collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x)));
        assert_eq!(xs[9_999], (0..10_000).map(|_| b.uniform()).last().unwrap());
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        assert!((mean - 0.5).abs() < 0.01, "mean {mean}");
    }
}
