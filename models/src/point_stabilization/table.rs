//! Table 3.1: V₂(x₀)/ℓ*(x₀) for the eight initial conditions of §3.5.1, and the search
//! for weights that reproduce it.

use std::f64::consts::PI;

use super::closed_loop::value_ratio;
use super::setup::{Setup, TightQp, Weights};
use crate::ScenarioError;

/// The eight initial conditions of §3.5.1 in the order of Table 3.1 (left column, then
/// right column): on the axes and on the diagonals of X, all with orientation π.
pub const INITIAL_CONDITIONS: [[f64; 3]; 8] = [
    [0.0, 2.0, PI],
    [0.0, -2.0, PI],
    [2.0, 0.0, PI],
    [-2.0, 0.0, PI],
    [2.0, 2.0, PI],
    [-2.0, 2.0, PI],
    [-2.0, -2.0, PI],
    [2.0, -2.0, PI],
];

/// Table 3.1 as printed (four decimals), in the order of [`INITIAL_CONDITIONS`].
pub const TABLE_3_1: [f64; 8] = [
    1.9877, 1.9877, 1.9877, 1.9877, 1.9887, 1.9887, 1.9887, 1.9887,
];

/// The measured initial states of the eight experiments of §3.5.2, in the order of
/// Table 3.2 (the robot was placed near the simulations' initial conditions). The
/// orientations are the printed measurements (3.14 is the two-decimal reading, not π).
#[allow(clippy::approx_constant)]
pub const EXPERIMENT_INITIAL_CONDITIONS: [[f64; 3]; 8] = [
    [0.00, 1.91, 3.11],
    [0.00, -1.90, 3.14],
    [1.89, -0.01, 3.14],
    [-1.88, 0.00, 3.13],
    [1.91, 1.90, 3.13],
    [-1.96, 1.87, 3.13],
    [-1.85, -1.83, 3.14],
    [1.89, -1.85, 3.13],
];

/// Table 3.2 as printed: V₂(x₀)/ℓ*(x₀) measured in the experiments, in the order of
/// [`EXPERIMENT_INITIAL_CONDITIONS`].
pub const TABLE_3_2: [f64; 8] = [
    1.9876, 1.9877, 1.9886, 1.9869, 1.9875, 1.9877, 1.9857, 1.9887,
];

/// A human-readable label of an initial condition, e.g. `"x0 = (0, 2, π)"`.
pub fn label(x0: [f64; 3]) -> String {
    let c = |v: f64| {
        if (v - PI).abs() < 1e-12 {
            "π".to_string()
        } else if (v + PI).abs() < 1e-12 {
            "−π".to_string()
        } else {
            format!("{v}")
        }
    };
    format!("x0 = ({}, {}, {})", c(x0[0]), c(x0[1]), c(x0[2]))
}

/// V₂(x₀)/ℓ*(x₀) of `setup` (whose horizon should be 2 for Table 3.1) for every initial
/// condition of [`INITIAL_CONDITIONS`], each from a tight solve (see [`value_ratio`]).
/// A solve that does not converge is an error (the ratio would not be a figure).
pub fn table_3_1<Q: TightQp>(setup: &Setup) -> Result<[f64; 8], ScenarioError> {
    let mut out = [0.0; 8];
    for (o, &x0) in out.iter_mut().zip(&INITIAL_CONDITIONS) {
        let (ratio, status) = value_ratio::<Q>(setup, x0)?;
        if !status.is_solved() {
            return Err(ScenarioError(format!(
                "Table 3.1: the solve from {} ended with {status}",
                label(x0)
            )));
        }
        *o = ratio;
    }
    Ok(out)
}

/// Whether `value` prints as `printed` with four decimals (|value − printed| ≤ 5e-5).
pub fn rounds_to(value: f64, printed: f64) -> bool {
    (value - printed).abs() <= 5e-5
}

/// Whether eight ratios reproduce Table 3.1 to its four printed decimals.
pub fn reproduces_table_3_1(ratios: &[f64; 8]) -> bool {
    ratios
        .iter()
        .zip(&TABLE_3_1)
        .all(|(&v, &t)| rounds_to(v, t))
}

/// One point of a weight search: the weights and the two distinct ratios of Table 3.1
/// (axis x₀ = (0, 2, π) and diagonal x₀ = (2, 2, π)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScanPoint {
    /// The weights.
    pub weights: Weights,
    /// V₂/ℓ* from (0, 2, π).
    pub axis: f64,
    /// V₂/ℓ* from (2, 2, π).
    pub diagonal: f64,
}

impl ScanPoint {
    /// Distance to the printed pair (1.9877, 1.9887) in the max norm.
    pub fn error(&self) -> f64 {
        (self.axis - TABLE_3_1[0])
            .abs()
            .max((self.diagonal - TABLE_3_1[4]).abs())
    }

    /// Whether both ratios round to the printed values.
    pub fn reproduces(&self) -> bool {
        rounds_to(self.axis, TABLE_3_1[0]) && rounds_to(self.diagonal, TABLE_3_1[4])
    }
}

/// Evaluates the axis and diagonal ratios of Table 3.1 for every weight in `candidates`
/// (thesis set-up otherwise: N = 2, τ = 0.025 s, ū_w = 12 rad/s, X = [−2, 2]² × [−π, π]).
pub fn scan<Q: TightQp>(
    candidates: impl IntoIterator<Item = Weights>,
) -> Result<Vec<ScanPoint>, ScenarioError> {
    candidates
        .into_iter()
        .map(|weights| {
            let setup = Setup {
                weights,
                ..Setup::thesis()
            };
            let (axis, _) = value_ratio::<Q>(&setup, INITIAL_CONDITIONS[0])?;
            let (diagonal, _) = value_ratio::<Q>(&setup, INITIAL_CONDITIONS[4])?;
            Ok(ScanPoint {
                weights,
                axis,
                diagonal,
            })
        })
        .collect()
}

/// The weights satisfying (3.6) with λ = `lambda` on a grid: q₁ = q₂ = 1 (the ratios are
/// invariant under scaling Q and R together), q₃ ∈ `q3`, r₁ = r₂ = s₁·λq₁/2 and
/// r₃ = s₃·λq₃ for the fractions s₁, s₃ ∈ `fractions` (each in (0, 1]).
pub fn assumption_3_6_grid(lambda: f64, q3: &[f64], fractions: &[f64]) -> Vec<Weights> {
    let mut out = Vec::new();
    for &q3 in q3 {
        for &s1 in fractions {
            for &s3 in fractions {
                out.push(Weights {
                    q: [1.0, 1.0, q3],
                    r: [0.5 * s1 * lambda, 0.5 * s1 * lambda, s3 * lambda * q3],
                });
            }
        }
    }
    out
}
