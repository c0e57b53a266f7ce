//! The static support polygon of the soles and the CoM's margin in it (the distance from the
//! ground projection of the CoM to the nearest edge of the convex hull of the sole corners,
//! positive inside): the textbook static-stability criterion for flat ground.

use nalgebra::{Isometry3, Point3, Vector2};

/// Convex hull of 2-D points (Andrew's monotone chain, Andrew 1979), counter-clockwise, without
/// repeated or collinear points.
pub fn convex_hull_2d(mut points: Vec<Vector2<f64>>) -> Vec<Vector2<f64>> {
    points.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    points.dedup_by(|a, b| (*a - *b).norm() < 1e-12);
    if points.len() < 3 {
        return points;
    }
    let cross = |o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>| {
        (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
    };
    let half = |sequence: &mut dyn Iterator<Item = &Vector2<f64>>| {
        let mut chain: Vec<Vector2<f64>> = Vec::new();
        for p in sequence {
            while chain.len() >= 2
                && cross(&chain[chain.len() - 2], &chain[chain.len() - 1], p) <= 0.0
            {
                chain.pop();
            }
            chain.push(*p);
        }
        chain.pop();
        chain
    };
    let mut lower = half(&mut points.iter());
    lower.extend(half(&mut points.iter().rev()));
    lower
}

/// World corners of a rectangle of half-extents `hx`, `hy` in the plane of `pose` (its x–y plane).
pub fn rectangle_corners(pose: &Isometry3<f64>, hx: f64, hy: f64) -> Vec<Point3<f64>> {
    [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)]
        .iter()
        .map(|(sx, sy)| pose * Point3::new(sx * hx, sy * hy, 0.0))
        .collect()
}

/// Signed distance from `point` to the boundary of the counter-clockwise convex polygon
/// `polygon` (positive inside); `None` for fewer than 3 vertices.
pub fn margin_in_polygon(point: &Vector2<f64>, polygon: &[Vector2<f64>]) -> Option<f64> {
    if polygon.len() < 3 {
        return None;
    }
    let mut margin = f64::INFINITY;
    for k in 0..polygon.len() {
        let (a, b) = (polygon[k], polygon[(k + 1) % polygon.len()]);
        let edge = b - a;
        // Left of a counter-clockwise edge is inside.
        let inside = (edge.x * (point.y - a.y) - edge.y * (point.x - a.x)) / edge.norm();
        margin = margin.min(inside);
    }
    Some(margin)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let h = convex_hull_2d(vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(1.0, 0.0),
            Vector2::new(0.5, 0.5),
            Vector2::new(1.0, 1.0),
            Vector2::new(0.0, 1.0),
        ]);
        assert_eq!(h.len(), 4);
    }

    #[test]
    fn margin_is_the_distance_to_the_nearest_edge_signed() {
        let square = convex_hull_2d(vec![
            Vector2::new(0.0, 0.0),
            Vector2::new(2.0, 0.0),
            Vector2::new(2.0, 1.0),
            Vector2::new(0.0, 1.0),
        ]);
        let m = margin_in_polygon(&Vector2::new(0.5, 0.3), &square).expect("polygon");
        assert!((m - 0.3).abs() < 1e-12, "{m}");
        let m = margin_in_polygon(&Vector2::new(3.0, 0.5), &square).expect("polygon");
        assert!((m + 1.0).abs() < 1e-12, "{m}");
    }
}
