//! A model with its terminal cost removed, for the certificates of MPC without terminal
//! ingredients.
//!
//! The growth bounds (2.35) and α_N of Theorem 2.1 are about the OCP
//! V_N(x) = min Σ_{k=0}^{N−1} ℓ(x_k, u_k), with no terminal cost F. Many models carry an
//! F (a stabilising ingredient of other MPC schemes); [`WithoutTerminalCost`] is the same
//! model with F ≡ 0, so that the estimator can answer "which horizon stabilises this
//! model's MPC without F?". Everything else is the wrapped model's own code: dynamics,
//! stage cost, path constraints and the fused stage kernels, and the terminal
//! *constraints* g_T (a state constraint at x_N such as an obstacle clearance is part of
//! the state set, not a stabilising ingredient; the estimator frees it for ℓ* as it frees
//! every state constraint there).

use nmpc_runtime::{
    CodegenReport, Model, Sparsity, StageDerivatives, TerminalDerivatives, TimeDomain,
};

/// `M` with its terminal cost F replaced by 0: the terminal part of the Lagrangian Hessian
/// is `∇²_x νᵀg_T` (the wrapped model's with σ = 0) and the terminal cost gradient is 0;
/// every stage function and the terminal constraints are `M`'s.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WithoutTerminalCost<M>(pub M);

impl<M: Model> Model for WithoutTerminalCost<M> {
    const NAME: &'static str = M::NAME;
    const NX: usize = M::NX;
    const NU: usize = M::NU;
    const NP: usize = M::NP;
    const NG: usize = M::NG;
    const NGT: usize = M::NGT;
    const TIME_DOMAIN: TimeDomain = M::TIME_DOMAIN;
    const HAS_TERMINAL_COST: bool = false;
    const DYNAMICS_JACOBIAN_SPARSITY: Sparsity = M::DYNAMICS_JACOBIAN_SPARSITY;
    const PATH_CONSTRAINTS_JACOBIAN_SPARSITY: Sparsity = M::PATH_CONSTRAINTS_JACOBIAN_SPARSITY;
    const LAGRANGIAN_HESSIAN_SPARSITY: Sparsity = M::LAGRANGIAN_HESSIAN_SPARSITY;
    const TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY: Sparsity =
        M::TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY;
    // M's pattern of ∇²(σF + νᵀg_T) contains that of ∇²(νᵀg_T).
    const TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY: Sparsity = M::TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY;

    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.dynamics(x, u, p, dt, out);
    }

    fn dynamics_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.dynamics_jacobian(x, u, p, dt, out);
    }

    fn stage_cost(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64) -> f64 {
        self.0.stage_cost(x, u, p, dt)
    }

    fn stage_cost_gradient(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.stage_cost_gradient(x, u, p, dt, out);
    }

    fn path_constraints(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.path_constraints(x, u, p, dt, out);
    }

    fn path_constraints_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        self.0.path_constraints_jacobian(x, u, p, dt, out);
    }

    fn lagrangian_hessian(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dt: f64,
        sigma: f64,
        mu: &[f64],
        nu: &[f64],
        out: &mut [f64],
    ) {
        self.0.lagrangian_hessian(x, u, p, dt, sigma, mu, nu, out);
    }

    fn terminal_cost(&self, _x: &[f64], _p: &[f64]) -> f64 {
        0.0
    }

    fn terminal_cost_gradient(&self, _x: &[f64], _p: &[f64], out: &mut [f64]) {
        out.fill(0.0);
    }

    fn terminal_constraints(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        self.0.terminal_constraints(x, p, out);
    }

    fn terminal_constraints_jacobian(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        self.0.terminal_constraints_jacobian(x, p, out);
    }

    fn terminal_lagrangian_hessian(
        &self,
        x: &[f64],
        p: &[f64],
        _sigma: f64,
        nu: &[f64],
        out: &mut [f64],
    ) {
        self.0.terminal_lagrangian_hessian(x, p, 0.0, nu, out);
    }

    fn stage_values(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dt: f64,
        dynamics: &mut [f64],
        constraints: &mut [f64],
    ) -> f64 {
        self.0.stage_values(x, u, p, dt, dynamics, constraints)
    }

    fn stage_derivatives(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dt: f64,
        sigma: f64,
        mu: &[f64],
        nu: &[f64],
        out: StageDerivatives<'_>,
    ) -> f64 {
        self.0.stage_derivatives(x, u, p, dt, sigma, mu, nu, out)
    }

    fn terminal_derivatives(
        &self,
        x: &[f64],
        p: &[f64],
        _sigma: f64,
        nu: &[f64],
        out: TerminalDerivatives<'_>,
    ) -> f64 {
        // M's fused kernel with σ = 0 leaves ∇²(νᵀg_T) in the Hessian; its cost gradient
        // is F's and is cleared.
        self.0.terminal_derivatives(
            x,
            p,
            0.0,
            nu,
            TerminalDerivatives {
                cost_gradient: &mut *out.cost_gradient,
                constraints: out.constraints,
                constraints_jacobian: out.constraints_jacobian,
                lagrangian_hessian: out.lagrangian_hessian,
            },
        );
        out.cost_gradient.fill(0.0);
        0.0
    }

    fn codegen_report(&self) -> CodegenReport {
        self.0.codegen_report()
    }
}
