//! Point stabilisation of the holonomic robot (thesis chapter 3, Proposition 1 and
//! Theorem 3.1): the growth bound from a straight-line open-loop maneuver of k_m steps.
//!
//! With weights satisfying (3.6) for a ratio λ and sampling time τ, the maneuver
//! x(j) = (1 − j/k_m)·x_0 has running costs bounded by c_j·‖x_0‖²_Q with (3.7)
//!
//! ```text
//! c_j = ((k_m − j)/k_m)² + λ/(τ² k_m²),   j = 0, …, k_m − 1,    c_j = 0 for j ≥ k_m,
//! ```
//!
//! hence γ_k = Σ_{j<k} c_j, in closed form (3.12) for k ≤ k_m
//! γ_k = [k³/3 − (k_m + 1/2)k² + (k_m² + k_m + λ/τ² + 1/6)k] / k_m², and γ_k = γ_{k_m} for
//! k ≥ k_m. For N = 2, α_2 = 1 − (γ_2 − 1)² (3.14) with
//! γ_2 = [2k_m² − 2k_m + 2λ/τ² + 1]/k_m² (3.16), so α_2 > 0 ⟺ γ_2 < 2 ⟺ k_m > λ/τ² + 1/2.
//!
//! # The thesis' k_m* (3.17) and the exact threshold
//! (3.17) states k_m > k_m* := ⌈λ/τ² + 1/2⌉. The exact condition is k_m > λ/τ² + 1/2, so
//! the least stabilising maneuver length is ⌊λ/τ² + 1/2⌋ + 1
//! ([`PointStabilization::min_stabilizing_k_m`]). The two differ by one whenever
//! λ/τ² + 1/2 is not an integer: for λ = 0.05, τ = 0.025, k_m* = ⌈80.5⌉ = 81 and k_m = 81
//! already gives γ_2 = 13121/6561 < 2 and α_2 = 13121/43046721 > 0 (§3.5.1 reads 81 as
//! the required length, which is the exact threshold). When λ/τ² + 1/2 is an integer n,
//! k_m = n gives γ_2 = 2 and α_2 = 0 exactly: not stabilising (ties are decided against
//! stability).
//!
//! # Maneuver time (3.8)
//! The maneuver must also respect the wheel-speed constraint (3.1) ‖Hu‖_∞ ≤ r·ū_w. In
//! continuous time the straight line x(t) = (1 − t/t_m)x_0 needs u(t) = −R(x_3(t))ᵀx_0/t_m,
//! so t_m·u(t) does not depend on t_m and (3.8) is the line search
//! t̄_m = max_{x_3 ∈ [0, π]} ‖H·R(x_3)ᵀx_0‖_∞ / (r ū_w), x_0 = (x̄_1, x̄_2, π).
//! Because ‖Hu‖_∞ = |u_1| + |u_2| + (a+b)|u_3| for mecanum wheels and the ℓ₁ norm of a
//! rotated planar vector of length ρ is at most √2·ρ (attained at 45°, which a rotation
//! range of π always contains), the line search has the closed form
//! t̄_m = (√(2(x̄_1² + x̄_2²)) + π(a+b)) / (r ū_w), which for x̄_1 = x̄_2 is the thesis'
//! special case (x̄_1 + x̄_2 + π(a+b)) / (r ū_w). The bound holds for every x_0 ∈ X.
//!
//! The inverse printed in (3.9) is the transpose of R_e⁻¹ (see
//! [`discrete_maneuver_controls`]); this does not affect any figure, since the cost bound
//! and the wheel-speed bound only use rotation-invariant norms.
//!
//! The discrete controls (3.9) are slightly larger than their continuous limit: the planar
//! part is divided by sinc(x_{0,3}/(2k_m)) < 1. [`discrete_wheel_speed_bound`] gives a
//! bound valid for all x_0 ∈ X, and [`min_admissible_k_m`] the least k_m that satisfies it.

use std::f64::consts::PI;

use nmpc::sinc;
use nmpc_certify::discrete::GrowthSequence;
use nmpc_certify::exact::{ceil_u64, check_positive, floor_u64, int, one, parse_decimal, to_f64};
use nmpc_certify::{BigRational, CertificateError, Figure, FigureValue};
use num_bigint::BigInt;
use num_traits::{Signed, Zero};

use super::holonomic;

/// The parameters of Proposition 1 / Theorem 3.1: weight ratio λ of (3.6) and sampling
/// time τ, both exact.
#[derive(Clone, Debug, PartialEq)]
pub struct PointStabilization {
    lambda: BigRational,
    tau: BigRational,
}

impl PointStabilization {
    /// λ > 0 and τ > 0.
    pub fn new(lambda: BigRational, tau: BigRational) -> Result<Self, CertificateError> {
        check_positive("lambda", &lambda)?;
        check_positive("tau", &tau)?;
        Ok(PointStabilization { lambda, tau })
    }

    /// λ and τ from exact decimal strings, e.g. `("0.05", "0.025")`.
    pub fn from_decimals(lambda: &str, tau: &str) -> Result<Self, CertificateError> {
        Self::new(parse_decimal(lambda)?, parse_decimal(tau)?)
    }

    /// λ.
    pub fn lambda(&self) -> &BigRational {
        &self.lambda
    }

    /// τ.
    pub fn tau(&self) -> &BigRational {
        &self.tau
    }

    /// λ/τ², the only combination of λ and τ in (3.7)–(3.18).
    pub fn weight_ratio(&self) -> BigRational {
        &self.lambda / (&self.tau * &self.tau)
    }

    fn check_k_m(k_m: u64) -> Result<(), CertificateError> {
        if k_m < 2 {
            return Err(CertificateError::invalid(
                "k_m",
                format!("Proposition 1 needs k_m ≥ 2, got {k_m}"),
            ));
        }
        Ok(())
    }

    /// c_j of (3.7): ((k_m − j)/k_m)² + λ/(τ²k_m²) for j < k_m, 0 for j ≥ k_m (the robot
    /// rests at the origin after the maneuver).
    pub fn rate(&self, k_m: u64, j: u64) -> Result<BigRational, CertificateError> {
        Self::check_k_m(k_m)?;
        if j >= k_m {
            return Ok(BigRational::zero());
        }
        let km = int(k_m as i64);
        let frac = BigRational::new(BigInt::from(k_m - j), BigInt::from(k_m));
        Ok(&frac * &frac + self.weight_ratio() / (&km * &km))
    }

    /// γ_k = Σ_{j=0}^{k−1} c_j by direct summation.
    pub fn gamma_sum(&self, k_m: u64, k: u64) -> Result<BigRational, CertificateError> {
        let mut sum = BigRational::zero();
        for j in 0..k.min(k_m) {
            sum += self.rate(k_m, j)?;
        }
        Self::check_k_m(k_m)?;
        Ok(sum)
    }

    /// γ_k from the closed form (3.12), valid for k ≤ k_m; for k > k_m the sum has
    /// stopped growing and γ_k = γ_{k_m}.
    pub fn gamma_closed_form(&self, k_m: u64, k: u64) -> Result<BigRational, CertificateError> {
        Self::check_k_m(k_m)?;
        let kk = int(k.min(k_m) as i64);
        let km = int(k_m as i64);
        let sixth = BigRational::new(1.into(), 6.into());
        let third = BigRational::new(1.into(), 3.into());
        let half = BigRational::new(1.into(), 2.into());
        let k2 = &kk * &kk;
        let k3 = &k2 * &kk;
        let bracket =
            k3 * third - (&km + half) * &k2 + (&km * &km + &km + self.weight_ratio() + sixth) * &kk;
        Ok(bracket / (&km * &km))
    }

    /// The growth sequence γ_k = Σ_{j<k} c_j of Proposition 1 for maneuver length k_m.
    pub fn growth_sequence(&self, k_m: u64) -> Result<GrowthSequence, CertificateError> {
        let rates = (0..k_m)
            .map(|j| self.rate(k_m, j))
            .collect::<Result<Vec<_>, _>>()?;
        GrowthSequence::from_rates(&rates)
    }

    /// γ_2 of (3.16): [2k_m² − 2k_m + 2λ/τ² + 1] / k_m².
    pub fn gamma_2(&self, k_m: u64) -> Result<BigRational, CertificateError> {
        Self::check_k_m(k_m)?;
        let km = int(k_m as i64);
        let two = int(2);
        Ok((&two * &km * &km - &two * &km + &two * self.weight_ratio() + one()) / (&km * &km))
    }

    /// α_2 of (3.14): 1 − (γ_2 − 1)².
    pub fn alpha_2(&self, k_m: u64) -> Result<BigRational, CertificateError> {
        let d = self.gamma_2(k_m)? - one();
        Ok(one() - &d * &d)
    }

    /// k_m* of (3.17) as printed: ⌈λ/τ² + 1/2⌉ (the theorem asks for k_m > k_m*).
    pub fn k_m_star(&self) -> Result<u64, CertificateError> {
        ceil_u64(
            "k_m*",
            &(self.weight_ratio() + BigRational::new(1.into(), 2.into())),
        )
    }

    /// The least k_m ≥ 2 with α_2 > 0: ⌊λ/τ² + 1/2⌋ + 1, from the exact condition
    /// k_m > λ/τ² + 1/2 (see the module docs for how it relates to (3.17)).
    pub fn min_stabilizing_k_m(&self) -> Result<u64, CertificateError> {
        let threshold = self.weight_ratio() + BigRational::new(1.into(), 2.into());
        Ok((floor_u64("k_m", &threshold)? + 1).max(2))
    }

    /// ᾱ_2 of (3.18): (λ/τ² + 1/4) / (λ/τ² + 1/2)², the supremum of α_2 over real k_m.
    pub fn alpha_2_bar(&self) -> BigRational {
        let w = self.weight_ratio();
        let quarter = BigRational::new(1.into(), 4.into());
        let half = BigRational::new(1.into(), 2.into());
        let d = &w + half;
        (w + quarter) / (&d * &d)
    }

    /// The real k_m where ᾱ_2 is attained: ∂γ_2/∂k_m = 0 ⟺ k_m = 2λ/τ² + 1.
    pub fn alpha_2_bar_argmax(&self) -> BigRational {
        int(2) * self.weight_ratio() + one()
    }

    /// The integer k_m ≥ `k_min` (and ≥ 2) that maximises α_2, with that α_2.
    ///
    /// α_2 increases in k_m below 2λ/τ² + 1 and decreases above it (γ_2 − 1 =
    /// 1 − 2/k + (2λ/τ²+1)/k² is a convex quadratic in 1/k, minimal at k = 2λ/τ² + 1),
    /// so the maximiser is the floor or the ceiling of that point, or `k_min` beyond it.
    pub fn best_k_m(&self, k_min: u64) -> Result<(u64, BigRational), CertificateError> {
        let w = self.alpha_2_bar_argmax();
        let k_min = k_min.max(2);
        let mut candidates = vec![k_min];
        for k in [floor_u64("k_m", &w)?, ceil_u64("k_m", &w)?] {
            if k >= k_min {
                candidates.push(k);
            }
        }
        let mut best: Option<(u64, BigRational)> = None;
        for k in candidates {
            let a = self.alpha_2(k)?;
            if best.as_ref().is_none_or(|(_, b)| a > *b) {
                best = Some((k, a));
            }
        }
        Ok(best.expect("k_min is always a candidate"))
    }
}

/// The outcome of checking assumption (3.6) for diagonal weights.
#[derive(Clone, Debug, PartialEq)]
pub struct WeightCheck {
    /// Each condition of (3.6) with whether it holds.
    pub conditions: Vec<(&'static str, bool)>,
    /// Whether all hold.
    pub holds: bool,
    /// The least λ for which the inequality conditions hold, max{2r_1/q_1, r_3/q_3}
    /// (`None` if an equality condition fails, since then no λ helps).
    pub smallest_lambda: Option<BigRational>,
}

/// Checks (3.6) for Q = diag(q_1, q_2, q_3), R = diag(r_1, r_2, r_3) (all > 0):
/// r_1 = r_2, q_1 = q_2, r_1 ≤ λq_1/2 and r_3 ≤ λq_3, exactly.
pub fn check_weights(
    q: &[BigRational; 3],
    r: &[BigRational; 3],
    lambda: &BigRational,
) -> Result<WeightCheck, CertificateError> {
    for (name, v) in [
        ("q_1", &q[0]),
        ("q_2", &q[1]),
        ("q_3", &q[2]),
        ("r_1", &r[0]),
        ("r_2", &r[1]),
        ("r_3", &r[2]),
    ] {
        check_positive(name, v)?;
    }
    let half = BigRational::new(1.into(), 2.into());
    let conditions = vec![
        ("r_1 = r_2", r[0] == r[1]),
        ("q_1 = q_2", q[0] == q[1]),
        ("r_1 ≤ λ q_1 / 2", r[0] <= lambda * &q[0] * &half),
        ("r_3 ≤ λ q_3", r[2] <= lambda * &q[2]),
    ];
    let holds = conditions.iter().all(|(_, ok)| *ok);
    let smallest_lambda = (conditions[0].1 && conditions[1].1).then(|| {
        let a = int(2) * &r[0] / &q[0];
        let b = &r[2] / &q[2];
        if a > b {
            a
        } else {
            b
        }
    });
    Ok(WeightCheck {
        conditions,
        holds,
        smallest_lambda,
    })
}

/// A mecanum-wheel robot's lower-level kinematics (2.46): u_w = H u / r with
/// H = [[1, −1, −(a+b)], [1, 1, a+b], [1, −1, a+b], [1, 1, −(a+b)]].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MecanumRobot {
    /// Wheel radius r (m).
    pub wheel_radius: f64,
    /// Wheel-speed limit ū_w (rad/s).
    pub max_wheel_speed: f64,
    /// Half the wheel base length a (m).
    pub half_length: f64,
    /// Half the wheel base width b (m).
    pub half_width: f64,
}

impl MecanumRobot {
    /// The Summit-XL-Steel of §3.5: r = 0.127 m, ū_w = 12 rad/s, a = 0.223 m, b = 0.205 m,
    /// the constants of the model [`holonomic`].
    pub const SUMMIT_XL_STEEL: MecanumRobot = MecanumRobot {
        wheel_radius: holonomic::WHEEL_RADIUS,
        max_wheel_speed: holonomic::MAX_WHEEL_SPEED,
        half_length: holonomic::HALF_LENGTH,
        half_width: holonomic::HALF_WIDTH,
    };

    /// Checks that all dimensions are finite and positive.
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_positive("wheel_radius", self.wheel_radius)?;
        CertificateError::check_positive("max_wheel_speed", self.max_wheel_speed)?;
        CertificateError::check_positive("half_length", self.half_length)?;
        CertificateError::check_positive("half_width", self.half_width)?;
        Ok(())
    }

    /// The matrix H of (2.46), row by row.
    pub fn h_matrix(&self) -> [[f64; 3]; 4] {
        let l = self.half_length + self.half_width;
        [
            [1.0, -1.0, -l],
            [1.0, 1.0, l],
            [1.0, -1.0, l],
            [1.0, 1.0, -l],
        ]
    }

    /// ‖H u‖_∞, the quantity (3.1) bounds by r ū_w.
    pub fn h_norm(&self, u: [f64; 3]) -> f64 {
        self.h_matrix()
            .iter()
            .map(|row| (row[0] * u[0] + row[1] * u[1] + row[2] * u[2]).abs())
            .fold(0.0, f64::max)
    }

    /// Whether u ∈ U of (3.1): ‖H u‖_∞ ≤ r ū_w.
    pub fn admits(&self, u: [f64; 3]) -> bool {
        self.h_norm(u) <= self.wheel_radius * self.max_wheel_speed
    }
}

/// The position bounds of X = [−x̄_1, x̄_1] × [−x̄_2, x̄_2] × [−π, π] (§3.2).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionBox {
    /// x̄_1 > 0 (m).
    pub x1_bar: f64,
    /// x̄_2 > 0 (m).
    pub x2_bar: f64,
}

impl PositionBox {
    /// Checks that both bounds are finite and positive.
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_positive("x1_bar", self.x1_bar)?;
        CertificateError::check_positive("x2_bar", self.x2_bar)?;
        Ok(())
    }

    /// √(x̄_1² + x̄_2²), the largest planar distance from the origin in X.
    pub fn radius(&self) -> f64 {
        self.x1_bar.hypot(self.x2_bar)
    }
}

/// The result of the line search (3.8).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManeuverTime {
    /// t̄_m (s).
    pub t_bar_m: f64,
    /// The orientation x_3 ∈ [0, π] where the maximum was found.
    pub argmax_x3: f64,
    /// An upper bound on (true t̄_m) − `t_bar_m` from the Lipschitz constant √2·ρ of the
    /// numerator along x_3 and the grid spacing.
    pub error_bound: f64,
    /// Number of grid points of the search.
    pub samples: usize,
}

/// t̄_m of (3.8) by a line search over x_3 ∈ [0, π] of ‖H R(x_3)ᵀ x_0‖_∞ for
/// x_0 = (x̄_1, x̄_2, π), on a uniform grid of `samples` ≥ 2 points refined by golden-section
/// search around the best grid point.
pub fn maneuver_time_line_search(
    robot: &MecanumRobot,
    bounds: &PositionBox,
    samples: usize,
) -> Result<ManeuverTime, CertificateError> {
    robot.validate()?;
    bounds.validate()?;
    if samples < 2 {
        return Err(CertificateError::invalid(
            "samples",
            "need at least 2 grid points",
        ));
    }
    let x0 = [bounds.x1_bar, bounds.x2_bar, PI];
    // t_m·u(t) = −R(x_3)ᵀ x_0 along the continuous-time straight-line maneuver.
    let numerator = |x3: f64| {
        let (s, c) = x3.sin_cos();
        let u = [-(c * x0[0] + s * x0[1]), -(-s * x0[0] + c * x0[1]), -x0[2]];
        robot.h_norm(u)
    };
    let h = PI / (samples - 1) as f64;
    let (mut best_x, mut best) = (0.0, numerator(0.0));
    for i in 1..samples {
        let x = i as f64 * h;
        let v = numerator(x);
        if v > best {
            best = v;
            best_x = x;
        }
    }
    let grid_best = best;
    // Golden-section refinement on the two cells around the best grid point.
    let (mut lo, mut hi) = ((best_x - h).max(0.0), (best_x + h).min(PI));
    let g = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let a = hi - g * (hi - lo);
        let b = lo + g * (hi - lo);
        let (fa, fb) = (numerator(a), numerator(b));
        if fa.max(fb) > best {
            best = fa.max(fb);
            best_x = if fa > fb { a } else { b };
        }
        if fa >= fb {
            hi = b;
        } else {
            lo = a;
        }
        if hi - lo < 1e-14 {
            break;
        }
    }
    let scale = robot.wheel_radius * robot.max_wheel_speed;
    let lipschitz = std::f64::consts::SQRT_2 * bounds.radius();
    let upper = grid_best + lipschitz * h / 2.0;
    Ok(ManeuverTime {
        t_bar_m: best / scale,
        argmax_x3: best_x,
        error_bound: ((upper - best) / scale).max(0.0),
        samples,
    })
}

/// The thesis' closed form of (3.8) for x̄_1 = x̄_2: (x̄_1 + x̄_2 + π(a+b)) / (r ū_w).
pub fn maneuver_time_equal_bounds(
    robot: &MecanumRobot,
    bounds: &PositionBox,
) -> Result<f64, CertificateError> {
    robot.validate()?;
    bounds.validate()?;
    if bounds.x1_bar != bounds.x2_bar {
        return Err(CertificateError::invalid(
            "bounds",
            format!(
                "the special case needs x̄_1 = x̄_2, got {} and {}",
                bounds.x1_bar, bounds.x2_bar
            ),
        ));
    }
    let l = robot.half_length + robot.half_width;
    Ok((bounds.x1_bar + bounds.x2_bar + PI * l) / (robot.wheel_radius * robot.max_wheel_speed))
}

/// The general closed form of (3.8) derived in the module docs:
/// (√(2(x̄_1² + x̄_2²)) + π(a+b)) / (r ū_w).
pub fn maneuver_time_closed_form(
    robot: &MecanumRobot,
    bounds: &PositionBox,
) -> Result<f64, CertificateError> {
    robot.validate()?;
    bounds.validate()?;
    let l = robot.half_length + robot.half_width;
    Ok((std::f64::consts::SQRT_2 * bounds.radius() + PI * l)
        / (robot.wheel_radius * robot.max_wheel_speed))
}

/// ⌈t/τ⌉, the number of steps of length τ that a maneuver of duration t needs
/// ("k_m ≥ ⌈t̄_m/τ⌉", §3.4.1).
///
/// A quotient within a relative 1e-9 of an integer n is taken as n: the inputs (π, square
/// roots, decimal τ as a double) carry rounding errors far above 1 ulp, so the float
/// quotient of an exact integer ratio such as 16/(0.1·2) = 80 may land on either side of
/// n, and a blind ceiling would add a spurious step. Using n then exceeds the limit the
/// step count protects by at most that relative 1e-9, far below any solver tolerance.
pub fn maneuver_steps(t: f64, tau: f64) -> Result<u64, CertificateError> {
    CertificateError::check_nonnegative("t", t)?;
    CertificateError::check_positive("tau", tau)?;
    let q = t / tau;
    if !q.is_finite() || q > 1e15 {
        return Err(CertificateError::invalid("t", "maneuver too long"));
    }
    let nearest = q.round();
    let k = if (q - nearest).abs() <= 1e-9 * nearest.max(1.0) {
        nearest
    } else {
        q.ceil()
    };
    Ok(k as u64)
}

/// The open-loop controls (3.9) of the discrete maneuver: u(j) = R_e(τ, x_3(j), u_3)⁻¹
/// (−x_0/k_m), j = 0..k_m−1, with u_3 = −x_{0,3}/(τk_m) and x_3(j) = (1 − j/k_m) x_{0,3}.
///
/// The planar block of R_e (2.48) is τ·sinc(τu_3/2)·R(x_3 + τu_3/2), so its inverse is
/// R(x_3 + τu_3/2)ᵀ / (τ sinc(τu_3/2)); this form is finite at u_3 = 0, where the printed
/// inverse of (3.9) is 0/0.
///
/// The matrix printed as R_e⁻¹ in (3.9) (and (5.17)) is the *transpose* of this inverse:
/// its off-diagonal signs are flipped, so it rotates the displacement by +φ instead of −φ.
/// That leaves ‖(u_1, u_2)‖ and hence the cost estimate (3.10) unchanged, but the printed
/// controls do not move the robot along the straight line. We use the true inverse.
pub fn discrete_maneuver_controls(
    x0: [f64; 3],
    k_m: u64,
    tau: f64,
) -> Result<Vec<[f64; 3]>, CertificateError> {
    for (name, v) in [("x0[0]", x0[0]), ("x0[1]", x0[1]), ("x0[2]", x0[2])] {
        CertificateError::check_finite(name, v)?;
    }
    CertificateError::check_positive("tau", tau)?;
    if k_m < 1 {
        return Err(CertificateError::invalid("k_m", "must be ≥ 1"));
    }
    let km = k_m as f64;
    let u3 = -x0[2] / (tau * km);
    let half = tau * u3 / 2.0;
    let scale = tau * sinc(half);
    let e = [-x0[0] / km, -x0[1] / km];
    Ok((0..k_m)
        .map(|j| {
            let x3 = (1.0 - j as f64 / km) * x0[2];
            let (s, c) = (x3 + half).sin_cos();
            [
                (c * e[0] + s * e[1]) / scale,
                (-s * e[0] + c * e[1]) / scale,
                u3,
            ]
        })
        .collect())
}

/// max_j ‖H u(j)‖_∞ / r (rad/s) over the discrete maneuver controls (3.9) from `x0`.
pub fn discrete_maneuver_peak_wheel_speed(
    robot: &MecanumRobot,
    x0: [f64; 3],
    k_m: u64,
    tau: f64,
) -> Result<f64, CertificateError> {
    robot.validate()?;
    Ok(discrete_maneuver_controls(x0, k_m, tau)?
        .iter()
        .map(|u| robot.h_norm(*u))
        .fold(0.0, f64::max)
        / robot.wheel_radius)
}

/// A bound on ‖H u(j)‖_∞ / r over every x_0 ∈ X and every step of the discrete maneuver
/// (3.9): (√2·ρ / sinc(π/(2k_m)) + π(a+b)) / (k_m τ r), ρ = √(x̄_1² + x̄_2²).
///
/// Derivation: |u_1| + |u_2| is the ℓ₁ norm of a rotated (x_{0,1}, x_{0,2})/k_m divided by
/// τ·sinc(x_{0,3}/(2k_m)); the ℓ₁ norm is at most √2·ρ/k_m, and sinc decreases on [0, π],
/// so |x_{0,3}| ≤ π gives the smallest divisor; (a+b)|u_3| ≤ (a+b)π/(τk_m).
pub fn discrete_wheel_speed_bound(
    robot: &MecanumRobot,
    bounds: &PositionBox,
    k_m: u64,
    tau: f64,
) -> Result<f64, CertificateError> {
    robot.validate()?;
    bounds.validate()?;
    CertificateError::check_positive("tau", tau)?;
    if k_m < 1 {
        return Err(CertificateError::invalid("k_m", "must be ≥ 1"));
    }
    let km = k_m as f64;
    let l = robot.half_length + robot.half_width;
    let planar = std::f64::consts::SQRT_2 * bounds.radius() / sinc(PI / (2.0 * km));
    Ok((planar + PI * l) / (km * tau * robot.wheel_radius))
}

/// The least k_m ≤ `limit` whose discrete maneuver satisfies (3.1) for every x_0 ∈ X by
/// [`discrete_wheel_speed_bound`], or `None` if there is none up to `limit`.
pub fn min_admissible_k_m(
    robot: &MecanumRobot,
    bounds: &PositionBox,
    tau: f64,
    limit: u64,
) -> Result<Option<u64>, CertificateError> {
    // The bound decreases in k_m (both 1/k_m and 1/sinc(π/(2k_m)) decrease), so the
    // continuous-time estimate ⌈t̄_m/τ⌉ − 1 is a safe place to start counting.
    let t = maneuver_time_closed_form(robot, bounds)?;
    let start = maneuver_steps(t, tau)?.saturating_sub(1).max(1);
    for k in start..=limit {
        if discrete_wheel_speed_bound(robot, bounds, k, tau)? <= robot.max_wheel_speed {
            return Ok(Some(k));
        }
    }
    Ok(None)
}

/// Everything Theorem 3.1 certifies for one parameter set, ready to print.
#[derive(Clone, Debug, PartialEq)]
pub struct PointStabilizationCertificate {
    /// λ/τ².
    pub weight_ratio: BigRational,
    /// k_m* of (3.17) as printed, ⌈λ/τ² + 1/2⌉.
    pub k_m_star: u64,
    /// The exact least stabilising k_m, ⌊λ/τ² + 1/2⌋ + 1.
    pub min_stabilizing_k_m: u64,
    /// ᾱ_2 of (3.18).
    pub alpha_2_bar: BigRational,
    /// The real k_m = 2λ/τ² + 1 where ᾱ_2 is attained.
    pub alpha_2_bar_k_m: BigRational,
    /// t̄_m of (3.8) by line search, if a robot and state box were given.
    pub maneuver_time: Option<ManeuverTime>,
    /// ⌈t̄_m/τ⌉.
    pub constraint_k_m: Option<u64>,
    /// The least k_m whose exact discrete controls (3.9) satisfy (3.1) on all of X.
    pub discrete_k_m: Option<u64>,
    /// The admissible, stabilising k_m with the largest α_2.
    pub best_k_m: u64,
    /// α_2 at `best_k_m` (the certified performance index of (3.13)).
    pub best_alpha_2: BigRational,
}

impl PointStabilizationCertificate {
    /// Computes the certificate; with `robot` = `Some((robot, X))` the maneuver must also
    /// respect the wheel-speed limit, else only α_2 > 0 constrains k_m.
    pub fn compute(
        params: &PointStabilization,
        robot: Option<(&MecanumRobot, &PositionBox)>,
    ) -> Result<Self, CertificateError> {
        let tau = to_f64(params.tau());
        let (maneuver_time, constraint_k_m, discrete_k_m) = match robot {
            Some((robot, bounds)) => {
                let mt = maneuver_time_line_search(robot, bounds, 20_001)?;
                let steps = maneuver_steps(mt.t_bar_m + mt.error_bound, tau)?;
                let discrete = min_admissible_k_m(robot, bounds, tau, steps.saturating_mul(4))?;
                (Some(mt), Some(steps), discrete)
            }
            None => (None, None, None),
        };
        let min_stab = params.min_stabilizing_k_m()?;
        let k_min = [Some(min_stab), constraint_k_m, discrete_k_m]
            .into_iter()
            .flatten()
            .max()
            .unwrap_or(min_stab);
        let (best_k_m, best_alpha_2) = params.best_k_m(k_min)?;
        Ok(PointStabilizationCertificate {
            weight_ratio: params.weight_ratio(),
            k_m_star: params.k_m_star()?,
            min_stabilizing_k_m: min_stab,
            alpha_2_bar: params.alpha_2_bar(),
            alpha_2_bar_k_m: params.alpha_2_bar_argmax(),
            maneuver_time,
            constraint_k_m,
            discrete_k_m,
            best_k_m,
            best_alpha_2,
        })
    }

    /// Whether α_2 > 0 at `best_k_m` (N = 2 is then stabilising, Theorem 3.1).
    pub fn stabilizing(&self) -> bool {
        self.best_alpha_2.is_positive()
    }

    /// The certificate's numbers as figures.
    pub fn figures(&self) -> Vec<Figure> {
        let mut f = vec![
            Figure::new(
                "weight_ratio",
                "λ/τ²",
                "(3.7)",
                FigureValue::Exact(self.weight_ratio.clone()),
            ),
            Figure::new(
                "k_m_star",
                "k_m* = ⌈λ/τ² + 1/2⌉ as printed (theorem: k_m > k_m*)",
                "(3.17)",
                FigureValue::Integer(self.k_m_star),
            ),
            Figure::new(
                "min_stabilizing_k_m",
                "least k_m with α_2 > 0 (exact: k_m > λ/τ² + 1/2)",
                "(3.14)-(3.16)",
                FigureValue::Integer(self.min_stabilizing_k_m),
            ),
            Figure::new(
                "alpha_2_bar",
                "supremum of α_2 over k_m",
                "(3.18)",
                FigureValue::Exact(self.alpha_2_bar.clone()),
            ),
            Figure::new(
                "alpha_2_bar_k_m",
                "k_m = 2λ/τ² + 1 attaining ᾱ_2",
                "Thm 3.1",
                FigureValue::Exact(self.alpha_2_bar_k_m.clone()),
            ),
        ];
        if let Some(mt) = &self.maneuver_time {
            f.push(Figure::new(
                "t_bar_m",
                "maneuver time by line search over x_3 (error bound: Lipschitz)",
                "(3.8)",
                FigureValue::RealWithError {
                    value: mt.t_bar_m,
                    error: mt.error_bound,
                },
            ));
        }
        if let Some(k) = self.constraint_k_m {
            f.push(Figure::new(
                "constraint_k_m",
                "⌈t̄_m/τ⌉, steps for the wheel-speed limit (continuous-time maneuver)",
                "(3.8)",
                FigureValue::Integer(k),
            ));
        }
        if let Some(k) = self.discrete_k_m {
            f.push(Figure::new(
                "discrete_k_m",
                "least k_m whose exact discrete controls (3.9) satisfy (3.1) on X",
                "(3.9), (3.1)",
                FigureValue::Integer(k),
            ));
        }
        f.push(Figure::new(
            "best_k_m",
            "admissible stabilising k_m with the largest α_2",
            "Thm 3.1",
            FigureValue::Integer(self.best_k_m),
        ));
        f.push(Figure::new(
            "best_alpha_2",
            "certified α_2 at best_k_m",
            "(3.14)",
            FigureValue::Exact(self.best_alpha_2.clone()),
        ));
        f.push(Figure::new(
            "stabilizing_N2",
            "N = 2 is stabilising (α_2 > 0)",
            "Thm 3.1",
            FigureValue::Bool(self.stabilizing()),
        ));
        f
    }
}
