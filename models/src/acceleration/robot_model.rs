use nmpc::prelude::*;

/// The acceleration-controlled kinematic model (2.45) of the holonomic robot in its full
/// 6-state form.
///
/// State x = (x₁, x₂, x₃, x₄, x₅, x₆): world position (m), orientation (rad) and the
/// body-frame speeds (m/s, m/s, rad/s); control u = (u₁, u₂, u₃): body-frame accelerations
/// (m/s², m/s², rad/s²); parameters p = (a₁, a₂, ū₃), the decelerations that the
/// admissible-set rows assume (see below).
///
/// - Dynamics (2.45): ẋ = [0 R(x₃); 0 0]x + [0; I]u with R(x₃) of (2.44), i.e.
///   ẋ₁ = cos x₃·x₄ − sin x₃·x₅, ẋ₂ = sin x₃·x₄ + cos x₃·x₅, ẋ₃ = x₆, ẋ₄₅₆ = u;
///   one RK4 step per interval (exact when x₃ ≡ 0, where the model is (4.6); with a free
///   orientation the local error is of order (x₆τ)⁵, below 10⁻⁸ for |x₆| ≤ 1 rad/s).
/// - Running cost (4.8) extended to all six states: Q = I₆, R = λI₃, λ = 0.01 (the thesis
///   prints no weights; Proposition 2's q_{i+3} = qᵢ, rᵢ = λqᵢ, extended to i = 3). With the
///   orientation fixed (x₃ = x₆ = u₃ = 0) this is the cost of the reduced model exactly.
/// - Path and terminal rows (g₁..g₁₁):
///   - g₁..g₄: the admissible-set rows of §4.2.3 as in the reduced model (see
///     [`crate::acceleration::double_integrator`]) for the axes (x₁, x₄) and (x₂, x₅) with
///     decelerations a₁ = p₀, a₂ = p₁: the thesis' rows, which use the body speeds x₄, x₅
///     because with x₃ ≡ 0 they are the world speeds.
///   - g₅..g₈: the same rows for the *world-frame* axes (x₁, ẋ₁) and (x₂, ẋ₂), with ẋ₁, ẋ₂
///     from the dynamics, for a free orientation.
///   - g₉, g₁₀: the same pair for the orientation axis (x₃, x₆) with deceleration ū₃ = p₂
///     (the rotation's own admissible set, for |x₃| ≤ x̄₃, |x₆| ≤ x̄₆).
///   - g₁₁ = x₄² + x₅², for a bound on the body speed's Euclidean norm.
///
///   Which rows are bounded is the controller's choice
///   ([`crate::acceleration::Orientation`]); rows without bounds are dropped from the QPs
///   and their multipliers are zero. The fixed orientation bounds g₁..g₄ (and fixes
///   x₃ = x₆ = 0 by state bounds): these are the rows of §4.2.3 literally. The world rows
///   g₅..g₈ describe the same set when x₃ ≡ 0, but their second derivatives couple x₃ with
///   x₄, x₅ (∂²ẋ₁/∂x₃² = −ẋ₁, …) for no benefit there. The free-orientation variant bounds
///   g₅..g₁₁ with reduced world decelerations, an inner approximation of the admissible
///   set derived in the chapter module.
#[nmpc_model]
pub mod robot {
    /// Number of states (x₁..x₆).
    pub const NX: usize = 6;
    /// Number of controls (u₁, u₂, u₃).
    pub const NU: usize = 3;
    /// Number of parameters (a₁, a₂, ū₃).
    pub const NP: usize = 3;
    /// Number of path (and terminal) constraint rows.
    pub const NG: usize = 11;
    /// RK4 steps per sampling interval.
    pub const RK4_STEPS: usize = 1;
    /// λ = rᵢ/qᵢ (§4.5.2).
    pub const LAMBDA: f64 = 0.01;
    /// State weights (q₁..q₆), q_{i+3} = qᵢ.
    pub const Q: [f64; NX] = [1.0, 1.0, 1.0, 1.0, 1.0, 1.0];
    /// Control weights (r₁, r₂, r₃) = λ(q₁, q₂, q₃).
    pub const R: [f64; NU] = [LAMBDA * 1.0, LAMBDA * 1.0, LAMBDA * 1.0];

    /// The world-frame velocity (ẋ₁, ẋ₂) = R(x₃)(x₄, x₅) of (2.43)-(2.44).
    pub fn world_velocity(x: [f64; NX]) -> [f64; 2] {
        let c = x[2].cos();
        let s = x[2].sin();
        [c * x[3] - s * x[4], s * x[3] + c * x[4]]
    }

    /// ẋ = [0 R(x₃); 0 0]x + [0; I]u, eq. (2.45).
    #[dynamics(continuous, rk4_steps = RK4_STEPS)]
    pub fn f(x: [f64; NX], u: [f64; NU], _p: [f64; NP]) -> [f64; NX] {
        let w = world_velocity(x);
        [w[0], w[1], x[5], u[0], u[1], u[2]]
    }

    /// ℓ(x, u) = ‖x‖²_Q + ‖u‖²_R, eq. (4.8) with x* = 0.
    #[stage_cost]
    pub fn l(x: [f64; NX], u: [f64; NU], _p: [f64; NP]) -> f64 {
        let mut s = 0.0;
        for i in 0..NX {
            s += Q[i] * x[i] * x[i];
        }
        for i in 0..NU {
            s += R[i] * u[i] * u[i];
        }
        s
    }

    /// (g⁺, g⁻) of one axis: x + max(v, 0)²/(2a) and x − min(v, 0)²/(2a).
    pub fn braking_limits(x: f64, v: f64, a: f64) -> [f64; 2] {
        let square = v * v;
        let signed_square = v * v.abs();
        [
            x + (square + signed_square) / (4.0 * a),
            x - (square - signed_square) / (4.0 * a),
        ]
    }

    /// The rows g₁..g₁₁ of a state (see the model's documentation).
    pub fn rows(x: [f64; NX], p: [f64; NP]) -> [f64; NG] {
        let body_first = braking_limits(x[0], x[3], p[0]);
        let body_second = braking_limits(x[1], x[4], p[1]);
        let w = world_velocity(x);
        let world_first = braking_limits(x[0], w[0], p[0]);
        let world_second = braking_limits(x[1], w[1], p[1]);
        let turn = braking_limits(x[2], x[5], p[2]);
        [
            body_first[0],
            body_first[1],
            body_second[0],
            body_second[1],
            world_first[0],
            world_first[1],
            world_second[0],
            world_second[1],
            turn[0],
            turn[1],
            x[3] * x[3] + x[4] * x[4],
        ]
    }

    /// The rows on x₀..x_{N−1}.
    #[path_constraint]
    pub fn g(x: [f64; NX], _u: [f64; NU], p: [f64; NP]) -> [f64; NG] {
        rows(x, p)
    }

    /// The rows on x_N.
    #[terminal_constraint]
    pub fn g_terminal(x: [f64; NX], p: [f64; NP]) -> [f64; NG] {
        rows(x, p)
    }
}
