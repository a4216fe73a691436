//! Plain-Rust kinematics of the holonomic robot (thesis §2.3), shared by chapters 3 and 5:
//! the smooth (sinc) form of the exact discretisation (2.47)–(2.48), its inverse, and the
//! mecanum wheel speeds (2.46). The `#[nmpc_model]` modules cannot call these (a model
//! module is self-contained), so they serve as independent oracles in tests and as the
//! helpers of the scenario code (wheel-speed series, reference controls).

use nmpc::sinc;

use super::holonomic;

/// The planar block of R_e (2.48) in smooth form: with h = τu₃/2 and m = x₃ + h,
///
/// ```text
/// (sin(x₃+τu₃) − sin x₃)/u₃ = τ sinc(h) cos m,   (cos(x₃+τu₃) − cos x₃)/u₃ = −τ sinc(h) sin m,
/// ```
///
/// so R_e = τ·sinc(h)·R(m) with the rotation R(m) = [[cos m, −sin m], [sin m, cos m]].
/// Returns `(τ sinc(h), m)`.
pub fn displacement_scale_and_angle(tau: f64, x3: f64, u3: f64) -> (f64, f64) {
    let h = 0.5 * tau * u3;
    (tau * sinc(h), x3 + h)
}

/// One step of the exact discretisation (2.47), `x⁺ = x + R_e(τ, x₃, u₃) u`, in the sinc
/// form of [`displacement_scale_and_angle`] (finite and smooth at u₃ = 0, where it is the
/// limit printed below (2.48)).
pub fn exact_step(tau: f64, x: [f64; 3], u: [f64; 3]) -> [f64; 3] {
    let (k, m) = displacement_scale_and_angle(tau, x[2], u[2]);
    let (s, c) = m.sin_cos();
    [
        x[0] + k * (c * u[0] - s * u[1]),
        x[1] + k * (s * u[0] + c * u[1]),
        x[2] + tau * u[2],
    ]
}

/// The controls (u₁, u₂) that move the robot by the planar displacement `d` in one step
/// while it turns at u₃: the planar block of R_e(τ, x₃, u₃)⁻¹ applied to `d`,
/// `R(m)ᵀ d / (τ sinc(h))`.
///
/// This is the true inverse. The matrix printed as R_e⁻¹ in (3.9), (5.17) (and used by
/// (5.5)) is its transpose: `(u₃/4) [[S, C], [−C, S]] / sin²(h)` with the entries of (2.48),
/// whereas R_e⁻¹ = `(u₃/4) [[S, −C], [C, S]] / sin²(h)`, since S² + C² = 4 sin²(h).
///
/// Singular only where sinc(h) = 0, i.e. |τu₃| = 2π (a full turn within one step).
pub fn inverse_displacement(tau: f64, x3: f64, u3: f64, d: [f64; 2]) -> [f64; 2] {
    let (k, m) = displacement_scale_and_angle(tau, x3, u3);
    let (s, c) = m.sin_cos();
    [(c * d[0] + s * d[1]) / k, (-s * d[0] + c * d[1]) / k]
}

/// The wheel speeds u_w = H u / r of (2.46) in rad/s (the model's own path-constraint
/// function, called as plain Rust).
pub fn wheel_speeds(u: [f64; 3]) -> [f64; 4] {
    holonomic::wheel_speeds([0.0; 3], u, [0.0; holonomic::NP])
}

/// max_i |u_w,i|, the quantity (3.1) bounds by ū_w = 12 rad/s.
pub fn max_wheel_speed(u: [f64; 3]) -> f64 {
    wheel_speeds(u).iter().fold(0.0, |m, w| m.max(w.abs()))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The literal R_e of (2.48), valid for u₃ ≠ 0.
    fn literal_step(tau: f64, x: [f64; 3], u: [f64; 3]) -> [f64; 3] {
        holonomic::f(x, u, [tau, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0])
    }

    #[test]
    fn sinc_form_equals_the_literal_form_away_from_zero() {
        for &(x3, u3) in &[(0.7, 0.9), (-2.0, -3.0), (3.1, 0.2)] {
            let (x, u) = ([0.3, -0.2, x3], [0.8, -0.5, u3]);
            let (a, b) = (exact_step(0.2, x, u), literal_step(0.2, x, u));
            for i in 0..3 {
                assert!((a[i] - b[i]).abs() < 1e-14, "{a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn inverse_displacement_inverts_the_literal_map() {
        for &(x3, u3) in &[(0.7, 0.9), (-2.0, -3.0), (3.1, 1e-3)] {
            let d = [0.12, -0.07];
            let [u1, u2] = inverse_displacement(0.2, x3, u3, d);
            let next = literal_step(0.2, [0.0, 0.0, x3], [u1, u2, u3]);
            assert!((next[0] - d[0]).abs() < 1e-12 && (next[1] - d[1]).abs() < 1e-12);
        }
    }

    #[test]
    fn wheel_speeds_follow_the_mecanum_matrix() {
        // ‖H u‖_∞ = |u₁| + |u₂| + (a + b)|u₃| (§3.2), divided by r.
        let u = [0.3, -0.4, 0.5];
        let want = (0.3 + 0.4 + 0.428 * 0.5) / 0.127;
        assert!((max_wheel_speed(u) - want).abs() < 1e-12);
    }
}
