//! Half-space rows of the contact wrench cone of a rectangular patch (Caron, Pham, Nakamura,
//! "Stability of surface contacts for humanoid robots", ICRA 2015, doi:10.1109/ICRA.2015.7139910;
//! Samadi 2021, eq. 15–17).
//!
//! A row `a · w ≤ b` acts on the local wrench `w = [f_x, f_y, f_z, τ_x, τ_y, τ_z]` (N, N·m) in
//! the surface frame, about the patch centre, with `τ = Σ p × f` over the patch.

use super::properties::{FrictionCoefficient, NormalForceBounds, RectangleHalfExtents};

/// What a constraint row stands for, to tell a user which physics blocks a stance.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum ConstraintFamily {
    /// `|f_x| ≤ μ f_z`, `|f_y| ≤ μ f_z`: the contact would slip.
    Friction,
    /// `|τ_x| ≤ Y f_z`, `|τ_y| ≤ X f_z`: the centre of pressure would leave the patch (tilting).
    CenterOfPressure,
    /// `τ_min ≤ τ_z ≤ τ_max`: the patch would spin about its normal.
    YawTorque,
    /// `f_z ≥ f_min`: the contact would unload or pull.
    NormalForceMin,
    /// `f_z ≤ f_max`.
    NormalForceMax,
}

impl ConstraintFamily {
    pub fn describe(self) -> &'static str {
        match self {
            ConstraintFamily::Friction => "friction (would slip)",
            ConstraintFamily::CenterOfPressure => "centre of pressure (would tilt)",
            ConstraintFamily::YawTorque => "yaw torque (would spin)",
            ConstraintFamily::NormalForceMin => "minimum normal force (would lift off)",
            ConstraintFamily::NormalForceMax => "maximum normal force",
        }
    }
}

/// One half-space `coeffs · w ≤ rhs` on a local contact wrench.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConeRow {
    pub coeffs: [f64; 6],
    pub rhs: f64,
    pub family: ConstraintFamily,
}

const fn row(coeffs: [f64; 6], family: ConstraintFamily) -> ConeRow {
    ConeRow {
        coeffs,
        rhs: 0.0,
        family,
    }
}

/// The 16 rows of the linearised wrench cone of a sticking rectangular contact:
/// 4 friction-pyramid rows, 4 centre-of-pressure rows and 8 yaw-torque rows (Caron 2015, eq. 13
/// with the τ_z bounds of its Proposition 3; Samadi 2021, eq. 15–17):
///
/// `τ_z ≥ −μ(X+Y) f_z + |Y f_x − μ τ_x| + |X f_y − μ τ_y|`,
/// `τ_z ≤  μ(X+Y) f_z − |Y f_x + μ τ_x| − |X f_y + μ τ_y|`,
///
/// each absolute value unfolded into its two signs. The normal-force bounds come from
/// [`normal_force_rows`].
pub fn fixed_contact_rows(mu: FrictionCoefficient, half: RectangleHalfExtents) -> [ConeRow; 16] {
    use ConstraintFamily::*;
    let mu = mu.get();
    let (x, y) = (half.x_m(), half.y_m());
    let mut rows = [row([0.0; 6], Friction); 16];
    rows[0] = row([1.0, 0.0, -mu, 0.0, 0.0, 0.0], Friction);
    rows[1] = row([-1.0, 0.0, -mu, 0.0, 0.0, 0.0], Friction);
    rows[2] = row([0.0, 1.0, -mu, 0.0, 0.0, 0.0], Friction);
    rows[3] = row([0.0, -1.0, -mu, 0.0, 0.0, 0.0], Friction);
    rows[4..8].copy_from_slice(&center_of_pressure_rows(half));
    rows[8..16].copy_from_slice(&yaw_torque_rows(mu, x, y));
    rows
}

/// The rows a sliding contact keeps (Samadi 2021, end of §II-B-2): its force is set by the
/// sliding equalities (eq. 9), so only the torque rows remain, here the four
/// centre-of-pressure rows that keep the sliding patch from tilting.
///
/// Deviation from the paper: the yaw-torque rows of a sticking patch are not used. For a patch
/// that translates with direction `α`, every point's friction force is `−μ α p(x, y)`, so its yaw
/// torque is fixed by its centre of pressure: `τ_z = μ (α_x τ_x + α_y τ_y)`
/// ([`sliding_yaw_torque_coeffs`]), an equality that lies inside Caron's yaw bounds. Keeping the
/// sticking rows instead would cap the Chebyshev radius at `X μ f_z` (a few hundredths of a
/// newton-metre for a small hand block), whatever the rest of the stance.
pub fn sliding_contact_rows(half: RectangleHalfExtents) -> [ConeRow; 4] {
    center_of_pressure_rows(half)
}

/// Coefficients `a` of the yaw equality `a · w = 0` of a translating sliding patch:
/// `τ_z − μ (α_x τ_x + α_y τ_y) = 0`, with `α` the unit sliding direction in the surface frame.
/// With the friction force `f_t = −μ f_z α` (eq. 9), this is `τ_z = (CoP × f_t)_z`.
pub fn sliding_yaw_torque_coeffs(mu: FrictionCoefficient, direction_local: [f64; 2]) -> [f64; 6] {
    let mu = mu.get();
    [
        0.0,
        0.0,
        0.0,
        -mu * direction_local[0],
        -mu * direction_local[1],
        1.0,
    ]
}

/// `f_z ≥ f_min` and, when bounded, `f_z ≤ f_max`.
pub fn normal_force_rows(bounds: NormalForceBounds) -> (ConeRow, Option<ConeRow>) {
    let min = ConeRow {
        coeffs: [0.0, 0.0, -1.0, 0.0, 0.0, 0.0],
        rhs: -bounds.min_n(),
        family: ConstraintFamily::NormalForceMin,
    };
    let max = bounds.max_n().map(|max_n| ConeRow {
        coeffs: [0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
        rhs: max_n,
        family: ConstraintFamily::NormalForceMax,
    });
    (min, max)
}

/// `|τ_x| ≤ Y f_z`, `|τ_y| ≤ X f_z`.
fn center_of_pressure_rows(half: RectangleHalfExtents) -> [ConeRow; 4] {
    let (x, y) = (half.x_m(), half.y_m());
    let f = ConstraintFamily::CenterOfPressure;
    [
        row([0.0, 0.0, -y, 1.0, 0.0, 0.0], f),
        row([0.0, 0.0, -y, -1.0, 0.0, 0.0], f),
        row([0.0, 0.0, -x, 0.0, 1.0, 0.0], f),
        row([0.0, 0.0, -x, 0.0, -1.0, 0.0], f),
    ]
}

/// The eight unfolded yaw-torque rows of [`fixed_contact_rows`].
fn yaw_torque_rows(mu: f64, x: f64, y: f64) -> [ConeRow; 8] {
    let f = ConstraintFamily::YawTorque;
    let mut rows = [row([0.0; 6], f); 8];
    let mut k = 0;
    for s1 in [1.0, -1.0] {
        for s2 in [1.0, -1.0] {
            // τ_z ≥ τ_min:  s1 (Y f_x − μ τ_x) + s2 (X f_y − μ τ_y) − μ(X+Y) f_z − τ_z ≤ 0
            rows[k] = row([s1 * y, s2 * x, -mu * (x + y), -s1 * mu, -s2 * mu, -1.0], f);
            // τ_z ≤ τ_max:  s1 (Y f_x + μ τ_x) + s2 (X f_y + μ τ_y) − μ(X+Y) f_z + τ_z ≤ 0
            rows[k + 1] = row([s1 * y, s2 * x, -mu * (x + y), s1 * mu, s2 * mu, 1.0], f);
            k += 2;
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    //! The H-representation above is checked against its V-representation: the wrenches that
    //! four friction pyramids at the patch corners can produce (Caron 2015, §III). Membership in
    //! the V-representation is an LP solved by Clarabel, independent of the rows under test.

    use super::*;
    use clarabel::algebra::CscMatrix;
    use clarabel::solver::{
        DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
    };

    /// Can corner forces `f_k` with `|f_kx|, |f_ky| ≤ μ f_kz` sum to the wrench `w` about the centre?
    fn in_corner_pyramids(w: &[f64; 6], mu: f64, x: f64, y: f64) -> bool {
        let corners = [(x, y), (-x, y), (-x, -y), (x, -y)];
        // Variables: 12 corner-force components. Equalities: 6 wrench rows. Cones: 16 pyramid rows.
        let mut dense_a = vec![[0.0f64; 12]; 6 + 16];
        for (k, &(px, py)) in corners.iter().enumerate() {
            let (fx, fy, fz) = (3 * k, 3 * k + 1, 3 * k + 2);
            dense_a[0][fx] = 1.0;
            dense_a[1][fy] = 1.0;
            dense_a[2][fz] = 1.0;
            // τ = p × f with p = (px, py, 0): τ_x = py f_z, τ_y = −px f_z, τ_z = px f_y − py f_x.
            dense_a[3][fz] = py;
            dense_a[4][fz] = -px;
            dense_a[5][fy] = px;
            dense_a[5][fx] = -py;
            // s = b − A f ≥ 0 with rows  ±f_x − μ f_z ≤ 0,  ±f_y − μ f_z ≤ 0.
            let base = 6 + 4 * k;
            dense_a[base][fx] = 1.0;
            dense_a[base][fz] = -mu;
            dense_a[base + 1][fx] = -1.0;
            dense_a[base + 1][fz] = -mu;
            dense_a[base + 2][fy] = 1.0;
            dense_a[base + 2][fz] = -mu;
            dense_a[base + 3][fy] = -1.0;
            dense_a[base + 3][fz] = -mu;
        }
        let a = CscMatrix::from(&dense_a);
        let mut b = vec![0.0; 22];
        b[..6].copy_from_slice(w);
        let p = CscMatrix::<f64>::zeros((12, 12));
        let cones = [
            SupportedConeT::ZeroConeT(6),
            SupportedConeT::NonnegativeConeT(16),
        ];
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .build()
            .unwrap();
        let mut solver = DefaultSolver::new(&p, &[0.0; 12], &a, &b, &cones, settings).unwrap();
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => true,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => false,
            other => panic!("LP status {other:?}"),
        }
    }

    fn max_violation(rows: &[ConeRow], w: &[f64; 6]) -> f64 {
        rows.iter()
            .map(|r| r.coeffs.iter().zip(w).map(|(a, b)| a * b).sum::<f64>() - r.rhs)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn h_representation_matches_corner_pyramids() {
        let (mu, x, y) = (0.6, 0.12, 0.065);
        let rows = fixed_contact_rows(
            FrictionCoefficient::new(mu).unwrap(),
            RectangleHalfExtents::new(x, y).unwrap(),
        );
        let mut state = 0x2545_f491_4f6c_dd1du64;
        let mut uniform = move || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let (mut inside, mut outside) = (0, 0);
        for _ in 0..600 {
            let fz = 100.0;
            let w = [
                uniform() * mu * fz,
                uniform() * mu * fz,
                fz,
                uniform() * y * fz,
                uniform() * x * fz,
                uniform() * mu * (x + y) * fz,
            ];
            let v = max_violation(&rows, &w);
            // Skip wrenches too near the boundary for an LP tolerance to decide.
            if v.abs() < 1e-3 {
                continue;
            }
            let h_member = v < 0.0;
            assert_eq!(
                h_member,
                in_corner_pyramids(&w, mu, x, y),
                "wrench {w:?}, violation {v}"
            );
            if h_member {
                inside += 1;
            } else {
                outside += 1;
            }
        }
        // The sample must exercise both sides, or the test proves nothing.
        assert!(
            inside > 50 && outside > 50,
            "inside {inside}, outside {outside}"
        );
    }

    #[test]
    fn sliding_rows_are_the_center_of_pressure_rows() {
        let mu = FrictionCoefficient::new(0.3).unwrap();
        let half = RectangleHalfExtents::new(0.1, 0.05).unwrap();
        let fixed = fixed_contact_rows(mu, half);
        let sliding = sliding_contact_rows(half);
        assert_eq!(&fixed[4..8], &sliding[..]);
        assert!(sliding
            .iter()
            .all(|r| r.family == ConstraintFamily::CenterOfPressure));
    }

    /// The yaw equality against a direct sum over a discretised patch: uniform sliding of a
    /// pressure distribution, friction −μ α p at every point.
    #[test]
    fn sliding_yaw_torque_matches_a_discretised_patch() {
        let (mu, x, y) = (0.4, 0.1, 0.05);
        let alpha = [0.6, -0.8];
        let coeffs = sliding_yaw_torque_coeffs(FrictionCoefficient::new(mu).unwrap(), alpha);
        // An uneven pressure, so the centre of pressure is off-centre.
        let mut w = [0.0; 6];
        let n = 40;
        for i in 0..n {
            for j in 0..n {
                let px = -x + (2.0 * i as f64 + 1.0) * x / n as f64;
                let py = -y + (2.0 * j as f64 + 1.0) * y / n as f64;
                let p = 1.0 + 3.0 * (px / x) + 0.5 * (py / y) + 2.0 * (px / x) * (py / y) + 4.0;
                let f = [-mu * alpha[0] * p, -mu * alpha[1] * p, p];
                w[0] += f[0];
                w[1] += f[1];
                w[2] += f[2];
                w[3] += py * f[2];
                w[4] += -px * f[2];
                w[5] += px * f[1] - py * f[0];
            }
        }
        let residual: f64 = coeffs.iter().zip(&w).map(|(a, b)| a * b).sum();
        assert!(
            residual.abs() < 1e-9 * w[2],
            "residual {residual}, wrench {w:?}"
        );
        // And it lies inside the sticking patch's yaw bounds (Caron 2015).
        let yaw = yaw_torque_rows(mu, x, y);
        assert!(max_violation(&yaw, &w) <= 1e-9 * w[2]);
    }

    #[test]
    fn normal_rows_bound_f_z() {
        let (min, max) = normal_force_rows(NormalForceBounds::new(5.0, Some(50.0)).unwrap());
        let max = max.unwrap();
        let w = |fz: f64| [0.0, 0.0, fz, 0.0, 0.0, 0.0];
        assert!(max_violation(&[min, max], &w(20.0)) < 0.0);
        assert!(max_violation(&[min], &w(4.0)) > 0.0);
        assert!(max_violation(&[max], &w(51.0)) > 0.0);
    }
}
