//! Model evaluations along the horizon: one fused kernel call per stage.

use crate::prelude::*;

use crate::layout::OcpDims;
use crate::model::{Model, StageDerivatives, TerminalDerivatives};
use crate::ocp::Ocp;

use super::iterate::Iterate;
use super::settings::HessianApproximation;

/// Values of the model along a trajectory: what the merit function needs.
#[derive(Clone, Debug)]
pub struct Values {
    /// `f(x_k, u_k, p_k)`, `N·NX`.
    pub dynamics: Vec<f64>,
    /// `g(x_k, u_k, p_k)`, `N·NG`.
    pub constraints: Vec<f64>,
    /// `g_T(x_N, p_N)`, `NGT`.
    pub terminal_constraints: Vec<f64>,
    /// `ℓ(x_k, u_k, p_k)` for `k < N`, then `F(x_N, p_N)`.
    pub costs: Vec<f64>,
}

impl Values {
    /// Zeroed storage.
    pub fn new(d: &OcpDims) -> Self {
        Self {
            dynamics: vec![0.0; d.horizon * d.nx],
            constraints: vec![0.0; d.horizon * d.ng],
            terminal_constraints: vec![0.0; d.ngt],
            costs: vec![0.0; d.horizon + 1],
        }
    }

    /// `J = Σ ℓ_k + F`.
    pub fn objective(&self) -> f64 {
        self.costs.iter().sum()
    }

    /// Evaluates values only (`stage_values` per stage, then the terminal cost and
    /// constraints) at `w`; returns whether everything is finite.
    pub fn evaluate<M: Model>(&mut self, ocp: &Ocp<M>, w: &[f64]) -> bool {
        let d = ocp.dims();
        let (model, dt) = (ocp.model(), ocp.interval());
        for k in 0..d.horizon {
            let z = &w[d.z(k)];
            self.costs[k] = model.stage_values(
                &z[..d.nx],
                &z[d.nx..],
                ocp.stage_params_of(k),
                dt,
                &mut self.dynamics[OcpDims::block(k, d.nx)],
                &mut self.constraints[OcpDims::block(k, d.ng)],
            );
        }
        let x_n = &w[d.x(d.horizon)];
        let p_n = ocp.stage_params_of(d.horizon);
        self.costs[d.horizon] = model.terminal_cost(x_n, p_n);
        model.terminal_constraints(x_n, p_n, &mut self.terminal_constraints);
        all_finite(&[
            &self.dynamics,
            &self.constraints,
            &self.terminal_constraints,
            &self.costs,
        ])
    }
}

/// Values and derivatives of the model along a trajectory: everything a QP needs.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Values at the linearisation point.
    pub values: Values,
    /// `N` blocks `∂f/∂(x,u)`, `NX × (NX+NU)` each.
    pub dynamics_jacobian: Vec<f64>,
    /// `∇ℓ_k` in the `z_k` blocks and `∇F` in the `x_N` block (the layout of `w`).
    pub gradient: Vec<f64>,
    /// `N` blocks `∂g/∂(x,u)`, `NG × (NX+NU)` each.
    pub constraints_jacobian: Vec<f64>,
    /// `∂g_T/∂x`, `NGT × NX`.
    pub terminal_jacobian: Vec<f64>,
    /// `N` Lagrangian Hessian blocks `(NX+NU)²`, then the terminal one `NX²`.
    pub hessian: Vec<f64>,
    /// Scratch: `μ_k = −λ_{k+1}` for the current stage.
    mu: Vec<f64>,
    /// Zero multipliers for the cost-only Hessian.
    zeros: Vec<f64>,
}

impl Linearization {
    /// Zeroed storage.
    pub fn new(d: &OcpDims) -> Self {
        let nz = d.nz();
        Self {
            values: Values::new(d),
            dynamics_jacobian: vec![0.0; d.horizon * d.nx * nz],
            gradient: vec![0.0; d.n_variables()],
            constraints_jacobian: vec![0.0; d.horizon * d.ng * nz],
            terminal_jacobian: vec![0.0; d.ngt * d.nx],
            hessian: vec![0.0; d.hessian_len()],
            mu: vec![0.0; d.nx],
            zeros: vec![0.0; d.nx.max(d.ng).max(d.ngt)],
        }
    }

    /// Evaluates `stage_derivatives` for every stage and `terminal_derivatives` at the
    /// iterate (with its multipliers for the exact Hessian); returns whether every output
    /// is finite.
    pub fn evaluate<M: Model>(
        &mut self,
        ocp: &Ocp<M>,
        it: &Iterate,
        hessian: HessianApproximation,
    ) -> bool {
        let d = ocp.dims();
        let (nx, nz, ng) = (d.nx, d.nz(), d.ng);
        let (model, dt) = (ocp.model(), ocp.interval());
        let exact = hessian == HessianApproximation::Exact;
        for k in 0..d.horizon {
            let z = &it.w[d.z(k)];
            let lambda = &it.equality[OcpDims::block(k + 1, nx)];
            for (m, l) in self.mu.iter_mut().zip(lambda) {
                *m = if exact { -l } else { 0.0 };
            }
            let nu = if exact {
                &it.path[OcpDims::block(k, ng)]
            } else {
                &self.zeros[..ng]
            };
            let out = StageDerivatives {
                dynamics: &mut self.values.dynamics[OcpDims::block(k, nx)],
                dynamics_jacobian: &mut self.dynamics_jacobian[OcpDims::block(k, nx * nz)],
                cost_gradient: &mut self.gradient[d.z(k)],
                constraints: &mut self.values.constraints[OcpDims::block(k, ng)],
                constraints_jacobian: &mut self.constraints_jacobian[OcpDims::block(k, ng * nz)],
                lagrangian_hessian: &mut self.hessian[OcpDims::block(k, nz * nz)],
            };
            self.values.costs[k] = model.stage_derivatives(
                &z[..nx],
                &z[nx..],
                ocp.stage_params_of(k),
                dt,
                1.0,
                &self.mu,
                nu,
                out,
            );
        }
        let n = d.horizon;
        let nu_t = if exact {
            &it.terminal[..]
        } else {
            &self.zeros[..d.ngt]
        };
        let out = TerminalDerivatives {
            cost_gradient: &mut self.gradient[d.x(n)],
            constraints: &mut self.values.terminal_constraints,
            constraints_jacobian: &mut self.terminal_jacobian,
            lagrangian_hessian: &mut self.hessian[n * nz * nz..],
        };
        self.values.costs[n] =
            model.terminal_derivatives(&it.w[d.x(n)], ocp.stage_params_of(n), 1.0, nu_t, out);
        self.values.evaluated_finite()
            && all_finite(&[
                &self.dynamics_jacobian,
                &self.gradient,
                &self.constraints_jacobian,
                &self.terminal_jacobian,
                &self.hessian,
            ])
    }
}

impl Values {
    fn evaluated_finite(&self) -> bool {
        all_finite(&[
            &self.dynamics,
            &self.constraints,
            &self.terminal_constraints,
            &self.costs,
        ])
    }
}

/// Whether every entry of every buffer is finite. The entries are tested eight at a time
/// without stopping inside a group, so the test vectorises; it stops at the first group
/// with a non-finite entry.
fn all_finite(buffers: &[&[f64]]) -> bool {
    buffers.iter().all(|b| {
        let mut groups = b.chunks_exact(8);
        let groups_finite = groups.all(|g| g.iter().fold(true, |ok, v| ok & v.is_finite()));
        groups_finite && groups.remainder().iter().all(|v| v.is_finite())
    })
}
