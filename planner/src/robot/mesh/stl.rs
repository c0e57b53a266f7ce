//! STL reader (vertices only), binary and ASCII (3D Systems, "StereoLithography Interface
//! Specification", 1989).
//!
//! Binary layout (little-endian): an 80-byte header, `u32` triangle count `n`, then `n` records of
//! 50 bytes: normal (3 `f32`), three vertices (3 × 3 `f32`), a `u16` attribute count.
//! ASCII: `solid NAME`, facets of `facet normal … / outer loop / vertex x y z` ×3 `/ endloop /
//! endfacet`, `endsolid`; only the `vertex` lines matter here.

use nalgebra::Point3;

use super::{parse_vertex_lines, MeshError};

const HEADER_BYTES: usize = 80;
const RECORD_BYTES: usize = 50;

/// Vertices of an STL file (binary or ASCII, detected as in the module doc of `mesh`).
pub(super) fn parse_stl(bytes: &[u8]) -> Result<Vec<Point3<f64>>, MeshError> {
    if let Some(count) = binary_triangle_count(bytes) {
        let expected = HEADER_BYTES + 4 + RECORD_BYTES * count as usize;
        if bytes.len() == expected {
            return Ok(parse_binary(bytes, count as usize));
        }
    }
    let starts_solid = {
        let text = &bytes[..bytes.len().min(512)];
        let skip = text.iter().take_while(|b| b.is_ascii_whitespace()).count();
        text[skip..].starts_with(b"solid")
    };
    if starts_solid && std::str::from_utf8(bytes).is_ok() {
        return parse_ascii(bytes);
    }
    match binary_triangle_count(bytes) {
        Some(count) => Err(MeshError::Malformed {
            format: "binary STL",
            location: format!("byte {}", bytes.len()),
            problem: format!(
                "the header announces {count} triangles ({} bytes) but the file has {} bytes (truncated?)",
                HEADER_BYTES as u64 + 4 + RECORD_BYTES as u64 * count as u64,
                bytes.len()
            ),
        }),
        None => Err(MeshError::Malformed {
            format: "STL",
            location: "byte 0".into(),
            problem: format!(
                "{} bytes: neither a binary STL (at least 84 bytes) nor an ASCII one (`solid`)",
                bytes.len()
            ),
        }),
    }
}

fn binary_triangle_count(bytes: &[u8]) -> Option<u32> {
    let raw = bytes.get(HEADER_BYTES..HEADER_BYTES + 4)?;
    Some(u32::from_le_bytes([raw[0], raw[1], raw[2], raw[3]]))
}

/// Binary records; the caller has checked that `bytes` holds exactly `count` of them.
fn parse_binary(bytes: &[u8], count: usize) -> Vec<Point3<f64>> {
    let f = |at: usize| {
        f32::from_le_bytes([bytes[at], bytes[at + 1], bytes[at + 2], bytes[at + 3]]) as f64
    };
    let mut points = Vec::with_capacity(3 * count);
    for t in 0..count {
        let record = HEADER_BYTES + 4 + RECORD_BYTES * t;
        for v in 0..3 {
            let at = record + 12 + 12 * v;
            points.push(Point3::new(f(at), f(at + 4), f(at + 8)));
        }
    }
    points
}

fn parse_ascii(bytes: &[u8]) -> Result<Vec<Point3<f64>>, MeshError> {
    parse_vertex_lines(bytes, "vertex", "ASCII STL")
}

#[cfg(test)]
mod tests {
    use super::*;

    fn binary(triangles: &[[[f32; 3]; 3]]) -> Vec<u8> {
        let mut out = vec![b' '; HEADER_BYTES];
        // A header starting with "solid" must not fool the reader.
        out[..5].copy_from_slice(b"solid");
        out.extend((triangles.len() as u32).to_le_bytes());
        for t in triangles {
            out.extend([0u8; 12]);
            for v in t {
                for c in v {
                    out.extend(c.to_le_bytes());
                }
            }
            out.extend([0u8; 2]);
        }
        out
    }

    #[test]
    fn binary_with_a_solid_header_is_read_as_binary() {
        let bytes = binary(&[[[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.5]]]);
        let points = parse_stl(&bytes).expect("valid");
        assert_eq!(points.len(), 3);
        assert_eq!(points[2], Point3::new(0.0, 2.0, 0.5));
    }

    #[test]
    fn truncated_and_garbage_files_are_errors() {
        let bytes = binary(&[[[0.0; 3]; 3], [[1.0; 3]; 3]]);
        for cut in [0, 10, 83, 84, 100, bytes.len() - 1] {
            assert!(parse_stl(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        let e =
            parse_stl(b"solid x\n facet normal 0 0 1\n outer loop\n vertex 0 0 nan\n").unwrap_err();
        assert!(e.to_string().contains("line 4"), "{e}");
        let e = parse_stl(b"solid x\n vertex 1 2\n").unwrap_err();
        assert!(e.to_string().contains("three coordinates"), "{e}");
        assert!(parse_stl(b"solid empty\nendsolid empty\n").is_err());
    }
}
