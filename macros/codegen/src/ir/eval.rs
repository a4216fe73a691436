//! A reference interpreter for the DAG: the oracle-side evaluator of the engine's tests and
//! the way to check a transformation (simplification, differentiation, lowering) numerically
//! without compiling generated code.

use super::graph::{Graph, Input, Node, NodeId};

/// Values of the kernel arguments an expression may read. Missing entries (a slice shorter
/// than an index) are an error of the caller and panic.
#[derive(Clone, Copy, Debug, Default)]
pub struct Inputs<'a> {
    /// `x`
    pub x: &'a [f64],
    /// `u`
    pub u: &'a [f64],
    /// `p`
    pub p: &'a [f64],
    /// `dt`
    pub dt: f64,
    /// `σ`
    pub sigma: f64,
    /// `μ`
    pub mu: &'a [f64],
    /// `ν`
    pub nu: &'a [f64],
}

impl Inputs<'_> {
    /// The value of one input leaf.
    pub fn get(&self, input: Input) -> f64 {
        match input {
            Input::State(i) => self.x[i as usize],
            Input::Control(i) => self.u[i as usize],
            Input::Param(i) => self.p[i as usize],
            Input::Dt => self.dt,
            Input::Sigma => self.sigma,
            Input::DynamicsMultiplier(i) => self.mu[i as usize],
            Input::ConstraintMultiplier(i) => self.nu[i as usize],
        }
    }
}

/// Evaluates `roots` at `inputs`, computing each reachable node once.
pub fn evaluate(graph: &Graph, roots: &[NodeId], inputs: &Inputs<'_>) -> Vec<f64> {
    let order = graph.reachable(roots);
    let mut value = vec![f64::NAN; graph.len()];
    for id in order {
        value[id.index()] = match graph.node(id) {
            Node::Const(c) => c.value(),
            Node::Input(i) => inputs.get(i),
            Node::Unary(op, a) => op.eval(value[a.index()]),
            Node::Binary(op, a, b) => op.eval(value[a.index()], value[b.index()]),
        };
    }
    roots.iter().map(|r| value[r.index()]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::op::{BinaryOp, UnaryOp};

    #[test]
    fn evaluates_shared_nodes_once_and_matches_plain_rust() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let u = g.input(Input::Control(1));
        let p = g.input(Input::Param(0));
        let s = g.add(x, u);
        let e = g.unary(UnaryOp::Exp, s);
        let a = g.binary(BinaryOp::Atan2, e, p);
        let r = g.mul(a, e);
        let xs = [0.3];
        let us = [9.0, -0.7];
        let ps = [1.5];
        let inputs = Inputs {
            x: &xs,
            u: &us,
            p: &ps,
            ..Default::default()
        };
        let v = evaluate(&g, &[r, e], &inputs);
        let ev = (0.3f64 - 0.7).exp();
        assert_eq!(v[1], ev);
        assert_eq!(v[0], ev.atan2(1.5) * ev);
    }
}
