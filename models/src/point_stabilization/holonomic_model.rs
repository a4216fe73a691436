use nmpc::prelude::*;

/// The holonomic robot of thesis chapter 3 as an `#[nmpc_model]`: the exact zero-order-hold
/// discretisation (2.47)–(2.48), the running cost (3.2) and the wheel speeds (2.46).
///
/// - State `x = (x₁, x₂, x₃)`: position (m) and orientation (rad).
/// - Control `u = (u₁, u₂, u₃)`: linear, lateral (m/s) and angular (rad/s) speed in the
///   robot frame.
/// - Parameters `p = (τ, q₁, q₂, q₃, r₁, r₂, r₃)`: the sampling time τ (s) and the diagonals
///   of `Q` and `R` in (3.2). They are run-time parameters so that the sweeps of
///   Figs. 3.3–3.4 (several τ, λ) run on one generated model.
///
/// The dynamics are written literally as printed, with the division by `u₃`. The code
/// generator's first e-graph pass rewrites the difference quotients into the equivalent
/// `τ·sinc(τu₃/2)·R(x₃ + τu₃/2)` form, so the generated kernels are finite and smooth at
/// `u₃ = 0` (where the literal Rust function below, called as plain Rust, is 0/0 = NaN).
#[nmpc_model]
pub mod holonomic {
    /// Number of run-time parameters: τ, q₁..q₃, r₁..r₃.
    pub const NP: usize = 7;
    /// Half the wheel base length a of the Summit-XL-Steel (§3.5), in m. The robot's data
    /// are kept here, in the model, and nowhere else: the chapter's certificate
    /// (`MecanumRobot::SUMMIT_XL_STEEL`) is built from these constants.
    pub const HALF_LENGTH: f64 = 0.223;
    /// Half the wheel base width b of the Summit-XL-Steel (m).
    pub const HALF_WIDTH: f64 = 0.205;
    /// a + b, the lever arm of the angular speed in the wheel speeds (2.46).
    pub const A_PLUS_B: f64 = HALF_LENGTH + HALF_WIDTH;
    /// Wheel radius r of the Summit-XL-Steel (m).
    pub const WHEEL_RADIUS: f64 = 0.127;
    /// Wheel-speed limit ū_w of the Summit-XL-Steel (rad/s), the bound of (3.1) on the
    /// path constraints [`wheel_speeds`] (imposed as run-time bounds by the OCP).
    pub const MAX_WHEEL_SPEED: f64 = 12.0;

    /// Exact discretisation (2.47)–(2.48): `x⁺ = x + R_e(τ, x₃, u₃) u` with
    /// `R_e = [[S, C, 0], [−C, S, 0], [0, 0, τ]]`, `S = (sin(x₃+τu₃) − sin x₃)/u₃`,
    /// `C = (cos(x₃+τu₃) − cos x₃)/u₃`.
    #[dynamics(discrete)]
    pub fn f(x: [f64; 3], u: [f64; 3], p: [f64; NP]) -> [f64; 3] {
        let tau = p[0];
        let s = ((x[2] + tau * u[2]).sin() - x[2].sin()) / u[2];
        let c = ((x[2] + tau * u[2]).cos() - x[2].cos()) / u[2];
        [
            x[0] + s * u[0] + c * u[1],
            x[1] - c * u[0] + s * u[1],
            x[2] + tau * u[2],
        ]
    }

    /// Running cost (3.2): `ℓ(x, u) = ‖x‖²_Q + ‖u‖²_R` with diagonal `Q`, `R`.
    #[stage_cost]
    pub fn l(x: [f64; 3], u: [f64; 3], p: [f64; NP]) -> f64 {
        let mut cost = 0.0;
        for i in 0..3 {
            cost += p[1 + i] * x[i] * x[i] + p[4 + i] * u[i] * u[i];
        }
        cost
    }

    /// Wheel speeds `u_w = H u / r` (2.46) of the mecanum-wheel robot, in rad/s; the
    /// control set (3.1) is `|u_w,i| ≤ ū_w`, imposed as run-time bounds on these four rows.
    #[path_constraint]
    pub fn wheel_speeds(_x: [f64; 3], u: [f64; 3], _p: [f64; NP]) -> [f64; 4] {
        [
            (u[0] - u[1] - A_PLUS_B * u[2]) / WHEEL_RADIUS,
            (u[0] + u[1] + A_PLUS_B * u[2]) / WHEEL_RADIUS,
            (u[0] - u[1] + A_PLUS_B * u[2]) / WHEEL_RADIUS,
            (u[0] + u[1] - A_PLUS_B * u[2]) / WHEEL_RADIUS,
        ]
    }
}
