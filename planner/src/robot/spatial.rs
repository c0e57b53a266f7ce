//! Spatial (6D) motion, force and inertia in Plücker coordinates, as in Featherstone 2008, ch. 2.
//!
//! Conventions used by every algorithm of this module:
//! - A motion vector is `[ω; v]` (angular first, Featherstone's order), with `v` the velocity of the point at
//!   the frame origin; a force vector is `[n; f]` with `n` the moment about the frame origin.
//! - A placement `pose_a_b: Isometry3` is the pose of frame `b` in frame `a` (rotation `R`, origin `p`).
//!   `motion_to_parent` maps a vector expressed in `b` to `a` (Featherstone's `aX_b`),
//!   `motion_to_child` the inverse, `force_to_parent` is `aX_b^*`.
//!
//! Vectors are kept as pairs of `Vector3` and transforms as rotation matrices, so that nothing allocates.

use nalgebra::{Isometry3, Matrix3, Vector3};

/// A spatial motion vector `[ω; v]` (Featherstone 2008, ch. 2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Motion {
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
}

/// A spatial force vector `[n; f]` (Featherstone 2008, ch. 2).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Force {
    pub angular: Vector3<f64>,
    pub linear: Vector3<f64>,
}

impl Motion {
    pub const ZERO: Motion = Motion {
        angular: Vector3::new(0.0, 0.0, 0.0),
        linear: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn new(angular: Vector3<f64>, linear: Vector3<f64>) -> Self {
        Self { angular, linear }
    }

    pub fn scaled(&self, s: f64) -> Motion {
        Motion::new(self.angular * s, self.linear * s)
    }

    pub fn add(&self, o: &Motion) -> Motion {
        Motion::new(self.angular + o.angular, self.linear + o.linear)
    }

    /// `self ×m other`, the motion cross product (Featherstone 2008, ch. 2).
    pub fn cross_motion(&self, o: &Motion) -> Motion {
        Motion::new(
            self.angular.cross(&o.angular),
            self.angular.cross(&o.linear) + self.linear.cross(&o.angular),
        )
    }

    /// `self ×f force`, the force cross product (Featherstone 2008, ch. 2).
    pub fn cross_force(&self, f: &Force) -> Force {
        Force {
            angular: self.angular.cross(&f.angular) + self.linear.cross(&f.linear),
            linear: self.angular.cross(&f.linear),
        }
    }

    /// Scalar product with a force (power), `m · f`.
    pub fn dot_force(&self, f: &Force) -> f64 {
        self.angular.dot(&f.angular) + self.linear.dot(&f.linear)
    }
}

impl Force {
    pub const ZERO: Force = Force {
        angular: Vector3::new(0.0, 0.0, 0.0),
        linear: Vector3::new(0.0, 0.0, 0.0),
    };

    pub fn add(&self, o: &Force) -> Force {
        Force {
            angular: self.angular + o.angular,
            linear: self.linear + o.linear,
        }
    }
}

/// Rotation matrix of a placement (faster to apply than the quaternion).
#[inline]
pub fn rotation(pose: &Isometry3<f64>) -> Matrix3<f64> {
    *pose.rotation.to_rotation_matrix().matrix()
}

/// Expresses in frame `a` a motion given in frame `b`, with `rot_a_b`, `pos_a_b` the placement of `b` in `a`.
#[inline]
pub fn motion_to_parent(rot_a_b: &Matrix3<f64>, pos_a_b: &Vector3<f64>, m: &Motion) -> Motion {
    let angular = rot_a_b * m.angular;
    Motion::new(angular, rot_a_b * m.linear + pos_a_b.cross(&angular))
}

/// Expresses in frame `b` a motion given in frame `a` (inverse of [`motion_to_parent`]).
#[inline]
pub fn motion_to_child(rot_a_b: &Matrix3<f64>, pos_a_b: &Vector3<f64>, m: &Motion) -> Motion {
    Motion::new(
        rot_a_b.tr_mul(&m.angular),
        rot_a_b.tr_mul(&(m.linear - pos_a_b.cross(&m.angular))),
    )
}

/// Expresses in frame `a` a force given in frame `b`.
#[inline]
pub fn force_to_parent(rot_a_b: &Matrix3<f64>, pos_a_b: &Vector3<f64>, f: &Force) -> Force {
    let linear = rot_a_b * f.linear;
    Force {
        angular: rot_a_b * f.angular + pos_a_b.cross(&linear),
        linear,
    }
}

/// A rigid body's spatial inertia about a frame's origin (Featherstone 2008, ch. 2), kept as
/// mass `m`, first moment `h = m c` and rotational inertia `i_origin` about the origin, all additive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Inertia {
    pub mass_kg: f64,
    /// First mass moment `m c` (kg m), `c` the centre of mass in this frame.
    pub first_moment: Vector3<f64>,
    /// Rotational inertia about the frame origin (kg m²).
    pub rotational_origin: Matrix3<f64>,
}

impl Default for Inertia {
    fn default() -> Self {
        Self::ZERO
    }
}

impl Inertia {
    pub const ZERO: Inertia = Inertia {
        mass_kg: 0.0,
        first_moment: Vector3::new(0.0, 0.0, 0.0),
        rotational_origin: Matrix3::new(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    };

    /// From mass, centre of mass and the rotational inertia about the centre of mass (parallel-axis theorem).
    pub fn from_com(mass_kg: f64, com: Vector3<f64>, rotational_com: Matrix3<f64>) -> Self {
        let c2 = com.dot(&com);
        let rotational_origin =
            rotational_com + (Matrix3::identity() * c2 - com * com.transpose()) * mass_kg;
        Self {
            mass_kg,
            first_moment: com * mass_kg,
            rotational_origin,
        }
    }

    /// Centre of mass in this frame, `None` for a massless body.
    pub fn com(&self) -> Option<Vector3<f64>> {
        (self.mass_kg > 0.0).then(|| self.first_moment / self.mass_kg)
    }

    pub fn add(&self, o: &Inertia) -> Inertia {
        Inertia {
            mass_kg: self.mass_kg + o.mass_kg,
            first_moment: self.first_moment + o.first_moment,
            rotational_origin: self.rotational_origin + o.rotational_origin,
        }
    }

    /// The same inertia expressed in frame `a`, given the placement of this frame (`b`) in `a`
    /// (written without dividing by the mass so that massless bodies pass).
    pub fn to_parent(&self, rot_a_b: &Matrix3<f64>, pos_a_b: &Vector3<f64>) -> Inertia {
        let h = rot_a_b * self.first_moment;
        let p = pos_a_b;
        let m = self.mass_kg;
        let rotated = rot_a_b * self.rotational_origin * rot_a_b.transpose();
        let shift = Matrix3::identity() * (2.0 * h.dot(p) + m * p.dot(p))
            - (h * p.transpose() + p * h.transpose() + p * p.transpose() * m);
        Inertia {
            mass_kg: m,
            first_moment: h + p * m,
            rotational_origin: rotated + shift,
        }
    }

    /// Momentum `I v` of a body moving with spatial velocity `v` (Featherstone 2008, ch. 2).
    #[inline]
    pub fn mul_motion(&self, v: &Motion) -> Force {
        let linear = v.linear * self.mass_kg + v.angular.cross(&self.first_moment);
        Force {
            angular: self.rotational_origin * v.angular + self.first_moment.cross(&v.linear),
            linear,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Translation3, UnitQuaternion};

    fn sample_pose() -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(0.3, -0.2, 0.5),
            UnitQuaternion::from_euler_angles(0.4, -0.7, 1.1),
        )
    }

    #[test]
    fn motion_transforms_are_inverse() {
        let pose = sample_pose();
        let (r, p) = (rotation(&pose), pose.translation.vector);
        let m = Motion::new(Vector3::new(0.1, 0.2, -0.3), Vector3::new(1.0, -2.0, 0.5));
        let back = motion_to_child(&r, &p, &motion_to_parent(&r, &p, &m));
        assert!((back.angular - m.angular).norm() < 1e-14);
        assert!((back.linear - m.linear).norm() < 1e-14);
    }

    #[test]
    fn power_is_frame_invariant() {
        let pose = sample_pose();
        let (r, p) = (rotation(&pose), pose.translation.vector);
        let m = Motion::new(Vector3::new(0.1, 0.2, -0.3), Vector3::new(1.0, -2.0, 0.5));
        let f = Force {
            angular: Vector3::new(-0.4, 0.9, 0.2),
            linear: Vector3::new(3.0, 0.1, -1.0),
        };
        let p_child = m.dot_force(&f);
        let p_parent = motion_to_parent(&r, &p, &m).dot_force(&force_to_parent(&r, &p, &f));
        assert!((p_child - p_parent).abs() < 1e-13);
    }

    #[test]
    fn inertia_transform_matches_momentum_transform() {
        let pose = sample_pose();
        let (r, p) = (rotation(&pose), pose.translation.vector);
        let inertia = Inertia::from_com(
            2.0,
            Vector3::new(0.1, -0.05, 0.2),
            Matrix3::from_diagonal(&Vector3::new(0.01, 0.02, 0.015)),
        );
        let v = Motion::new(Vector3::new(0.3, -0.1, 0.7), Vector3::new(0.2, 0.5, -0.4));
        // Momentum computed in b then moved to a equals the inertia moved to a times the motion in a.
        let h_a = force_to_parent(&r, &p, &inertia.mul_motion(&v));
        let h_a2 = inertia
            .to_parent(&r, &p)
            .mul_motion(&motion_to_parent(&r, &p, &v));
        assert!((h_a.angular - h_a2.angular).norm() < 1e-13);
        assert!((h_a.linear - h_a2.linear).norm() < 1e-13);
    }
}
