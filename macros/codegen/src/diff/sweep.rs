//! The two elementary passes over the DAG: the reverse (adjoint) sweep and the forward
//! (tangent) sweep. Both take every local partial derivative from the operator table
//! ([`UnaryOp::derivative`], [`BinaryOp::partials`](crate::ir::BinaryOp::partials)) and build the chain rule with the
//! graph's smart constructors, so products with `0` and `1` fold away and partials that
//! both sweeps need (`cos a` for `sin a`, …) are one shared node.

use std::fmt;

use super::deps::Dependencies;
use crate::ir::{Graph, Node, NodeId, UnaryOp};

/// Why a derivative could not be built.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum DiffError {
    /// The operator table has no derivative for `op` (only `sinc_d3`, whose derivative would
    /// be a fourth derivative of `sinc`).
    NoDerivative {
        /// The operator.
        op: UnaryOp,
    },
}

impl fmt::Display for DiffError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DiffError::NoDerivative { op } => write!(
                f,
                "cannot differentiate `{}`: nmpc provides derivatives of `sinc` up to the third \
                 order, and the Hessian of this model would need a higher one",
                op.name()
            ),
        }
    }
}

impl std::error::Error for DiffError {}

/// The local partial derivatives `∂v/∂c` of node `v` with respect to each child `c` that
/// depends on a variable (at most two; children without dependencies are left out because
/// their derivative contributions vanish).
fn local_partials(
    graph: &mut Graph,
    deps: &Dependencies,
    v: NodeId,
) -> Result<Vec<(NodeId, NodeId)>, DiffError> {
    Ok(match graph.node(v) {
        Node::Const(_) | Node::Input(_) => Vec::new(),
        Node::Unary(op, a) => {
            if !deps.any(a) {
                return Ok(Vec::new());
            }
            let d = op
                .derivative(graph, a, v)
                .ok_or(DiffError::NoDerivative { op })?;
            vec![(a, d)]
        }
        Node::Binary(op, a, b) => {
            let (da, db) = (deps.any(a), deps.any(b));
            if !da && !db {
                return Ok(Vec::new());
            }
            let [pa, pb] = op.partials(graph, a, b, v);
            let mut out = Vec::with_capacity(2);
            if da {
                out.push((a, pa));
            }
            if db {
                out.push((b, pb));
            }
            out
        }
    })
}

/// Reverse sweep: the gradient with respect to the variables of `deps` of
/// `Σ_r w_r · e_r` for the `seeds` `(e_r, w_r)` (an expression and its weight, which must not
/// depend on the variables: a multiplier, `σ`, or the constant `1`).
///
/// Every node `v` reachable from the seeds gets an adjoint `v̄ = Σ_{parents p} p̄ · ∂p/∂v`,
/// accumulated over parents in descending id order (deterministic), and only along edges into
/// nodes that depend on a variable. Returns `z̄_k` for every variable `k` (constant `0` where
/// nothing depends on `z_k`). The cost is proportional to the size of the seeds' cone,
/// independent of the number of variables.
pub fn reverse(
    graph: &mut Graph,
    deps: &Dependencies,
    seeds: &[(NodeId, NodeId)],
) -> Result<Vec<NodeId>, DiffError> {
    let vars = deps.variables().clone();
    let zero = graph.constant(0.0);
    let mut adjoint: Vec<Option<NodeId>> = vec![None; graph.len()];
    let mut roots = Vec::with_capacity(seeds.len());
    for &(root, weight) in seeds {
        if !deps.any(root) {
            continue;
        }
        adjoint[root.index()] = Some(accumulate(graph, adjoint[root.index()], weight));
        roots.push(root);
    }
    for v in graph.reachable(&roots).into_iter().rev() {
        let Some(bar) = adjoint[v.index()] else {
            continue;
        };
        if graph.is_const(bar, 0.0) {
            continue;
        }
        for (child, partial) in local_partials(graph, deps, v)? {
            let contribution = signed_mul(graph, bar, partial);
            adjoint[child.index()] = Some(accumulate(graph, adjoint[child.index()], contribution));
        }
    }
    Ok(vars
        .leaves()
        .iter()
        .map(|&leaf| {
            let id = graph.input(leaf);
            adjoint.get(id.index()).copied().flatten().unwrap_or(zero)
        })
        .collect())
}

/// Forward sweep: the directional derivatives `ṫ = ∂t/∂z_k` of every target `t` in the
/// direction of variable `k`.
///
/// Every node `v` that depends on `z_k` and is reachable from the targets gets a tangent
/// `v̇ = Σ_{children c} ∂v/∂c · ċ`, in ascending id order; nodes that do not depend on `z_k`
/// have tangent `0` and are never visited. `deps` must be up to date for the targets.
pub fn forward(
    graph: &mut Graph,
    deps: &Dependencies,
    k: usize,
    targets: &[NodeId],
) -> Result<Vec<NodeId>, DiffError> {
    let zero = graph.constant(0.0);
    let one = graph.constant(1.0);
    let mut tangent: Vec<Option<NodeId>> = vec![None; graph.len()];
    let live: Vec<NodeId> = targets
        .iter()
        .copied()
        .filter(|&t| deps.contains(t, k))
        .collect();
    for v in graph.reachable(&live) {
        if !deps.contains(v, k) {
            continue;
        }
        let dot = match graph.node(v) {
            // The only leaf depending on z_k is z_k itself.
            Node::Input(_) => one,
            Node::Const(_) => continue,
            Node::Unary(..) | Node::Binary(..) => {
                let mut acc = None;
                for (child, partial) in local_partials(graph, deps, v)? {
                    if let Some(child_dot) = tangent[child.index()] {
                        let term = signed_mul(graph, partial, child_dot);
                        acc = Some(accumulate(graph, acc, term));
                    }
                }
                acc.unwrap_or(zero)
            }
        };
        tangent[v.index()] = Some(dot);
    }
    Ok(targets
        .iter()
        .map(|t| tangent[t.index()].unwrap_or(zero))
        .collect())
}

/// `acc + term`, or `term` for an empty accumulator.
fn accumulate(graph: &mut Graph, acc: Option<NodeId>, term: NodeId) -> NodeId {
    match acc {
        None => term,
        Some(a) => signed_add(graph, a, term),
    }
}

/// `(m, true)` for `−m`, `(a, false)` otherwise.
fn strip_neg(graph: &Graph, a: NodeId) -> (NodeId, bool) {
    match graph.node(a) {
        Node::Unary(UnaryOp::Neg, m) => (m, true),
        _ => (a, false),
    }
}

/// `a · b` with the signs of negated factors moved out: `(−a)·(−b) = a·b` and
/// `(−a)·b = −(a·b)`. Both are exact in IEEE arithmetic (rounding is symmetric), so values
/// are unchanged bit for bit; the outer negation is usually absorbed by the accumulation
/// ([`signed_add`]), which is how chain-rule products of negative partials (`cos′ = −sin`,
/// `∂(a − b)/∂b = −1`, `∂(a/b)/∂b = −a/b²`) avoid a negation each.
fn signed_mul(graph: &mut Graph, a: NodeId, b: NodeId) -> NodeId {
    let (ma, na) = strip_neg(graph, a);
    let (mb, nb) = strip_neg(graph, b);
    let m = graph.mul(ma, mb);
    if na != nb {
        graph.neg(m)
    } else {
        m
    }
}

/// `a + b` with negations absorbed: `a + (−b) = a − b`, `(−a) + b = b − a`,
/// `(−a) + (−b) = −(a + b)` (exact in IEEE arithmetic, like [`signed_mul`]).
fn signed_add(graph: &mut Graph, a: NodeId, b: NodeId) -> NodeId {
    match (strip_neg(graph, a), strip_neg(graph, b)) {
        ((a, false), (b, true)) => graph.sub(a, b),
        ((a, true), (b, false)) => graph.sub(b, a),
        ((a, true), (b, true)) => {
            let s = graph.add(a, b);
            graph.neg(s)
        }
        _ => graph.add(a, b),
    }
}
