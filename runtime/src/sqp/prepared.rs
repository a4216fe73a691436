//! A read-only view of the QP that [`Sqp::prepare`] loaded into the backend, so that the
//! QP of a solve can be inspected, or handed to another backend (the benchmarks time a
//! backend on it alone), without rebuilding it from the model.

use super::{Phase, Sqp};
use crate::model::Model;
use crate::qp::{QpData, QpSolver, QpStructure};

/// The QP the backend holds after a successful [`Sqp::prepare`] (see
/// [`Sqp::prepared_qp`]): the problem of [`crate::qp`] in the step `Δw = w⁺ − w` from the
/// prepared iterate `w` ([`PreparedQp::point`]),
///
/// ```text
/// H_k  = ∇²_{z_k}(ℓ_k − λ_{k+1}ᵀ f_k + ν_kᵀ g_k),   H_N = ∇²_{x_N}(F + ν_Tᵀ g_T)
///        (multipliers zero for CostOnly), plus μ I (SqpSettings::damping, full SQP
///        only), couplings of variables fixed by equal bounds dropped, convexified
///        (Regularization; in full mode only where SqpSettings::reduced_hessian_test
///        asks for it),
/// g    = ∇J(w) with J = Σ_k ℓ_k + F,   [A_k | B_k] = ∂f_k/∂(x_k, u_k),
/// G_k  = ∂g_k/∂z_k,   G_T = ∂g_T/∂x_N,
/// r_0  = 0,   r_{k+1} = f_k(x_k, u_k) − x_{k+1},
/// lower = w_lo − w,   upper = w_hi − w,   g_lo − g_k(z_k) ≤ G_k Δz_k ≤ g_hi − g_k(z_k),
/// g_T,lo − g_T(x_N) ≤ G_T Δx_N ≤ g_T,hi − g_T(x_N),
/// ```
///
/// with the iterate's multipliers `λ, ν`, each bound relative to the iterate (an
/// infinite side stays infinite; sides not finite in the [`QpStructure`] are ignored), and
/// the soft-constraint weights of the problem.
/// `r_0 = 0` because the state `x̂` is not known when the QP is prepared:
/// [`Sqp::feedback`] replaces it by `x̂ − x_0` and solves. The data are exactly what the
/// backend received in its last [`QpSolver::update`], and `structure` what it was built
/// with.
#[derive(Clone, Copy, Debug)]
pub struct PreparedQp<'a> {
    /// Dimensions and structural non-zeros, fixed at set-up.
    pub structure: &'a QpStructure,
    /// The QP's values.
    pub data: QpData<'a>,
    /// The iterate `w` the QP is linearised at (the layout of [`crate::layout`]).
    pub point: &'a [f64],
}

impl<M: Model, Q: QpSolver> Sqp<M, Q> {
    /// The QP loaded by the last [`Sqp::prepare`] ([`PreparedQp`]), if that preparation
    /// succeeded and is still pending: `None` before it, after the following
    /// [`Sqp::solve`] or [`Sqp::feedback`], after anything that makes a preparation stale
    /// (new parameters, bounds, soft weights or settings, [`Sqp::reset`]), and when the
    /// preparation failed. Borrows the solver's buffers; allocation-free.
    ///
    /// In [`crate::SqpMode::Full`], `prepare` followed by `solve(x̂)` starts the solve
    /// from the prepared iterate; when `x̂` equals its `x_0` the first QP of that solve is
    /// this one (unless the iterate already meets the tolerances and no QP is solved).
    pub fn prepared_qp(&self) -> Option<PreparedQp<'_>> {
        if self.phase != Phase::Prepared || self.preparation.status.is_err() {
            return None;
        }
        Some(PreparedQp {
            structure: &self.structure,
            data: self.qp_buffers.data(&self.lin, &self.bounds),
            point: &self.it.w,
        })
    }
}
