//! Chapter 3: point stabilisation of the holonomic robot without terminal ingredients.
//!
//! # What is implemented
//! - [`holonomic`]: the exact discretisation (2.47)–(2.48) written literally (the division
//!   by u₃ is removed by the code generator, see the model's docs), the running cost (3.2)
//!   with Q, R and τ as run-time parameters, and the mecanum wheel speeds H u / r (2.46)
//!   as path constraints with the Summit-XL-Steel data (r = 0.127 m, a = 0.223 m,
//!   b = 0.205 m). [`kinematics`] has the same kinematics in plain Rust (sinc form, the
//!   true R_e⁻¹) for tests and scenario code.
//! - [`setup`]: the OCP (3.3)–(3.4): J_N = Σ_{k=0}^{N−1} ℓ(x_k, u_k), no terminal cost,
//!   x_k ∈ X = [−2, 2]² × [−π, π] for k = 1..N, |H u_k / r| ≤ ū_w = 12 rad/s (3.1).
//! - [`table`]: Table 3.1, V₂(x₀)/ℓ*(x₀) with ℓ*(x₀) = min_u ℓ(x₀, u) = ‖x₀‖²_Q (u = 0 is
//!   admissible), and the search for weights that reproduce it.
//! - [`closed_loop`]: the closed loops of §3.5.1 until ‖x(n)‖ ≤ 0.05, with the wheel-speed
//!   series, the value function, the relaxed Lyapunov inequality (2.37) checked by
//!   `nmpc_certify::monitor` against Theorem 3.1's certified α₂, and the sweeps of
//!   Figs. 3.3–3.4 ([`cases`]).
//!
//! # Choices where the thesis is silent or inconsistent
//! - **Weights.** The thesis does not print Q and R. [`Weights::table_3_1`] uses
//!   Q = diag(1, 1, 2), R = λQ with λ = 0.05 (r_i/q_i = λ): V₂/ℓ* = 1.987687 on the axes
//!   and 1.988739 on the diagonals, i.e. 1.9877 / 1.9887 as printed (q₃/q₁ in about
//!   [1.98, 2.26] works; Q = I gives 1.9893 on the diagonals). These weights violate the
//!   first inequality of (3.6), r₁ ≤ λq₁/2 (0.05 > 0.025), while r₃ ≤ λq₃ holds; they
//!   satisfy (3.6) with λ = 0.1.
//! - **No weights satisfying (3.6) with λ = 0.05 reproduce Table 3.1.** V₂ is
//!   non-decreasing in R (the cost is, for every control sequence) and ℓ* does not depend
//!   on R, so both ratios are largest at the boundary r₁ = r₂ = λq₁/2, r₃ = λq₃
//!   ([`Weights::assumption_3_6`]), which leaves the single ratio q₃/q₁. Along it the axis
//!   ratio increases with q₃/q₁ towards the pure-rotation value 1 + λ/(λ + τ²) =
//!   1.98765432 but stays below 1.98764 up to q₃/q₁ = 100 (it needs ≥ 1.98765 to print as
//!   1.9877), while the diagonal ratio peaks at 1.98865 near q₃/q₁ = 0.7, where the axis
//!   ratio is 1.9857.
//! - **Orientation.** X bounds x₃ to [−π, π] as a box (no angle wrapping), so the initial
//!   conditions with x₃ = π lie on its boundary and the robot turns through the negative
//!   angles, as in Fig. 3.2.
//! - **Convergence** is ‖x(n)‖₂ ≤ 0.05 on the whole state (orientation in rad included),
//!   the criterion of §3.5.
//! - **Certificate.** The monitor checks (2.37) with the α₂ that Theorem 3.1 certifies for
//!   the set-up's λ and τ at the admissible maneuver length that maximises it (for the
//!   thesis set-up k_m = 161 ≥ ⌈t̄_m/τ⌉ = 141, so α₂ = ᾱ₂ = 321/25921 of (3.18)). Strictly
//!   the certificate needs (3.6), which the fitted weights meet only with λ = 0.1
//!   (ᾱ₂ = 0.00622, a weaker requirement than the one checked).
//! - **Sweeps.** The thesis does not print the sampling times of Fig. 3.4 (right); we use
//!   [`SWEEP_TAUS`]. Convergence times are to ‖x‖ ≤ 0.05, and every run also reports the
//!   decay rate of V so that times to other levels of V can be compared.
//! - **QP backend.** [`RiccatiQp`] (every control is penalised) at its default settings.

mod holonomic_model;

pub mod certificate;
pub mod closed_loop;
pub mod kinematics;
pub mod setup;
pub mod table;

pub use closed_loop::{run, RunOptions, CONVERGENCE_RADIUS};
pub use holonomic_model::holonomic;
pub use setup::{Setup, Weights};
pub use table::{
    table_3_1, EXPERIMENT_INITIAL_CONDITIONS, INITIAL_CONDITIONS, TABLE_3_1, TABLE_3_2,
};

use crate::{Case, RunLength, ScenarioError, ScenarioRun};
use nmpc::{RiccatiQp, RiccatiSettings};

/// Scenario of the eight closed loops of §3.5.1 (Table 3.1, Figs. 3.2–3.3 left).
pub const SCENARIO: &str = "ch3-point-stabilisation";
/// Scenario of the simulated analogue of the experiments of §3.5.2 (Table 3.2): the same
/// controller from the experiments' measured initial states.
pub const EXPERIMENTS: &str = "ch3-experiments";
/// Scenario of the horizon sweeps of Figs. 3.3 (right, λ = 0.05) and 3.4 (left, λ = 1).
pub const HORIZON_SWEEP: &str = "ch3-horizon-sweep";
/// Scenario of the sampling-time sweep of Fig. 3.4 (right).
pub const SAMPLING_SWEEP: &str = "ch3-sampling-sweep";

/// The horizons of Figs. 3.3 (right) and 3.4 (left).
pub const SWEEP_HORIZONS: [usize; 5] = [2, 3, 5, 10, 20];
/// The weight ratios of Figs. 3.3 (right) and 3.4 (left).
pub const SWEEP_LAMBDAS: [f64; 2] = [0.05, 1.0];
/// The sampling times of our Fig. 3.4 (right) (the thesis does not print its values).
pub const SWEEP_TAUS: [f64; 5] = [0.0125, 0.025, 0.05, 0.1, 0.2];
/// The initial condition of the sweeps, x₀ = (2, 2, π).
pub const SWEEP_X0: [f64; 3] = INITIAL_CONDITIONS[4];

/// Closed-loop steps of a [`RunLength::Short`] run.
pub const SHORT_STEPS: usize = 60;

fn options(length: RunLength) -> RunOptions {
    RunOptions {
        max_steps: match length {
            RunLength::Full => RunOptions::default().max_steps,
            RunLength::Short => SHORT_STEPS,
        },
        ..RunOptions::default()
    }
}

/// Runs one closed loop with the Riccati QP backend.
fn run_case(
    setup: &Setup,
    x0: [f64; 3],
    scenario: &str,
    label: String,
    length: RunLength,
    table_value: Option<f64>,
) -> Result<ScenarioRun, ScenarioError> {
    run::<RiccatiQp>(
        setup,
        x0,
        scenario,
        label,
        &options(length),
        RiccatiSettings::default(),
        table_value,
    )
}

/// The chapter's closed loops: the eight initial conditions of Table 3.1, the simulated
/// analogue of the experiments (Table 3.2: the measured initial states; the thesis'
/// figures there are measured on the robot, ours are simulated), the horizon
/// sweeps (N ∈ {2, 3, 5, 10, 20}, λ ∈ {0.05, 1}) and the sampling-time sweep
/// (τ ∈ [`SWEEP_TAUS`], N = 2, λ = 0.05), the sweeps from x₀ = (2, 2, π).
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for (i, &x0) in INITIAL_CONDITIONS.iter().enumerate() {
        cases.push(Case::new(SCENARIO, table::label(x0), move |length| {
            let label = table::label(x0);
            run_case(
                &Setup::thesis(),
                x0,
                SCENARIO,
                label,
                length,
                Some(TABLE_3_1[i]),
            )
        }));
    }
    for (i, &x0) in EXPERIMENT_INITIAL_CONDITIONS.iter().enumerate() {
        let label = format!("x0 = ({}, {}, {})", x0[0], x0[1], x0[2]);
        cases.push(Case::new(EXPERIMENTS, label.clone(), move |length| {
            run_case(
                &Setup::thesis(),
                x0,
                EXPERIMENTS,
                label.clone(),
                length,
                Some(TABLE_3_2[i]),
            )
        }));
    }
    for &lambda in &SWEEP_LAMBDAS {
        for &n in &SWEEP_HORIZONS {
            let label = format!("N = {n}, λ = {lambda}");
            cases.push(Case::new(HORIZON_SWEEP, label.clone(), move |length| {
                let setup = Setup::sweep(n, lambda, 0.025);
                run_case(&setup, SWEEP_X0, HORIZON_SWEEP, label.clone(), length, None)
            }));
        }
    }
    for &tau in &SWEEP_TAUS {
        let label = format!("τ = {tau} s");
        cases.push(Case::new(SAMPLING_SWEEP, label.clone(), move |length| {
            let setup = Setup::sweep(2, 0.05, tau);
            run_case(
                &setup,
                SWEEP_X0,
                SAMPLING_SWEEP,
                label.clone(),
                length,
                None,
            )
        }));
    }
    cases
}
