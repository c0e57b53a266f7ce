//! The range each physical quantity of an input file may take, checked when the file is read.
//!
//! The bounds are what a robotics user would call sane for a humanoid on the ground (docs/inputs.md
//! lists them); they also keep every later computation finite: with every coordinate at most
//! 10³ m, every force at most 10⁶ N and every speed at most 10 m/s, no norm, product or solver
//! scaling can overflow an `f64` (whose largest value is 1.8·10³⁰⁸; a squared 1.4·10¹⁵⁴ already
//! overflows).

use nalgebra::Vector3;

use crate::error::{finite, InvalidValue};

/// Largest Coulomb friction coefficient μ (dimensionless). Rubber on dry concrete is about 1;
/// μ = 10 is far above any real pair and leaves room for "does not slip" idealisations.
pub const MAX_FRICTION: f64 = 10.0;
/// Largest half-extent of a robot's contact patch, m (a 10 m × 10 m sole).
pub const MAX_PATCH_HALF_EXTENT_M: f64 = 5.0;
/// Largest sliding speed of a contact, m/s (a wiping hand moves at a few cm/s).
pub const MAX_SLIDING_SPEED_MPS: f64 = 10.0;
/// Largest magnitude of gravity, m/s² (Earth 9.81, Jupiter's cloud tops 24.8).
pub const MAX_GRAVITY_MPS2: f64 = 100.0;
/// Smallest magnitude of gravity, m/s²: static balance is defined against gravity.
pub const MIN_GRAVITY_MPS2: f64 = 1e-6;
/// Largest robot mass, kg (HRP-4 is 39 kg).
pub const MAX_MASS_KG: f64 = 10_000.0;
/// Largest magnitude of an angle (roll, pitch, yaw), rad: one full turn.
pub const MAX_ANGLE_RAD: f64 = std::f64::consts::TAU;
/// Largest magnitude of a world coordinate or of an environment size, m (a 2 km wide site).
pub const MAX_COORDINATE_M: f64 = 1_000.0;
/// Largest force, N: 10 t under 100 m/s².
pub const MAX_FORCE_N: f64 = MAX_MASS_KG * MAX_GRAVITY_MPS2;

/// `value` if it is finite and in `[min, max]`; otherwise the error naming `field`.
pub fn in_range(
    field: &str,
    value: f64,
    min: f64,
    max: f64,
    unit: &str,
) -> Result<f64, InvalidValue> {
    finite(field, value)?;
    if value < min || value > max {
        return Err(InvalidValue::new(
            field,
            format!(
                "must be in [{}, {}]{}, got {}",
                number(min),
                number(max),
                unit_suffix(unit),
                number(value)
            ),
        ));
    }
    Ok(value)
}

/// `value` if it is finite, `> 0` and `≤ max`; otherwise the error naming `field`.
pub fn positive_at_most(
    field: &str,
    value: f64,
    max: f64,
    unit: &str,
) -> Result<f64, InvalidValue> {
    finite(field, value)?;
    if value <= 0.0 || value > max {
        return Err(InvalidValue::new(
            field,
            format!(
                "must be in (0, {}]{}, got {}",
                number(max),
                unit_suffix(unit),
                number(value)
            ),
        ));
    }
    Ok(value)
}

/// `v` as written by a person: `0.5`, `1000`, but `1e300` rather than 301 digits.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if a != 0.0 && !(1e-4..1e7).contains(&a) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

fn unit_suffix(unit: &str) -> String {
    if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    }
}

/// Each component of `v` (`field[i]`) finite and at most `max` in magnitude.
pub fn components_at_most(
    field: &str,
    v: &[f64],
    max: f64,
    unit: &str,
) -> Result<(), InvalidValue> {
    for (i, x) in v.iter().enumerate() {
        // The field's name is only written for an error: a controller checks its stance's
        // vectors every cycle and must not allocate.
        if !(x.is_finite() && (-max..=max).contains(x)) {
            in_range(&format!("{field}[{i}]"), *x, -max, max, unit)?;
        }
    }
    Ok(())
}

/// A world position (`field[i]`), each coordinate within [`MAX_COORDINATE_M`].
pub fn position_m(field: &str, v: [f64; 3]) -> Result<[f64; 3], InvalidValue> {
    components_at_most(field, &v, MAX_COORDINATE_M, "m")?;
    Ok(v)
}

/// Roll, pitch, yaw (`field[i]`), each within [`MAX_ANGLE_RAD`].
pub fn rpy_rad(field: &str, v: [f64; 3]) -> Result<[f64; 3], InvalidValue> {
    components_at_most(field, &v, MAX_ANGLE_RAD, "rad")?;
    Ok(v)
}

/// A friction coefficient of an input file, in [0, [`MAX_FRICTION`]].
pub fn friction(field: &str, mu: f64) -> Result<f64, InvalidValue> {
    in_range(field, mu, 0.0, MAX_FRICTION, "")
}

/// A robot mass in (0, [`MAX_MASS_KG`]] kg.
pub fn mass_kg(field: &str, m: f64) -> Result<f64, InvalidValue> {
    positive_at_most(field, m, MAX_MASS_KG, "kg")
}

/// Gravity: each component within [`MAX_GRAVITY_MPS2`], the magnitude in
/// [[`MIN_GRAVITY_MPS2`], [`MAX_GRAVITY_MPS2`]] m/s².
pub fn gravity_mps2(field: &str, g: [f64; 3]) -> Result<Vector3<f64>, InvalidValue> {
    components_at_most(field, &g, MAX_GRAVITY_MPS2, "m/s²")?;
    let g = Vector3::from(g);
    let norm = norm_without_overflow(g.as_slice());
    if norm < MIN_GRAVITY_MPS2 {
        return Err(InvalidValue::new(
            field,
            "must not be zero: static balance is defined against gravity",
        ));
    }
    if norm > MAX_GRAVITY_MPS2 {
        return Err(InvalidValue::new(
            field,
            format!(
                "|g| must be at most {MAX_GRAVITY_MPS2} m/s², got {}",
                number(norm)
            ),
        ));
    }
    Ok(g)
}

/// Euclidean norm of `v` computed on `v / max|vᵢ|`, so that it neither overflows (components
/// above 1.3·10¹⁵⁴) nor underflows; finite whenever every component is.
pub fn norm_without_overflow(v: &[f64]) -> f64 {
    let scale = v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
    if scale == 0.0 || !scale.is_finite() {
        return scale;
    }
    scale * v.iter().map(|x| (x / scale).powi(2)).sum::<f64>().sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_norm_does_not_overflow_where_the_naive_one_does() {
        let big = 1.4e154;
        assert!(Vector3::<f64>::new(big, big, 0.0).norm().is_infinite());
        let n = norm_without_overflow(&[big, big, 0.0]);
        assert!(
            (n / (big * std::f64::consts::SQRT_2) - 1.0).abs() < 1e-15,
            "{n}"
        );
        assert_eq!(norm_without_overflow(&[3.0, -4.0]), 5.0);
        assert_eq!(norm_without_overflow(&[0.0, 0.0]), 0.0);
        let tiny = 1e-300;
        assert!((norm_without_overflow(&[tiny, tiny]) / (tiny * 2f64.sqrt()) - 1.0).abs() < 1e-15);
    }

    #[test]
    fn ranges_name_the_field_and_the_bounds() {
        let e = in_range("friction", 1e300, 0.0, MAX_FRICTION, "").unwrap_err();
        assert_eq!(e.field, "friction");
        assert!(
            e.problem.contains("[0, 10]") && e.problem.contains("1e300"),
            "{e}"
        );
        assert_eq!(in_range("x", 10.0, 0.0, 10.0, "").unwrap(), 10.0);
        let e = gravity_mps2("g", [0.0, 0.0, -1.55e154]).unwrap_err();
        assert_eq!(e.field, "g[2]");
        let e = gravity_mps2("g", [80.0, 0.0, -80.0]).unwrap_err();
        assert!(e.field == "g" && e.problem.contains("113.1"), "{e}");
        assert!(gravity_mps2("g", [0.0, 0.0, 0.0]).is_err());
        assert!(gravity_mps2("g", [0.0, 0.0, -9.81]).is_ok());
        let e = rpy_rad("rpy", [0.0, 1e300, 0.0]).unwrap_err();
        assert_eq!(e.field, "rpy[1]");
        assert!(mass_kg("m", 0.0).is_err() && mass_kg("m", 10_001.0).is_err());
        assert!(mass_kg("m", 39.0).is_ok());
    }
}
