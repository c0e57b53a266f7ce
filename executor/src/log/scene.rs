//! The 3D scene of a run for Foxglove's 3D panel: the environment's boxes and the contact
//! patches as `foxglove.SceneUpdate` messages (JSON) on `/scene`, in the `world` frame.
//!
//! Only the fields of Foxglove's schema that we fill are modelled; every primitive list is
//! written (empty when unused), as Foxglove expects them all.

use nalgebra::UnitQuaternion;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::records::LogRecord;

/// Topic of the scene.
pub const SCENE_TOPIC: &str = "/scene";
/// Frame of every entity.
pub const WORLD_FRAME: &str = "world";

/// A box to draw: an obstacle or surface block, or a contact patch (a thin box).
#[derive(Clone, Debug, PartialEq)]
pub struct SceneBox {
    /// Entity id, unique in the scene (e.g. `obstacle/wall`, `patch/RightHandPad`).
    pub id: String,
    /// Centre, world, m.
    pub position_world_m: [f64; 3],
    /// `[roll, pitch, yaw]` with `R = Rz(yaw)·Ry(pitch)·Rx(roll)`, as in the plan, rad.
    pub rpy_world_rad: [f64; 3],
    /// Full edge lengths along the box's own axes, m.
    pub size_m: [f64; 3],
    /// Colour, each in [0, 1].
    pub rgba: [f64; 4],
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Time {
    pub sec: u32,
    pub nsec: u32,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Vector3 {
    pub x: f64,
    pub y: f64,
    pub z: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Quaternion {
    pub x: f64,
    pub y: f64,
    pub z: f64,
    pub w: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Pose {
    pub position: Vector3,
    pub orientation: Quaternion,
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Color {
    pub r: f64,
    pub g: f64,
    pub b: f64,
    pub a: f64,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct CubePrimitive {
    pub pose: Pose,
    pub size: Vector3,
    pub color: Color,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct TextPrimitive {
    pub pose: Pose,
    pub billboard: bool,
    pub font_size: f64,
    pub scale_invariant: bool,
    pub color: Color,
    pub text: String,
}

/// Foxglove's `SceneEntity` (the primitive lists we never fill hold no items).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SceneEntity {
    pub timestamp: Time,
    pub frame_id: String,
    pub id: String,
    /// Zero: the entity stays until replaced.
    pub lifetime: Time,
    pub frame_locked: bool,
    pub metadata: Vec<serde_json::Value>,
    pub arrows: Vec<serde_json::Value>,
    pub cubes: Vec<CubePrimitive>,
    pub spheres: Vec<serde_json::Value>,
    pub cylinders: Vec<serde_json::Value>,
    pub lines: Vec<serde_json::Value>,
    pub triangles: Vec<serde_json::Value>,
    pub texts: Vec<TextPrimitive>,
    pub models: Vec<serde_json::Value>,
}

/// Foxglove's `SceneUpdate`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SceneUpdate {
    pub deletions: Vec<serde_json::Value>,
    pub entities: Vec<SceneEntity>,
}

impl LogRecord for SceneUpdate {
    const SCHEMA_NAME: &'static str = "foxglove.SceneUpdate";
}

impl SceneUpdate {
    /// One entity per box (a cube and its id as a text label above it), at `time_s`.
    pub fn from_boxes(time_s: f64, boxes: &[SceneBox]) -> SceneUpdate {
        let t = time_s.max(0.0);
        let timestamp = Time {
            sec: t.trunc() as u32,
            nsec: ((t.fract() * 1e9).round() as u32).min(999_999_999),
        };
        let entities = boxes
            .iter()
            .map(|b| {
                let [roll, pitch, yaw] = b.rpy_world_rad;
                let q = UnitQuaternion::from_euler_angles(roll, pitch, yaw);
                let [x, y, z] = b.position_world_m;
                let pose = Pose {
                    position: Vector3 { x, y, z },
                    orientation: Quaternion {
                        x: q.i,
                        y: q.j,
                        z: q.k,
                        w: q.w,
                    },
                };
                let [r, g, bl, a] = b.rgba;
                let color = Color { r, g, b: bl, a };
                let label_height = 0.5 * b.size_m[0].max(b.size_m[1]).max(b.size_m[2]) + 0.03;
                SceneEntity {
                    timestamp: timestamp.clone(),
                    frame_id: WORLD_FRAME.to_owned(),
                    id: b.id.clone(),
                    lifetime: Time { sec: 0, nsec: 0 },
                    frame_locked: false,
                    metadata: Vec::new(),
                    arrows: Vec::new(),
                    cubes: vec![CubePrimitive {
                        pose,
                        size: Vector3 {
                            x: b.size_m[0],
                            y: b.size_m[1],
                            z: b.size_m[2],
                        },
                        color,
                    }],
                    spheres: Vec::new(),
                    cylinders: Vec::new(),
                    lines: Vec::new(),
                    triangles: Vec::new(),
                    texts: vec![TextPrimitive {
                        pose: Pose {
                            position: Vector3 {
                                x,
                                y,
                                z: z + label_height,
                            },
                            orientation: Quaternion {
                                x: 0.0,
                                y: 0.0,
                                z: 0.0,
                                w: 1.0,
                            },
                        },
                        billboard: true,
                        font_size: 14.0,
                        scale_invariant: true,
                        color: Color {
                            r: 0.1,
                            g: 0.1,
                            b: 0.1,
                            a: 1.0,
                        },
                        text: b.id.clone(),
                    }],
                    models: Vec::new(),
                }
            })
            .collect();
        SceneUpdate {
            deletions: Vec::new(),
            entities,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::log::{read_log, Recorder, RunInfo};

    #[test]
    fn a_scene_is_written_with_foxglove_names_and_skipped_by_the_reader() {
        let path = std::env::temp_dir().join(format!("executor-scene-{}.mcap", std::process::id()));
        let run = RunInfo {
            plan_name: "scene".into(),
            plan_state_count: 1,
            robot: "hrp4".into(),
            backend: crate::log::RunBackend::Simulation,
            control_period_s: 0.005,
            joint_names: vec![],
        };
        let wall = SceneBox {
            id: "obstacle/wall".into(),
            position_world_m: [0.5, 0.35, 1.0],
            rpy_world_rad: [0.0, -std::f64::consts::FRAC_PI_2, 0.0],
            size_m: [0.2, 1.0, 1.2],
            rgba: [0.6, 0.6, 0.6, 0.5],
        };
        let mut rec = Recorder::create(&path, &run).unwrap();
        rec.write_scene(
            1.5,
            &SceneUpdate::from_boxes(1.5, std::slice::from_ref(&wall)),
        )
        .unwrap();
        rec.write_balance(
            1.5,
            &crate::log::records::BalanceRecord {
                chebyshev_radius: 0.1,
                status: crate::log::records::BalanceVerdict::Feasible,
                radius_at_measured_com: None,
            },
        )
        .unwrap();
        rec.finish().unwrap();

        let bytes = std::fs::read(&path).unwrap();
        let m = mcap::MessageStream::new(&bytes)
            .unwrap()
            .map(Result::unwrap)
            .find(|m| m.channel.topic == SCENE_TOPIC)
            .unwrap();
        assert_eq!(
            m.channel.schema.as_ref().unwrap().name,
            "foxglove.SceneUpdate"
        );
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        let e = &v["entities"][0];
        assert_eq!(e["frame_id"], "world");
        assert_eq!(e["timestamp"]["sec"], 1);
        assert_eq!(e["timestamp"]["nsec"], 500_000_000);
        // Ry(−π/2): the quaternion (0, −sin π/4, 0, cos π/4).
        let q = &e["cubes"][0]["pose"]["orientation"];
        assert!((q["y"].as_f64().unwrap() + std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert!((q["w"].as_f64().unwrap() - std::f64::consts::FRAC_1_SQRT_2).abs() < 1e-12);
        assert_eq!(e["cubes"][0]["size"]["z"], 1.2);
        assert!(e["arrows"].as_array().unwrap().is_empty());

        let read = read_log(&path).unwrap();
        assert_eq!(read.log.balance.len(), 1);
        std::fs::remove_file(&path).ok();
    }
}
