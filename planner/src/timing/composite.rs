//! A path made of pieces joined end to end, evaluated by the arc length of the whole.

use nalgebra::UnitQuaternion;

use super::circle::CirclePath;
use super::error::TimingError;
use super::line::LinePath;
use super::path::{ArcLengthPath, CurvatureBounds, PathPoint};
use super::transfer::TransferCurve;

/// One piece of a [`CompositePath`].
#[derive(Clone, Debug, PartialEq)]
pub enum PathSegment {
    Line(LinePath),
    Circle(CirclePath),
    Transfer(TransferCurve),
}

impl PathSegment {
    fn path(&self) -> &dyn ArcLengthPath {
        match self {
            PathSegment::Line(p) => p,
            PathSegment::Circle(p) => p,
            PathSegment::Transfer(p) => p,
        }
    }
}

impl ArcLengthPath for PathSegment {
    fn length_m(&self) -> f64 {
        self.path().length_m()
    }
    fn point_at(&self, s_m: f64) -> PathPoint {
        self.path().point_at(s_m)
    }
    fn orientation_at(&self, s_m: f64) -> UnitQuaternion<f64> {
        self.path().orientation_at(s_m)
    }
    fn curvature_bounds(&self, from_m: f64, to_m: f64) -> CurvatureBounds {
        self.path().curvature_bounds(from_m, to_m)
    }
}

/// Pieces travelled one after the other. The caller joins them (each piece starts where the
/// previous one ends: checked to 1 µm); the last piece may be marked as the final approach
/// ([`ArcLengthPath::approach_length_m`]). Where the tangent turns between two pieces (a
/// corner) the motion comes to rest ([`ArcLengthPath::rest_points_m`]).
#[derive(Clone, Debug, PartialEq)]
pub struct CompositePath {
    segments: Vec<PathSegment>,
    /// Arc length at the start of each segment, plus the total at the end (m).
    starts_m: Vec<f64>,
    final_approach: bool,
}

/// Consecutive pieces must meet within this distance (m).
pub const JOINT_TOLERANCE_M: f64 = 1e-6;

/// Consecutive pieces whose tangents differ by more than this (‖t₁ − t₀‖) meet at a corner.
const CORNER_TOLERANCE: f64 = 1e-9;

impl CompositePath {
    pub fn new(segments: Vec<PathSegment>) -> Result<Self, TimingError> {
        if segments.is_empty() {
            return Err(TimingError::ZeroLengthPath { length_m: 0.0 });
        }
        for (k, pair) in segments.windows(2).enumerate() {
            let end = pair[0].point_at(pair[0].length_m()).position_world_m;
            let start = pair[1].point_at(0.0).position_world_m;
            let gap = (end - start).norm();
            if gap > JOINT_TOLERANCE_M {
                return Err(TimingError::Degenerate {
                    what: "composite path",
                    problem: format!(
                        "segment {} starts {gap:.3e} m away from the end of segment {k}",
                        k + 1
                    ),
                });
            }
        }
        let mut starts_m = Vec::with_capacity(segments.len() + 1);
        let mut s = 0.0;
        for seg in &segments {
            starts_m.push(s);
            s += seg.length_m();
        }
        starts_m.push(s);
        Ok(Self {
            segments,
            starts_m,
            final_approach: false,
        })
    }

    /// Marks the last segment as the final approach, timed on its own.
    pub fn with_final_approach(mut self) -> Self {
        self.final_approach = true;
        self
    }

    pub fn segments(&self) -> &[PathSegment] {
        &self.segments
    }

    /// The segment holding `s_m` and the arc length within it.
    fn locate(&self, s_m: f64) -> (&PathSegment, f64) {
        let s = s_m.clamp(0.0, self.length_m());
        let k = self
            .starts_m
            .partition_point(|&start| start <= s)
            .saturating_sub(1)
            .min(self.segments.len() - 1);
        (&self.segments[k], s - self.starts_m[k])
    }
}

impl ArcLengthPath for CompositePath {
    fn length_m(&self) -> f64 {
        self.starts_m[self.segments.len()]
    }

    fn point_at(&self, s_m: f64) -> PathPoint {
        let (seg, s) = self.locate(s_m);
        seg.point_at(s)
    }

    fn orientation_at(&self, s_m: f64) -> UnitQuaternion<f64> {
        let (seg, s) = self.locate(s_m);
        seg.orientation_at(s)
    }

    fn curvature_bounds(&self, from_m: f64, to_m: f64) -> CurvatureBounds {
        self.segments
            .iter()
            .zip(self.starts_m.windows(2))
            .filter(|(_, se)| se[1] > from_m && se[0] < to_m)
            .fold(CurvatureBounds::STRAIGHT, |b, (seg, se)| {
                b.max(seg.curvature_bounds(from_m - se[0], to_m - se[0]))
            })
    }

    fn approach_length_m(&self) -> f64 {
        match (self.final_approach, self.segments.last()) {
            (true, Some(last)) => last.length_m(),
            _ => 0.0,
        }
    }

    fn rest_points_m(&self) -> Vec<f64> {
        self.segments
            .windows(2)
            .zip(&self.starts_m[1..])
            .filter(|(pair, _)| {
                let end = pair[0].point_at(pair[0].length_m()).tangent_world;
                let start = pair[1].point_at(0.0).tangent_world;
                (end - start).norm() > CORNER_TOLERANCE
            })
            .map(|(_, &s)| s)
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, Vector3};

    fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
        Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
    }

    #[test]
    fn pieces_are_travelled_in_order() {
        let a = LinePath::new(&at(0.0, 0.0, 0.0), &at(0.1, 0.0, 0.0)).unwrap();
        let b = LinePath::new(&at(0.1, 0.0, 0.0), &at(0.1, 0.2, 0.0)).unwrap();
        let path = CompositePath::new(vec![PathSegment::Line(a), PathSegment::Line(b)])
            .unwrap()
            .with_final_approach();
        assert!((path.length_m() - 0.3).abs() < 1e-15);
        assert!((path.approach_length_m() - 0.2).abs() < 1e-15);
        assert!(
            (path.point_at(0.05).position_world_m - Vector3::new(0.05, 0.0, 0.0)).norm() < 1e-15
        );
        assert!((path.point_at(0.2).position_world_m - Vector3::new(0.1, 0.1, 0.0)).norm() < 1e-15);
        assert_eq!(path.point_at(0.2).tangent_world, Vector3::y());
    }

    #[test]
    fn disjoint_pieces_are_an_error() {
        let a = LinePath::new(&at(0.0, 0.0, 0.0), &at(0.1, 0.0, 0.0)).unwrap();
        let b = LinePath::new(&at(0.2, 0.0, 0.0), &at(0.3, 0.0, 0.0)).unwrap();
        let e = CompositePath::new(vec![PathSegment::Line(a), PathSegment::Line(b)]).unwrap_err();
        assert!(e.to_string().contains("segment 1 starts"), "{e}");
    }
}
