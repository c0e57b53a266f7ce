//! Admittance laws (Samadi 2021, §IV, after Caron et al. 2019, its ref. \[25\]): a contact's
//! wrench error becomes a contact-surface velocity for the whole-body QP.
//!
//! Frames: the patch frame, z along the surface normal into the robot, so pressing harder is a
//! motion along −z; torques about the patch centre.

use nalgebra::Vector3;

/// Normal admittance `v_z = −K_f (f_d − f_m)`, clamped to `±max_speed_mps`: too little force
/// moves the patch into the surface (−z).
pub fn normal_velocity_mps(
    gain_mps_per_n: f64,
    desired_n: f64,
    measured_n: f64,
    max_speed_mps: f64,
) -> f64 {
    -(gain_mps_per_n * (desired_n - measured_n)).clamp(-max_speed_mps, max_speed_mps)
}

/// The admittance's reference height `h_ref` along the goal's normal, as mc_rtc's admittance
/// task integrates its reference: `h_ref ← h_ref + v_adm dt`, kept within `window_m` of the
/// measured height `h` (anti-windup), and the task velocity `v_adm + K (h_ref − h)`. The
/// reference moves until the force error is zero, so tasks competing in the whole-body QP
/// (posture, CoM) cannot leave a steady-state force error, as a pure velocity target would.
pub fn track_reference_height(
    reference_m: &mut Option<f64>,
    height_m: f64,
    admittance_velocity_mps: f64,
    dt_s: f64,
    gain_per_s: f64,
    window_m: f64,
) -> f64 {
    let h_ref = reference_m.get_or_insert(height_m);
    *h_ref =
        (*h_ref + admittance_velocity_mps * dt_s).clamp(height_m - window_m, height_m + window_m);
    admittance_velocity_mps + (*h_ref - height_m) * gain_per_s
}

/// CoP admittance `ω_{x,y} = −K_τ (τ_d − τ_m)`, clamped: `τ_x = Σ y f_z` grows with pressure at
/// +y, which a rotation with `ω_x < 0` brings (the +y edge turns into the surface); likewise
/// `τ_y = −Σ x f_z` grows with `ω_y < 0`.
pub fn cop_angular_velocity_radps(
    gain_radps_per_nm: f64,
    desired_nm: &Vector3<f64>,
    measured_nm: &Vector3<f64>,
    max_radps: f64,
) -> [f64; 2] {
    [0, 1].map(|a| {
        -(gain_radps_per_nm * (desired_nm[a] - measured_nm[a])).clamp(-max_radps, max_radps)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A rigid rectangle on a bed of springs (4 corners): the laws' signs move the measured
    /// wrench towards the desired one, integrated step by step.
    #[test]
    fn the_laws_converge_on_a_spring_bed() {
        let (hx, hy, k) = (0.1, 0.05, 1e4 / 4.0);
        let corners = [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)];
        // Patch height z (negative: pressed) and tilts (θx, θy).
        let (mut z, mut tx, mut ty) = (0.002, 0.02, -0.01);
        let wrench = |z: f64, tx: f64, ty: f64| {
            let (mut f, mut t) = (0.0, Vector3::zeros());
            for (x, y) in corners {
                // Corner height for small rotations: z + θx y − θy x.
                let depth = -(z + tx * y - ty * x);
                if depth > 0.0 {
                    let fz = k * depth;
                    f += fz;
                    t += Vector3::new(y * fz, -x * fz, 0.0);
                }
            }
            (f, t)
        };
        let desired_torque = Vector3::new(0.1, -0.2, 0.0);
        let mut reference = None;
        let dt = 0.005;
        for _ in 0..2000 {
            let (f, t) = wrench(z, tx, ty);
            let v = normal_velocity_mps(0.002, 10.0, f, 0.05);
            let vz = track_reference_height(&mut reference, z, v, dt, 10.0, 0.01);
            let w = cop_angular_velocity_radps(0.05, &desired_torque, &t, 0.3);
            z += vz * dt;
            tx += w[0] * dt;
            ty += w[1] * dt;
        }
        let (f, t) = wrench(z, tx, ty);
        assert!((f - 10.0).abs() < 1e-6, "{f}");
        assert!((t.xy() - desired_torque.xy()).norm() < 1e-4, "{t}");
    }

    #[test]
    fn the_reference_height_cannot_wind_up() {
        let mut reference = None;
        for _ in 0..1000 {
            track_reference_height(&mut reference, 0.0, -0.05, 0.005, 10.0, 0.01);
        }
        assert_eq!(reference, Some(-0.01));
    }
}
