//! Wavefront OBJ reader, vertices only: the `v x y z [w]` lines (Wavefront Technologies, "Object
//! Files (.obj)", Advanced Visualizer manual, appendix B1). Every other statement is ignored.

use nalgebra::Point3;

use super::{parse_vertex_lines, MeshError};

pub(super) fn parse_obj(bytes: &[u8]) -> Result<Vec<Point3<f64>>, MeshError> {
    parse_vertex_lines(bytes, "v", "OBJ")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_vertices_and_ignores_the_rest() {
        let text = b"# cube\nmtllib a.mtl\nv 0 0 0\nvt 0.5 0.5\nvn 0 0 1\nv 1 0 0 1.0\n  v 0 1 0\nf 1 2 3\n";
        let points = parse_obj(text).expect("valid");
        assert_eq!(points.len(), 3);
        assert_eq!(points[1], Point3::new(1.0, 0.0, 0.0));
    }

    #[test]
    fn bad_lines_are_named() {
        let e = parse_obj(b"v 0 0 0\nv 1 x 0\n").unwrap_err();
        assert!(
            e.to_string().contains("line 2") && e.to_string().contains("`x`"),
            "{e}"
        );
        assert!(parse_obj(b"f 1 2 3\n").is_err());
        assert!(parse_obj(&[0xff, 0xfe, 0x00]).is_err());
    }
}
