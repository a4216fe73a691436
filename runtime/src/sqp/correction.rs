//! Second-order correction of a rejected full step (Wächter & Biegler 2006, §2.4, for
//! the filter line search; Nocedal & Wright, *Numerical Optimization*, 2nd ed., §15.6,
//! for SQP): the remedy for the Maratos effect.
//!
//! Near a solution the full SQP step `d` can increase both the objective and the
//! constraint violation, because the linearised constraints ignore their curvature; the
//! filter (like any merit function) then rejects it and backtracking destroys the fast
//! local convergence. The correction keeps the QP's Hessian, gradient and Jacobians at the
//! iterate `w` and replaces every nonlinear constraint value `c(w)` by
//! `c(w + d) − ∇c(w)ᵀ d`, so that the corrected step `d̄` satisfies
//! `c(w + d) + ∇c(w)ᵀ(d̄ − d) = 0` — the linearisation of `c` at the trial point, taken
//! along the difference of the two steps. In the QP's terms (module [`crate::qp`]):
//!
//! ```text
//! r_{k+1} = f(x_k + d_{x,k}, u_k + d_{u,k}) − (x_{k+1} + d_{x,k+1})      (defect at the trial)
//!           + d_{x,k+1} − [A_k B_k] d_{z,k}                             (minus its linearisation)
//! glo_k − g_k  →  glo_k − (g(z_k + d_{z,k}) − G_k d_{z,k})                (and ghi_k, the terminal rows)
//! ```
//!
//! `r_0 = x̂ − x_0` and the bounds of `w` are linear in `w` and stay as they are. `d` is
//! the step as the SQP would take it (clamped to the bounds, `x_0 = x̂`). The corrected
//! QP is solved by the same backend (one more QP solve); its solution replaces the
//! first one only if the filter accepts `w + d̄`.

use crate::clock::Instant;

use crate::layout::OcpDims;
use crate::qp::{QpData, QpGuess, QpSolution, QpSolver, QpStatus};

use super::evaluation::{Linearization, Values};
use super::iterate::Bounds;
use super::{relative_bound, QpBuffers};

/// What the line search asks for: the QP solution of the corrected problem for a
/// rejected trial point.
pub trait Corrector {
    /// The corrected QP's solution for the trial point `trial_w` (the full step as taken)
    /// with model values `trial_values`, or `None` when no correction can be computed
    /// (the QP failed or the deadline passed).
    fn correct(&mut self, trial_w: &[f64], trial_values: &Values) -> Option<&QpSolution>;
}

/// The corrector of one SQP iteration: the backend and the QP it solved at `w`.
pub struct SecondOrderCorrection<'a, Q: QpSolver> {
    /// Dimensions.
    pub dims: &'a OcpDims,
    /// The backend (its QP is replaced by the corrected one).
    pub qp: &'a mut Q,
    /// The linearisation at `w` (the QP's matrices, convexified as solved).
    pub lin: &'a Linearization,
    /// The iterate `w`.
    pub w: &'a [f64],
    /// The bounds of the OCP.
    pub bounds: &'a Bounds,
    /// The QP's right-hand sides at `w`.
    pub at: &'a QpBuffers,
    /// The first QP's solution (its multipliers warm-start the corrected QP).
    pub first: &'a QpSolution,
    /// Storage of the corrected right-hand sides.
    pub buffers: &'a mut QpBuffers,
    /// Storage of the corrected solution.
    pub solution: &'a mut QpSolution,
    /// The solve's deadline.
    pub deadline: Option<Instant>,
    /// QP iterations spent on corrections (added to the solve's count).
    pub qp_iterations: u32,
}

impl<Q: QpSolver> Corrector for SecondOrderCorrection<'_, Q> {
    fn correct(&mut self, trial_w: &[f64], trial_values: &Values) -> Option<&QpSolution> {
        let d = *self.dims;
        let (nx, nz, ng) = (d.nx, d.nz(), d.ng);
        let step = |i: usize| trial_w[i] - self.w[i];
        let b = &mut *self.buffers;
        b.lower.copy_from_slice(&self.at.lower);
        b.upper.copy_from_slice(&self.at.upper);
        b.residual[..nx].copy_from_slice(&self.at.residual[..nx]);
        for k in 0..d.horizon {
            let jac = &self.lin.dynamics_jacobian[OcpDims::block(k, nx * nz)];
            let f = &trial_values.dynamics[OcpDims::block(k, nx)];
            let (z, next) = (d.z(k).start, d.x(k + 1).start);
            for r in 0..nx {
                let mut e = f[r] - trial_w[next + r] + step(next + r);
                for c in 0..nz {
                    e -= jac[r + c * nx] * step(z + c);
                }
                b.residual[(k + 1) * nx + r] = e;
            }
            let jac = &self.lin.constraints_jacobian[OcpDims::block(k, ng * nz)];
            for r in 0..ng {
                let mut value = trial_values.constraints[k * ng + r];
                for c in 0..nz {
                    value -= jac[r + c * ng] * step(z + c);
                }
                let i = k * ng + r;
                b.path_lower[i] = relative_bound(self.bounds.path_lower[i], value);
                b.path_upper[i] = relative_bound(self.bounds.path_upper[i], value);
            }
        }
        let ngt = d.ngt;
        let xn = d.x(d.horizon).start;
        for r in 0..ngt {
            let mut value = trial_values.terminal_constraints[r];
            for c in 0..nx {
                value -= self.lin.terminal_jacobian[r + c * ngt] * step(xn + c);
            }
            b.terminal_lower[r] = relative_bound(self.bounds.terminal_lower[r], value);
            b.terminal_upper[r] = relative_bound(self.bounds.terminal_upper[r], value);
        }
        let data: QpData<'_> = b.data(self.lin, self.bounds);
        self.qp.update(&data).ok()?;
        self.qp.warm_start(&QpGuess {
            equality: &self.first.equality,
            bounds: &self.first.bounds,
            path: &self.first.path,
            terminal: &self.first.terminal,
        });
        let status = self.qp.solve(self.deadline, self.solution);
        self.qp_iterations += self.solution.iterations;
        let finite = self.solution.step.iter().all(|s| s.is_finite());
        (status == QpStatus::Solved && finite).then_some(&*self.solution)
    }
}
