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
//! - **Jacobians** (`∂f/∂z`, `∂g/∂z`) are built both as one reverse sweep per output row
//!   (each visits only the row's own cone; adjoints of a shared trunk are hash-consed across
//!   rows) and as one forward sweep per variable (tangents shared across outputs), and the
//!   smaller result is kept ([`jacobian`]).
//! - **Hessians of Lagrangians** `∇²(σℓ + μᵀf + νᵀg)` start with one reverse sweep seeded
//!   with the multipliers, which gives the gradient `∇L` as nodes of the same graph (all
//!   outputs' adjoints summed in one pass, not one Hessian per output). The second
//!   derivatives are then built both ways and the smaller result is kept
//!   ([`lagrangian_hessian`]): forward-over-reverse (one forward sweep per variable `z_k`
//!   over the entries `∂L/∂z_i`, `i ≤ k`: column `k` of the upper triangle) and
//!   reverse-over-reverse (one reverse sweep per entry `∂L/∂z_i`: row `i`, columns `k ≥ i`).
//!   Both reuse the local partials of the first sweep (the same nodes, by hash-consing) and
//!   only visit nodes that depend on the variables at hand, so both are as sparse as the
//!   dependency structure allows; which one shares more depends on the model, and building
//!   both costs milliseconds.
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

/// The two symbolic orders in which [`jacobian`] can build first derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JacobianMode {
    /// One reverse sweep per output: row `i`.
    Reverse,
    /// One forward sweep per variable: column `k`.
    Forward,
}

/// The Jacobian `∂e_i/∂z_k` of `roots` (one row per root, one column per variable).
///
/// Both [`JacobianMode`]s are built (each in a copy of the graph) and the one needing fewer
/// operations is kept, reverse on a tie: reverse rows share the adjoints of a common trunk
/// across variables, forward columns share tangents across outputs (e.g. 6% fewer
/// operations for the RK4 flow of the test cart-pendulum, whose outputs share every stage).
/// `graph` and `deps` become those of the kept result.
pub fn jacobian(
    graph: &mut Graph,
    deps: &mut Dependencies,
    roots: &[NodeId],
) -> Result<Vec<Vec<NodeId>>, DiffError> {
    let mut best: Option<(usize, Graph, Dependencies, Vec<Vec<NodeId>>)> = None;
    for mode in [JacobianMode::Reverse, JacobianMode::Forward] {
        let (mut g, mut d) = (graph.clone(), deps.clone());
        let rows = jacobian_by(mode, &mut g, &mut d, roots)?;
        let ops = g.op_count(&rows.concat());
        if best.as_ref().is_none_or(|b| ops < b.0) {
            best = Some((ops, g, d, rows));
        }
    }
    let (_, g, d, rows) = best.expect("two modes were tried");
    *graph = g;
    *deps = d;
    Ok(rows)
}

/// [`jacobian`] in one given order; `deps` is updated for the nodes added.
pub fn jacobian_by(
    mode: JacobianMode,
    graph: &mut Graph,
    deps: &mut Dependencies,
    roots: &[NodeId],
) -> Result<Vec<Vec<NodeId>>, DiffError> {
    let rows = match mode {
        JacobianMode::Reverse => {
            let one = graph.constant(1.0);
            roots
                .iter()
                .map(|&r| sweep::reverse(graph, deps, &[(r, one)]))
                .collect::<Result<Vec<_>, _>>()?
        }
        JacobianMode::Forward => {
            let n = deps.variables().len();
            let mut rows = vec![Vec::with_capacity(n); roots.len()];
            for k in 0..n {
                let column = sweep::forward(graph, deps, k, roots)?;
                for (row, id) in rows.iter_mut().zip(column) {
                    row.push(id);
                }
            }
            rows
        }
    };
    deps.update(graph);
    Ok(rows)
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

/// The two symbolic orders in which [`lagrangian_hessian`] can build second derivatives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HessianMode {
    /// One forward sweep per variable `z_k` over the gradient: column `k`, rows `i ≤ k`.
    ForwardOverReverse,
    /// One reverse sweep per gradient entry `∂L/∂z_i`: row `i`, columns `k ≥ i`.
    ReverseOverReverse,
}

/// The Hessian `∇²_z L` of the Lagrangian `L = Σ_r w_r · e_r` given as `terms` `(e_r, w_r)`
/// (for a stage: `(ℓ, σ)`, `(f_i, μ_i)`, `(g_j, ν_j)`), upper triangle only.
///
/// Both [`HessianMode`]s are built (each in a copy of the graph) and the one needing fewer
/// operations is kept, forward-over-reverse on a tie, so the choice is deterministic. Neither
/// order wins everywhere: forward-over-reverse is 5–7% smaller on the holonomic robot and on
/// the RK4-discretised test model, reverse-over-reverse 13–18% smaller on the Newton–Euler
/// arms, whose torques are long chains that every gradient entry shares.
///
/// `graph` and `deps` become those of the kept result.
pub fn lagrangian_hessian(
    graph: &mut Graph,
    deps: &mut Dependencies,
    terms: &[(NodeId, NodeId)],
) -> Result<SymmetricMatrix, DiffError> {
    let mut best: Option<(usize, Graph, Dependencies, SymmetricMatrix)> = None;
    for mode in [
        HessianMode::ForwardOverReverse,
        HessianMode::ReverseOverReverse,
    ] {
        let (mut g, mut d) = (graph.clone(), deps.clone());
        let h = lagrangian_hessian_by(mode, &mut g, &mut d, terms)?;
        let ops = g.op_count(&h.upper);
        if best.as_ref().is_none_or(|b| ops < b.0) {
            best = Some((ops, g, d, h));
        }
    }
    let (_, g, d, h) = best.expect("two modes were tried");
    *graph = g;
    *deps = d;
    Ok(h)
}

/// [`lagrangian_hessian`] in one given order; `deps` is updated for the nodes added.
pub fn lagrangian_hessian_by(
    mode: HessianMode,
    graph: &mut Graph,
    deps: &mut Dependencies,
    terms: &[(NodeId, NodeId)],
) -> Result<SymmetricMatrix, DiffError> {
    let n = deps.variables().len();
    let grad = sweep::reverse(graph, deps, terms)?;
    deps.update(graph);
    let zero = graph.constant(0.0);
    let mut upper = vec![zero; n * (n + 1) / 2];
    match mode {
        HessianMode::ForwardOverReverse => {
            for k in 0..n {
                let column = sweep::forward(graph, deps, k, &grad[..=k])?;
                for (i, id) in column.into_iter().enumerate() {
                    upper[k * (k + 1) / 2 + i] = id;
                }
                deps.update(graph);
            }
        }
        HessianMode::ReverseOverReverse => {
            let one = graph.constant(1.0);
            for i in 0..n {
                let row = sweep::reverse(graph, deps, &[(grad[i], one)])?;
                for (k, &id) in row.iter().enumerate().skip(i) {
                    upper[k * (k + 1) / 2 + i] = id;
                }
                deps.update(graph);
            }
        }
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
    fn both_hessian_modes_agree_and_the_smaller_is_kept() {
        let mut g = Graph::new();
        let e = sample(&mut g);
        let x1 = g.input(Input::State(1));
        let c = g.unary(UnaryOp::Cos, x1);
        let e2 = g.mul(e, c);
        let sigma = g.input(Input::Sigma);
        let mu = g.input(Input::DynamicsMultiplier(0));
        let terms = [(e, sigma), (e2, mu)];
        let deps = Dependencies::new(&g, Variables::stage(2, 1));
        let inputs = Inputs {
            x: &[0.3, -1.2],
            u: &[0.8],
            p: &[2.5],
            sigma: 1.7,
            mu: &[-0.6],
            ..Default::default()
        };
        let mut counts = Vec::new();
        let mut values = Vec::new();
        for mode in [
            HessianMode::ForwardOverReverse,
            HessianMode::ReverseOverReverse,
        ] {
            let (mut g, mut d) = (g.clone(), deps.clone());
            let h = lagrangian_hessian_by(mode, &mut g, &mut d, &terms).unwrap();
            let roots: Vec<NodeId> = h.upper().map(|(_, _, id)| id).collect();
            counts.push(g.op_count(&roots));
            values.push(evaluate(&g, &roots, &inputs));
        }
        for (a, b) in values[0].iter().zip(&values[1]) {
            assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
        }
        let (mut g2, mut d2) = (g.clone(), deps.clone());
        let h = lagrangian_hessian(&mut g2, &mut d2, &terms).unwrap();
        let roots: Vec<NodeId> = h.upper().map(|(_, _, id)| id).collect();
        assert_eq!(g2.op_count(&roots), counts[0].min(counts[1]));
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
        let j = jacobian(&mut g, &mut deps, &[f]).unwrap();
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
