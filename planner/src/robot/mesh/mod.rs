//! Collision meshes named by a URDF: file resolution, and their vertices.
//!
//! Only what a convex hull needs is read: the vertex positions. Formats (by file extension,
//! case-insensitive):
//! - `.stl`, binary or ASCII, and `.obj`, Wavefront (the vertices its faces use): read by the
//!   `mesh-loader` crate;
//! - `.dae`, COLLADA: every geometry the scene instances, moved by its node chain and scaled by
//!   the document's `<unit>` ([`collada`], our reader: see there why not `mesh-loader`'s).
//!
//! Anything else (`.ply`, ...) is [`MeshError::UnsupportedFormat`]. No reader panics on a
//! malformed file: every problem is a [`MeshError`], which the loader turns into a warning.

mod collada;
mod resolve;

pub use resolve::{resolve_mesh_path, PACKAGE_PATH_ENV};

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};

/// The mesh formats read, by lower-case file extension, with the name errors use.
const FORMATS: [(&str, &str); 3] = [("stl", "STL"), ("obj", "OBJ"), ("dae", "COLLADA")];

/// Why a collision mesh could not be read.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum MeshError {
    /// `package://NAME/...` where no folder `NAME` was found.
    #[error("package `{package}` not found (searched the parent folders of the URDF and ${env})", env = PACKAGE_PATH_ENV)]
    PackageNotFound { package: String },
    /// A URL scheme other than `file://` and `package://`.
    #[error(
        "unsupported URL scheme in `{filename}` (only plain paths, file:// and package:// are)"
    )]
    UnsupportedScheme { filename: String },
    /// The resolved file does not exist.
    #[error("file not found: {}", path.display())]
    NotFound { path: PathBuf },
    /// The file exists but could not be read.
    #[error("cannot read {}: {message}", path.display())]
    Io { path: PathBuf, message: String },
    /// A format we do not read (only STL, OBJ and COLLADA).
    #[error("unsupported mesh format `{extension}` (only .stl, .obj and .dae are read)")]
    UnsupportedFormat { extension: String },
    /// The file does not follow its format, as the reader reported it.
    #[error("malformed {format}: {problem}")]
    Malformed {
        format: &'static str,
        problem: String,
    },
    /// The vertices span no volume (fewer than 4, all on a plane, or a zero scale).
    #[error("the {count} vertices span no volume: no convex hull")]
    Degenerate { count: usize },
}

/// Vertices of the mesh file at `path` (in metres, for COLLADA after its node transforms and
/// unit), multiplied by `scale` (the URDF `scale` attribute, per axis).
pub fn read_mesh_vertices(
    path: &Path,
    scale: &Vector3<f64>,
) -> Result<Vec<Point3<f64>>, MeshError> {
    let extension = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let Some(&(_, format)) = FORMATS.iter().find(|(ext, _)| *ext == extension) else {
        return Err(MeshError::UnsupportedFormat { extension });
    };
    let bytes = std::fs::read(path).map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            MeshError::NotFound {
                path: path.to_path_buf(),
            }
        } else {
            MeshError::Io {
                path: path.to_path_buf(),
                message: e.to_string(),
            }
        }
    })?;
    let malformed = |problem: String| MeshError::Malformed { format, problem };
    let read = if extension == "dae" {
        collada::parse_collada(&bytes)?
    } else {
        let loader = mesh_loader::Loader::default();
        let scene = if extension == "stl" {
            loader.load_stl_from_slice(&bytes, path)
        } else {
            loader.load_obj_from_slice(&bytes, path)
        }
        .map_err(|e| malformed(e.to_string()))?;
        scene
            .meshes
            .iter()
            .flat_map(|m| &m.vertices)
            .map(|v| Point3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
            .collect()
    };
    let mut points = Vec::with_capacity(read.len());
    for p in read {
        if !p.coords.iter().all(|c| c.is_finite()) {
            return Err(malformed(format!("a vertex is not finite ({p})")));
        }
        points.push(Point3::from(p.coords.component_mul(scale)));
    }
    if points.is_empty() {
        return Err(malformed("no vertex in the file".into()));
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::collision::{separation, CollisionGeometry, RobotCollision, ShapeKind};
    use crate::robot::loader::{load_urdf_file, LoadOptions, LoadedModel};
    use crate::robot::model::Geometry;
    use nalgebra::{Isometry3, Vector3};

    /// A fresh folder under the system's temp dir, removed when dropped.
    struct TempDir(PathBuf);

    impl TempDir {
        fn new(name: &str) -> Self {
            let dir = std::env::temp_dir().join(format!("planner_{name}_{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).expect("temp dir");
            Self(dir)
        }
    }

    impl Drop for TempDir {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// The 12 triangles of the unit cube [-0.5, 0.5]³ (two per face).
    fn cube_triangles() -> Vec<[[f32; 3]; 3]> {
        let mut out = Vec::new();
        for axis in 0..3 {
            for side in [-0.5f32, 0.5] {
                let corner = |a: f32, b: f32| {
                    let mut p = [0.0f32; 3];
                    p[axis] = side;
                    p[(axis + 1) % 3] = a;
                    p[(axis + 2) % 3] = b;
                    p
                };
                out.push([corner(-0.5, -0.5), corner(0.5, -0.5), corner(0.5, 0.5)]);
                out.push([corner(-0.5, -0.5), corner(0.5, 0.5), corner(-0.5, 0.5)]);
            }
        }
        out
    }

    fn binary_stl(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut out = b"binary unit cube".to_vec();
        out.resize(80, 0);
        out.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            out.extend([0u8; 12]);
            for c in t.iter().flatten() {
                out.extend(c.to_le_bytes());
            }
            out.extend([0u8; 2]);
        }
        out
    }

    fn ascii_stl(triangles: &[[[f32; 3]; 3]]) -> String {
        let mut out = String::from("solid cube\n");
        for t in triangles {
            out.push_str("  facet normal 0 0 0\n    outer loop\n");
            for v in t {
                out.push_str(&format!("      vertex {} {} {}\n", v[0], v[1], v[2]));
            }
            out.push_str("    endloop\n  endfacet\n");
        }
        out.push_str("endsolid cube\n");
        out
    }

    const TETRAHEDRON_OBJ: &str = "# unit tetrahedron\nv 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n";

    const INERTIAL: &str = r#"<inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>"#;

    /// A URDF with one fixed-base link per `(name, inner xml)`, all hanging from `base`.
    fn urdf(links: &[(&str, String)]) -> String {
        let mut xml = format!(r#"<robot name="meshes"><link name="base">{INERTIAL}</link>"#);
        for (name, inner) in links {
            xml.push_str(&format!(
                r#"<link name="{name}">{INERTIAL}{inner}</link>
                <joint name="{name}_joint" type="fixed"><parent link="base"/><child link="{name}"/></joint>"#
            ));
        }
        xml.push_str("</robot>");
        xml
    }

    fn collision(filename: &str, scale: Option<&str>) -> String {
        let scale = scale
            .map(|s| format!(r#" scale="{s}""#))
            .unwrap_or_default();
        format!(
            r#"<collision><geometry><mesh filename="{filename}"{scale}/></geometry></collision>"#
        )
    }

    fn load(dir: &Path, xml: &str) -> LoadedModel {
        let file = dir.join("robot.urdf");
        std::fs::write(&file, xml).expect("write URDF");
        load_urdf_file(&file, &LoadOptions::default()).expect("valid URDF")
    }

    /// The collision shape declared in URDF link `link` and its parry geometry.
    fn shape_of(loaded: &LoadedModel, link: &str) -> (Geometry, CollisionGeometry) {
        let (collision, _) = RobotCollision::new(&loaded.model, &[]);
        let shape = collision
            .shapes()
            .iter()
            .find(|s| s.link == link)
            .unwrap_or_else(|| panic!("no shape for {link}"));
        let declared = loaded.model.bodies()[shape.body]
            .collisions
            .iter()
            .find(|c| c.link == link)
            .map(|c| c.geometry.clone())
            .expect("declared");
        (declared, shape.geometry.clone())
    }

    /// Distance from the shape at the identity to a 1 mm ball at `point`, plus the 1 mm.
    fn distance_to_point(shape: &CollisionGeometry, point: Vector3<f64>) -> f64 {
        let ball = CollisionGeometry::new(ShapeKind::Sphere { radius_m: 1e-3 }).expect("ball");
        let at = Isometry3::translation(point.x, point.y, point.z);
        separation(shape, &Isometry3::identity(), &ball, &at, 10.0)
            .expect("within range")
            .distance_m
            + 1e-3
    }

    /// A tetrahedron in millimetres (`<unit meter="0.001">`), its geometry instanced by a child
    /// node translated 100 mm along x, inside a parent node rotated 90° about z.
    const TETRAHEDRON_DAE: &str = r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="millimeter" meter="0.001"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="tet" name="tet"><mesh>
      <source id="tet-pos">
        <float_array id="tet-pos-array" count="12">10 0 0  0 20 0  0 0 30  0 0 0</float_array>
        <technique_common><accessor source="#tet-pos-array" count="4" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="tet-vtx"><input semantic="POSITION" source="#tet-pos"/></vertices>
      <triangles count="4"><input semantic="VERTEX" source="#tet-vtx" offset="0"/>
        <p>0 1 2 0 1 3 0 2 3 1 2 3</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="parent" name="parent"><rotate>0 0 1 90</rotate>
        <node id="child" name="child"><translate>100 0 0</translate>
          <instance_geometry url="#tet"/>
        </node>
      </node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
"##;

    #[test]
    fn collada_vertices_get_their_node_transforms_and_unit() {
        let tmp = TempDir::new("mesh_collada");
        let file = tmp.0.join("tet.DAE");
        std::fs::write(&file, TETRAHEDRON_DAE).expect("write");
        let points = read_mesh_vertices(&file, &Vector3::new(1.0, 1.0, 2.0)).expect("reads");
        // By hand: p_world = unit · R_z(90°) · (p + (100, 0, 0)), R_z(90°)(x, y, z) = (−y, x, z),
        // then the URDF scale (1, 1, 2).
        let by_hand = |p: [f64; 3]| {
            let moved = [p[0] + 100.0, p[1], p[2]];
            let turned = [-moved[1], moved[0], moved[2]];
            Point3::new(turned[0] * 1e-3, turned[1] * 1e-3, turned[2] * 1e-3 * 2.0)
        };
        let expected: Vec<_> = [
            [10.0, 0.0, 0.0],
            [0.0, 20.0, 0.0],
            [0.0, 0.0, 30.0],
            [0.0; 3],
        ]
        .map(by_hand)
        .to_vec();
        for e in &expected {
            assert!(
                points.iter().any(|p| (p - e).norm() < 1e-9),
                "{e} not in {points:?}"
            );
        }
        for p in &points {
            assert!(
                expected.iter().any(|e| (p - e).norm() < 1e-9),
                "{p} unexpected"
            );
        }
        // Through the URDF loader, the link gets the hull of those four vertices (parry computes
        // hulls in f32: equal within 1e-6 m).
        let xml = urdf(&[("collada", collision("tet.DAE", Some("1 1 2")))]);
        let loaded = load(&tmp.0, &xml);
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        let (declared, _) = shape_of(&loaded, "collada");
        match declared {
            Geometry::ConvexHull { vertices_m, .. } => {
                assert_eq!(vertices_m.len(), 4);
                for v in &vertices_m {
                    assert!(expected.iter().any(|e| (v - e).norm() < 1e-6), "{v}");
                }
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn stl_and_obj_meshes_become_convex_hulls_with_their_scale() {
        let tmp = TempDir::new("mesh_hulls");
        // pkg/urdf/robot.urdf, meshes in pkg/meshes: reached as a relative path, a file:// URL and
        // a package:// URL.
        let meshes = tmp.0.join("pkg").join("meshes");
        let urdf_dir = tmp.0.join("pkg").join("urdf");
        std::fs::create_dir_all(&meshes).expect("dir");
        std::fs::create_dir_all(&urdf_dir).expect("dir");
        std::fs::write(meshes.join("cube.stl"), binary_stl(&cube_triangles())).expect("write");
        std::fs::write(meshes.join("cube_ascii.STL"), ascii_stl(&cube_triangles())).expect("write");
        std::fs::write(meshes.join("tet.obj"), TETRAHEDRON_OBJ).expect("write");
        let file_url = format!("file://{}", meshes.join("cube.stl").display());
        let xml = urdf(&[
            ("binary", collision(&file_url, Some("2 1 1"))),
            ("ascii", collision("../meshes/cube_ascii.STL", None)),
            (
                "obj",
                collision("package://pkg/meshes/tet.obj", Some("0.5 0.5 0.5")),
            ),
        ]);
        let loaded = load(&urdf_dir, &xml);
        assert!(loaded.warnings.is_empty(), "{:?}", loaded.warnings);
        assert!(!loaded.model.has_mesh_collisions());

        // Binary cube scaled 2 × 1 × 1: [-1, 1] × [-0.5, 0.5]²; a box 0.5 m wide centred at x = 3
        // is 1.5 m away.
        let (declared, hull) = shape_of(&loaded, "binary");
        match &declared {
            Geometry::ConvexHull { mesh, vertices_m } => {
                assert_eq!(mesh, &file_url);
                assert_eq!(vertices_m.len(), 8);
            }
            other => panic!("{other:?}"),
        }
        let obstacle = CollisionGeometry::new(ShapeKind::Box {
            half_extents_m: Vector3::new(0.5, 0.5, 0.5),
        })
        .expect("box");
        let d = separation(
            &hull,
            &Isometry3::identity(),
            &obstacle,
            &Isometry3::translation(3.0, 0.2, 0.0),
            10.0,
        )
        .expect("in range")
        .distance_m;
        assert!((d - 1.5).abs() < 1e-5, "{d}");
        assert!((distance_to_point(&hull, Vector3::new(0.0, 0.0, 2.0)) - 1.5).abs() < 1e-5);

        // ASCII cube, unscaled: the corner (1, 1, 1) is √3/2 from (0.5, 0.5, 0.5).
        let (_, hull) = shape_of(&loaded, "ascii");
        let d = distance_to_point(&hull, Vector3::new(1.0, 1.0, 1.0));
        assert!((d - 0.75f64.sqrt()).abs() < 1e-5, "{d}");

        // Tetrahedron scaled 0.5: the face x + y + z = 0.5 is (3 − 0.5)/√3 from (1, 1, 1).
        let (declared, hull) = shape_of(&loaded, "obj");
        assert!(
            matches!(&declared, Geometry::ConvexHull { vertices_m, .. } if vertices_m.len() == 4)
        );
        let d = distance_to_point(&hull, Vector3::new(1.0, 1.0, 1.0));
        assert!((d - 2.5 / 3f64.sqrt()).abs() < 1e-5, "{d}");
    }

    #[test]
    fn a_truncated_binary_stl_warns_and_falls_back_to_the_visual() {
        let tmp = TempDir::new("mesh_truncated");
        let bytes = binary_stl(&cube_triangles());
        std::fs::write(tmp.0.join("cut.stl"), &bytes[..bytes.len() - 7]).expect("write");
        let visual = r#"<visual><origin xyz="0 0 0.1"/><geometry><box size="0.2 0.2 0.2"/></geometry></visual>"#;
        let xml = urdf(&[
            (
                "with_visual",
                format!("{visual}{}", collision("cut.stl", None)),
            ),
            ("bare", collision("cut.stl", None)),
        ]);
        let loaded = load(&tmp.0, &xml);
        assert_eq!(loaded.warnings.len(), 2, "{:?}", loaded.warnings);
        for w in &loaded.warnings {
            assert!(
                matches!(
                    w.mesh_error,
                    Some(MeshError::Malformed { format: "STL", .. })
                ),
                "{w}"
            );
            assert!(
                w.to_string().contains("cut.stl")
                    && w.to_string().contains("invalid as binary STL"),
                "{w}"
            );
        }
        let text = loaded.warnings[0].to_string();
        assert!(
            text.contains("link `with_visual`") && text.contains("visual 0 (box)"),
            "{text}"
        );
        let (declared, _) = shape_of(&loaded, "with_visual");
        assert!(matches!(declared, Geometry::Box { .. }), "{declared:?}");
        let body = &loaded.model.bodies()[0];
        let fallback = body
            .collisions
            .iter()
            .find(|c| c.link == "with_visual")
            .expect("shape");
        assert!((fallback.pose_body_shape.translation.z - 0.1).abs() < 1e-12);
        // Without a visual, the mesh is kept unconverted and gives no shape.
        let text = loaded.warnings[1].to_string();
        assert!(
            text.contains("link `bare`") && text.contains("no collision shape"),
            "{text}"
        );
        assert!(loaded.model.has_mesh_collisions());
        let (collision, warnings) = RobotCollision::new(&loaded.model, &[]);
        assert_eq!(collision.shapes().len(), 1);
        assert_eq!(warnings.len(), 1);
    }

    #[test]
    fn missing_unsupported_and_garbage_files_warn_naming_file_and_link() {
        let tmp = TempDir::new("mesh_missing");
        std::fs::write(tmp.0.join("arm.dae"), "<COLLADA/>").expect("write");
        std::fs::write(tmp.0.join("arm.ply"), "ply\n").expect("write");
        std::fs::write(tmp.0.join("noise.stl"), [7u8; 20]).expect("write");
        std::fs::write(
            tmp.0.join("flat.obj"),
            "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
        )
        .expect("write");
        let xml = urdf(&[
            ("missing", collision("meshes/ghost.stl", None)),
            ("collada", collision("arm.dae", None)),
            ("ply", collision("arm.ply", None)),
            ("noise", collision("noise.stl", None)),
            ("flat", collision("flat.obj", None)),
            (
                "nopkg",
                collision("package://no_such_package_here/a.stl", None),
            ),
        ]);
        let loaded = load(&tmp.0, &xml);
        let by_link = |link: &str| {
            loaded
                .warnings
                .iter()
                .find(|w| w.element.contains(&format!("`{link}`")))
                .unwrap_or_else(|| panic!("no warning for {link}: {:?}", loaded.warnings))
        };
        let w = by_link("missing");
        assert!(
            matches!(w.mesh_error, Some(MeshError::NotFound { .. })),
            "{w}"
        );
        assert!(
            w.to_string().contains("meshes/ghost.stl") && w.to_string().contains("not found"),
            "{w}"
        );
        let w = by_link("collada");
        assert!(
            matches!(
                &w.mesh_error,
                Some(MeshError::Malformed {
                    format: "COLLADA",
                    ..
                })
            ),
            "{w}"
        );
        let w = by_link("ply");
        assert!(
            matches!(&w.mesh_error, Some(MeshError::UnsupportedFormat { extension }) if extension == "ply"),
            "{w}"
        );
        let w = by_link("noise");
        assert!(
            matches!(w.mesh_error, Some(MeshError::Malformed { .. })),
            "{w}"
        );
        let w = by_link("flat");
        assert!(
            matches!(w.mesh_error, Some(MeshError::Degenerate { count: 6 })),
            "{w}"
        );
        let w = by_link("nopkg");
        assert!(
            matches!(w.mesh_error, Some(MeshError::PackageNotFound { .. })),
            "{w}"
        );
        assert_eq!(loaded.warnings.len(), 6);
        let (collision, _) = RobotCollision::new(&loaded.model, &[]);
        assert!(collision.shapes().is_empty());
    }
}
