//! Backtracking line search on the ℓ1 merit function.
//!
//! `φ_ρ(w) = J(w) + P(w) + ρ ‖c(w)‖₁`, where `P` is the soft penalty
//! ([`super::kkt::soft_penalty`]) and `‖c‖₁` sums the equality defects and the hard
//! inequality violations ([`super::kkt::violation`]); the slope of `P` along the step is
//! bounded by [`super::kkt::soft_slope`]. Along a QP step `Δw` that satisfies
//! the linearised constraints, the directional derivative is at most
//! `D = ∇Jᵀ Δw − ρ ‖c(w)‖₁` (Nocedal & Wright, Thm. 18.2), which is negative for
//! `ρ > ‖multipliers‖∞` and a positive semidefinite QP Hessian; the penalty is raised to
//! `penalty_factor · ‖multipliers‖∞` when it is below that (it never decreases within a
//! solve). Trial points are clamped to the bounds, as the step finally taken is. A step `α`
//! is accepted when `φ(w + αΔw) ≤ φ(w) + η α D` (Armijo), allowing
//! for rounding in `φ` itself and, in proportion to `α`, for the QP's inexactness (its
//! duality gap, and `ρ` times the linearised dynamics defect its step leaves).

use crate::prelude::*;

use crate::clock::Instant;

use crate::layout::OcpDims;
use crate::model::Model;
use crate::ocp::Ocp;
use crate::qp::QpSolution;

use super::evaluation::{Linearization, Values};
use super::iterate::{Bounds, Iterate};
use super::kkt::{objective, soft_slope, violation};
use super::settings::SqpSettings;

/// How a line search ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LineSearch {
    /// Step length accepted.
    Accepted(f64),
    /// The full step of the second-order correction's QP accepted (take its solution
    /// with `α = 1` instead of the first QP's; see [`super::correction`]).
    Corrected,
    /// Every step down to `min_step` was rejected.
    Failed,
    /// The deadline passed.
    TimedOut,
}

/// Scratch space of the line search.
#[derive(Clone, Debug)]
pub struct Trial {
    /// Trial point `w + αΔw`.
    pub w: Vec<f64>,
    /// Model values there.
    pub values: Values,
}

pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
}

/// Backtracks from `α = 1`; `rho` is the merit penalty, updated in place.
#[allow(clippy::too_many_arguments)]
pub fn backtrack<M: Model>(
    ocp: &Ocp<M>,
    settings: &SqpSettings,
    it: &Iterate,
    lin: &Linearization,
    qp: &QpSolution,
    bounds: &Bounds,
    x0: &[f64],
    rho: &mut f64,
    trial: &mut Trial,
    deadline: Option<Instant>,
) -> LineSearch {
    let d = ocp.dims();
    let multipliers = max_abs(&qp.equality)
        .max(max_abs(&qp.bounds))
        .max(max_abs(&qp.path))
        .max(max_abs(&qp.terminal));
    if *rho < multipliers {
        *rho = settings.penalty_factor * multipliers;
    }
    let (infeasibility, _) = violation(&d, &it.w, Some(x0), &lin.values, bounds);
    let phi = objective(&d, &it.w, &lin.values, bounds) + *rho * infeasibility;
    let slope = lin
        .gradient
        .iter()
        .zip(&qp.step)
        .map(|(g, s)| g * s)
        .sum::<f64>()
        + soft_slope(&d, &it.w, &qp.step, lin, bounds)
        - *rho * infeasibility;
    // A non-negative slope means the step is no descent direction to working precision
    // (near a solution); sufficient decrease is then only asked up to rounding. The slope
    // bound `D` holds for the exact QP solution; the backend's solution may be worse by its
    // duality gap `qp.gap` (`∇Jᵀ Δw ≤ −ΔwᵀHΔw + gap` from a feasible point), which is
    // allowed for too: near a solution the remaining decrease is of the order of that gap,
    // and asking for more rejects every step.
    let slope = slope.min(0.0);
    let rounding = 1e3 * f64::EPSILON * (1.0 + phi.abs());
    // The same holds for the QP's feasibility: the step satisfies the linearised dynamics
    // only to the backend's tolerance, and clamping it to the bounds (below) moves the
    // fixed variables back by what the QP left, so the step's first-order change of the
    // merit includes `ρ ‖r‖₁`, `r` the linearised dynamics defect of the step taken.
    // Computed at the first rejection only: most full steps are accepted without it.
    let mut defect: Option<f64> = None;
    let mut alpha = 1.0;
    loop {
        // The trial point is the point the SQP would take (`Sqp::solve` clamps the step
        // to the bounds and restores `x_0 = x̂`): the QP keeps bounds only to its
        // tolerance, and a variable fixed by `lower = upper` would otherwise add that
        // tolerance, times `ρ`, to the merit of every trial and stall the search.
        clamped_trial(&d, it, qp, bounds, x0, alpha, &mut trial.w);
        if trial.values.evaluate(ocp, &trial.w) {
            let (infeasibility, _) = violation(&d, &trial.w, Some(x0), &trial.values, bounds);
            let phi_trial = objective(&d, &trial.w, &trial.values, bounds) + *rho * infeasibility;
            let bound = phi + settings.armijo * alpha * slope + rounding + alpha * qp.gap;
            if phi_trial <= bound {
                return LineSearch::Accepted(alpha);
            }
            let defect = *defect
                .get_or_insert_with(|| linearized_defect(ocp, it, lin, qp, bounds, x0, trial));
            if phi_trial <= bound + alpha * *rho * defect {
                return LineSearch::Accepted(alpha);
            }
        }
        alpha *= settings.backtrack;
        if alpha < settings.min_step {
            return LineSearch::Failed;
        }
        if deadline.is_some_and(|t| Instant::now() >= t) {
            return LineSearch::TimedOut;
        }
    }
}

/// `w + αΔw` clamped to the bounds, with `x_0 = x̂`: the point the SQP takes.
pub(super) fn clamped_trial(
    d: &OcpDims,
    it: &Iterate,
    qp: &QpSolution,
    bounds: &Bounds,
    x0: &[f64],
    alpha: f64,
    out: &mut [f64],
) {
    for ((t, w), s) in out.iter_mut().zip(&it.w).zip(&qp.step) {
        *t = w + alpha * s;
    }
    bounds.clamp(out);
    out[d.x(0)].copy_from_slice(x0);
}

/// `Σ_k ‖Δx_{k+1} − [A_k B_k] Δz_k − (f_k − x_{k+1})‖₁` for the full step as the SQP
/// takes it (clamped, [`clamped_trial`] at `α = 1`; `trial.w` is the scratch): zero for
/// an exact QP solution without clamping, otherwise the linearised dynamics defect that
/// the step leaves, to first order the growth of `‖c‖₁` along it.
pub(super) fn linearized_defect<M: Model>(
    ocp: &Ocp<M>,
    it: &Iterate,
    lin: &Linearization,
    qp: &QpSolution,
    bounds: &Bounds,
    x0: &[f64],
    trial: &mut Trial,
) -> f64 {
    let d = ocp.dims();
    let (nx, nz) = (d.nx, d.nz());
    clamped_trial(&d, it, qp, bounds, x0, 1.0, &mut trial.w);
    let step = |i: usize| trial.w[i] - it.w[i];
    let mut defect = 0.0;
    for k in 0..d.horizon {
        let jac = &lin.dynamics_jacobian[OcpDims::block(k, nx * nz)];
        let f = &lin.values.dynamics[OcpDims::block(k, nx)];
        let (z, next) = (d.z(k).start, d.x(k + 1).start);
        for r in 0..nx {
            let mut e = step(next + r) - (f[r] - it.w[next + r]);
            for c in 0..nz {
                e -= jac[r + c * nx] * step(z + c);
            }
            defect += e.abs();
        }
    }
    defect
}
