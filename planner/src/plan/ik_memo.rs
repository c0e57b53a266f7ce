//! An exact memo of the posture checks' IK solves: the IK is deterministic, so a solve asked again
//! with bit-identical targets and seed returns the stored result instead of iterating again (the
//! search asks the same start-of-swing sample for every swing shape of a placement).

use std::collections::HashMap;

use nalgebra::{DVector, Isometry3};

use crate::ik::{IkResult, IkTargets, TargetMode};

/// Entries kept before the memo starts over (each holds a posture and its residuals, ~1 kB).
const MAX_ENTRIES: usize = 20_000;

/// The bits of one solve's inputs: every target (surface, pose, mode), the CoM target, the seed.
#[derive(Debug, Hash, PartialEq, Eq)]
struct Key {
    contacts: Vec<(String, [u64; 7], bool)>,
    com_world: Option<[u64; 3]>,
    seed: Option<Vec<u64>>,
}

fn pose_bits(pose: &Isometry3<f64>) -> [u64; 7] {
    let t = pose.translation.vector;
    let r = pose.rotation.coords;
    [t.x, t.y, t.z, r.x, r.y, r.z, r.w].map(f64::to_bits)
}

impl Key {
    fn new(targets: &IkTargets, seed: Option<&DVector<f64>>) -> Self {
        Self {
            contacts: targets
                .contacts
                .iter()
                .map(|c| {
                    (
                        c.surface.clone(),
                        pose_bits(&c.pose_world_surface),
                        c.mode == TargetMode::Fixed,
                    )
                })
                .collect(),
            com_world: targets.com_world.map(|c| [c.x, c.y, c.z].map(f64::to_bits)),
            seed: seed.map(|q| q.iter().map(|x| x.to_bits()).collect()),
        }
    }
}

/// Results of earlier solves by their exact inputs, with hit and miss counts.
#[derive(Debug, Default)]
pub struct IkMemo {
    results: HashMap<Key, IkResult>,
    pub hits: usize,
    pub misses: usize,
}

impl IkMemo {
    /// The stored result for `targets` from `seed`, or `solve()`'s (stored when it is `Ok`).
    pub fn get_or_solve<E>(
        &mut self,
        targets: &IkTargets,
        seed: Option<&DVector<f64>>,
        solve: impl FnOnce() -> Result<IkResult, E>,
    ) -> Result<IkResult, E> {
        let key = Key::new(targets, seed);
        if let Some(r) = self.results.get(&key) {
            self.hits += 1;
            return Ok(r.clone());
        }
        self.misses += 1;
        let result = solve()?;
        if self.results.len() >= MAX_ENTRIES {
            self.results.clear();
        }
        self.results.insert(key, result.clone());
        Ok(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ik::{ContactTarget, IkStatus};
    use nalgebra::Point3;

    fn targets(x: f64) -> IkTargets {
        IkTargets {
            contacts: vec![ContactTarget {
                surface: "LeftFoot".into(),
                pose_world_surface: Isometry3::translation(x, 0.1, 0.0),
                mode: TargetMode::Fixed,
            }],
            com_world: Some(Point3::new(0.0, 0.0, 0.8)),
        }
    }

    fn result(q0: f64) -> IkResult {
        IkResult {
            status: IkStatus::Reached,
            q: DVector::from_element(3, q0),
            iterations: 1,
            contacts: Vec::new(),
            com_error_m: 0.0,
            min_self: None,
            min_environment: None,
        }
    }

    #[test]
    fn only_bit_identical_inputs_share_a_result() {
        let mut memo = IkMemo::default();
        let seed = DVector::from_element(3, 0.5);
        let solve = |q0: f64| move || Ok::<_, ()>(result(q0));
        assert_eq!(
            memo.get_or_solve(&targets(0.0), None, solve(1.0))
                .unwrap()
                .q[0],
            1.0
        );
        // The same inputs: the stored result, the solver not called.
        let r = memo.get_or_solve(&targets(0.0), None, || Err(()));
        assert_eq!(r.unwrap().q[0], 1.0);
        // A target 1 ulp away, a seed, another seed, another CoM: each solved anew.
        let next = f64::from_bits(0.0f64.to_bits() + 1);
        assert_eq!(
            memo.get_or_solve(&targets(next), None, solve(2.0))
                .unwrap()
                .q[0],
            2.0
        );
        assert_eq!(
            memo.get_or_solve(&targets(0.0), Some(&seed), solve(3.0))
                .unwrap()
                .q[0],
            3.0
        );
        let other = DVector::from_element(3, 0.25);
        assert_eq!(
            memo.get_or_solve(&targets(0.0), Some(&other), solve(4.0))
                .unwrap()
                .q[0],
            4.0
        );
        let mut moved = targets(0.0);
        moved.com_world = Some(Point3::new(0.0, 0.0, 0.81));
        assert_eq!(
            memo.get_or_solve(&moved, None, solve(5.0)).unwrap().q[0],
            5.0
        );
        assert_eq!((memo.hits, memo.misses), (1, 5));
        // A failed solve is not stored.
        let mut far = targets(0.0);
        far.contacts[0].mode = TargetMode::Sliding;
        assert!(memo.get_or_solve(&far, None, || Err(())).is_err());
        assert_eq!(memo.get_or_solve(&far, None, solve(6.0)).unwrap().q[0], 6.0);
    }
}
