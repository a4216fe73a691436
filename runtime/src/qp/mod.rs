//! The QP subproblem of one SQP iteration and the backends that solve it.
//!
//! Each SQP iteration linearises the OCP at the iterate `w` and asks for the step `Δw` that
//! solves the stage-structured quadratic program
//!
//! ```text
//! min_Δw  ½ Σ_k Δz_kᵀ H_k Δz_k + ½ Δx_Nᵀ H_N Δx_N + gᵀ Δw
//! s.t.    Δx_0                              = r_0
//!         Δx_{k+1} − A_k Δx_k − B_k Δu_k    = r_{k+1}          k = 0..N−1
//!         lower ≤ Δw ≤ upper                                   (finite entries only)
//!         glo_k ≤ G_k Δz_k ≤ ghi_k                              k = 0..N−1
//!         gtlo ≤ G_T Δx_N ≤ gthi
//! ```
//!
//! # Soft sides
//! A side of a bound or constraint may be *soft* ([`QpStructure::soft_lower`],
//! [`QpStructure::soft_upper`]): `a_iᵀΔ ≤ b_i` becomes `a_iᵀΔ ≤ b_i + t_i` with a slack
//! `t_i ≥ 0` that the objective charges `z_i t_i + ½ Z_i t_i²` (`z_i`, `Z_i ≥ 0` the ℓ1
//! and quadratic weights of [`QpData`], acados' `zl, zu, Zl, Zu`). The slacks are not part
//! of the step `Δw`: a backend eliminates them (the Riccati backend per stage, inside its
//! Newton system) or adds them as variables of its own (clarabel). At the solution the
//! slack is `t_i = max(0, a_iᵀΔ − b_i)` and the side's multiplier is clipped to
//! `0 ≤ |ν_i| ≤ z_i + Z_i t_i` (equal where `t_i > 0`): with `z_i` above the largest
//! multiplier of the hard QP the soft QP has the hard one's solution (an exact penalty).
//!
//! with `[A_k | B_k] = ∂f/∂(x,u)` and `r_{k+1} = f(x_k, u_k) − x_{k+1}` (the shooting
//! defect). The [`QpStructure`] (dimensions, structural non-zeros, which bounds are
//! finite) is fixed when the solver is built; each iteration passes new values as a
//! [`QpData`]. Keeping the stage structure in the interface (instead of one sparse matrix)
//! is what lets a structure-exploiting backend, e.g. a Riccati recursion over the stages,
//! sit next to the general sparse interior-point backend `ClarabelQp` (cargo feature `clarabel`).
//!
//! # Multiplier convention
//! The QP Lagrangian is `½ΔᵀHΔ + gᵀΔ + λᵀ(EΔ − r) + Σ_i ν_i (a_iᵀΔ − b_i)`, where `E` is
//! the equality matrix above and each two-sided inequality carries one *signed*
//! multiplier `ν_i`: positive when the upper side is active (`b_i` = upper bound),
//! negative when the lower side is. Stationarity then reads `HΔ + g + Eᵀλ + Σ_i ν_i a_i = 0`.

use crate::prelude::*;

#[cfg(feature = "clarabel")]
pub mod clarabel;
pub mod riccati;

use crate::clock::Instant;

#[cfg(feature = "clarabel")]
pub use self::clarabel::{ClarabelQp, ClarabelSettings};
pub use self::riccati::{RiccatiQp, RiccatiSettings};

/// The backend of [`crate::Sqp::new`]: [`RiccatiQp`], with or without the `clarabel`
/// feature.
///
/// Every OCP of this crate is stage-structured, and on every thesis OCP the Riccati
/// interior point was 6–31× faster than clarabel (benches/RESULTS.md) and allocates
/// nothing. Choose `ClarabelQp` (feature `clarabel`) by the solver's type,
/// `Sqp::<_, ClarabelQp>::with_qp_settings(ocp, settings, Default::default())`, when the
/// Riccati backend cannot solve the QPs (a control that is neither penalised nor bounded
/// makes `R̄` singular, and its solves report `QpFailure`) or when an infeasible QP must be
/// certified as such (clarabel's homogeneous embedding; the Riccati backend detects
/// infeasibility by a heuristic, see [`riccati`]).
pub type DefaultQp = RiccatiQp;
use crate::layout::OcpDims;
use crate::model::Model;

/// Dimensions and structural non-zeros of the stage-structured QP, fixed at set-up.
///
/// Patterns list `(row, column)` entries sorted by column, then row; Hessian patterns hold
/// the upper triangle only. Entries outside a pattern are ignored (treated as zero).
#[derive(Clone, Debug, PartialEq)]
pub struct QpStructure {
    /// Problem dimensions.
    pub dims: OcpDims,
    /// Upper triangle of each stage Hessian block `H_k` (`(NX+NU)²`).
    pub stage_hessian: Vec<(usize, usize)>,
    /// Upper triangle of the terminal block `H_N` (`NX²`).
    pub terminal_hessian: Vec<(usize, usize)>,
    /// Entries of `[A_k | B_k]` (`NX × (NX+NU)`).
    pub dynamics_jacobian: Vec<(usize, usize)>,
    /// Entries of `G_k` (`NG × (NX+NU)`).
    pub path_jacobian: Vec<(usize, usize)>,
    /// Entries of `G_T` (`NGT × NX`).
    pub terminal_jacobian: Vec<(usize, usize)>,
    /// Per variable of `w`: whether its lower step bound is finite.
    pub lower_finite: Vec<bool>,
    /// Per variable of `w`: whether its upper step bound is finite.
    pub upper_finite: Vec<bool>,
    /// Per stage and path constraint (`N·NG`, stage-major): lower side finite.
    pub path_lower_finite: Vec<bool>,
    /// Per stage and path constraint: upper side finite.
    pub path_upper_finite: Vec<bool>,
    /// Per terminal constraint: lower side finite.
    pub terminal_lower_finite: Vec<bool>,
    /// Per terminal constraint: upper side finite.
    pub terminal_upper_finite: Vec<bool>,
    /// Per *constraint row* (the variables of `w`, then the path constraints stage-major,
    /// then the terminal constraints: [`OcpDims::n_rows`]): whether the lower side is soft
    /// (see the [module documentation](self)). Ignored where the side is not finite.
    pub soft_lower: Vec<bool>,
    /// Per constraint row: whether the upper side is soft.
    pub soft_upper: Vec<bool>,
}

impl QpStructure {
    /// Number of soft sides that exist (soft and finite).
    pub fn soft_sides(&self) -> usize {
        (0..self.dims.n_rows())
            .map(|r| usize::from(self.is_soft(r, false)) + usize::from(self.is_soft(r, true)))
            .sum()
    }

    /// Whether side `upper` of constraint row `row` is soft and finite.
    pub fn is_soft(&self, row: usize, upper: bool) -> bool {
        let d = &self.dims;
        let n = d.n_variables();
        let np = d.horizon * d.ng;
        let finite = if row < n {
            if upper {
                self.upper_finite[row]
            } else {
                self.lower_finite[row]
            }
        } else if row < n + np {
            if upper {
                self.path_upper_finite[row - n]
            } else {
                self.path_lower_finite[row - n]
            }
        } else if upper {
            self.terminal_upper_finite[row - n - np]
        } else {
            self.terminal_lower_finite[row - n - np]
        };
        finite
            && if upper {
                self.soft_upper[row]
            } else {
                self.soft_lower[row]
            }
    }
}

/// The numerical values of one QP (see the [module documentation](self) for the problem).
///
/// Dense blocks are column-major and stored stage after stage. Bound entries whose side is
/// not finite in the [`QpStructure`] are ignored.
#[derive(Clone, Copy, Debug)]
pub struct QpData<'a> {
    /// `N` blocks `H_k` (`(NX+NU)²` each), then `H_N` (`NX²`); full symmetric storage.
    pub hessian: &'a [f64],
    /// Gradient `g` of the objective, one entry per variable of `w`.
    pub gradient: &'a [f64],
    /// `N` blocks `[A_k | B_k]`, `NX × (NX+NU)` each.
    pub dynamics_jacobian: &'a [f64],
    /// Right-hand sides `r_0, r_1, …, r_N` (`(N+1)·NX`).
    pub residual: &'a [f64],
    /// Lower step bounds, one per variable.
    pub lower: &'a [f64],
    /// Upper step bounds, one per variable.
    pub upper: &'a [f64],
    /// `N` blocks `G_k`, `NG × (NX+NU)` each.
    pub path_jacobian: &'a [f64],
    /// Lower bounds of `G_k Δz_k` (`N·NG`).
    pub path_lower: &'a [f64],
    /// Upper bounds of `G_k Δz_k` (`N·NG`).
    pub path_upper: &'a [f64],
    /// `G_T`, `NGT × NX`.
    pub terminal_jacobian: &'a [f64],
    /// Lower bounds of `G_T Δx_N`.
    pub terminal_lower: &'a [f64],
    /// Upper bounds of `G_T Δx_N`.
    pub terminal_upper: &'a [f64],
    /// ℓ1 weights `z` of the soft lower sides, per constraint row ([`OcpDims::n_rows`];
    /// finite and non-negative where the side is soft, ignored elsewhere).
    pub soft_l1_lower: &'a [f64],
    /// ℓ1 weights of the soft upper sides.
    pub soft_l1_upper: &'a [f64],
    /// Quadratic weights `Z` of the soft lower sides.
    pub soft_l2_lower: &'a [f64],
    /// Quadratic weights of the soft upper sides.
    pub soft_l2_upper: &'a [f64],
}

/// Primal and dual solution of a QP, in the stage layout (see the multiplier convention in
/// the [module documentation](self)).
#[derive(Clone, Debug, PartialEq)]
pub struct QpSolution {
    /// The step `Δw`.
    pub step: Vec<f64>,
    /// Equality multipliers `λ_0, …, λ_N` (`(N+1)·NX`).
    pub equality: Vec<f64>,
    /// Signed bound multipliers, one per variable (on a soft side `|ν| ≤ z + Z t`).
    pub bounds: Vec<f64>,
    /// Signed path constraint multipliers (`N·NG`).
    pub path: Vec<f64>,
    /// Signed terminal constraint multipliers (`NGT`).
    pub terminal: Vec<f64>,
    /// Iterations the backend needed.
    pub iterations: u32,
    /// Duality gap of the returned solution, an upper bound on how far its QP objective
    /// may lie above the optimum (`sᵀλ` for an interior-point backend; `0` for a backend
    /// that does not report it). The SQP's line search allows for it.
    pub gap: f64,
}

impl QpSolution {
    /// Zeroed storage for problems of dimensions `dims`.
    pub fn new(dims: &OcpDims) -> Self {
        Self {
            step: vec![0.0; dims.n_variables()],
            equality: vec![0.0; dims.n_equalities()],
            bounds: vec![0.0; dims.n_variables()],
            path: vec![0.0; dims.horizon * dims.ng],
            terminal: vec![0.0; dims.ngt],
            iterations: 0,
            gap: 0.0,
        }
    }
}

/// How a QP solve ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum QpStatus {
    /// Solved to the backend's tolerances (including clarabel's reduced-accuracy
    /// "almost solved").
    Solved,
    /// The constraints admit no point.
    Infeasible,
    /// The objective is unbounded below on the feasible set (the Hessian is not convex
    /// enough, or a direction is unpenalised).
    Unbounded,
    /// The deadline passed before the backend finished.
    MaxTime,
    /// The backend hit its iteration limit or a numerical problem.
    Failed,
}

/// Why a QP backend could not be built or refused new data.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct QpError(pub String);

impl core::fmt::Display for QpError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "QP backend: {}", self.0)
    }
}

impl core::error::Error for QpError {}

/// A solver for the stage-structured QP.
///
/// The SQP builds a backend once (with the structure and a first set of values), then per
/// iteration calls [`QpSolver::update`] and [`QpSolver::solve`]; the real-time iteration's
/// feedback phase changes only the initial-state right-hand side `r_0` with
/// [`QpSolver::update_initial_residual`]. Implementations should not allocate in
/// `update`, `update_initial_residual` and `solve`.
pub trait QpSolver: Sized {
    /// Backend settings.
    type Settings: Clone + Default + core::fmt::Debug;

    /// Whether the backend needs every Hessian block positive semidefinite (a general
    /// convex solver), or solves any QP whose reduced Hessian on the set of its dynamics is
    /// positive definite (a Riccati recursion, which factorises only the reduced control
    /// blocks). In the latter case the SQP skips the convexification wherever the QP is
    /// convex as it stands (see [`crate::SqpSettings::reduced_hessian_test`]).
    const CONVEX_BLOCKS_REQUIRED: bool = true;

    /// Builds the backend for `structure`; `initial` is a representative set of values
    /// (backends may use it for scaling).
    fn new(
        structure: &QpStructure,
        initial: &QpData<'_>,
        settings: &Self::Settings,
    ) -> Result<Self, QpError>;

    /// Builds the backend for the QPs of model `M` (what [`crate::Sqp`] calls): backends
    /// may specialise their kernels for `M`'s dimensions, which are compile-time constants
    /// there. The default is [`QpSolver::new`].
    fn for_model<M: Model>(
        structure: &QpStructure,
        initial: &QpData<'_>,
        settings: &Self::Settings,
    ) -> Result<Self, QpError> {
        Self::new(structure, initial, settings)
    }

    /// Replaces every value of the QP.
    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError>;

    /// Replaces only `r_0`, the right-hand side of `Δx_0 = r_0` (length `NX`).
    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError>;

    /// Offers a guess of the next solution's multipliers (the SQP passes its current
    /// multipliers, shifted along with the primal iterate between samples), valid until the
    /// next [`QpSolver::update`]. Backends that can warm-start use it; the default ignores
    /// it.
    fn warm_start(&mut self, _guess: &QpGuess<'_>) {}

    /// Solves the current QP into `out`, stopping at `deadline` if one is given.
    fn solve(&mut self, deadline: Option<Instant>, out: &mut QpSolution) -> QpStatus;
}

/// A guess of a QP's multipliers, in the layout and sign convention of [`QpSolution`].
#[derive(Clone, Copy, Debug)]
pub struct QpGuess<'a> {
    /// Equality multipliers `λ_0, …, λ_N`.
    pub equality: &'a [f64],
    /// Signed bound multipliers, one per variable.
    pub bounds: &'a [f64],
    /// Signed path constraint multipliers.
    pub path: &'a [f64],
    /// Signed terminal constraint multipliers.
    pub terminal: &'a [f64],
}
