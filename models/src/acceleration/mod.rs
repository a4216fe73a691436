//! Chapter 4: acceleration-constrained regulation with an admissible set from the theory
//! of barriers.
//!
//! # Models
//! - [`double_integrator`]: the reduced fixed-orientation model (4.6), x = (x₁, x₂, x₄, x₅),
//!   u = (u₁, u₂), the prediction model of §4.5.2.
//! - [`robot`]: the acceleration-controlled model (2.45), x = (x₁, …, x₆), u = (u₁, u₂, u₃).
//!
//! Both are continuous (`#[dynamics(continuous, rk4_steps = 1)]`): the generated code
//! integrates the dynamics and the running cost (4.8) over each interval, so the OCP's
//! objective is J_T of (4.9) (exact dynamics; the cost quadrature error is Σqᵢuᵢ²τ⁵/80 per
//! interval, see [`double_integrator`]). τ = δ = 0.1 s, λ = 0.01, Q = I, R = λI.
//!
//! # The OCP (4.10)
//! [`RegulationSettings`] builds it: |uᵢ| ≤ āᵢ = 1 m/s², |xᵢ| ≤ x̄ᵢ = 1 m, |x_{i+3}| ≤ v̄ᵢ =
//! 1 m/s, and (4.10c) x(t) ∈ A as path constraints. A is the viability kernel of §4.2.3
//! (derived and proven in [`admissible`]): per axis
//! −x̄ ≤ x + v|v|/(2ā) ≤ x̄, |x| ≤ x̄, |v| ≤ v̄. An OCP constrains the states x₀..x_N only, and
//! x₀ is the measurement, so the rows are imposed on x₁..x_{N−1} as path constraints and
//! on x_N as terminal constraints, while their bounds on x₀ are left open (a measurement
//! that rounding puts a hair outside the set must not make the problem infeasible).
//!
//! ## Between the samples
//! (4.10c) asks x(t) ∈ A for all t, the OCP checks the samples. Under a control held over
//! a step of length τ, s(t) = x + v|v|/(2ā) has ṡ = v(1 + u/ā) ≥ 0 while v > 0 and ṡ ≤ 0
//! while v < 0, so on a step where v keeps its sign s and x are monotone and their extremes
//! are the samples; where v changes sign (say from + to −) the largest s and x are both the
//! peak position x(t_c) = s(t_c). [`admissible`] bounds that peak by the samples'
//! limit plus ε = āτ²σ⁵/2 (σ = (√5 − 1)/2; ε = 4.51·10⁻⁴ m for ā = 1, τ = 0.1 s). So
//! [`Tightening::IntersampleBound`] (the default) imposes the rows with x̄ − ε on x₁..x_N:
//! every predicted *continuous* trajectory then lies in A. Velocities are linear over a
//! step and need no margin; the position bounds |x| ≤ x̄ are implied by the tightened rows.
//! The closed loop checks the claim at 100 fine instants per step
//! ([`plant`]; the grid error is 1.25·10⁻⁷ m).
//!
//! The price is the controller's set of initial states: A_ε = A(x̄ − ε), a shell of 0.45 mm
//! smaller than A along the barrier. Starting in A \ A_ε is infeasible (from there s cannot
//! decrease before the motion toward the wall has stopped), which the OCP reports as a
//! status. [`Tightening::None`] imposes A itself and is kept for comparison: its
//! continuous trajectories may leave A by at most ε.
//!
//! ## Recursive feasibility of the sampled problem
//! A_ε is invariant for the *sampled* system when x̄ − ε ≥ 3āτ²/4 and v̄ ≥ āτ: from
//! (x, v) ∈ A_ε with v > 0, hold u = −ā if v ≥ āτ (s stays constant, x moves toward it);
//! if 0 < v < āτ, hold u = −ā when x ≥ −(x̄ − ε) + āτ² (v reverses; the peak is s, and the
//! lower row at the end sample is s − ā(τ − v/ā)² ≥ x − āτ²) and u = −v/τ otherwise (the
//! axis stops at the sample, x + vτ/2 ≤ −(x̄ − ε) + 3āτ²/2 ≤ x̄ − ε); mirror for v < 0.
//! Hence the shifted optimal sequence completed by this control is feasible for the next
//! OCP (tested on a grid of states).
//!
//! # Stability certificate (§4.5.1)
//! The thesis reports T̂ = 2.45 s from (4.20). The chapter's [`certificate`] finds
//! T̂ = 8.04 s with (4.16) as printed and 9.86 s with the derived (valid) Part I; the
//! printed Part I is not a bound of the maneuver's cost (see
//! [`certificate`]). The runs use N = 25 (T = 2.5 s, the thesis'
//! horizon, not certified by either reading: α_{2.5,0.1} < 0) and one run uses N = 81
//! (T = 8.1 s ≥ 8.04 s, certified by the printed formulas); every run records α_{T,δ} of both
//! readings and checks the relaxed Lyapunov inequality (2.42) along the closed loop with
//! the monitor of `nmpc_certify` (V_T(x_{n+1}) ≤ V_T(x_n) − α∫₀^δ ℓ, ∫₀^δ ℓ being the
//! integrated running cost of the applied control, the model's stage cost).
//!
//! # The 6-state model
//! With the thesis' x̄₃ = x̄₆ = 0 ([`Orientation::Fixed`]), x₃ = x₆ = 0 are state bounds on
//! x₁..x_N, which forces u₃ = 0, and the model is (4.6) exactly (tested: same
//! trajectories and value function as the reduced model). The Riccati backend solves
//! these equality bounds as equality rows (see [`run_robot`]).
//!
//! [`Orientation::Free`] lifts the restriction (the thesis' future work, §4.6), with
//! bounds |x₃| ≤ x̄₃, |x₆| ≤ ω̄, |u₃| ≤ ū₃. Its admissible set is not known in closed form;
//! the controller imposes an inner approximation S instead:
//! ‖(x₄, x₅)‖₂ ≤ ρ ≤ v̄, the orientation axis (x₃, x₆) in its own kernel (deceleration
//! ū₃), and the world-frame axes (xᵢ, ẋᵢ) in the kernel for the deceleration
//! a_w = (ā − ω̄ρ)/√2. S is viable: brake the rotation at ū₃ and each world axis at a_w;
//! the world acceleration is ẇ = R(x₃)(u + x₆Jv) (J the rotation by π/2), so the body
//! control u = R(x₃)ᵀẇ − x₆Jv has |uᵢ| ≤ ‖ẇ‖₂ + |x₆|‖v‖₂ ≤ √2a_w + ω̄ρ = ā, the body
//! speeds satisfy |vᵢ| ≤ ‖v‖₂ = ‖w‖₂ ≤ ρ (‖w‖ only decreases), and each world axis stops at
//! its (admissible) braking position. That argument is in continuous time; the intersample
//! bound does not carry over (the world acceleration is not constant over a step), so
//! this variant is not certified between samples: the run checks X at the fine instants.
//!
//! # Cases
//! [`cases`]: the four initial states of [`INITIAL_CONDITIONS`] at N = 25; the untightened
//! controller from [`BARRIER_START`] (on the barrier of A, outside A_ε); the first state at
//! N = 81; the 6-state model with fixed orientation from
//! the second state; and the free-orientation run from [`FREE_ORIENTATION_START`].

pub mod admissible;
pub mod certificate;
mod controller;
mod double_integrator_model;
pub mod plant;
mod robot_model;
mod scenarios;

pub use controller::{FreeOrientation, Orientation, RegulationSettings, Tightening};
pub use double_integrator_model::double_integrator;
pub use robot_model::robot;
pub use scenarios::{
    certified_alphas, metric, run_reduced, run_reduced_with, run_robot, run_robot_with,
    BARRIER_START, CONVERGENCE_RADIUS, FREE_ORIENTATION_START, INITIAL_CONDITIONS, PLANT_SUBSTEPS,
    SCENARIO, SCENARIO_ROBOT,
};

use crate::Case;

/// The thesis' free-orientation limits for [`Orientation::Free`] are not printed; these are
/// ours: x̄₃ = π/4, ω̄ = 0.25 rad/s, ū₃ = 0.5 rad/s², ρ = 1 m/s (so a_w = 0.53 m/s²).
pub const FREE_ORIENTATION: FreeOrientation = FreeOrientation {
    angle: std::f64::consts::FRAC_PI_4,
    rate: 0.25,
    angular_acceleration: 0.5,
    speed_radius: 1.0,
};

/// ū₃ of the fixed-orientation runs (unused by the optimum, since x₆ ≡ 0 forces u₃ = 0).
pub const FIXED_ORIENTATION: Orientation = Orientation::Fixed {
    angular_acceleration: 1.0,
};

/// Embeds a reduced-model state (x₁, x₂, x₄, x₅) in the 6-state model with x₃ = x₆ = 0.
pub fn embed(x: [f64; 4]) -> [f64; 6] {
    [x[0], x[1], 0.0, x[2], x[3], 0.0]
}

/// The chapter's closed-loop cases (see the module docs).
pub fn cases() -> Vec<Case> {
    let thesis = RegulationSettings::thesis();
    let mut cases = Vec::new();
    for x0 in INITIAL_CONDITIONS {
        cases.push(Case::new(
            SCENARIO,
            format!("x0 = {x0:?}, N = 25"),
            move |length| run_reduced(&thesis, x0, length),
        ));
    }
    let untightened = RegulationSettings {
        tightening: Tightening::None,
        ..thesis
    };
    let x0 = BARRIER_START;
    cases.push(Case::new(
        SCENARIO,
        format!("x0 = {x0:?} (on the barrier), N = 25, untightened"),
        move |length| run_reduced(&untightened, x0, length),
    ));
    let certified = thesis.with_horizon(81);
    let x0 = INITIAL_CONDITIONS[0];
    cases.push(Case::new(
        SCENARIO,
        format!("x0 = {x0:?}, N = 81 (T̂ of the printed formulas)"),
        move |length| run_reduced(&certified, x0, length),
    ));
    let x0 = embed(INITIAL_CONDITIONS[1]);
    cases.push(Case::new(
        SCENARIO_ROBOT,
        format!("fixed orientation, x0 = {x0:?}"),
        move |length| run_robot(&thesis, &FIXED_ORIENTATION, x0, length),
    ));
    cases.push(Case::new(
        SCENARIO_ROBOT,
        format!("free orientation, x0 = {FREE_ORIENTATION_START:?}"),
        move |length| {
            run_robot(
                &thesis,
                &Orientation::Free(FREE_ORIENTATION),
                FREE_ORIENTATION_START,
                length,
            )
        },
    ));
    cases
}
