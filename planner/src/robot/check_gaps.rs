//! Bodies that carry mass or a contact surface but have no collision shape (a robot that would
//! fall through the floor of a simulation, or be planned without collision checking).
//!
//! Two kinds: a body whose collision elements could not be read (a mesh in an unsupported
//! format, missing, malformed), or that carries a contact surface, is an **error**
//! ([`ShapeGap::is_error`]): `executor run` refuses it. A body with mass whose URDF declares no
//! collision element at all is only reported: some URDFs leave the small links between
//! coincident joint axes without geometry on purpose (JVRC-1's hip-pitch links, 1 kg each, at the
//! hip joint centre, inside the neighbouring links' shapes).

use serde::Serialize;

use super::collision::ShapeKind;
use super::model::{FrameKind, RobotModel};

/// A body (a moving URDF link with its merged fixed links) that needs a collision shape and has
/// none: every collision element it declared was a mesh that could not be read, or it declared none.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ShapeGap {
    /// URDF link of the body.
    pub body: String,
    /// Mass of the body and its merged fixed links, kg.
    pub mass_kg: f64,
    /// Contact surfaces of the description on the body.
    pub surfaces: Vec<String>,
    /// Collision elements declared but not usable (meshes that could not be read).
    pub unusable_elements: usize,
}

impl ShapeGap {
    /// Whether the gap is an error: declared collision elements were lost, or a contact surface
    /// has nothing to touch with.
    pub fn is_error(&self) -> bool {
        self.unusable_elements > 0 || !self.surfaces.is_empty()
    }
}

impl std::fmt::Display for ShapeGap {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "body `{}` ({:.3} kg{}) has no collision shape",
            self.body,
            self.mass_kg,
            if self.surfaces.is_empty() {
                String::new()
            } else {
                format!(", surfaces {}", self.surfaces.join(", "))
            }
        )?;
        if self.unusable_elements > 0 {
            write!(
                f,
                " ({} collision element(s) could not be read)",
                self.unusable_elements
            )
        } else {
            write!(f, " (the URDF declares none)")
        }
    }
}

/// The bodies of `model` with mass (> 0) or a contact surface and no usable collision shape, in
/// body order.
pub fn bodies_without_collision(model: &RobotModel) -> Vec<ShapeGap> {
    let mut gaps = Vec::new();
    for (i, body) in model.bodies().iter().enumerate() {
        let usable = body
            .collisions
            .iter()
            .filter(|c| ShapeKind::from_geometry(&c.geometry).is_some())
            .count();
        let surfaces: Vec<String> = model
            .frames()
            .iter()
            .filter(|f| f.kind == FrameKind::Surface && f.body == i)
            .map(|f| f.name.clone())
            .collect();
        let mass_kg = body.inertia.mass_kg;
        if usable == 0 && (mass_kg > 0.0 || !surfaces.is_empty()) {
            gaps.push(ShapeGap {
                body: body.name.clone(),
                mass_kg,
                surfaces,
                unusable_elements: body.collisions.len(),
            });
        }
    }
    gaps
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::loader::{load_urdf_str, LoadOptions};
    use crate::robot::test_util::hrp4;

    #[test]
    fn the_shipped_hrp4_has_no_error_gap_and_only_its_finger_links_lack_shapes() {
        let robot = hrp4();
        let gaps = bodies_without_collision(&robot.model);
        assert!(gaps.iter().all(|g| !g.is_error()), "{gaps:?}");
        // Its URDF declares no collision on the finger links (docs/format-robot.md).
        assert!(gaps.iter().all(|g| g.body.contains("_HAND_J")), "{gaps:?}");
    }

    #[test]
    fn a_body_whose_only_mesh_is_missing_is_an_error_one_without_collision_a_note_a_massless_one_nothing(
    ) {
        let inertial = |m: f64| {
            format!(
                r#"<inertial><mass value="{m}"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#
            )
        };
        let mesh =
            r#"<collision><geometry><mesh filename="no_such_file.stl"/></geometry></collision>"#;
        let xml = format!(
            r#"<robot name="gaps">
              <link name="base">{}<collision><geometry><box size="0.1 0.1 0.1"/></geometry></collision></link>
              <link name="heavy">{}{mesh}</link>
              <link name="light">{}</link>
              <link name="air"/>
              <joint name="j1" type="revolute"><parent link="base"/><child link="heavy"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
              <joint name="j2" type="revolute"><parent link="heavy"/><child link="light"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
              <joint name="j3" type="revolute"><parent link="light"/><child link="air"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>
            </robot>"#,
            inertial(2.0),
            inertial(1.5),
            inertial(0.5)
        );
        let loaded = load_urdf_str(
            &xml,
            std::path::Path::new("/nowhere/gaps.urdf"),
            &LoadOptions::default(),
        )
        .expect("valid URDF");
        let gaps = bodies_without_collision(&loaded.model);
        assert_eq!(gaps.len(), 2, "{gaps:?}");
        assert_eq!(gaps[0].body, "heavy");
        assert!(gaps[0].is_error());
        assert!((gaps[0].mass_kg - 1.5).abs() < 1e-12);
        assert_eq!(gaps[0].unusable_elements, 1);
        assert!(
            gaps[0].to_string().contains("could not be read"),
            "{}",
            gaps[0]
        );
        // A body with mass and no collision element declared: reported, not an error.
        assert_eq!(gaps[1].body, "light");
        assert!(!gaps[1].is_error());
        assert!(gaps[1].to_string().contains("declares none"), "{}", gaps[1]);
    }
}
