//! COLLADA (`.dae`) vertex reader: every geometry instanced by the scene, moved by its node chain and
//! scaled by the document's unit (COLLADA 1.4.1 specification, Khronos 2008: §5 "transform
//! elements" `<matrix>`, `<translate>`, `<rotate>`, `<scale>`; `<asset><unit meter>`).
//!
//! A vertex `p` of a geometry instanced by node `n_k` inside `n_1 … n_{k−1}` is, in metres,
//! `unit · T_1 · … · T_k · p`, each `T_i` the product of the node's transform elements in document
//! order (column vectors; a `<matrix>` is written row by row). Only the positions named by each
//! mesh's `<vertices><input semantic="POSITION">` are read (a hull needs no faces). A file without a
//! scene gives its geometries untransformed (unit applied). `<up_axis>` is not applied (as ROS tools
//! do for URDF meshes). Not read: `<lookat>`, `<skew>`, `<instance_node>` (each a clear error).
//!
//! We read COLLADA ourselves because `mesh-loader` 0.1.13 composes nested node transforms in the
//! reverse order and does not scale the child nodes' translations by the unit: on the test file of
//! `tests::collada_vertices_get_their_node_transforms_and_unit` it gave (100, 0.01, 0) for the
//! vertex computed by hand at (0, 0.11, 0).

use std::collections::HashMap;

use nalgebra::{Matrix4, Point3, Rotation3, Translation3, Unit, Vector3};
use roxmltree::{Document, Node};

use super::MeshError;

/// Receives each instanced geometry's id and its node chain's transform.
type AddGeometry<'f> = dyn FnMut(&str, &Matrix4<f64>) -> Result<(), MeshError> + 'f;

fn malformed(problem: impl Into<String>) -> MeshError {
    MeshError::Malformed {
        format: "COLLADA",
        problem: problem.into(),
    }
}

/// The vertices of a COLLADA document, in metres.
pub(super) fn parse_collada(bytes: &[u8]) -> Result<Vec<Point3<f64>>, MeshError> {
    let text = std::str::from_utf8(bytes).map_err(|e| malformed(format!("not UTF-8: {e}")))?;
    let doc = Document::parse(text).map_err(|e| malformed(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "COLLADA" {
        return Err(malformed("the root element is not <COLLADA>"));
    }
    let unit = unit_m(&root)?;
    let geometries = geometries(&root)?;
    let mut points = Vec::new();
    let mut add = |id: &str, m: &Matrix4<f64>| -> Result<(), MeshError> {
        let local = geometries
            .get(id)
            .ok_or_else(|| malformed(format!("no <geometry id=\"{id}\">")))?;
        let world = Matrix4::new_scaling(unit) * m;
        points.extend(local.iter().map(|p| world.transform_point(p)));
        Ok(())
    };
    match visual_scene(&root)? {
        Some(scene) => {
            for node in children(&scene, "node") {
                walk(&node, &Matrix4::identity(), &mut add)?;
            }
        }
        None => {
            for id in geometries.keys() {
                add(id, &Matrix4::identity())?;
            }
        }
    }
    Ok(points)
}

fn children<'a, 'i>(node: &Node<'a, 'i>, name: &'static str) -> impl Iterator<Item = Node<'a, 'i>> {
    node.children()
        .filter(move |c| c.is_element() && c.tag_name().name() == name)
}

fn child<'a, 'i>(node: &Node<'a, 'i>, name: &'static str) -> Option<Node<'a, 'i>> {
    children(node, name).next()
}

/// Metres per file unit (`<asset><unit meter>`, default 1).
fn unit_m(root: &Node) -> Result<f64, MeshError> {
    let Some(unit) = child(root, "asset").and_then(|a| child(&a, "unit")) else {
        return Ok(1.0);
    };
    match unit.attribute("meter") {
        None => Ok(1.0),
        Some(v) => match v.trim().parse::<f64>() {
            Ok(m) if m.is_finite() && m > 0.0 => Ok(m),
            _ => Err(malformed(format!(
                "<unit meter=\"{v}\"> is not a number > 0"
            ))),
        },
    }
}

/// The numbers of an element's text, each finite.
fn numbers(node: &Node, what: &str) -> Result<Vec<f64>, MeshError> {
    node.text()
        .unwrap_or("")
        .split_whitespace()
        .map(|t| match t.parse::<f64>() {
            Ok(v) if v.is_finite() => Ok(v),
            _ => Err(malformed(format!("{what}: `{t}` is not a finite number"))),
        })
        .collect()
}

/// Each `<geometry id>`'s mesh positions (geometry frame, file units).
fn geometries(root: &Node) -> Result<HashMap<String, Vec<Point3<f64>>>, MeshError> {
    let mut out = HashMap::new();
    let library = children(root, "library_geometries").flat_map(|l| children(&l, "geometry"));
    for geometry in library {
        let id = geometry.attribute("id").unwrap_or("").to_owned();
        let Some(mesh) = child(&geometry, "mesh") else {
            continue;
        };
        out.insert(id.clone(), positions(&mesh, &id)?);
    }
    Ok(out)
}

/// The positions of a `<mesh>`: its `<vertices>`' POSITION source, `stride` numbers a point.
fn positions(mesh: &Node, geometry: &str) -> Result<Vec<Point3<f64>>, MeshError> {
    let what = format!("geometry `{geometry}`");
    let source_id = child(mesh, "vertices")
        .and_then(|v| children(&v, "input").find(|i| i.attribute("semantic") == Some("POSITION")))
        .and_then(|i| i.attribute("source"))
        .ok_or_else(|| malformed(format!("{what}: no <vertices> POSITION input")))?;
    let source = children(mesh, "source")
        .find(|s| s.attribute("id") == source_id.strip_prefix('#'))
        .ok_or_else(|| malformed(format!("{what}: no <source id=\"{source_id}\">")))?;
    let array = child(&source, "float_array")
        .ok_or_else(|| malformed(format!("{what}: source without <float_array>")))?;
    let values = numbers(&array, &what)?;
    let stride = child(&source, "technique_common")
        .and_then(|t| child(&t, "accessor"))
        .and_then(|a| a.attribute("stride"))
        .map_or(Ok(3), |s| s.parse::<usize>())
        .map_err(|_| malformed(format!("{what}: bad accessor stride")))?;
    if stride < 3 {
        return Err(malformed(format!("{what}: accessor stride {stride} < 3")));
    }
    Ok(values
        .chunks_exact(stride)
        .map(|c| Point3::new(c[0], c[1], c[2]))
        .collect())
}

/// The `<visual_scene>` the `<scene>` instances (or the first one), if any.
fn visual_scene<'a, 'i>(root: &Node<'a, 'i>) -> Result<Option<Node<'a, 'i>>, MeshError> {
    let scenes: Vec<Node> = children(root, "library_visual_scenes")
        .flat_map(|l| children(&l, "visual_scene"))
        .collect();
    let wanted = child(root, "scene")
        .and_then(|s| child(&s, "instance_visual_scene"))
        .and_then(|i| i.attribute("url"));
    match wanted {
        None => Ok(scenes.into_iter().next()),
        Some(url) => scenes
            .into_iter()
            .find(|s| s.attribute("id") == url.strip_prefix('#'))
            .map(Some)
            .ok_or_else(|| {
                malformed(format!(
                    "<instance_visual_scene url=\"{url}\"> names no scene"
                ))
            }),
    }
}

/// Visits a node: its transform after `parent`, its geometries, its child nodes.
fn walk(node: &Node, parent: &Matrix4<f64>, add: &mut AddGeometry) -> Result<(), MeshError> {
    let mut m = *parent;
    for element in node.children().filter(|c| c.is_element()) {
        let name = element.tag_name().name();
        let what = format!("node `{}` <{name}>", node.attribute("id").unwrap_or(""));
        let count = |n: usize| -> Result<Vec<f64>, MeshError> {
            let v = numbers(&element, &what)?;
            if v.len() == n {
                Ok(v)
            } else {
                Err(malformed(format!(
                    "{what}: {} numbers, expected {n}",
                    v.len()
                )))
            }
        };
        match name {
            "matrix" => m *= Matrix4::from_row_slice(&count(16)?),
            "translate" => {
                let v = count(3)?;
                m *= Translation3::new(v[0], v[1], v[2]).to_homogeneous();
            }
            "rotate" => {
                let v = count(4)?;
                let axis = Vector3::new(v[0], v[1], v[2]);
                if axis.norm() > 0.0 {
                    let r =
                        Rotation3::from_axis_angle(&Unit::new_normalize(axis), v[3].to_radians());
                    m *= r.to_homogeneous();
                }
            }
            "scale" => {
                let v = count(3)?;
                m *= Matrix4::new_nonuniform_scaling(&Vector3::new(v[0], v[1], v[2]));
            }
            "lookat" | "skew" | "instance_node" => {
                return Err(malformed(format!("{what} is not supported")))
            }
            _ => {}
        }
    }
    for g in children(node, "instance_geometry") {
        let url = g.attribute("url").unwrap_or("");
        add(url.strip_prefix('#').unwrap_or(url), &m)?;
    }
    for c in children(node, "node") {
        walk(&c, &m, add)?;
    }
    Ok(())
}
