use nmpc::prelude::*;

/// The augmented path-following system of thesis chapter 5 as an `#[nmpc_model]`: the
/// robot's exact discretisation with the path parameter as a fourth state (2.52)–(2.54),
/// and the running cost (5.4) with the reference control (5.5).
///
/// - State `z = (x₁, x₂, x₃, θ)`, control `w = (u₁, u₂, u₃, v)`.
/// - Parameters (per stage, `NP` of them): `τ`; the weights `q₁, q₂, q₃, q̂` and
///   `r₁, r₂, r₃, r̂` of (5.4); and the path as a local polynomial
///   `p_j(θ) = Σ_{i=0}^{DEGREE} c_{j,i} (θ − θ_c)^i`, `j = 1, 2, 3`, given by its centre
///   `θ_c` and coefficients. One generated model therefore follows any path: the scenario
///   code fits the polynomials at every sample (see `path_following::reference`).
///
/// The dynamics are (2.47)–(2.48) written literally, with the division by `u₃` (the code
/// generator removes it, see `point_stabilization::holonomic`), plus `θ⁺ = θ + τv` (2.50).
///
/// The reference control (5.5) is `u_ref = R_e(τ, x₃, u₃)⁻¹ (p(θ⁺) − p(θ))` with the
/// thesis' linearisation `p(θ⁺) − p(θ) ≈ p′(θ) v τ`. Its third row gives
/// `u₃,ref = p₃′(θ) v`, and R_e⁻¹ is evaluated at that `u₃` (the angular speed that follows
/// the path's orientation exactly) and at the robot's own orientation `x₃`, as printed.
/// It is the true inverse (the matrix printed below (3.9) is its transpose), written in its
/// smooth form `R_e⁻¹ = diag(R(m)ᵀ / (τ sinc h), 1/τ)` with `h = τu₃/2`, `m = x₃ + h`:
///
/// ```text
/// u_ref = ( v/sinc(h) · ( cos m · p₁′ + sin m · p₂′),
///           v/sinc(h) · (−sin m · p₁′ + cos m · p₂′),
///           p₃′ v ).
/// ```
#[nmpc_model]
pub mod augmented {
    /// Highest degree of the local path polynomials.
    pub const DEGREE: usize = 5;
    /// Coefficients per path component.
    pub const NC: usize = DEGREE + 1;
    /// Index of τ in the parameters.
    pub const TAU: usize = 0;
    /// Index of `q₁` (then `q₂, q₃, q̂`).
    pub const Q: usize = 1;
    /// Index of `r₁` (then `r₂, r₃, r̂`).
    pub const R: usize = 5;
    /// Index of the polynomial centre θ_c.
    pub const CENTRE: usize = 9;
    /// Index of `c_{1,0}`; `c_{j,i}` is at `COEFFICIENTS + (j − 1)·NC + i`.
    pub const COEFFICIENTS: usize = 10;
    /// Number of parameters per stage.
    pub const NP: usize = COEFFICIENTS + 3 * NC;

    /// The path polynomial and its slope at θ: `(p(θ), p′(θ))`, by Horner's rule.
    pub fn path(theta: f64, p: &[f64; NP]) -> ([f64; 3], [f64; 3]) {
        let s = theta - p[CENTRE];
        let mut value = [0.0; 3];
        let mut slope = [0.0; 3];
        for j in 0..3 {
            let mut v = 0.0;
            let mut d = 0.0;
            for i in (0..NC).rev() {
                d = d * s + v;
                v = v * s + p[COEFFICIENTS + j * NC + i];
            }
            value[j] = v;
            slope[j] = d;
        }
        (value, slope)
    }

    /// The reference control (5.5) at orientation `x3`, path slope `dp` and path speed `v`
    /// (see the module docs for the smooth form of R_e⁻¹).
    pub fn reference_control(x3: f64, dp: [f64; 3], v: f64, tau: f64) -> [f64; 3] {
        let u3 = dp[2] * v;
        let h = 0.5 * tau * u3;
        let m = x3 + h;
        let k = v / nmpc::sinc(h);
        [
            k * (m.cos() * dp[0] + m.sin() * dp[1]),
            k * (m.cos() * dp[1] - m.sin() * dp[0]),
            u3,
        ]
    }

    /// (2.52)–(2.54): `z⁺ = z + R_aug(τ, x₃, u₃) w`, with R_e of (2.48) written literally.
    #[dynamics(discrete)]
    pub fn f(z: [f64; 4], w: [f64; 4], p: [f64; NP]) -> [f64; 4] {
        let tau = p[TAU];
        let s = ((z[2] + tau * w[2]).sin() - z[2].sin()) / w[2];
        let c = ((z[2] + tau * w[2]).cos() - z[2].cos()) / w[2];
        [
            z[0] + s * w[0] + c * w[1],
            z[1] - c * w[0] + s * w[1],
            z[2] + tau * w[2],
            z[3] + tau * w[3],
        ]
    }

    /// (5.4): `ℓ = Σ q_i (x_i − p_i(θ))² + q̂ θ² + Σ r_i (u_i − u_ref,i(θ, v))² + r̂ v²`.
    #[stage_cost]
    pub fn l(z: [f64; 4], w: [f64; 4], p: [f64; NP]) -> f64 {
        let (point, slope) = path(z[3], &p);
        let u_ref = reference_control(z[2], slope, w[3], p[TAU]);
        let mut cost = p[Q + 3] * z[3] * z[3] + p[R + 3] * w[3] * w[3];
        for i in 0..3 {
            let e = z[i] - point[i];
            let du = w[i] - u_ref[i];
            cost += p[Q + i] * e * e + p[R + i] * du * du;
        }
        cost
    }
}
