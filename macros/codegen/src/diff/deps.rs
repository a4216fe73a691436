//! Dependency analysis: for every node of a [`Graph`], the set of differentiation variables
//! it depends on structurally.
//!
//! A node depends on variable `z_k` if the leaf `z_k` is reachable from it. Derivatives are
//! only propagated along edges into nodes with a non-empty set (reverse mode) and tangents
//! only through nodes whose set contains the direction (forward mode), so parameters,
//! multipliers, constants and `dt` never produce derivative nodes, and a derivative entry whose
//! output does not depend on the variable is never built: it is the constant `0`.

use crate::ir::{Graph, Input, Node, NodeId};

/// The differentiation variables `z` of one family of kernels, in output order.
///
/// Stage kernels differentiate with respect to `z = (x, u)` (states first, then controls,
/// as the `Model` trait orders them); terminal kernels with respect to `x` only.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Variables {
    leaves: Vec<Input>,
}

impl Variables {
    /// `z = (x_0, …, x_{nx−1}, u_0, …, u_{nu−1})`.
    pub fn stage(nx: usize, nu: usize) -> Self {
        let x = (0..nx).map(|i| Input::State(i as u32));
        let u = (0..nu).map(|j| Input::Control(j as u32));
        Variables {
            leaves: x.chain(u).collect(),
        }
    }

    /// `z = (x_0, …, x_{nx−1})`.
    pub fn terminal(nx: usize) -> Self {
        Variables::stage(nx, 0)
    }

    /// Number of variables `n`.
    pub fn len(&self) -> usize {
        self.leaves.len()
    }

    /// Whether there are no variables.
    pub fn is_empty(&self) -> bool {
        self.leaves.is_empty()
    }

    /// The leaves, in order.
    pub fn leaves(&self) -> &[Input] {
        &self.leaves
    }

    /// The position `k` of `input` in `z`, if it is a variable.
    pub fn position(&self, input: Input) -> Option<usize> {
        self.leaves.iter().position(|&l| l == input)
    }
}

/// Variable sets of every node of a graph, as bit sets (`words` 64-bit words per node).
///
/// The graph may grow after the analysis (differentiation appends nodes); [`Self::update`]
/// extends the sets to the new nodes, which is cheap because nodes are topologically ordered.
#[derive(Clone, Debug)]
pub struct Dependencies {
    vars: Variables,
    words: usize,
    bits: Vec<u64>,
    nodes: usize,
}

impl Dependencies {
    /// The variable sets of every node of `graph` with respect to `vars`.
    pub fn new(graph: &Graph, vars: Variables) -> Self {
        let words = vars.len().div_ceil(64).max(1);
        let mut deps = Dependencies {
            vars,
            words,
            bits: Vec::new(),
            nodes: 0,
        };
        deps.update(graph);
        deps
    }

    /// The variables.
    pub fn variables(&self) -> &Variables {
        &self.vars
    }

    /// Extends the analysis to nodes added to `graph` since the last call.
    pub fn update(&mut self, graph: &Graph) {
        let nodes = graph.nodes();
        self.bits.resize(nodes.len() * self.words, 0);
        for (i, node) in nodes.iter().enumerate().skip(self.nodes) {
            let w = self.words;
            match *node {
                Node::Const(_) => {}
                Node::Input(input) => {
                    if let Some(k) = self.vars.position(input) {
                        self.bits[i * w + k / 64] |= 1 << (k % 64);
                    }
                }
                Node::Unary(..) | Node::Binary(..) => {
                    // Children precede their parent, so their sets are final.
                    for child in node.children() {
                        let c = child.index();
                        for j in 0..w {
                            self.bits[i * w + j] |= self.bits[c * w + j];
                        }
                    }
                }
            }
        }
        self.nodes = nodes.len();
    }

    fn set(&self, id: NodeId) -> &[u64] {
        let i = id.index();
        assert!(
            i < self.nodes,
            "dependency sets are stale: call Dependencies::update after growing the graph"
        );
        &self.bits[i * self.words..(i + 1) * self.words]
    }

    /// Whether `id` depends on any variable.
    pub fn any(&self, id: NodeId) -> bool {
        self.set(id).iter().any(|&w| w != 0)
    }

    /// Whether `id` depends on variable `k`.
    pub fn contains(&self, id: NodeId, k: usize) -> bool {
        self.set(id)[k / 64] & (1 << (k % 64)) != 0
    }

    /// The variables `id` depends on, ascending.
    pub fn list(&self, id: NodeId) -> Vec<usize> {
        (0..self.vars.len())
            .filter(|&k| self.contains(id, k))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::UnaryOp;

    #[test]
    fn sets_follow_reachability_and_ignore_non_variables() {
        let mut g = Graph::new();
        let x1 = g.input(Input::State(1));
        let u0 = g.input(Input::Control(0));
        let p = g.input(Input::Param(0));
        let mu = g.input(Input::DynamicsMultiplier(0));
        let a = g.mul(x1, p);
        let b = g.unary(UnaryOp::Sin, a);
        let c = g.add(b, u0);
        let d = g.mul(mu, p);
        let deps = Dependencies::new(&g, Variables::stage(2, 1));
        assert_eq!(deps.list(c), vec![1, 2]);
        assert_eq!(deps.list(b), vec![1]);
        assert!(!deps.any(d));
        assert!(!deps.any(p));
    }

    #[test]
    fn update_extends_to_new_nodes_and_many_words() {
        let mut g = Graph::new();
        let vars = Variables::stage(70, 2);
        let x69 = g.input(Input::State(69));
        let mut deps = Dependencies::new(&g, vars);
        let u1 = g.input(Input::Control(1));
        let s = g.add(x69, u1);
        deps.update(&g);
        assert_eq!(deps.list(s), vec![69, 71]);
        assert_eq!(deps.variables().position(Input::Control(1)), Some(71));
    }
}
