//! Exact first and second derivatives by a direct pass over the DAG (not by rewrite rules).
//!
//! # Modes, and why
//! The model functions are small DAGs (tens to a few thousand nodes) with few outputs and few
//! variables (`n = NX + NU`, typically below 20), and derivatives are built symbolically once,
//! at compile time; what matters is the size of the resulting expressions, not the cost of
//! building them.
//! - **Gradients** (`∇ℓ`, `∇F`, and the gradient of a Lagrangian) use one reverse sweep
//!   ([`sweep::reverse`]): its result has the size of the function's DAG whatever `n`,
//!   whereas forward mode would build `n` tangent copies.
//! - **Jacobians** (`∂f/∂z`, `∂g/∂z`) use one reverse sweep per output row: each sweep only
//!   visits the row's own cone, so structurally independent rows cost nothing extra, and the
//!   adjoints of the shared trunk are hash-consed across rows wherever they coincide.
//! - **Hessians of Lagrangians** `∇²(σℓ + μᵀf + νᵀg)` use forward-over-reverse: one reverse
//!   sweep seeded with the multipliers gives the gradient `∇L` as nodes of the same graph
//!   (all outputs' adjoints summed in one pass, not one Hessian per output), then one forward
//!   sweep per variable `z_k` differentiates the gradient entries `∂L/∂z_i`, `i ≤ k`:
//!   column `k` of the upper triangle. The forward sweep reuses the local partials the
//!   reverse sweep built (the same nodes, by hash-consing), and it only visits nodes that
//!   depend on `z_k`, so it is as sparse as the dependency structure allows.
//!
//! # Structural zeros
//! [`deps::Dependencies`] records which variables each node depends on. Derivatives are only
//! propagated through nodes that depend on the variable at hand; an entry whose expression
//! does not depend on `z_k` is the constant `0` without any work, and the graph's folding
//! turns products with a zero partial into `0` as well (e.g. the second derivative of a
//! linear map). An entry is a *structural non-zero* exactly when its node is not the constant
//! `0` ([`nonzero_pattern`]); sparsity patterns are read off that way.
//!
//! # Signs
//! Chain-rule products and sums move negations outwards and absorb them:
//! `(−a)·b = −(a·b)`, `(−a)·(−b) = a·b`, `a + (−b) = a − b`. These identities are exact in
//! IEEE arithmetic, so no value changes by a single bit, and the negative partials of the
//! operator table (`cos′ = −sin`, `∂(a − b)/∂b = −1`, `∂(a/b)/∂b = −(a/b)/b`) stop costing a
//! negation each: about 10% fewer operations in Jacobians and Hessians of the test models.
//!
//! # Special functions
//! `sinc` is differentiated by its own derivative operators (`sinc′ = sinc_d1`,
//! `sinc_d1′ = sinc_d2`, …) from the operator table, which are finite at `0`; a Hessian of a
//! model that uses `sinc` therefore needs `sinc_d2`, and only a model using `sinc_d3` itself
//! would fail, with [`DiffError::NoDerivative`].

pub mod deps;
pub mod sweep;

pub use deps::{Dependencies, Variables};
pub use sweep::DiffError;

use crate::ir::{Graph, NodeId};

/// The upper triangle of a symmetric `n × n` matrix of nodes, packed column by column:
/// entry `(i, k)` with `i ≤ k` is at `k(k+1)/2 + i`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SymmetricMatrix {
    n: usize,
    upper: Vec<NodeId>,
}

impl SymmetricMatrix {
    /// Dimension `n`.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Entry `(i, k)` (either order).
    pub fn get(&self, i: usize, k: usize) -> NodeId {
        let (i, k) = if i <= k { (i, k) } else { (k, i) };
        self.upper[k * (k + 1) / 2 + i]
    }

    /// The upper-triangular entries `(i, k, node)`, `i ≤ k`, column by column.
    pub fn upper(&self) -> impl Iterator<Item = (usize, usize, NodeId)> + '_ {
        (0..self.n).flat_map(move |k| (0..=k).map(move |i| (i, k, self.get(i, k))))
    }
}

/// The Jacobian `∂e_i/∂z_k` of `roots` (one row per root, one column per variable), by one
/// reverse sweep per row.
pub fn jacobian(
    graph: &mut Graph,
    deps: &Dependencies,
    roots: &[NodeId],
) -> Result<Vec<Vec<NodeId>>, DiffError> {
    let one = graph.constant(1.0);
    roots
        .iter()
        .map(|&r| sweep::reverse(graph, deps, &[(r, one)]))
        .collect()
}

/// The gradient `∂e/∂z_k` of one expression, by one reverse sweep.
pub fn gradient(
    graph: &mut Graph,
    deps: &Dependencies,
    root: NodeId,
) -> Result<Vec<NodeId>, DiffError> {
    let one = graph.constant(1.0);
    sweep::reverse(graph, deps, &[(root, one)])
}

/// The Hessian `∇²_z L` of the Lagrangian `L = Σ_r w_r · e_r` given as `terms` `(e_r, w_r)`
/// (for a stage: `(ℓ, σ)`, `(f_i, μ_i)`, `(g_j, ν_j)`), by forward-over-reverse (see the
/// [module documentation](self)). Only the upper triangle is built.
///
/// `deps` is updated for the nodes the sweeps add to `graph`.
pub fn lagrangian_hessian(
    graph: &mut Graph,
    deps: &mut Dependencies,
    terms: &[(NodeId, NodeId)],
) -> Result<SymmetricMatrix, DiffError> {
    let n = deps.variables().len();
    let grad = sweep::reverse(graph, deps, terms)?;
    deps.update(graph);
    let mut upper = Vec::with_capacity(n * (n + 1) / 2);
    for k in 0..n {
        let column = sweep::forward(graph, deps, k, &grad[..=k])?;
        upper.extend(column);
        deps.update(graph);
    }
    Ok(SymmetricMatrix { n, upper })
}

/// The structural non-zeros among `entries` `((row, col), node)`: those whose node is not the
/// constant `0`, in the order given.
pub fn nonzero_pattern(
    graph: &Graph,
    entries: impl IntoIterator<Item = ((usize, usize), NodeId)>,
) -> Vec<(usize, usize)> {
    entries
        .into_iter()
        .filter(|&(_, id)| !graph.is_const(id, 0.0))
        .map(|(rc, _)| rc)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{evaluate, Input, Inputs, UnaryOp};

    /// `e = sin(x0·u0) + x1²·p0`, with its derivatives in closed form.
    fn sample(g: &mut Graph) -> NodeId {
        let x0 = g.input(Input::State(0));
        let x1 = g.input(Input::State(1));
        let u0 = g.input(Input::Control(0));
        let p0 = g.input(Input::Param(0));
        let a = g.mul(x0, u0);
        let s = g.unary(UnaryOp::Sin, a);
        let q = g.unary(UnaryOp::Powi(2), x1);
        let t = g.mul(q, p0);
        g.add(s, t)
    }

    #[test]
    fn gradient_and_hessian_match_closed_forms() {
        let mut g = Graph::new();
        let e = sample(&mut g);
        let sigma = g.input(Input::Sigma);
        let mut deps = Dependencies::new(&g, Variables::stage(2, 1));
        let grad = gradient(&mut g, &deps, e).unwrap();
        let h = lagrangian_hessian(&mut g, &mut deps, &[(e, sigma)]).unwrap();
        let (x0, x1, u0, p0, sg) = (0.3, -1.2, 0.8, 2.5, 1.7);
        let inputs = Inputs {
            x: &[x0, x1],
            u: &[u0],
            p: &[p0],
            sigma: sg,
            ..Default::default()
        };
        let gv = evaluate(&g, &grad, &inputs);
        let c = (x0 * u0).cos();
        let s = (x0 * u0).sin();
        assert_eq!(gv, vec![u0 * c, 2.0 * x1 * p0, x0 * c]);
        let want = [
            [-u0 * u0 * s, 0.0, c - x0 * u0 * s],
            [0.0, 2.0 * p0, 0.0],
            [c - x0 * u0 * s, 0.0, -x0 * x0 * s],
        ];
        for (i, k, id) in h.upper() {
            let v = evaluate(&g, &[id], &inputs)[0];
            let w = sg * want[i][k];
            assert!((v - w).abs() < 1e-14, "H[{i}][{k}] = {v}, want {w}");
        }
        // Structural zeros are the constant 0, not expressions that evaluate to 0.
        assert!(g.is_const(h.get(0, 1), 0.0));
        assert!(g.is_const(h.get(2, 1), 0.0));
        let pattern = nonzero_pattern(&g, h.upper().map(|(i, k, id)| ((i, k), id)));
        assert_eq!(pattern, vec![(0, 0), (1, 1), (0, 2), (2, 2)]);
    }

    #[test]
    fn linear_maps_have_constant_jacobians_and_zero_hessians() {
        let mut g = Graph::new();
        let x0 = g.input(Input::State(0));
        let u0 = g.input(Input::Control(0));
        let tau = g.constant(0.025);
        let tu = g.mul(tau, u0);
        let f = g.add(x0, tu);
        let mu = g.input(Input::DynamicsMultiplier(0));
        let mut deps = Dependencies::new(&g, Variables::stage(1, 1));
        let j = jacobian(&mut g, &deps, &[f]).unwrap();
        assert!(g.is_const(j[0][0], 1.0));
        assert!(g.is_const(j[0][1], 0.025));
        let h = lagrangian_hessian(&mut g, &mut deps, &[(f, mu)]).unwrap();
        assert!(h.upper().all(|(_, _, id)| g.is_const(id, 0.0)));
    }

    #[test]
    fn sinc_uses_its_own_derivative_operators() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let e = g.unary(UnaryOp::Sinc, x);
        let one = g.constant(1.0);
        let mut deps = Dependencies::new(&g, Variables::terminal(1));
        let h = lagrangian_hessian(&mut g, &mut deps, &[(e, one)]).unwrap();
        assert_eq!(format!("{}", g.display(h.get(0, 0))), "(sinc_d2 x0)");
        let inputs = Inputs {
            x: &[0.0],
            ..Default::default()
        };
        let v = evaluate(&g, &[h.get(0, 0)], &inputs)[0];
        assert!((v + 1.0 / 3.0).abs() < 1e-16);
    }

    #[test]
    fn missing_derivative_is_an_error_not_a_panic() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let e = g.unary(UnaryOp::SincD3, x);
        let deps = Dependencies::new(&g, Variables::terminal(1));
        let err = gradient(&mut g, &deps, e).unwrap_err();
        assert_eq!(
            err,
            DiffError::NoDerivative {
                op: UnaryOp::SincD3
            }
        );
        assert!(err.to_string().contains("sinc_d3"));
    }

    #[test]
    fn negative_partials_are_absorbed_into_subtractions() {
        // d/dx (sin x · cos x) = cos x · cos x − sin x · sin x: three operations beyond sin
        // and cos, and no negation (the plain chain rule would build cos·cos + sin·(−sin)).
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let s = g.unary(UnaryOp::Sin, x);
        let c = g.unary(UnaryOp::Cos, x);
        let e = g.mul(s, c);
        let deps = Dependencies::new(&g, Variables::terminal(1));
        let d = gradient(&mut g, &deps, e).unwrap()[0];
        assert_eq!(g.op_count(&[d]), 2 + 3, "{}", g.display(d));
        assert!(g
            .reachable(&[d])
            .iter()
            .all(|&id| !matches!(g.node(id), crate::ir::Node::Unary(UnaryOp::Neg, _))));
        let inputs = Inputs {
            x: &[0.7],
            ..Default::default()
        };
        let v = evaluate(&g, &[d], &inputs)[0];
        assert_eq!(v, 0.7f64.cos() * 0.7f64.cos() - 0.7f64.sin() * 0.7f64.sin());
    }

    #[test]
    fn a_seed_shared_by_two_outputs_accumulates() {
        // L = μ0·e + μ1·e has gradient (μ0 + μ1)·e′.
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let e = g.unary(UnaryOp::Exp, x);
        let m0 = g.input(Input::DynamicsMultiplier(0));
        let m1 = g.input(Input::DynamicsMultiplier(1));
        let deps = Dependencies::new(&g, Variables::terminal(1));
        let grad = sweep::reverse(&mut g, &deps, &[(e, m0), (e, m1)]).unwrap();
        let inputs = Inputs {
            x: &[0.5],
            mu: &[2.0, 3.0],
            ..Default::default()
        };
        let v = evaluate(&g, &grad, &inputs)[0];
        assert!((v - 5.0 * 0.5f64.exp()).abs() < 1e-14);
    }
}
