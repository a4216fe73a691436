//! The interface between generated code and the solver: [`Model`].
//!
//! A model describes one stage of the optimal control problem
//!
//! ```text
//! minimise  Σ_{k=0}^{N−1} ℓ(x_k, u_k, p_k) + F(x_N, p_N)
//! s.t.      x_{k+1} = f(x_k, u_k, p_k),   g_lo ≤ g(x_k, u_k, p_k) ≤ g_hi,   gT_lo ≤ g_T(x_N, p_N) ≤ gT_hi
//! ```
//!
//! `#[nmpc_model]` implements this trait for a `pub struct Model;` that it adds to the
//! annotated module; hand-written implementations are welcome too (the runtime's tests use
//! them as fixtures).
//!
//! # Conventions
//! - `z = (x, u)` is the stage variable, of length `NX + NU`; derivatives "with respect to
//!   (x, u)" are ordered states first, then controls.
//! - Matrices are dense and column-major: entry `(i, j)` of an `R × C` matrix is
//!   `out[i + j * R]`.
//! - Every stage kernel takes the interval length `dt`. Discrete models (`#[dynamics(discrete)]`)
//!   ignore it. Continuous models (`#[dynamics(continuous, rk4_steps = K)]`) use it: their
//!   `dynamics` is the flow of `ẋ = f_c(x, u, p)` over `dt` by `K` fixed classical RK4
//!   steps of length `dt/K`, and their `stage_cost` is the running cost integrated over the
//!   interval by the same RK4 scheme (the cost is carried as an extra quadrature state
//!   `q̇ = ℓ_c(x, u, p)`, `q(0) = 0`). All derivatives are those of the discretised maps.
//!   Terminal kernels evaluate at one instant and take no `dt`.
//! - Path constraints `g(x_k, u_k, p_k)` are evaluated at the start of the interval.
//! - Slices must have exactly the documented lengths; kernels may panic if a slice is
//!   shorter (a caller bug, checked by the runtime at set-up), and never panic on numbers.
//!
//! The default methods make a minimal hand-written model short: only the value kernels and
//! their first and second derivatives are required; the fused kernels
//! ([`Model::stage_values`], [`Model::stage_derivatives`], [`Model::terminal_derivatives`])
//! default to calling them, and generated models override them with code that shares
//! subexpressions between all outputs.

/// Whether the model's dynamics are a discrete map or an ODE discretised by generated code.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeDomain {
    /// `x⁺ = f(x, u, p)`; the kernels ignore `dt`.
    Discrete,
    /// `ẋ = f_c(x, u, p)`, discretised over each interval `dt` by `rk4_steps` RK4 steps.
    Continuous {
        /// Number of fixed RK4 steps per interval.
        rk4_steps: usize,
    },
}

/// The structural non-zeros of a derivative matrix.
///
/// Entries outside the pattern are exactly zero for every input; kernels still write the
/// whole dense output (zeros included), so the pattern is only an optimisation hint for
/// sparse assembly.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sparsity {
    /// Every entry may be non-zero (for symmetric matrices: every upper-triangular entry).
    Dense,
    /// Only these `(row, column)` entries may be non-zero, sorted by column, then row. For
    /// symmetric matrices (Hessians) only entries with `row <= column` are listed.
    Entries(&'static [(usize, usize)]),
}

impl Sparsity {
    /// Whether entry `(row, col)` may be non-zero. For symmetric patterns pass any order:
    /// `(row, col)` and `(col, row)` are looked up as the upper-triangular entry.
    pub fn contains(&self, row: usize, col: usize, symmetric: bool) -> bool {
        let (r, c) = if symmetric && row > col {
            (col, row)
        } else {
            (row, col)
        };
        match self {
            Sparsity::Dense => true,
            // The entries are sorted by column, then row: search with that key order.
            Sparsity::Entries(entries) => entries
                .binary_search_by_key(&(c, r), |&(row, col)| (col, row))
                .is_ok(),
        }
    }

    /// The structural non-zeros of a `rows × cols` matrix, column by column; for a symmetric
    /// matrix only the upper triangle (`row <= col`).
    pub fn entries(
        &self,
        rows: usize,
        cols: usize,
        symmetric: bool,
    ) -> impl Iterator<Item = (usize, usize)> + '_ {
        let dense = matches!(self, Sparsity::Dense);
        let listed: &'static [(usize, usize)] = match self {
            Sparsity::Dense => &[],
            Sparsity::Entries(e) => e,
        };
        let dense_iter = (0..cols)
            .flat_map(move |c| (0..rows).map(move |r| (r, c)))
            .filter(move |&(r, c)| dense && (!symmetric || r <= c));
        dense_iter.chain(listed.iter().copied())
    }
}

/// Operation counts of one generated kernel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct KernelReport {
    /// Kernel name, as the trait method it implements (e.g. `"dynamics_jacobian"`).
    pub name: &'static str,
    /// Operations after differentiation and before e-graph simplification.
    pub ops_before_simplification: usize,
    /// Operations in the emitted code: one per arithmetic operation or function call;
    /// loads of inputs and stores of outputs are not counted.
    pub ops_emitted: usize,
    /// The budget that cut this kernel's e-graph pass short, if any.
    pub budget_hit: Option<SimplificationBudget>,
}

/// A budget of the code generator's e-graph simplification that cut a pass short. The
/// kernel is correct either way (the e-graph holds only equal forms, and extraction never
/// returns one costlier than its input); it may be less simplified than the rules allow.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SimplificationBudget {
    /// The e-graph reached its e-node limit: the usual end of the kernel pass on kernels of
    /// more than a few dozen operations, whose e-graph may grow to ten e-nodes per input
    /// e-node.
    Nodes,
    /// The e-class analysis used up its update budget: never seen on the thesis models
    /// (they use under 3 % of it); a sign of an input the analysis converges on slowly.
    AnalysisUpdates,
}

/// What the code generator did for one model.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CodegenReport {
    /// Model (module) name.
    pub model: &'static str,
    /// One entry per generated kernel.
    pub kernels: &'static [KernelReport],
    /// The budget that cut the e-graph pass on the model's own outputs (before
    /// differentiation, shared by every kernel) short, if any.
    pub model_pass_budget_hit: Option<SimplificationBudget>,
}

impl CodegenReport {
    /// The report of the kernel called `name`, if it was generated.
    pub fn kernel(&self, name: &str) -> Option<&KernelReport> {
        self.kernels.iter().find(|k| k.name == name)
    }
}

/// Output buffers of [`Model::stage_derivatives`]: everything one SQP iteration needs from
/// one stage. Lengths as documented on the individual kernels.
#[derive(Debug)]
pub struct StageDerivatives<'a> {
    /// `f(x, u, p)`, length `NX`.
    pub dynamics: &'a mut [f64],
    /// `[∂f/∂x | ∂f/∂u]`, `NX × (NX+NU)` column-major.
    pub dynamics_jacobian: &'a mut [f64],
    /// `∇_(x,u) ℓ`, length `NX+NU`.
    pub cost_gradient: &'a mut [f64],
    /// `g(x, u, p)`, length `NG`.
    pub constraints: &'a mut [f64],
    /// `∂g/∂(x,u)`, `NG × (NX+NU)` column-major.
    pub constraints_jacobian: &'a mut [f64],
    /// `∇²_(x,u) (σℓ + μᵀf + νᵀg)`, `(NX+NU) × (NX+NU)` column-major, symmetric.
    pub lagrangian_hessian: &'a mut [f64],
}

/// Output buffers of [`Model::terminal_derivatives`].
#[derive(Debug)]
pub struct TerminalDerivatives<'a> {
    /// `∇_x F`, length `NX`.
    pub cost_gradient: &'a mut [f64],
    /// `g_T(x, p)`, length `NGT`.
    pub constraints: &'a mut [f64],
    /// `∂g_T/∂x`, `NGT × NX` column-major.
    pub constraints_jacobian: &'a mut [f64],
    /// `∇²_x (σF + νᵀg_T)`, `NX × NX` column-major, symmetric.
    pub lagrangian_hessian: &'a mut [f64],
}

/// One stage of an optimal control problem, with exact first and second derivatives.
///
/// See the [module documentation](self) for the conventions (ordering, storage, `dt`).
pub trait Model {
    /// Model name (the module name for generated models).
    const NAME: &'static str;
    /// Number of states.
    const NX: usize;
    /// Number of controls.
    const NU: usize;
    /// Number of parameters per stage.
    const NP: usize;
    /// Number of path constraints.
    const NG: usize;
    /// Number of terminal constraints.
    const NGT: usize;
    /// Discrete map or ODE.
    const TIME_DOMAIN: TimeDomain;
    /// Whether the model defines a terminal cost (otherwise `F ≡ 0`).
    const HAS_TERMINAL_COST: bool = false;

    /// Structural non-zeros of [`Model::dynamics_jacobian`] (`NX × (NX+NU)`).
    const DYNAMICS_JACOBIAN_SPARSITY: Sparsity = Sparsity::Dense;
    /// Structural non-zeros of [`Model::path_constraints_jacobian`] (`NG × (NX+NU)`).
    const PATH_CONSTRAINTS_JACOBIAN_SPARSITY: Sparsity = Sparsity::Dense;
    /// Structural non-zeros (upper triangle) of [`Model::lagrangian_hessian`].
    const LAGRANGIAN_HESSIAN_SPARSITY: Sparsity = Sparsity::Dense;
    /// Structural non-zeros of [`Model::terminal_constraints_jacobian`] (`NGT × NX`).
    const TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY: Sparsity = Sparsity::Dense;
    /// Structural non-zeros (upper triangle) of [`Model::terminal_lagrangian_hessian`].
    const TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY: Sparsity = Sparsity::Dense;

    /// `out = f(x, u, p)` (length `NX`): the next state.
    fn dynamics(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]);

    /// `out = [∂f/∂x | ∂f/∂u]`, `NX × (NX+NU)` column-major.
    fn dynamics_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]);

    /// The stage cost `ℓ(x, u, p)`.
    fn stage_cost(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64) -> f64;

    /// `out = ∇_(x,u) ℓ` (length `NX+NU`).
    fn stage_cost_gradient(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]);

    /// `out = g(x, u, p)` (length `NG`). Default: no path constraints.
    fn path_constraints(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        let _ = (x, u, p, dt, out);
    }

    /// `out = ∂g/∂(x,u)`, `NG × (NX+NU)` column-major. Default: no path constraints.
    fn path_constraints_jacobian(&self, x: &[f64], u: &[f64], p: &[f64], dt: f64, out: &mut [f64]) {
        let _ = (x, u, p, dt, out);
    }

    /// `out = ∇²_(x,u) (σ·ℓ + μᵀf + νᵀg)`, `(NX+NU)²` column-major, symmetric;
    /// `mu` has length `NX`, `nu` length `NG`.
    #[allow(clippy::too_many_arguments)]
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
    );

    /// The terminal cost `F(x, p)`. Default: `0`.
    fn terminal_cost(&self, x: &[f64], p: &[f64]) -> f64 {
        let _ = (x, p);
        0.0
    }

    /// `out = ∇_x F` (length `NX`). Default: zero.
    fn terminal_cost_gradient(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        let _ = (x, p);
        out.fill(0.0);
    }

    /// `out = g_T(x, p)` (length `NGT`). Default: no terminal constraints.
    fn terminal_constraints(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        let _ = (x, p, out);
    }

    /// `out = ∂g_T/∂x`, `NGT × NX` column-major. Default: no terminal constraints.
    fn terminal_constraints_jacobian(&self, x: &[f64], p: &[f64], out: &mut [f64]) {
        let _ = (x, p, out);
    }

    /// `out = ∇²_x (σ·F + νᵀg_T)`, `NX²` column-major, symmetric; `nu` has length `NGT`.
    /// Default: zero (no terminal cost or constraints).
    fn terminal_lagrangian_hessian(
        &self,
        x: &[f64],
        p: &[f64],
        sigma: f64,
        nu: &[f64],
        out: &mut [f64],
    ) {
        let _ = (x, p, sigma, nu);
        out.fill(0.0);
    }

    /// Fused values for line searches: writes `f` into `dynamics` and `g` into
    /// `constraints`, returns `ℓ`.
    fn stage_values(
        &self,
        x: &[f64],
        u: &[f64],
        p: &[f64],
        dt: f64,
        dynamics: &mut [f64],
        constraints: &mut [f64],
    ) -> f64 {
        self.dynamics(x, u, p, dt, dynamics);
        self.path_constraints(x, u, p, dt, constraints);
        self.stage_cost(x, u, p, dt)
    }

    /// Fused values and derivatives of one stage (see [`StageDerivatives`]); returns `ℓ`.
    #[allow(clippy::too_many_arguments)]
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
        self.dynamics(x, u, p, dt, out.dynamics);
        self.dynamics_jacobian(x, u, p, dt, out.dynamics_jacobian);
        self.stage_cost_gradient(x, u, p, dt, out.cost_gradient);
        self.path_constraints(x, u, p, dt, out.constraints);
        self.path_constraints_jacobian(x, u, p, dt, out.constraints_jacobian);
        self.lagrangian_hessian(x, u, p, dt, sigma, mu, nu, out.lagrangian_hessian);
        self.stage_cost(x, u, p, dt)
    }

    /// Fused terminal values and derivatives (see [`TerminalDerivatives`]); returns `F`.
    fn terminal_derivatives(
        &self,
        x: &[f64],
        p: &[f64],
        sigma: f64,
        nu: &[f64],
        out: TerminalDerivatives<'_>,
    ) -> f64 {
        self.terminal_cost_gradient(x, p, out.cost_gradient);
        self.terminal_constraints(x, p, out.constraints);
        self.terminal_constraints_jacobian(x, p, out.constraints_jacobian);
        self.terminal_lagrangian_hessian(x, p, sigma, nu, out.lagrangian_hessian);
        self.terminal_cost(x, p)
    }

    /// Operation counts of the generated kernels (empty for hand-written models).
    fn codegen_report(&self) -> CodegenReport {
        CodegenReport {
            model: Self::NAME,
            kernels: &[],
            model_pass_budget_hit: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::prelude::*;

    #[test]
    fn dense_symmetric_pattern_is_the_upper_triangle() {
        let e: Vec<_> = Sparsity::Dense.entries(3, 3, true).collect();
        assert_eq!(e, vec![(0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)]);
        assert!(Sparsity::Dense.contains(2, 0, true));
    }

    #[test]
    fn listed_pattern_lookup_is_order_insensitive_when_symmetric() {
        const P: Sparsity = Sparsity::Entries(&[(0, 0), (1, 2)]);
        assert!(P.contains(2, 1, true));
        assert!(!P.contains(2, 1, false));
        assert!(!P.contains(1, 1, true));
        assert_eq!(P.entries(3, 3, true).count(), 2);
    }

    #[test]
    fn lookup_follows_the_column_major_order_of_the_entries() {
        // Sorted by column, then row, which is not the tuple order.
        const P: Sparsity = Sparsity::Entries(&[(0, 0), (2, 0), (1, 1), (0, 2)]);
        for &(r, c) in &[(0, 0), (2, 0), (1, 1), (0, 2)] {
            assert!(P.contains(r, c, false), "({r}, {c})");
        }
        assert!(!P.contains(1, 0, false));
        assert!(!P.contains(2, 2, false));
    }
}
