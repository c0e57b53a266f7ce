//! `planner robot check`: what a robot description amounts to (mass, height, joints, surfaces,
//! sensors, half-sitting balance, self-collision pairs) and the problems found in it.
//!
//! Positions are in a world frame where the robot stands upright at half-sitting with its base
//! above the origin and its lowest sole corner at z = 0 (`_world`). A sole is a surface whose z
//! axis points within 30° of up at half-sitting and whose lowest corner is within 5 mm of the
//! lowest such corner.

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector2, Vector3};
use serde::Serialize;

use super::check_gaps::{bodies_without_collision, ShapeGap};
use super::check_pairs::{study_pairs, PairSettings, PairStudy};
use super::check_sole::{hull_face_under, protrusions, HullFace, Protrusion};
use super::check_support::{convex_hull_2d, margin_in_polygon, rectangle_corners};
use super::collision::RobotCollision;
use super::com::center_of_mass;
use super::configuration::{neutral, set_base_pose};
use super::data::RobotData;
use super::description::LoadedRobot;
use super::error::RobotError;
use super::fk::forward_kinematics;
use super::model::JointType;

/// Cosine of the largest tilt of a sole's z axis from up (30°).
const SOLE_COS_TILT: f64 = 0.866;
/// Soles are the up-facing surfaces whose lowest corner is within this of the lowest one, m.
const SOLE_HEIGHT_TOLERANCE_M: f64 = 0.005;

/// One actuated joint.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct JointReport {
    pub name: String,
    /// `revolute`, `continuous` or `prismatic`.
    pub kind: &'static str,
    /// Position limits, rad (m for prismatic joints); `null` when unlimited.
    pub lower: Option<f64>,
    pub upper: Option<f64>,
    /// Velocity limit, rad/s (m/s); `null` when unlimited.
    pub velocity: Option<f64>,
    /// Effort limit, N·m (N); `null` when unlimited.
    pub effort: Option<f64>,
    pub half_sitting: f64,
}

/// One contact surface at half-sitting.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SurfaceReport {
    pub name: String,
    pub link: String,
    pub half_extents_m: [f64; 2],
    pub position_world_m: [f64; 3],
    /// The surface's z axis (into the robot).
    pub z_axis_world: [f64; 3],
    pub is_sole: bool,
    /// The face of the link's collision hull under the surface.
    pub hull_face: Option<HullFace>,
    /// Other links reaching beyond the surface's plane over its patch (each a problem).
    pub protrusions: Vec<Protrusion>,
}

/// One force sensor frame at half-sitting.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SensorReport {
    pub name: String,
    pub link: String,
    pub frame: String,
    pub position_world_m: [f64; 3],
    /// Height above the sole of the sensor's link, when that link carries a sole.
    pub height_above_sole_m: Option<f64>,
}

/// Everything `planner robot check` reports.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RobotReport {
    pub robot: String,
    pub urdf: String,
    pub mass_kg: f64,
    /// Lowest to highest collision-shape point with every joint at 0, m.
    pub height_zero_m: f64,
    /// The same at half-sitting, m.
    pub height_half_sitting_m: f64,
    /// Actuated joints (coordinates of `q` after the base).
    pub dof: usize,
    pub joints: Vec<JointReport>,
    pub surfaces: Vec<SurfaceReport>,
    pub force_sensors: Vec<SensorReport>,
    pub com_half_sitting_world_m: [f64; 3],
    /// Signed distance of the CoM's ground projection to the edge of the soles' convex hull
    /// (positive inside); `null` without soles.
    pub support_margin_m: Option<f64>,
    pub soles: Vec<String>,
    /// Collision meshes the loader could not read (each a problem).
    pub mesh_warnings: Vec<String>,
    /// The loader's other remarks (massless bodies, unlimited velocities, …): notes, not problems.
    pub notes: Vec<String>,
    pub shape_gaps: Vec<ShapeGap>,
    pub pairs: PairStudy,
    /// What makes the check fail (exit 1); empty when it passes.
    pub problems: Vec<String>,
}

/// Checks `robot`; `warnings` are its loader's warnings.
pub fn check_robot(
    robot: &LoadedRobot,
    settings: &PairSettings,
) -> Result<RobotReport, RobotError> {
    let model = &robot.model;
    let (collision, collision_warnings) = RobotCollision::new(model, &[]);
    let q_hs = standing(robot);
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &q_hs);
    let com = center_of_mass(model, &mut data);
    let height_half_sitting_m = height(&collision, &data);
    let surfaces = surfaces(robot, &collision, &data);
    let soles: Vec<&SurfaceReport> = surfaces.iter().filter(|s| s.is_sole).collect();
    let support_margin_m = support_margin(robot, &data, &soles, &com);
    let mut zero = RobotData::new(model);
    let mut q0 = neutral(model);
    set_base_pose(model, &mut q0, &Isometry3::identity());
    forward_kinematics(model, &mut zero, &q0);
    let pairs = study_pairs(model, &q_hs, &robot.description.collision_ignore, settings)?;
    let mut report = RobotReport {
        robot: model.name().to_owned(),
        urdf: model.source().display().to_string(),
        mass_kg: model.total_mass_kg(),
        height_zero_m: height(&collision, &zero),
        height_half_sitting_m,
        dof: model.actuated_joints().count(),
        joints: joints(robot),
        force_sensors: sensors(robot, &data, &surfaces),
        soles: soles.iter().map(|s| s.name.clone()).collect(),
        surfaces,
        com_half_sitting_world_m: com.into(),
        support_margin_m,
        mesh_warnings: robot
            .warnings
            .iter()
            .filter(|w| w.mesh_error.is_some())
            .map(|w| w.to_string())
            .collect(),
        notes: robot
            .warnings
            .iter()
            .filter(|w| w.mesh_error.is_none())
            .chain(&collision_warnings)
            .map(|w| w.to_string())
            .collect(),
        shape_gaps: bodies_without_collision(model),
        pairs,
        problems: Vec::new(),
    };
    report.problems = problems(&report);
    Ok(report)
}

/// Half-sitting, upright, base above the origin, lowest sole corner at z = 0.
fn standing(robot: &LoadedRobot) -> DVector<f64> {
    let model = &robot.model;
    let mut q = robot.description.half_sitting(model);
    set_base_pose(model, &mut q, &Isometry3::identity());
    let mut data = RobotData::new(model);
    forward_kinematics(model, &mut data, &q);
    let lowest = robot
        .description
        .surfaces
        .iter()
        .filter_map(|s| {
            model
                .frame_id(&s.name)
                .map(|id| (s, data.pose_world_frame(id)))
        })
        .filter(|(_, pose)| (*pose * Vector3::z()).z >= SOLE_COS_TILT)
        .flat_map(|(s, pose)| rectangle_corners(pose, s.half_extents_m[0], s.half_extents_m[1]))
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    if lowest.is_finite() {
        let lift = Isometry3::from_parts(
            Translation3::new(0.0, 0.0, -lowest),
            UnitQuaternion::identity(),
        );
        set_base_pose(model, &mut q, &lift);
    }
    q
}

/// Vertical extent of all collision shapes, m (0 without shapes).
fn height(collision: &RobotCollision, data: &RobotData) -> f64 {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (i, s) in collision.shapes().iter().enumerate() {
        let pose = collision.pose_world_shape(data, i);
        for p in s.geometry.outline_points() {
            let z = (pose * p).z;
            lo = lo.min(z);
            hi = hi.max(z);
        }
    }
    if hi >= lo {
        hi - lo
    } else {
        0.0
    }
}

fn joints(robot: &LoadedRobot) -> Vec<JointReport> {
    let q = robot.description.half_sitting(&robot.model);
    let finite = |v: f64| v.is_finite().then_some(v);
    robot
        .model
        .actuated_joints()
        .map(|j| JointReport {
            name: j.name.clone(),
            kind: match j.joint_type {
                JointType::Prismatic => "prismatic",
                JointType::Continuous => "continuous",
                _ => "revolute",
            },
            lower: finite(j.limits.lower),
            upper: finite(j.limits.upper),
            velocity: finite(j.limits.velocity),
            effort: finite(j.limits.effort),
            half_sitting: q[j.idx_q],
        })
        .collect()
}

fn surfaces(
    robot: &LoadedRobot,
    collision: &RobotCollision,
    data: &RobotData,
) -> Vec<SurfaceReport> {
    let model = &robot.model;
    let mut out: Vec<SurfaceReport> = robot
        .description
        .surfaces
        .iter()
        .filter_map(|s| {
            let id = model.frame_id(&s.name)?;
            let pose = data.pose_world_frame(id);
            let z = pose * Vector3::z();
            Some(SurfaceReport {
                name: s.name.clone(),
                link: s.link.clone(),
                half_extents_m: s.half_extents_m,
                position_world_m: pose.translation.vector.into(),
                z_axis_world: z.into(),
                is_sole: z.z >= SOLE_COS_TILT,
                hull_face: hull_face_under(
                    model,
                    collision,
                    id,
                    &s.pose_link_surface.to_isometry(),
                ),
                protrusions: protrusions(model, collision, data, id, s.half_extents_m),
            })
        })
        .collect();
    let lowest_corner = |s: &SurfaceReport| {
        let pose = data.pose_world_frame(model.frame_id(&s.name).expect("surface frame"));
        rectangle_corners(pose, s.half_extents_m[0], s.half_extents_m[1])
            .iter()
            .map(|p| p.z)
            .fold(f64::INFINITY, f64::min)
    };
    let floor = out
        .iter()
        .filter(|s| s.is_sole)
        .map(lowest_corner)
        .fold(f64::INFINITY, f64::min);
    for s in &mut out {
        let on_floor = s.is_sole && lowest_corner(s) <= floor + SOLE_HEIGHT_TOLERANCE_M;
        s.is_sole = on_floor;
    }
    out
}

fn sensors(robot: &LoadedRobot, data: &RobotData, surfaces: &[SurfaceReport]) -> Vec<SensorReport> {
    let model = &robot.model;
    robot
        .description
        .force_sensors
        .iter()
        .filter_map(|s| {
            let frame = model.frame_id(&s.frame)?;
            let position = data.pose_world_frame(frame).translation.vector;
            let body = model.frame(frame).body;
            let sole = surfaces.iter().find(|f| {
                f.is_sole
                    && model
                        .frame_id(&f.name)
                        .is_some_and(|id| model.frame(id).body == body)
            });
            Some(SensorReport {
                name: s.name.clone(),
                link: s.link.clone(),
                frame: s.frame.clone(),
                position_world_m: position.into(),
                height_above_sole_m: sole.map(|f| position.z - f.position_world_m[2]),
            })
        })
        .collect()
}

fn support_margin(
    robot: &LoadedRobot,
    data: &RobotData,
    soles: &[&SurfaceReport],
    com: &Vector3<f64>,
) -> Option<f64> {
    let corners: Vec<Vector2<f64>> = soles
        .iter()
        .flat_map(|s| {
            let pose = data.pose_world_frame(robot.model.frame_id(&s.name).expect("surface frame"));
            rectangle_corners(pose, s.half_extents_m[0], s.half_extents_m[1])
        })
        .map(|p| Vector2::new(p.x, p.y))
        .collect();
    margin_in_polygon(&com.xy(), &convex_hull_2d(corners))
}

/// The report's failures, one sentence each.
fn problems(report: &RobotReport) -> Vec<String> {
    let mut out: Vec<String> = report
        .mesh_warnings
        .iter()
        .map(|w| format!("URDF: {w}"))
        .collect();
    out.extend(
        report
            .shape_gaps
            .iter()
            .filter(|g| g.is_error())
            .map(|g| g.to_string()),
    );
    for c in report
        .pairs
        .colliding_at_half_sitting
        .iter()
        .filter(|c| !c.ignored_by_description)
    {
        out.push(format!(
            "links `{}` and `{}` overlap by {:.1} mm at half-sitting and are checked: add them to collision_ignore",
            c.links[0],
            c.links[1],
            -c.distance_m * 1e3
        ));
    }
    for s in &report.surfaces {
        for p in &s.protrusions {
            out.push(format!(
                "surface `{}`: link `{}` reaches {:.1} mm beyond it at half-sitting: it would touch first",
                s.name,
                p.link,
                p.depth_m * 1e3
            ));
        }
    }
    match report.support_margin_m {
        None => out
            .push("no support polygon: no sole (a surface facing up at half-sitting) found".into()),
        Some(m) if m <= 0.0 => out.push(format!(
            "the half-sitting CoM is {:.1} mm outside the soles' support polygon",
            -m * 1e3
        )),
        Some(_) => {}
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::test_util::hrp4;

    fn hrp4_report() -> RobotReport {
        let settings = PairSettings {
            samples: 50,
            ..PairSettings::default()
        };
        check_robot(&hrp4(), &settings).expect("the shipped robot checks")
    }

    #[test]
    fn hrp4_height_and_hull_faces_are_the_figures_its_generator_was_written_with() {
        let r = hrp4_report();
        // docs/format-robot.md: 1.510 m sole to head top with straight legs (the generator's
        // figure), soles 0.24 × 0.13 m 0.110 m below the ankle axes.
        assert!(
            (r.height_zero_m - 1.510).abs() < 1e-6,
            "{}",
            r.height_zero_m
        );
        for name in ["RightFoot", "LeftFoot"] {
            let s = r.surfaces.iter().find(|s| s.name == name).expect("foot");
            assert!(s.is_sole);
            let face = s.hull_face.as_ref().expect("a hull");
            assert!(
                face.centre_surface_m.iter().all(|c| c.abs() < 1e-9),
                "{face:?}"
            );
            assert!((face.half_extents_m[0] - 0.12).abs() < 1e-9, "{face:?}");
            assert!((face.half_extents_m[1] - 0.065).abs() < 1e-9, "{face:?}");
            assert!((face.centre_link_m[2] + 0.11).abs() < 1e-9, "{face:?}");
            assert!(s.protrusions.is_empty(), "{:?}", s.protrusions);
        }
        assert_eq!(r.soles.len(), 2);
    }

    #[test]
    fn hrp4_support_margin_is_the_rectangle_formula_on_its_feet() {
        let r = hrp4_report();
        // Both soles flat at half-sitting, side by side and aligned: their hull is the bounding
        // rectangle, and the margin is the CoM's distance to its nearest side.
        let feet: Vec<&SurfaceReport> = r.surfaces.iter().filter(|s| s.is_sole).collect();
        let x_centre = feet[0].position_world_m[0];
        assert!((feet[1].position_world_m[0] - x_centre).abs() < 1e-9);
        let y_out = feet
            .iter()
            .map(|f| f.position_world_m[1].abs())
            .fold(0.0, f64::max);
        let [hx, hy] = feet[0].half_extents_m;
        let com = r.com_half_sitting_world_m;
        let expected = (hx - (com[0] - x_centre).abs()).min(y_out + hy - com[1].abs());
        let margin = r.support_margin_m.expect("soles");
        assert!((margin - expected).abs() < 1e-9, "{margin} vs {expected}");
        assert!(margin > 0.05, "{margin}");
    }

    #[test]
    fn hrp4_pairs_overlapping_at_half_sitting_are_those_its_description_ignores() {
        let r = hrp4_report();
        assert!(r.problems.is_empty(), "{:?}", r.problems);
        let described: Vec<[String; 2]> = hrp4().description.collision_ignore;
        for c in &r.pairs.colliding_at_half_sitting {
            assert!(c.ignored_by_description, "{c:?}");
            let [a, b] = &c.links;
            assert!(
                described
                    .iter()
                    .any(|[x, y]| (x == a && y == b) || (x == b && y == a)),
                "{c:?} not in {described:?}"
            );
        }
    }
}
