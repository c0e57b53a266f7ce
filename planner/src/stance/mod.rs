//! A stance: the robot's mass, its set of contacts (fixed or sliding) and what is asked of its CoM.

mod file;
mod perturbation;
mod stance_def;

pub use file::{
    load_stance_file, parse_stance_json, ComFile, ContactFile, ModeFile, NormalForceFile,
    ObstacleFile, StanceFile,
};
pub use perturbation::{perturb, PerturbationRanges, SplitMix64};
pub use stance_def::{ComConstraint, Stance, STANDARD_GRAVITY_MPS2};
