//! Settings of the SQP solver.

use core::fmt;
use core::time::Duration;

/// Which Hessian the QP subproblems use.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum HessianApproximation {
    /// The exact Hessian of the Lagrangian, `∇²(ℓ + μᵀf + νᵀg)` per stage, from the model's
    /// `stage_derivatives` (with `μ = −λ_{k+1}`, see [`crate::Multipliers`]).
    Exact,
    /// The Hessian of the cost only, `∇²ℓ` (multipliers set to zero): the Gauss–Newton
    /// approximation for least-squares costs; cheaper and convex for convex costs, but
    /// only linearly convergent.
    CostOnly,
}

/// How indefinite Hessian blocks are made positive semidefinite.
///
/// Every stage block `H_k` (and the terminal block) is split into the connected components
/// of its sparsity graph; a component whose smallest eigenvalue is negative is rebuilt from
/// its eigen-decomposition `V Λ Vᵀ` with modified eigenvalues. Positive semidefinite
/// components are left exactly as they are (so a convex QP is never changed).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Regularization {
    /// `λ_i ← max(|λ_i|, min_eigenvalue)`: flips negative curvature (the "mirror"
    /// modification; keeps the magnitude of curvature information).
    Mirror,
    /// `λ_i ← max(λ_i, min_eigenvalue)`: removes negative curvature (the projection of
    /// acados' `PROJECT`). The default: on the zoo's cold starts it needs 28 SQP
    /// iterations on the cart-pole swing-up where mirroring needs 46 (acados: 30 with
    /// `PROJECT`, 46 with `MIRROR`), 6 against 7 on the quadrotor, 14 against 13 on the
    /// unicycle, the same elsewhere; on the thesis loops the same SQP iterations or fewer
    /// (numbers in `benches/RESULTS.md`).
    Clip,
    /// No modification; the QP backend may fail on a non-convex QP.
    None,
}

/// How a step is accepted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum Globalization {
    /// Backtracking (Armijo) line search on the ℓ1 merit function
    /// `φ(w) = J(w) + ρ ‖c(w)‖₁` (equality defects and inequality violations), with the
    /// penalty `ρ` raised to `penalty_factor · ‖multipliers‖∞` when needed.
    MeritLineSearch,
    /// Always take the full step (as the real-time iteration does).
    FullStep,
    /// Backtracking with the filter of Wächter & Biegler (2006), as in IPOPT: a trial is
    /// accepted when it reduces the constraint violation `‖c‖₁` or the objective enough
    /// and is not dominated by an earlier iterate of the solve (see the `filter` module
    /// of the SQP for the tests and constants). No penalty parameter: a full step that
    /// raises the objective while it restores feasibility is accepted.
    Filter,
}

/// How each solve initialises its iterate from the previous one.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum WarmStart {
    /// Shift the previous primal-dual solution one stage forward; the new last control
    /// duplicates the old last control and the new last state is propagated through the
    /// model (`x_N = f(x_{N−1}, u_{N−1})`). The right choice in closed loop.
    ShiftPropagate,
    /// Shift one stage, but keep the old last control at the end of the horizon: the
    /// controls become `(u_1, …, u_{N−2}, u_{N−2}, u_{N−1})` (the penultimate one repeated)
    /// and `x_{N−1}`, `x_N` are propagated through the model; the multipliers follow their
    /// stages in the same way.
    ///
    /// Without a terminal cost the optimal last control serves only the last stage (it is
    /// myopic: the path speed of chapter 5 drops to its bound `v = 0`, the holonomic
    /// robot's last wheel speeds go to zero), and [`WarmStart::ShiftPropagate`] moves it to
    /// stage `N − 2`, where the next optimum is interior: its first QP has to change
    /// which bounds are active there. Measured along the benchmark loops (Riccati backend,
    /// SQP / interior-point iterations per full solve, against `ShiftPropagate`):
    /// sinusoid 2.69 / 10.68 → 1.93 / 4.41, holonomic 2.04 / 2.88 → 1.31 / 1.37, square
    /// 2.62 / 17.49 → 2.54 / 14.15; per real-time iteration on the sinusoid 9.09 → 7.40
    /// interior-point iterations. It is a heuristic: on the Lagrangian arm's transient
    /// (a nonconvex problem) it led some solves to the 50-iteration limit.
    ShiftRepeatPenultimate,
    /// Shift one stage; the last state and control are duplicated.
    ShiftDuplicate,
    /// Start from the previous solution as it is (re-solving the same horizon).
    Previous,
    /// Always start from the initial guess (see `Sqp::set_initial_guess`; without one:
    /// every state equal to `x̂`, controls zero, projected onto the bounds).
    Cold,
}

/// Full SQP to convergence, or one real-time iteration per solve.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SqpMode {
    /// Iterate until the KKT tolerances, `max_iter` or `max_time`.
    Full,
    /// One QP per call (acados' SQP-RTI): `solve` = `prepare` (shift, linearise and load
    /// the QP, if not done yet) + `feedback` (insert `x̂`, solve the QP, take the full step).
    RealTimeIteration,
}

/// Settings of [`crate::Sqp`]; see [`SqpSettings::validate`] for the admissible values.
///
/// With the `serde` feature the settings are read from (and written to) a table of the same
/// keys, every key optional (defaults of [`SqpSettings::default`]), unknown keys refused,
/// the enums in kebab case (`hessian = "cost-only"`), and `max_time` as `max_time_ms`
/// (milliseconds, absent for no limit). Deserialisation does not validate: call
/// [`SqpSettings::validate`] (the solver's set-up does).
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SqpSettings {
    /// Maximum number of SQP iterations (QP solves) per solve; 0 only evaluates.
    pub max_iter: usize,
    /// Wall-clock limit of one solve (or feedback), `None` for no limit.
    #[cfg_attr(
        feature = "serde",
        serde(
            rename = "max_time_ms",
            with = "milliseconds",
            skip_serializing_if = "Option::is_none"
        )
    )]
    pub max_time: Option<Duration>,
    /// Termination tolerance on the stationarity residual `‖∇_w L‖∞`.
    pub tol_stationarity: f64,
    /// Termination tolerance on the largest constraint violation.
    pub tol_primal: f64,
    /// Termination tolerance on the largest `|multiplier · slack|`.
    pub tol_complementarity: f64,
    /// Hessian of the QP subproblems.
    pub hessian: HessianApproximation,
    /// Convexification of indefinite Hessian blocks.
    pub regularization: Regularization,
    /// Smallest eigenvalue a regularised Hessian component receives.
    pub min_eigenvalue: f64,
    /// Leave the Hessian unmodified when the QP is convex on the set of its dynamics (its
    /// reduced Hessian is positive definite, with Cholesky pivots above `min_eigenvalue`)
    /// and the backend solves such QPs ([`crate::QpSolver::CONVEX_BLOCKS_REQUIRED`] is
    /// `false`); `regularization` then applies only to the iterates where the test fails.
    /// Keeps the exact Hessian, and Newton's quadratic convergence, wherever that is
    /// possible. Only in [`SqpMode::Full`]: a real-time iteration takes one full step per
    /// sample and never iterates to convergence, and with the exact Hessian the
    /// Newton–Euler arm's real-time iterations ended with a 15 times larger Σ V_N along the
    /// benchmark loop than with the convexified one.
    pub reduced_hessian_test: bool,
    /// Levenberg–Marquardt factor `c ≥ 0` (full SQP only): every Hessian block gets
    /// `μ I` added, `μ = c · min(1, ‖∇_w L‖∞)` at the current iterate, before the
    /// convexity test and `regularization`. The shift damps the steps far from a solution
    /// and fades with the stationarity residual, so it keeps Newton's local quadratic
    /// convergence (`μ = O(‖∇L‖)`). 0 (the default) turns it off.
    pub damping: f64,
    /// Step acceptance rule. Default [`Globalization::Filter`]: along the thesis'
    /// benchmark loops it takes the same iterations as the merit line search (the
    /// Lagrangian arm 3.20 instead of 4.02 SQP iterations per solve, and on the chapter 5
    /// loops, which use full steps, the same iterations as those), and on the zoo's cold
    /// starts with the exact Hessian it converges where the merit line search stops at
    /// `max_iter` (cart-pole swing-up, mirrored Hessian: 46 iterations against 50 =
    /// `max_iter`; clipped: 28 against 50) and needs
    /// fewer or equal iterations elsewhere except the CSTR (6 against 5); numbers in
    /// `benches/RESULTS.md`.
    pub globalization: Globalization,
    /// With [`Globalization::Filter`]: when the full step is rejected, does not reduce
    /// the constraint violation and violates the constraints by more than `tol_primal`, try once the second-order correction (one more QP with
    /// the constraint values taken at the rejected trial point, Wächter & Biegler 2006,
    /// §2.4) before backtracking — the remedy for the Maratos effect, which otherwise
    /// turns Newton's quadratic convergence into a crawl near constrained solutions.
    /// Costs one QP solve, only on such rejections.
    pub second_order_correction: bool,
    /// Armijo sufficient-decrease constant `η ∈ (0, ½)`.
    pub armijo: f64,
    /// Backtracking factor `β ∈ (0, 1)`: the step shrinks to `β·α` on rejection.
    pub backtrack: f64,
    /// Smallest step length tried before the line search fails.
    pub min_step: f64,
    /// Factor `≥ 1` between the merit penalty `ρ` and the largest multiplier magnitude.
    pub penalty_factor: f64,
    /// Initialisation of each solve from the previous one.
    pub warm_start: WarmStart,
    /// Full SQP or real-time iteration.
    pub mode: SqpMode,
}

impl Default for SqpSettings {
    fn default() -> Self {
        Self {
            max_iter: 50,
            max_time: None,
            tol_stationarity: 1e-6,
            tol_primal: 1e-8,
            tol_complementarity: 1e-6,
            hessian: HessianApproximation::Exact,
            regularization: Regularization::Clip,
            min_eigenvalue: 1e-8,
            reduced_hessian_test: true,
            damping: 0.0,
            globalization: Globalization::Filter,
            second_order_correction: true,
            armijo: 1e-4,
            backtrack: 0.5,
            min_step: 1e-6,
            penalty_factor: 1.5,
            warm_start: WarmStart::ShiftPropagate,
            mode: SqpMode::Full,
        }
    }
}

/// `Option<Duration>` as an optional number of milliseconds (finite and positive).
#[cfg(feature = "serde")]
mod milliseconds {
    use core::time::Duration;

    use serde::{de::Error, Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(d: &Option<Duration>, s: S) -> Result<S::Ok, S::Error> {
        match d {
            Some(d) => s.serialize_f64(d.as_secs_f64() * 1000.0),
            None => s.serialize_none(),
        }
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Option<Duration>, D::Error> {
        match Option::<f64>::deserialize(d)? {
            None => Ok(None),
            Some(ms) if ms.is_finite() && ms > 0.0 => {
                Ok(Some(Duration::from_secs_f64(ms / 1000.0)))
            }
            Some(ms) => Err(D::Error::custom(format!(
                "max_time_ms must be finite and positive, got {ms}"
            ))),
        }
    }
}

/// A setting outside its admissible range.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SettingsError {
    /// The field.
    pub field: &'static str,
    /// What it must satisfy.
    pub requirement: &'static str,
}

impl fmt::Display for SettingsError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "invalid setting `{}`: {}", self.field, self.requirement)
    }
}

impl core::error::Error for SettingsError {}

impl SqpSettings {
    /// Checks every field: tolerances finite and positive, `armijo ∈ (0, ½)`,
    /// `backtrack ∈ (0, 1)`, `min_step ∈ (0, 1]`, `penalty_factor ≥ 1` and finite,
    /// `min_eigenvalue ≥ 0` and finite, `damping ≥ 0` and finite, `max_time` non-zero, and
    /// set only where there is a clock (the `std` feature).
    pub fn validate(&self) -> Result<(), SettingsError> {
        let fail = |field, requirement| Err(SettingsError { field, requirement });
        for (field, v) in [
            ("tol_stationarity", self.tol_stationarity),
            ("tol_primal", self.tol_primal),
            ("tol_complementarity", self.tol_complementarity),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return fail(field, "must be finite and positive");
            }
        }
        if !(self.armijo > 0.0 && self.armijo < 0.5) {
            return fail("armijo", "must lie in (0, 0.5)");
        }
        if !(self.backtrack > 0.0 && self.backtrack < 1.0) {
            return fail("backtrack", "must lie in (0, 1)");
        }
        if !(self.min_step > 0.0 && self.min_step <= 1.0) {
            return fail("min_step", "must lie in (0, 1]");
        }
        if !(self.penalty_factor.is_finite() && self.penalty_factor >= 1.0) {
            return fail("penalty_factor", "must be finite and at least 1");
        }
        if !(self.damping.is_finite() && self.damping >= 0.0) {
            return fail("damping", "must be finite and non-negative");
        }
        if !(self.min_eigenvalue.is_finite() && self.min_eigenvalue >= 0.0) {
            return fail("min_eigenvalue", "must be finite and non-negative");
        }
        if self.max_time == Some(Duration::ZERO) {
            return fail("max_time", "must be positive (use None for no limit)");
        }
        if self.max_time.is_some() && !crate::clock::HAS_CLOCK {
            return fail(
                "max_time",
                "needs a clock: this build of nmpc-runtime has no `std` feature (use max_iter)",
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid_and_bad_values_are_named() {
        assert!(SqpSettings::default().validate().is_ok());
        let s = SqpSettings {
            backtrack: 1.0,
            ..SqpSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "backtrack");
        let s = SqpSettings {
            tol_primal: f64::NAN,
            ..SqpSettings::default()
        };
        assert_eq!(s.validate().unwrap_err().field, "tol_primal");
    }
}
