//! Chapter 5: model predictive path following with an augmented path state.
//!
//! # What is implemented
//! - [`augmented`]: the augmented system (2.52)–(2.54), z = (x, θ), w = (u, v), with the
//!   exact discretisation written literally, and the running cost (5.4) with the
//!   reference control (5.5). The path enters as run-time parameters (a local polynomial
//!   per stage), so one generated model follows any path.
//! - [`reference`](mod@reference) and [`fit`]: the paths (the sinusoid (5.22) and the via-point polyline
//!   (5.23), both from [`certificate`]) and their polynomial
//!   approximations, refitted at every sample: per stage for the sinusoid, the thesis'
//!   regression (5.24) over the next M = N points with Δθ = v̄τ for the via points.
//! - [`setup`]: the OCP (5.8) with Z = X × [θ̄, 0], W = U × [0, v̄], v̄ from (5.6)
//!   ([`certificate::v_bar`]: 0.4 for the sinusoid, 2 for the square).
//! - [`closed_loop`]: closed loops from θ₀ = argmin_θ ‖x₀ − p(θ)‖ until θ = 0 is reached,
//!   with the tracking error against the true path, the path-approximation error, V_N and
//!   the relaxed Lyapunov inequality (monitor), and Proposition 4's k_m, k_n and N̂.
//!
//! # Choices where the thesis is silent or inconsistent
//! - **State set of the sinusoid.** The printed X = [−8, 2] × [−2, 2] × ℝ does not
//!   contain the path (x₁ ∈ [−15, 0], |x₂| ≤ 10): we use X = [−16, 2] × [−11, 11] × ℝ.
//! - **The square.** The caption of Fig. 5.5 ends the path at (−5, 0, 0), outside
//!   X = [−3, 3]² × S. We keep X and take the square with corners (±2, ±2), traversed
//!   counter-clockwise from (−2, −2) back to it (θ̄ = −16, as printed; p(0) = (−2, −2, 0)).
//!   On a closed path the nearest parameter is ambiguous at the start/end corner; ties go
//!   to the smallest θ, so the whole path is followed.
//! - **Objective.** (5.7) sums ℓ over j = 0..N, which needs a control w(N) that the OCP
//!   does not have; we sum j = 0..N−1 as in (3.3), and apply the first control w*(0) (the
//!   printed μ_N = w*(1) is read as the first element of the sequence).
//! - **Reference control.** (5.5) evaluates R_e⁻¹ at u₃ itself; its third row gives
//!   u₃,ref = p₃′(θ)v, so R_e⁻¹ is evaluated there (the angular speed that follows the
//!   path's orientation) and at the robot's orientation x₃ (as printed). It is the true
//!   inverse in its smooth sinc form; the matrix printed below (3.9)/(5.17) is its
//!   transpose, which moves a rotated robot in the wrong direction (tested).
//! - **Orientation error** x₃ − p₃(θ) is not wrapped (the orientation is unbounded, S or ℝ).
//! - **Path polynomials.** Degree 5 (the model's `DEGREE`; the thesis leaves m open). For
//!   the sinusoid, one polynomial per stage k, fitted to the true path over the window
//!   θ_k ∈ [θ(n), θ(n) + k v̄τ] that an admissible prediction can reach: the approximation
//!   error is at most 1.1e-5 m, three orders below the 1e-2 m tracking requirement. For the
//!   square, the regression (5.24) uses θ_i = θ(n) + iΔθ for i = 0..M−1 (the printed
//!   i = 1..M leaves out the current point), which covers exactly the stages that carry a
//!   cost; its polynomials cut the corners by up to 0.27 m, the error the thesis attributes
//!   "in part" to the regression. Both paths are extended beyond θ = 0 for the fits
//!   (analytically, resp. along the last segment); the OCP keeps θ ≤ 0.
//! - **Solver.** Full SQP steps (see [`closed_loop::settings`]), Riccati QP backend.
//! - **Certificate.** k_m uses the distance from X to the *nearest* path point (what the
//!   maneuver of Proposition 4 covers) for our X; k_n = ⌈|θ̄|/(τv̄)⌉ with v̄ from (5.6)
//!   (188 and 80, the thesis prints 40 for both); N̂ is found in exact arithmetic, where
//!   α_N = 0 exactly for N ≤ k_m + 1. For the sinusoid this gives k_m = 27 (as printed)
//!   and N̂ = 29, one more than the N = 28 the thesis uses; for the square k_m = 16, N̂ = 19.

mod augmented_model;

pub mod certificate;
pub mod closed_loop;
pub mod fit;
pub mod reference;
pub mod setup;

pub use augmented_model::augmented;
pub use closed_loop::{run, RunOptions, ThesisFigures};
pub use fit::LocalPolynomial;
pub use reference::{Approximation, Approximator, Path};
pub use setup::{Setup, Weights};

use std::f64::consts::PI;

use crate::{Case, RunLength, ScenarioError, ScenarioRun};
use nmpc::RiccatiQp;

/// Scenario of the sinusoid (5.22), Figs. 5.3–5.4.
pub const SINUSOID: &str = "ch5-sinusoid";
/// Scenario of the via points on a square (5.23)–(5.24), Fig. 5.5.
pub const SQUARE: &str = "ch5-square";

/// Our four initial robot states for the sinusoid (the thesis does not print those of
/// Fig. 5.3): off the path on both sides, with orientation errors up to π.
pub const SINUSOID_INITIAL_STATES: [[f64; 3]; 4] = [
    [-14.0, -2.0, 0.0],
    [-12.0, 9.0, PI],
    [-6.0, -6.0, -PI / 4.0],
    [-2.0, -6.0, PI / 2.0],
];

/// Our four initial robot states for the square (one is shown in Fig. 5.5): near the
/// start corner and near three different sides.
pub const SQUARE_INITIAL_STATES: [[f64; 3]; 4] = [
    [-2.5, -2.5, 0.0],
    [0.0, -1.0, PI / 2.0],
    [2.5, 1.0, 0.0],
    [-1.0, 2.8, -PI / 2.0],
];

/// The thesis' figures for the sinusoid: k_m = 27, k_n = 40, N = 28, tracking ≤ 1e-2 m.
pub const SINUSOID_THESIS: ThesisFigures = ThesisFigures {
    k_m: 27.0,
    k_n: 40.0,
    n_hat: 28.0,
    tracking: Some(1e-2),
    on_path_tolerance: 1e-2,
};

/// The thesis' figures for the square: k_m = 34, k_n = 40, N = 35. The thesis gives no
/// tracking bound; the robot counts as on the path within 0.3 m, about the largest
/// distance between the degree-5 regression polynomial and the square's corners (0.27 m).
pub const SQUARE_THESIS: ThesisFigures = ThesisFigures {
    k_m: 34.0,
    k_n: 40.0,
    n_hat: 35.0,
    tracking: None,
    on_path_tolerance: 0.3,
};

/// Closed-loop steps of a [`RunLength::Short`] run.
pub const SHORT_STEPS: usize = 30;

/// A label such as `"x0 = (-14, -2, 0)"`.
pub fn label(x0: [f64; 3]) -> String {
    format!("x0 = ({}, {}, {:.4})", x0[0], x0[1], x0[2])
}

fn run_case(
    setup: Result<Setup, ScenarioError>,
    x0: [f64; 3],
    scenario: &str,
    thesis: &ThesisFigures,
    length: RunLength,
) -> Result<ScenarioRun, ScenarioError> {
    let options = RunOptions {
        max_steps: match length {
            RunLength::Full => RunOptions::default().max_steps,
            RunLength::Short => SHORT_STEPS,
        },
        ..RunOptions::default()
    };
    run::<RiccatiQp>(
        &setup?,
        x0,
        scenario,
        label(x0),
        &options,
        Default::default(),
        thesis,
    )
}

/// The chapter's closed loops: four initial states for each path, with the Riccati QP
/// backend.
pub fn cases() -> Vec<Case> {
    let mut cases = Vec::new();
    for &x0 in &SINUSOID_INITIAL_STATES {
        cases.push(Case::new(SINUSOID, label(x0), move |length| {
            run_case(Setup::sinusoid(), x0, SINUSOID, &SINUSOID_THESIS, length)
        }));
    }
    for &x0 in &SQUARE_INITIAL_STATES {
        cases.push(Case::new(SQUARE, label(x0), move |length| {
            run_case(Setup::square(), x0, SQUARE, &SQUARE_THESIS, length)
        }));
    }
    cases
}
