//! Whole-stance goal tasks, expanded into the tasks the search knows: a `stance` task becomes,
//! in the same step, one `place` per stance contact (on the surface its patch lies on), one
//! `release` per other limb of the robot, and a `com_region` for a boxed or fixed CoM.
//!
//! What is taken from the goal stance: the contacts' limbs and poses, and the CoM constraint. The
//! friction and patch size are the scenario surface's and the robot's, as for every placement; a
//! placed contact lands at [`STANCE_LANDING_FORCE_N`] and is then left to the balance. A free CoM
//! target is not a task (the plan's CoM is the Chebyshev QP's); a fixed CoM becomes a box of
//! ± [`FIXED_COM_TOLERANCE_M`].

use nalgebra::{UnitQuaternion, Vector3};

use crate::plan::pose_from_file;
use crate::scenario::{PlacementFile, Surface, TaskFile};
use crate::stance::{ComFile, ContactFile, ModeFile};
use crate::InvalidValue;

/// Landing force of a contact placed for a goal stance, N (the auxiliary contacts' default).
pub const STANCE_LANDING_FORCE_N: f64 = 10.0;

/// Half-size of the CoM box standing for a goal stance's fixed CoM, m.
pub const FIXED_COM_TOLERANCE_M: f64 = 0.01;

/// Largest angle between a goal contact's normal and its surface's, rad.
const NORMAL_TOLERANCE_RAD: f64 = 1e-3;

/// The tasks standing for a goal stance. `limbs`: every limb the robot can put in contact (its
/// `release` tasks for the limbs the stance leaves free). Errors name `contacts[k]` or `com`.
pub fn expand_stance(
    com: &ComFile,
    contacts: &[ContactFile],
    surfaces: &[Surface],
    limbs: &[String],
) -> Result<Vec<TaskFile>, InvalidValue> {
    let mut tasks = Vec::with_capacity(limbs.len() + 1);
    for (k, c) in contacts.iter().enumerate() {
        let field = |f: &str| format!("contacts[{k}].{f}");
        if c.mode != ModeFile::Fixed {
            return Err(InvalidValue::new(
                field("mode"),
                "a goal stance's contacts must be fixed (a slide is a `slide` or `wipe_circle` task)",
            ));
        }
        if !limbs.contains(&c.limb) {
            return Err(InvalidValue::new(
                field("limb"),
                format!("limb `{}` has no robot contact surface", c.limb),
            ));
        }
        let pose = pose_from_file(c.position_world_m, c.rpy_world_rad);
        let surface = surfaces
            .iter()
            .filter(|s| s.allows(&c.limb))
            .find(|s| s.check_patch(&pose, [1e-9, 1e-9]).is_ok())
            .ok_or_else(|| {
                InvalidValue::new(
                    field("position_world_m"),
                    format!(
                        "the patch centre is on no surface `{}` may touch (or not flat on it)",
                        c.limb
                    ),
                )
            })?;
        // The patch orientation in the surface frame: a yaw about the common normal.
        let relative = surface.pose_world_surface.rotation.inverse() * pose.rotation;
        let tilt = (relative * Vector3::z()).z.clamp(-1.0, 1.0).acos();
        if tilt > NORMAL_TOLERANCE_RAD {
            return Err(InvalidValue::new(
                field("rpy_world_rad"),
                format!(
                    "the patch is tilted {tilt:.4} rad from surface `{}`'s normal",
                    surface.name
                ),
            ));
        }
        let yaw = yaw_of(&relative);
        tasks.push(TaskFile::Place(PlacementFile {
            limb: c.limb.clone(),
            surface: surface.name.clone(),
            position_world_m: c.position_world_m,
            yaw_surface_rad: yaw,
            tolerance_m: 0.0,
            normal_force_n: STANCE_LANDING_FORCE_N,
            approach_speed_mps: None,
            duration_s: None,
        }));
    }
    for limb in limbs {
        if !contacts.iter().any(|c| &c.limb == limb) {
            tasks.push(TaskFile::Release { limb: limb.clone() });
        }
    }
    match com {
        ComFile::Free { .. } => {}
        ComFile::Box {
            min_world_m,
            max_world_m,
            ..
        } => tasks.push(TaskFile::ComRegion {
            min_world_m: *min_world_m,
            max_world_m: *max_world_m,
        }),
        ComFile::Fixed { position_world_m } => {
            let p = Vector3::from(*position_world_m);
            let d = Vector3::repeat(FIXED_COM_TOLERANCE_M);
            tasks.push(TaskFile::ComRegion {
                min_world_m: (p - d).into(),
                max_world_m: (p + d).into(),
            });
        }
    }
    Ok(tasks)
}

/// The yaw of a rotation about z (its z axis unchanged to within the caller's tolerance).
fn yaw_of(r: &UnitQuaternion<f64>) -> f64 {
    let x = r * Vector3::x();
    x.y.atan2(x.x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stance::NormalForceFile;
    use nalgebra::{Isometry3, Vector2};

    fn floor() -> Surface {
        Surface {
            name: "floor".into(),
            pose_world_surface: Isometry3::identity(),
            vertices_local_m: vec![
                Vector2::new(-1.0, -1.0),
                Vector2::new(1.0, -1.0),
                Vector2::new(1.0, 1.0),
                Vector2::new(-1.0, 1.0),
            ],
            friction: 0.5,
            limbs: vec!["left_foot".into(), "right_foot".into()],
        }
    }

    fn foot(limb: &str, y: f64, yaw: f64) -> ContactFile {
        ContactFile {
            name: limb.into(),
            limb: limb.into(),
            position_world_m: [0.1, y, 0.0],
            rpy_world_rad: [0.0, 0.0, yaw],
            half_extents_m: [0.12, 0.065],
            friction: 0.5,
            normal_force_n: Some(NormalForceFile {
                min: 0.0,
                max: None,
            }),
            mode: ModeFile::Fixed,
        }
    }

    fn limbs() -> Vec<String> {
        ["left_foot", "right_foot", "right_hand"]
            .map(String::from)
            .to_vec()
    }

    #[test]
    fn a_stance_becomes_placements_releases_and_a_com_box() {
        let tasks = expand_stance(
            &ComFile::Fixed {
                position_world_m: [0.1, 0.0, 0.78],
            },
            &[foot("left_foot", 0.09, 0.3), foot("right_foot", -0.09, 0.0)],
            &[floor()],
            &limbs(),
        )
        .unwrap();
        assert_eq!(tasks.len(), 4, "{tasks:?}");
        match &tasks[0] {
            TaskFile::Place(p) => {
                assert_eq!(
                    (p.limb.as_str(), p.surface.as_str()),
                    ("left_foot", "floor")
                );
                assert!((p.yaw_surface_rad - 0.3).abs() < 1e-12);
                assert_eq!(p.position_world_m, [0.1, 0.09, 0.0]);
            }
            t => panic!("{t:?}"),
        }
        assert_eq!(
            tasks[2],
            TaskFile::Release {
                limb: "right_hand".into()
            }
        );
        match &tasks[3] {
            TaskFile::ComRegion {
                min_world_m,
                max_world_m,
            } => {
                assert!((min_world_m[0] - 0.09).abs() < 1e-12);
                assert!((max_world_m[2] - 0.79).abs() < 1e-12);
            }
            t => panic!("{t:?}"),
        }
    }

    #[test]
    fn bad_goal_stances_name_the_contact_and_the_problem() {
        let free = ComFile::Free {
            target_world_m: [0.0, 0.0, 0.78],
        };
        let mut off = foot("left_foot", 0.09, 0.0);
        off.position_world_m[2] = 0.05;
        let e = expand_stance(&free, &[off], &[floor()], &limbs()).unwrap_err();
        assert!(
            e.to_string().contains("contacts[0].position_world_m"),
            "{e}"
        );
        let mut hand = foot("right_hand", 0.0, 0.0);
        hand.limb = "right_hand".into();
        let e = expand_stance(&free, &[hand], &[floor()], &limbs()).unwrap_err();
        assert!(
            e.to_string().contains("no surface `right_hand` may touch"),
            "{e}"
        );
        let mut sliding = foot("left_foot", 0.09, 0.0);
        sliding.mode = ModeFile::Sliding {
            velocity_local_mps: [0.05, 0.0],
            normal_force_n: 50.0,
        };
        let e = expand_stance(&free, &[sliding], &[floor()], &limbs()).unwrap_err();
        assert!(e.to_string().contains("contacts[0].mode"), "{e}");
        let e = expand_stance(&free, &[foot("tail", 0.0, 0.0)], &[floor()], &limbs()).unwrap_err();
        assert!(e.to_string().contains("contacts[0].limb"), "{e}");
    }
}
