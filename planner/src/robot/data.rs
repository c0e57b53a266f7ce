//! The reusable workspace of the algorithms (Pinocchio's Model/Data split): sized once, never reallocated.

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Vector3};

use super::model::{FrameId, RobotModel};
use super::spatial::{Force, Inertia, Motion};

/// Results and scratch memory of the algorithms for one [`RobotModel`].
///
/// Create it once with [`RobotData::new`]; the per-cycle algorithms (`fk`, `jacobian`, `com`, `crba`,
/// `rnea`) write into it without allocating. Each field says which algorithm fills it.
#[derive(Clone, Debug)]
pub struct RobotData {
    /// Pose of body `i` in its parent body (world for the root), `fk`.
    pub pose_parent_body: Vec<Isometry3<f64>>,
    /// Pose of body `i` in the world, `fk`.
    pub pose_world_body: Vec<Isometry3<f64>>,
    /// Pose of frame `k` (every URDF link, and the surfaces) in the world, `fk`.
    pub pose_world_frame: Vec<Isometry3<f64>>,
    /// Rotation matrices of `pose_parent_body`, `fk`.
    pub rot_parent_body: Vec<Matrix3<f64>>,
    /// Rotation matrices of `pose_world_body`, `fk`.
    pub rot_world_body: Vec<Matrix3<f64>>,
    /// Mass of the subtree rooted at body `i`, kg, `com`.
    pub subtree_mass_kg: Vec<f64>,
    /// First mass moment of the subtree rooted at body `i` in the world, `Σ m c` (kg m), `com`.
    pub subtree_moment_world: Vec<Vector3<f64>>,
    /// Centre of mass of the whole robot in the world, m, `com`.
    pub com_world: Vector3<f64>,
    /// Spatial velocity of body `i` in its frame, `rnea`.
    pub velocity_body: Vec<Motion>,
    /// Spatial acceleration of body `i` in its frame (gravity included as a base acceleration), `rnea`.
    pub accel_body: Vec<Motion>,
    /// Spatial force transmitted by joint `i` in body `i`'s frame, `rnea`.
    pub force_body: Vec<Force>,
    /// Composite inertia of the subtree at body `i` in its frame, `crba`.
    pub composite_inertia: Vec<Inertia>,
    /// Joint-space mass matrix, nv × nv, `crba` (full, both triangles).
    pub mass_matrix: DMatrix<f64>,
    /// Generalised forces, nv, `rnea` (base wrench in the base frame: force then moment).
    pub tau: DVector<f64>,
}

impl RobotData {
    pub fn new(model: &RobotModel) -> Self {
        let nb = model.bodies().len();
        let nf = model.frames().len();
        Self {
            pose_parent_body: vec![Isometry3::identity(); nb],
            pose_world_body: vec![Isometry3::identity(); nb],
            pose_world_frame: vec![Isometry3::identity(); nf],
            rot_parent_body: vec![Matrix3::identity(); nb],
            rot_world_body: vec![Matrix3::identity(); nb],
            subtree_mass_kg: vec![0.0; nb],
            subtree_moment_world: vec![Vector3::zeros(); nb],
            com_world: Vector3::zeros(),
            velocity_body: vec![Motion::ZERO; nb],
            accel_body: vec![Motion::ZERO; nb],
            force_body: vec![Force::ZERO; nb],
            composite_inertia: vec![Inertia::ZERO; nb],
            mass_matrix: DMatrix::zeros(model.nv(), model.nv()),
            tau: DVector::zeros(model.nv()),
        }
    }

    /// World pose of a frame, as of the last [`crate::robot::forward_kinematics`].
    pub fn pose_world_frame(&self, frame: FrameId) -> &Isometry3<f64> {
        &self.pose_world_frame[frame.0]
    }
}
