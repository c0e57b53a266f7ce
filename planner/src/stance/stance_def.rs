//! The validated stance type the balance core consumes.

use nalgebra::{Point3, Vector3};

use crate::contact::Contact;
use crate::error::InvalidValue;
use crate::input_bounds::{self, norm_without_overflow, position_m};

/// Standard gravity, m/s².
pub const STANDARD_GRAVITY_MPS2: f64 = 9.80665;

/// What the Chebyshev QP may do with the centre of mass.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ComConstraint {
    /// Free, pulled towards `target_world` by the cost (the paper's use). Its height has no
    /// effect on static balance (it drops out of eq. 1–2 under vertical gravity), so the
    /// solution keeps the target's height.
    Free { target_world: Point3<f64> },
    /// Held in the axis-aligned box `[min_world, max_world]`, pulled towards `target_world`.
    /// The box is a hard constraint without Chebyshev margin (its rows are in metres, the
    /// wrench rows are not).
    Box {
        min_world: Point3<f64>,
        max_world: Point3<f64>,
        target_world: Point3<f64>,
    },
    /// Fixed at `position_world`: the QP then answers "can this CoM be balanced, with which margin?".
    Fixed { position_world: Point3<f64> },
}

impl ComConstraint {
    /// The position the cost pulls the CoM towards.
    pub fn target_world(&self) -> Point3<f64> {
        match *self {
            ComConstraint::Free { target_world } | ComConstraint::Box { target_world, .. } => {
                target_world
            }
            ComConstraint::Fixed { position_world } => position_world,
        }
    }

    fn validate(&self) -> Result<(), InvalidValue> {
        let check = |name: &str, p: &Point3<f64>| -> Result<(), InvalidValue> {
            position_m(name, p.coords.into()).map(|_| ())
        };
        match self {
            ComConstraint::Free { target_world } => check("free.target_world_m", target_world),
            ComConstraint::Fixed { position_world } => {
                check("fixed.position_world_m", position_world)
            }
            ComConstraint::Box {
                min_world,
                max_world,
                target_world,
            } => {
                check("box.min_world_m", min_world)?;
                check("box.max_world_m", max_world)?;
                check("box.target_world_m", target_world)?;
                for axis in 0..3 {
                    if min_world[axis] > max_world[axis] {
                        return Err(InvalidValue::new(
                            format!("box.max_world_m[{axis}]"),
                            format!(
                                "the box is empty: max {} m < min {} m",
                                max_world[axis], min_world[axis]
                            ),
                        ));
                    }
                }
                Ok(())
            }
        }
    }
}

/// A robot's stance: its contacts and its CoM constraint. Built only through [`Stance::new`],
/// which rejects invalid values, so the balance core never sees them.
#[derive(Clone, Debug, PartialEq)]
pub struct Stance {
    mass_kg: f64,
    gravity_world_mps2: Vector3<f64>,
    contacts: Vec<Contact>,
    com: ComConstraint,
}

impl Stance {
    pub fn new(
        mass_kg: f64,
        gravity_world_mps2: Vector3<f64>,
        contacts: Vec<Contact>,
        com: ComConstraint,
    ) -> Result<Self, InvalidValue> {
        Self::check(mass_kg, gravity_world_mps2, &contacts, &com)?;
        Ok(Self {
            mass_kg,
            gravity_world_mps2,
            contacts,
            com,
        })
    }

    /// Makes this stance `contacts` with `com` (its mass and gravity kept), validated as
    /// [`Stance::new`] validates, in place: the contact list and the contacts' names reuse
    /// their buffers, so a controller that rebuilds its stance every cycle allocates nothing
    /// once warm. On an error the stance is unchanged.
    pub fn assign(&mut self, contacts: &[Contact], com: ComConstraint) -> Result<(), InvalidValue> {
        Self::check(self.mass_kg, self.gravity_world_mps2, contacts, &com)?;
        self.contacts.truncate(contacts.len());
        for (i, source) in contacts.iter().enumerate() {
            match self.contacts.get_mut(i) {
                Some(c) => c.assign_from(source),
                None => self.contacts.push(source.clone()),
            }
        }
        self.com = com;
        Ok(())
    }

    /// The rules of [`Stance::new`]: every value in range, names and limbs unique, the CoM
    /// constraint valid. Allocates only to describe an error.
    fn check(
        mass_kg: f64,
        gravity_world_mps2: Vector3<f64>,
        contacts: &[Contact],
        com: &ComConstraint,
    ) -> Result<(), InvalidValue> {
        input_bounds::mass_kg("mass_kg", mass_kg)?;
        input_bounds::gravity_mps2("gravity_world_mps2", gravity_world_mps2.into())?;
        for (i, contact) in contacts.iter().enumerate() {
            contact
                .validate()
                .map_err(|e| e.within(&format!("contacts[{i}]")))?;
            for (j, other) in contacts[..i].iter().enumerate() {
                if other.name == contact.name {
                    return Err(InvalidValue::new(
                        format!("contacts[{i}].name"),
                        format!("`{}` is already the name of contacts[{j}]", contact.name),
                    ));
                }
                if other.limb == contact.limb {
                    return Err(InvalidValue::new(
                        format!("contacts[{i}].limb"),
                        format!(
                            "limb `{}` already makes contacts[{j}] (`{}`): a limb has at most one contact",
                            contact.limb, other.name
                        ),
                    ));
                }
            }
        }
        com.validate().map_err(|e| e.within("com"))
    }

    /// A stance under standard gravity along −z.
    pub fn with_standard_gravity(
        mass_kg: f64,
        contacts: Vec<Contact>,
        com: ComConstraint,
    ) -> Result<Self, InvalidValue> {
        Self::new(
            mass_kg,
            Vector3::new(0.0, 0.0, -STANDARD_GRAVITY_MPS2),
            contacts,
            com,
        )
    }

    pub fn mass_kg(&self) -> f64 {
        self.mass_kg
    }

    pub fn gravity_world_mps2(&self) -> Vector3<f64> {
        self.gravity_world_mps2
    }

    /// The robot's weight `m ‖g‖`, N.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * norm_without_overflow(self.gravity_world_mps2.as_slice())
    }

    pub fn contacts(&self) -> &[Contact] {
        &self.contacts
    }

    pub fn com(&self) -> &ComConstraint {
        &self.com
    }

    /// The same stance with a different CoM constraint.
    pub fn with_com(&self, com: ComConstraint) -> Result<Self, InvalidValue> {
        com.validate().map_err(|e| e.within("com"))?;
        Ok(Self {
            com,
            ..self.clone()
        })
    }

    /// The same stance without the contact named `name` (a removed contact), if present.
    pub fn without_contact(&self, name: &str) -> Self {
        let mut out = self.clone();
        out.contacts.retain(|c| c.name != name);
        out
    }

    /// Mutable access to one contact, for perturbation; the result is re-validated.
    pub fn map_contact(
        &self,
        name: &str,
        f: impl FnOnce(&mut Contact),
    ) -> Result<Self, InvalidValue> {
        let mut contacts = self.contacts.clone();
        if let Some(c) = contacts.iter_mut().find(|c| c.name == name) {
            f(c);
        }
        Self::new(self.mass_kg, self.gravity_world_mps2, contacts, self.com)
    }
}

#[cfg(test)]
mod assign_tests {
    use super::*;
    use crate::contact::{FrictionCoefficient, NormalForceBounds, RectangleHalfExtents};
    use nalgebra::{Isometry3, Point3};

    fn foot(name: &str, limb: &str, y: f64) -> Contact {
        Contact {
            name: name.into(),
            limb: limb.into(),
            pose_world_surface: Isometry3::translation(0.0, y, 0.0),
            half_extents: RectangleHalfExtents::new(0.12, 0.065).expect("sole"),
            friction: FrictionCoefficient::new(0.7).expect("mu"),
            normal_force: NormalForceBounds::new(0.0, None).expect("bounds"),
            mode: crate::contact::ContactMode::Fixed,
        }
    }

    #[test]
    fn assigning_in_place_gives_the_stance_new_builds_and_a_bad_one_changes_nothing() {
        let com = ComConstraint::Free {
            target_world: Point3::new(0.0, 0.0, 0.8),
        };
        let a = vec![
            foot("RightFoot", "right_foot", -0.1),
            foot("LeftFoot", "left_foot", 0.1),
        ];
        let b = vec![foot("Left", "left_foot", 0.12)];
        let mut s = Stance::with_standard_gravity(39.0, a.clone(), com).expect("valid");
        let held = ComConstraint::Fixed {
            position_world: Point3::new(0.0, 0.05, 0.8),
        };
        s.assign(&b, held).expect("valid");
        assert_eq!(
            s,
            Stance::with_standard_gravity(39.0, b.clone(), held).expect("valid")
        );
        let twice = vec![foot("X", "left_foot", 0.0), foot("Y", "left_foot", 0.1)];
        let before = s.clone();
        let e = s.assign(&twice, com).expect_err("one limb, two contacts");
        assert_eq!(e.field, "contacts[1].limb");
        assert_eq!(s, before);
        s.assign(&a, com).expect("valid");
        assert_eq!(
            s,
            Stance::with_standard_gravity(39.0, a, com).expect("valid")
        );
    }
}
