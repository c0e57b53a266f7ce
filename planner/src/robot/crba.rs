//! Joint-space mass matrix by the composite-rigid-body algorithm (Featherstone 2008, §6.2, Table 6.2).
//!
//! Deviation from the book: mimic joints. A mimic joint `i` moves as `s_i · v[k(i)]`, so with `G` the map
//! from `v` to the per-joint rates, `M = Gᵀ M_joints G`; each product `S_iᵀ I^c S_j` is added to
//! `M[k(i), k(j)]` scaled by `s_i s_j` (and to its transpose), which the ancestor walk below does.

use nalgebra::{DMatrix, DVector};

use super::data::RobotData;
use super::fk::forward_kinematics;
use super::model::RobotModel;
use super::spatial::force_to_parent;

/// Computes the mass matrix `M(q)` (nv × nv, symmetric, both triangles filled) into
/// `data.mass_matrix` and returns it. Runs forward kinematics for `q`. Does not allocate.
///
/// # Panics
/// If `q.len() != model.nq()`.
pub fn crba<'d>(model: &RobotModel, data: &'d mut RobotData, q: &DVector<f64>) -> &'d DMatrix<f64> {
    forward_kinematics(model, data, q);
    let bodies = model.bodies();
    for (i, body) in bodies.iter().enumerate() {
        data.composite_inertia[i] = body.inertia;
    }
    // Composite inertias, leaves to root: I^c_λ(i) += λX_i^* I^c_i iX_λ(i).
    for i in (1..bodies.len()).rev() {
        if let Some(p) = bodies[i].parent {
            let moved = data.composite_inertia[i].to_parent(
                &data.rot_parent_body[i],
                &data.pose_parent_body[i].translation.vector,
            );
            data.composite_inertia[p] = data.composite_inertia[p].add(&moved);
        }
    }
    let m = &mut data.mass_matrix;
    m.fill(0.0);
    for (i, body) in bodies.iter().enumerate() {
        let joint = &body.joint;
        for c in 0..joint.motion_dim() {
            let row_i = joint.idx_v + c;
            let mut force = data.composite_inertia[i].mul_motion(&joint.motion_subspace(c));
            // The joint's own block.
            for c2 in 0..joint.motion_dim() {
                let value = joint.scale * joint.scale * joint.motion_subspace(c2).dot_force(&force);
                m[(joint.idx_v + c2, row_i)] += value;
            }
            // Ancestors: carry F = I^c_i S_i up the tree.
            let mut j = i;
            while let Some(p) = bodies[j].parent {
                force = force_to_parent(
                    &data.rot_parent_body[j],
                    &data.pose_parent_body[j].translation.vector,
                    &force,
                );
                j = p;
                let ancestor = &bodies[j].joint;
                for c2 in 0..ancestor.motion_dim() {
                    let value = joint.scale
                        * ancestor.scale
                        * ancestor.motion_subspace(c2).dot_force(&force);
                    let row_j = ancestor.idx_v + c2;
                    m[(row_j, row_i)] += value;
                    m[(row_i, row_j)] += value;
                }
            }
        }
    }
    &data.mass_matrix
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::test_util::{hrp4, random_configuration, Rng};
    use nalgebra::Matrix3;

    #[test]
    fn mass_matrix_is_symmetric_positive_definite() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let mut rng = Rng::new(31);
        for _ in 0..5 {
            let q = random_configuration(model, &mut rng);
            let m = crba(model, &mut data, &q).clone();
            let asym = (&m - m.transpose()).amax();
            assert!(asym < 1e-12, "asymmetry {asym:e}");
            let eig = m.clone().symmetric_eigen().eigenvalues;
            assert!(eig.min() > 0.0, "smallest eigenvalue {}", eig.min());
            assert!(m.cholesky().is_some());
        }
    }

    #[test]
    fn base_block_holds_the_total_mass() {
        let robot = hrp4();
        let model = &robot.model;
        let mut data = RobotData::new(model);
        let q = random_configuration(model, &mut Rng::new(32));
        let m = crba(model, &mut data, &q);
        let block = m.fixed_view::<3, 3>(0, 0).into_owned();
        let expected = Matrix3::identity() * model.total_mass_kg();
        assert!((block - expected).amax() < 1e-12);
    }
}
