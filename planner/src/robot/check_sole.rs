//! The face of a link's collision hull under a contact surface: where the hull is farthest along
//! the surface's outward normal (−z), a help to place the surface (for a foot: its sole).

use nalgebra::Point3;
use serde::Serialize;

use super::collision::RobotCollision;
use super::data::RobotData;
use super::model::{FrameId, RobotModel};

/// Hull points within this distance of the extreme one belong to the face, m.
pub const FACE_TOLERANCE_M: f64 = 0.002;

/// The hull face under a surface, in the surface's own frame and in its link's frame.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct HullFace {
    /// Centre of the face's bounding rectangle in the surface frame: the offset of the face from
    /// the declared surface (z < 0: the hull reaches below the surface).
    pub centre_surface_m: [f64; 3],
    /// The same centre in the surface's link frame: the `pose_link_surface.xyz_m` that puts the
    /// surface on the face (with the surface's `rpy_rad` unchanged).
    pub centre_link_m: [f64; 3],
    /// Half-extents of the face's bounding rectangle along the surface's x and y, m.
    pub half_extents_m: [f64; 2],
    /// Number of hull points on the face.
    pub points: usize,
}

/// The face of the collision shapes of `surface`'s body that lies farthest along the surface's
/// −z axis; `pose_link_surface` places the surface in its link's frame. `None` when the body has
/// no collision shape.
pub fn hull_face_under(
    model: &RobotModel,
    collision: &RobotCollision,
    surface: FrameId,
    pose_link_surface: &nalgebra::Isometry3<f64>,
) -> Option<HullFace> {
    let frame = model.frame(surface);
    let surface_body = frame.pose_body_frame.inverse();
    let points: Vec<Point3<f64>> = collision
        .shapes()
        .iter()
        .filter(|s| s.body == frame.body)
        .flat_map(|s| {
            let pose = surface_body * s.pose_body_shape;
            s.geometry
                .outline_points()
                .into_iter()
                .map(move |p| pose * p)
        })
        .collect();
    let lowest = points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
    if !lowest.is_finite() {
        return None;
    }
    let face: Vec<&Point3<f64>> = points
        .iter()
        .filter(|p| p.z <= lowest + FACE_TOLERANCE_M)
        .collect();
    let span = |axis: usize| {
        let lo = face.iter().map(|p| p[axis]).fold(f64::INFINITY, f64::min);
        let hi = face
            .iter()
            .map(|p| p[axis])
            .fold(f64::NEG_INFINITY, f64::max);
        ((lo + hi) / 2.0, (hi - lo) / 2.0)
    };
    let ((cx, hx), (cy, hy)) = (span(0), span(1));
    let centre = Point3::new(cx, cy, lowest);
    let in_link = pose_link_surface * centre;
    Some(HullFace {
        centre_surface_m: [cx, cy, lowest],
        centre_link_m: [in_link.x, in_link.y, in_link.z],
        half_extents_m: [hx, hy],
        points: face.len(),
    })
}

/// Another body's shape reaching beyond a surface's plane over its patch at half-sitting: it
/// would touch the environment before the surface does (a finger beside a palm, a toe cap).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Protrusion {
    /// URDF link of the shape.
    pub link: String,
    /// How far beyond the surface plane it reaches, m (> 0).
    pub depth_m: f64,
}

/// Within this margin around a patch, shapes of other bodies count as over it, m.
pub const PROTRUSION_MARGIN_M: f64 = 0.01;

/// The shapes of bodies other than `surface`'s whose points (at the configuration of `data`)
/// lie more than 1 mm beyond the surface's plane (surface z < −1 mm) within the patch of
/// half-extents `half_extents_m` grown by [`PROTRUSION_MARGIN_M`]; deepest first.
pub fn protrusions(
    model: &RobotModel,
    collision: &RobotCollision,
    data: &RobotData,
    surface: FrameId,
    half_extents_m: [f64; 2],
) -> Vec<Protrusion> {
    let frame = model.frame(surface);
    let surface_world = data.pose_world_frame(surface).inverse();
    let mut out: Vec<Protrusion> = Vec::new();
    for (i, s) in collision.shapes().iter().enumerate() {
        if s.body == frame.body {
            continue;
        }
        let pose = surface_world * collision.pose_world_shape(data, i);
        let depth = s
            .geometry
            .outline_points()
            .into_iter()
            .map(|p| pose * p)
            .filter(|p| {
                p.x.abs() <= half_extents_m[0] + PROTRUSION_MARGIN_M
                    && p.y.abs() <= half_extents_m[1] + PROTRUSION_MARGIN_M
            })
            .map(|p| -p.z)
            .fold(f64::NEG_INFINITY, f64::max);
        if depth > 1e-3 {
            match out.iter_mut().find(|o| o.link == s.link) {
                Some(o) => o.depth_m = o.depth_m.max(depth),
                None => out.push(Protrusion {
                    link: s.link.clone(),
                    depth_m: depth,
                }),
            }
        }
    }
    out.sort_by(|a, b| b.depth_m.total_cmp(&a.depth_m));
    out
}
