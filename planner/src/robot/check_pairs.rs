//! Self-collision pairs of a robot and a suggested `collision_ignore`, built as MoveIt's setup
//! assistant builds its disabled-collision matrix (docs/sources.md, "MoveIt setup assistant"):
//! 1. **adjacent** links: joined by a joint, where links without a collision shape of their own
//!    (massless links, fixed-joint frames) are collapsed, so that their neighbours become
//!    adjacent to each other;
//! 2. **colliding at half-sitting** (MoveIt's "default" pose): overlapping by construction;
//! 3. **always colliding**: in at least [`PairSettings::always_fraction`] of N random
//!    configurations drawn uniformly within the joint limits (seeded: the same seed gives the
//!    same list).
//!
//! MoveIt also disables pairs that never collided in the samples; we do not (a rare collision the
//! samples missed would go unchecked): they are counted and kept checked.

use std::collections::{BTreeMap, BTreeSet};

use nalgebra::{DVector, Isometry3};
use serde::Serialize;

use super::collision::{separation, RobotCollision};
use super::data::RobotData;
use super::error::RobotError;
use super::fk::forward_kinematics;
use super::model::RobotModel;

/// How the pairs are studied.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairSettings {
    /// Random configurations drawn.
    pub samples: usize,
    /// Seed of the random configurations.
    pub seed: u64,
    /// Fraction of the samples in collision from which a pair is "always colliding".
    pub always_fraction: f64,
}

impl Default for PairSettings {
    fn default() -> Self {
        Self {
            samples: 1000,
            seed: 1,
            always_fraction: 0.95,
        }
    }
}

/// Two links joined by a joint, possibly through links without a collision shape.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Adjacency {
    pub links: [String; 2],
    /// The shapeless links between them (empty: one joint joins them).
    pub through: Vec<String>,
    /// Whether the planner skips the pair anyway (same body, or parent and child bodies).
    pub skipped_by_planner: bool,
}

/// Why a pair is suggested for `collision_ignore`.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "reason", rename_all = "snake_case")]
pub enum IgnoreReason {
    Adjacent { through: Vec<String> },
    CollidingAtHalfSitting { distance_m: f64 },
    AlwaysColliding { fraction: f64 },
}

impl std::fmt::Display for IgnoreReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Adjacent { through } => {
                write!(
                    f,
                    "adjacent through {} (no collision shape)",
                    through.join(", ")
                )
            }
            Self::CollidingAtHalfSitting { distance_m } => write!(
                f,
                "overlapping at half-sitting by {:.1} mm",
                -distance_m * 1e3
            ),
            Self::AlwaysColliding { fraction } => {
                write!(f, "colliding in {:.1} % of the samples", fraction * 100.0)
            }
        }
    }
}

/// One suggested `collision_ignore` entry.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct IgnoreSuggestion {
    pub links: [String; 2],
    #[serde(flatten)]
    pub reason: IgnoreReason,
}

/// A checked pair that collides at half-sitting.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairContact {
    pub links: [String; 2],
    pub distance_m: f64,
    /// Whether the description's `collision_ignore` (or adjacency) already skips it.
    pub ignored_by_description: bool,
}

/// A pair kept checked that collided in some samples.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairFraction {
    pub links: [String; 2],
    pub fraction: f64,
}

/// The study of every pair of links with collision shapes.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairStudy {
    pub samples: usize,
    pub seed: u64,
    pub always_fraction: f64,
    /// Link pairs in different, non-adjacent bodies (the pairs the planner would check with an
    /// empty `collision_ignore`).
    pub link_pairs: usize,
    pub adjacent: Vec<Adjacency>,
    pub colliding_at_half_sitting: Vec<PairContact>,
    pub suggestions: Vec<IgnoreSuggestion>,
    pub sometimes_colliding: Vec<PairFraction>,
    pub never_colliding: usize,
}

impl PairStudy {
    /// The suggestions as a `collision_ignore` value.
    pub fn collision_ignore(&self) -> Vec<[String; 2]> {
        self.suggestions.iter().map(|s| s.links.clone()).collect()
    }
}

type LinkPair = (String, String);

fn ordered(a: &str, b: &str) -> LinkPair {
    if a <= b {
        (a.to_owned(), b.to_owned())
    } else {
        (b.to_owned(), a.to_owned())
    }
}

/// Studies the self-collision pairs of `model` at `q_half_sitting` and over random
/// configurations; `ignore` is the description's `collision_ignore`.
pub fn study_pairs(
    model: &RobotModel,
    q_half_sitting: &DVector<f64>,
    ignore: &[[String; 2]],
    settings: &PairSettings,
) -> Result<PairStudy, RobotError> {
    let (all, _) = RobotCollision::new(model, &[]);
    let (described, _) = RobotCollision::new(model, ignore);
    let described_pairs: BTreeSet<(usize, usize)> =
        described.self_pairs().iter().copied().collect();
    let mut pairs: BTreeMap<LinkPair, Vec<(usize, usize)>> = BTreeMap::new();
    for &(i, j) in all.self_pairs() {
        let key = ordered(&all.shapes()[i].link, &all.shapes()[j].link);
        pairs.entry(key).or_default().push((i, j));
    }
    let shaped: BTreeSet<String> = all.shapes().iter().map(|s| s.link.clone()).collect();
    let adjacent = adjacencies(model, &shaped, &pairs)?;
    let mut suggestions = Vec::new();
    let mut open: BTreeMap<LinkPair, Vec<(usize, usize)>> = pairs.clone();
    for a in adjacent.iter().filter(|a| !a.skipped_by_planner) {
        open.remove(&ordered(&a.links[0], &a.links[1]));
        suggestions.push(IgnoreSuggestion {
            links: a.links.clone(),
            reason: IgnoreReason::Adjacent {
                through: a.through.clone(),
            },
        });
    }
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, q_half_sitting);
    let mut colliding_at_half_sitting = Vec::new();
    for (key, shape_pairs) in &pairs {
        let Some(distance_m) = pair_distance(&all, &data, shape_pairs) else {
            continue;
        };
        colliding_at_half_sitting.push(PairContact {
            links: [key.0.clone(), key.1.clone()],
            distance_m,
            ignored_by_description: shape_pairs.iter().all(|p| !described_pairs.contains(p)),
        });
        if open.remove(key).is_some() {
            suggestions.push(IgnoreSuggestion {
                links: [key.0.clone(), key.1.clone()],
                reason: IgnoreReason::CollidingAtHalfSitting { distance_m },
            });
        }
    }
    let counts = sample_collisions(model, &all, &open, settings);
    let mut sometimes_colliding = Vec::new();
    let mut never_colliding = 0;
    for (key, count) in counts {
        let fraction = count as f64 / settings.samples.max(1) as f64;
        let links = [key.0.clone(), key.1.clone()];
        if count == 0 {
            never_colliding += 1;
        } else if fraction >= settings.always_fraction {
            suggestions.push(IgnoreSuggestion {
                links,
                reason: IgnoreReason::AlwaysColliding { fraction },
            });
        } else {
            sometimes_colliding.push(PairFraction { links, fraction });
        }
    }
    Ok(PairStudy {
        samples: settings.samples,
        seed: settings.seed,
        always_fraction: settings.always_fraction,
        link_pairs: pairs.len(),
        adjacent,
        colliding_at_half_sitting,
        suggestions,
        sometimes_colliding,
        never_colliding,
    })
}

/// The most negative signed distance over the shape pairs, when some pair overlaps.
fn pair_distance(
    collision: &RobotCollision,
    data: &RobotData,
    shape_pairs: &[(usize, usize)],
) -> Option<f64> {
    let mut deepest: Option<f64> = None;
    for &(i, j) in shape_pairs {
        let (a, b) = (&collision.shapes()[i], &collision.shapes()[j]);
        let (pa, pb): (Isometry3<f64>, Isometry3<f64>) = (
            collision.pose_world_shape(data, i),
            collision.pose_world_shape(data, j),
        );
        let centres = (pa.translation.vector - pb.translation.vector).norm();
        if centres >= a.geometry.bounding_radius_m + b.geometry.bounding_radius_m {
            continue;
        }
        if let Some(s) = separation(&a.geometry, &pa, &b.geometry, &pb, 0.0) {
            if s.distance_m < 0.0 {
                deepest = Some(deepest.map_or(s.distance_m, |d: f64| d.min(s.distance_m)));
            }
        }
    }
    deepest
}

/// For each pair, in how many of the random configurations it collides.
fn sample_collisions(
    model: &RobotModel,
    collision: &RobotCollision,
    pairs: &BTreeMap<LinkPair, Vec<(usize, usize)>>,
    settings: &PairSettings,
) -> BTreeMap<LinkPair, usize> {
    let mut counts: BTreeMap<LinkPair, usize> = pairs.keys().map(|k| (k.clone(), 0)).collect();
    let mut rng = crate::stance::SplitMix64::new(settings.seed);
    let mut data = RobotData::new(model);
    let mut q = super::configuration::neutral(model);
    for _ in 0..settings.samples {
        for j in model.actuated_joints() {
            let (lo, hi) = (j.limits.lower, j.limits.upper);
            let (lo, hi) = if lo.is_finite() && hi.is_finite() {
                (lo, hi)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            q[j.idx_q] = rng.range(lo, hi);
        }
        forward_kinematics(model, &mut data, &q);
        for (key, shape_pairs) in pairs {
            if pair_distance(collision, &data, shape_pairs).is_some() {
                *counts.get_mut(key).expect("every pair counted") += 1;
            }
        }
    }
    counts
}

/// Adjacent pairs of links with shapes, collapsing the links without (MoveIt's connection graph:
/// a link without geometry joins its neighbours to each other).
fn adjacencies(
    model: &RobotModel,
    shaped: &BTreeSet<String>,
    pairs: &BTreeMap<LinkPair, Vec<(usize, usize)>>,
) -> Result<Vec<Adjacency>, RobotError> {
    let urdf = urdf_rs::read_file(model.source()).map_err(|e| RobotError::UrdfSyntax {
        file: model.source().to_path_buf(),
        message: e.to_string(),
    })?;
    // Edge (a, b) → the shapeless links it passes through.
    let mut edges: BTreeMap<LinkPair, Vec<String>> = BTreeMap::new();
    for j in &urdf.joints {
        edges.insert(ordered(&j.parent.link, &j.child.link), Vec::new());
    }
    for link in urdf.links.iter().filter(|l| !shaped.contains(&l.name)) {
        let name = &link.name;
        let around: Vec<(String, Vec<String>)> = edges
            .iter()
            .filter_map(|((a, b), via)| {
                if a == name {
                    Some((b.clone(), via.clone()))
                } else if b == name {
                    Some((a.clone(), via.clone()))
                } else {
                    None
                }
            })
            .collect();
        edges.retain(|(a, b), _| a != name && b != name);
        for (k, (x, via_x)) in around.iter().enumerate() {
            for (y, via_y) in &around[k + 1..] {
                let mut via = via_x.clone();
                via.push(name.clone());
                via.extend(via_y.iter().cloned());
                edges.entry(ordered(x, y)).or_insert(via);
            }
        }
    }
    Ok(edges
        .into_iter()
        .filter(|((a, b), _)| a != b && shaped.contains(a) && shaped.contains(b))
        .map(|((a, b), through)| {
            let skipped_by_planner = !pairs.contains_key(&(a.clone(), b.clone()));
            Adjacency {
                links: [a, b],
                through,
                skipped_by_planner,
            }
        })
        .collect())
}
