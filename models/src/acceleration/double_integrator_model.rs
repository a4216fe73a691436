use nmpc::prelude::*;

/// The reduced fixed-orientation model (4.6) of the acceleration-controlled holonomic
/// robot: two independent double integrators.
///
/// State x = (x₁, x₂, x₄, x₅) (positions in m, speeds in m/s; the thesis keeps the indices
/// of the 6-state model (2.45), so `x[2]` is x₄), control u = (u₁, u₂) (accelerations in
/// m/s²), parameters p = (ā₁, ā₂), the acceleration limits of (4.2), which the admissible-set
/// constraints need (they are the same numbers as the run-time control bounds; see
/// [`crate::acceleration::RegulationSettings`]).
///
/// - Dynamics (4.6): ẋ = (x₄, x₅, u₁, u₂), continuous, discretised by one classical RK4
///   step per interval. The system matrix is nilpotent (A² = 0) and the solution is a
///   quadratic polynomial in t for a constant control, so one RK4 step reproduces the exact
///   flow x₁⁺ = x₁ + τx₄ + τ²u₁/2, x₄⁺ = x₄ + τu₁ (to rounding; tested).
/// - Running cost (4.8) with x* = 0: ℓ = Σ qᵢxᵢ² + Σ rᵢuᵢ², integrated over each interval
///   (4.9) by the same RK4 step (as a quadrature state). This is *not* exact: the position
///   is quadratic in t, so ℓ is quartic and RK4's Simpson-like weights, evaluated at RK4's
///   intermediate states, overestimate the integral by exactly Σᵢ qᵢuᵢ²h⁵/80 per step of
///   length h (i = 1, 2: the position weights; the speed and control terms are
///   integrated exactly). With τ = 0.1 s and |u| ≤ 1 that is at most 1.25·10⁻⁷·qᵢ per
///   interval, against an interval cost of order 10⁻¹ away from the origin; tested against
///   the closed-form integral.
/// - Weights: the thesis prints none. Proposition 2 asks q₄ = q₁, q₅ = q₂ and
///   rᵢ = λqᵢ with λ = 0.01 (§4.5.2). We take q₁ = q₂ = 1, hence Q = I and R = 0.01·I.
///   The growth bound c(t) of (4.16) depends only on λ and the maneuver times, not on the
///   scale of qᵢ (the bound holds axis by axis), so this choice loses no generality for the
///   certificate.
/// - Admissible set of §4.2.3 (the viability kernel, see
///   [`crate::acceleration::admissible`]): per axis (x, v, ā),
///   `−x̄ ≤ x + v|v|/(2ā) ≤ x̄` with |x| ≤ x̄, |v| ≤ v̄. The model imposes it through the
///   one-sided pair
///   `g⁺ = x + max(v, 0)²/(2ā) ≤ x̄` and `g⁻ = x − min(v, 0)²/(2ā) ≥ −x̄`,
///   written as x ± (v² ± v|v|)/(4ā). For v ≥ 0 the first is the stopping position and the
///   second is the position bound; for v ≤ 0 the other way round; so the two describe
///   exactly the same set (tested against `acceleration::admissible`), but each function is
///   convex (g⁺) or concave (g⁻) and C¹, so the SQP's linearisations are outer
///   approximations and the constraint Hessians ν∇²g are positive semidefinite for the
///   multiplier sign of the active side, whereas the two-sided stopping-position form
///   mixes curvature signs. Row order: (g⁺₁, g⁻₁, g⁺₂, g⁻₂).
///   The same functions are the terminal constraint (the path constraints of an OCP act on
///   x₀..x_{N−1}; the terminal constraint adds x_N).
#[nmpc_model]
pub mod double_integrator {
    /// Number of states (x₁, x₂, x₄, x₅).
    pub const NX: usize = 4;
    /// Number of controls (u₁, u₂).
    pub const NU: usize = 2;
    /// Number of parameters (ā₁, ā₂).
    pub const NP: usize = 2;
    /// RK4 steps per sampling interval: one is exact for these dynamics.
    pub const RK4_STEPS: usize = 1;
    /// λ = rᵢ/qᵢ of Proposition 2 (§4.5.2).
    pub const LAMBDA: f64 = 0.01;
    /// State weights (q₁, q₂, q₄, q₅), with q₄ = q₁ and q₅ = q₂ (Proposition 2).
    pub const Q: [f64; NX] = [1.0, 1.0, 1.0, 1.0];
    /// Control weights (r₁, r₂) = λ(q₁, q₂).
    pub const R: [f64; NU] = [LAMBDA * 1.0, LAMBDA * 1.0];

    /// ẋ = (x₄, x₅, u₁, u₂), eq. (4.6).
    #[dynamics(continuous, rk4_steps = RK4_STEPS)]
    pub fn f(x: [f64; NX], u: [f64; NU], _p: [f64; NP]) -> [f64; NX] {
        [x[2], x[3], u[0], u[1]]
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

    /// (g⁺, g⁻) of one axis: x + max(v, 0)²/(2ā) and x − min(v, 0)²/(2ā).
    pub fn braking_limits(x: f64, v: f64, a: f64) -> [f64; 2] {
        let square = v * v;
        let signed_square = v * v.abs();
        [
            x + (square + signed_square) / (4.0 * a),
            x - (square - signed_square) / (4.0 * a),
        ]
    }

    /// The admissible-set rows of a state, (g⁺₁, g⁻₁, g⁺₂, g⁻₂).
    pub fn admissible_rows(x: [f64; NX], p: [f64; NP]) -> [f64; 4] {
        let first = braking_limits(x[0], x[2], p[0]);
        let second = braking_limits(x[1], x[3], p[1]);
        [first[0], first[1], second[0], second[1]]
    }

    /// The admissible set on x₁..x_{N−1} (and x₀, whose bounds the controller leaves
    /// open since x₀ is the measurement).
    #[path_constraint]
    pub fn g(x: [f64; NX], _u: [f64; NU], p: [f64; NP]) -> [f64; 4] {
        admissible_rows(x, p)
    }

    /// The admissible set on x_N.
    #[terminal_constraint]
    pub fn g_terminal(x: [f64; NX], p: [f64; NP]) -> [f64; 4] {
        admissible_rows(x, p)
    }
}
