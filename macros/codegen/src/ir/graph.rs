//! The scalar expression DAG every stage of the engine works on.
//!
//! A [`Graph`] is hash-consed: building the same node twice returns the same [`NodeId`],
//! so common subexpressions are shared by construction. Children always have smaller ids
//! than their parents, so the node vector is in topological order and a forward scan is a
//! valid evaluation order.
//!
//! The smart constructors ([`Graph::unary`], [`Graph::binary`] and the shortcuts) fold
//! constants and apply a handful of local identities (`a + 0 = a`, `a · 1 = a`, `a · 0 = 0`,
//! `−(−a) = a`, `a − a = 0`, `a / a = 1`, …) so that differentiation does not flood the
//! graph with trivial nodes. Folding never creates a non-finite constant: an operation on
//! constants whose result is NaN or infinite stays symbolic, so that it surfaces in the
//! emitted code exactly where the model wrote it. Everything else (algebraic and
//! trigonometric identities, removable singularities) is the e-graph's job.

use std::collections::HashMap;
use std::fmt;

use super::op::{BinaryOp, UnaryOp};

/// Index of a node in a [`Graph`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct NodeId(u32);

impl NodeId {
    /// The position of the node in [`Graph::nodes`].
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// A leaf that is read from a kernel argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Input {
    /// `x[i]`
    State(u32),
    /// `u[i]`
    Control(u32),
    /// `p[i]`
    Param(u32),
    /// The interval length `dt` of continuous models.
    Dt,
    /// The cost weight `σ` of a Lagrangian Hessian.
    Sigma,
    /// `μ[i]`, the multiplier of the i-th dynamics output in a Lagrangian.
    DynamicsMultiplier(u32),
    /// `ν[i]`, the multiplier of the i-th (path or terminal) constraint in a Lagrangian.
    ConstraintMultiplier(u32),
}

/// A constant, stored by its bit pattern so that nodes can be hashed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Constant(u64);

impl Constant {
    /// The constant `v`; `-0.0` is stored as `0.0`.
    pub fn new(v: f64) -> Self {
        let v = if v == 0.0 { 0.0 } else { v };
        Constant(v.to_bits())
    }

    /// The value.
    pub fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

/// One node of the DAG.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Node {
    /// A literal.
    Const(Constant),
    /// A kernel argument.
    Input(Input),
    /// `op(a)`
    Unary(UnaryOp, NodeId),
    /// `op(a, b)`
    Binary(BinaryOp, NodeId, NodeId),
}

impl Node {
    /// The children of the node, in argument order.
    pub fn children(&self) -> impl Iterator<Item = NodeId> {
        let (a, b) = match *self {
            Node::Const(_) | Node::Input(_) => (None, None),
            Node::Unary(_, a) => (Some(a), None),
            Node::Binary(_, a, b) => (Some(a), Some(b)),
        };
        a.into_iter().chain(b)
    }

    /// Whether the node is an operation (counted by [`Graph::op_count`]).
    pub fn is_op(&self) -> bool {
        matches!(self, Node::Unary(..) | Node::Binary(..))
    }
}

/// A hash-consed expression DAG; see the [module documentation](self).
#[derive(Clone, Default)]
pub struct Graph {
    nodes: Vec<Node>,
    index: HashMap<Node, NodeId>,
}

impl Graph {
    /// An empty graph.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the graph has no nodes.
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// All nodes, in topological order (children before parents).
    pub fn nodes(&self) -> &[Node] {
        &self.nodes
    }

    /// The node `id`.
    pub fn node(&self, id: NodeId) -> Node {
        self.nodes[id.index()]
    }

    /// The value of `id` if it is a constant.
    pub fn const_value(&self, id: NodeId) -> Option<f64> {
        match self.node(id) {
            Node::Const(c) => Some(c.value()),
            _ => None,
        }
    }

    /// Whether `id` is the constant `v`.
    pub fn is_const(&self, id: NodeId, v: f64) -> bool {
        self.const_value(id) == Some(v)
    }

    /// Adds `node` verbatim (no folding), or returns the existing copy.
    ///
    /// # Panics
    /// If a child id is not already in the graph (ids must come from this graph).
    pub fn intern(&mut self, node: Node) -> NodeId {
        if let Some(&id) = self.index.get(&node) {
            return id;
        }
        let id = NodeId(u32::try_from(self.nodes.len()).expect("graph exceeds u32::MAX nodes"));
        for child in node.children() {
            assert!(
                child < id,
                "child {child:?} of a new node is not in the graph"
            );
        }
        self.nodes.push(node);
        self.index.insert(node, id);
        id
    }

    /// The constant `v`.
    pub fn constant(&mut self, v: f64) -> NodeId {
        self.intern(Node::Const(Constant::new(v)))
    }

    /// The input leaf `input`.
    pub fn input(&mut self, input: Input) -> NodeId {
        self.intern(Node::Input(input))
    }

    /// `op(a)`, with constant folding and local identities.
    pub fn unary(&mut self, op: UnaryOp, a: NodeId) -> NodeId {
        if let Some(v) = self.const_value(a) {
            let r = op.eval(v);
            if r.is_finite() {
                return self.constant(r);
            }
        }
        match (op, self.node(a)) {
            (UnaryOp::Neg, Node::Unary(UnaryOp::Neg, inner)) => return inner,
            (UnaryOp::Powi(0), _) => return self.constant(1.0),
            (UnaryOp::Powi(1), _) => return a,
            _ => {}
        }
        self.intern(Node::Unary(op, a))
    }

    /// `op(a, b)`, with constant folding and local identities. The arguments of `+`, `·`
    /// and `hypot` are put in a canonical order so that `a + b` and `b + a` share a node.
    pub fn binary(&mut self, op: BinaryOp, a: NodeId, b: NodeId) -> NodeId {
        if let (Some(x), Some(y)) = (self.const_value(a), self.const_value(b)) {
            let r = op.eval(x, y);
            if r.is_finite() {
                return self.constant(r);
            }
        }
        let is = |g: &Self, id: NodeId, v: f64| g.is_const(id, v);
        match op {
            BinaryOp::Add => {
                if is(self, a, 0.0) {
                    return b;
                }
                if is(self, b, 0.0) {
                    return a;
                }
            }
            BinaryOp::Sub => {
                if is(self, b, 0.0) {
                    return a;
                }
                if is(self, a, 0.0) {
                    return self.unary(UnaryOp::Neg, b);
                }
                if a == b {
                    return self.constant(0.0);
                }
            }
            BinaryOp::Mul => {
                if is(self, a, 0.0) || is(self, b, 0.0) {
                    return self.constant(0.0);
                }
                if is(self, a, 1.0) {
                    return b;
                }
                if is(self, b, 1.0) {
                    return a;
                }
                if is(self, a, -1.0) {
                    return self.unary(UnaryOp::Neg, b);
                }
                if is(self, b, -1.0) {
                    return self.unary(UnaryOp::Neg, a);
                }
            }
            BinaryOp::Div => {
                if is(self, b, 1.0) {
                    return a;
                }
                if is(self, b, -1.0) {
                    return self.unary(UnaryOp::Neg, a);
                }
                if is(self, a, 0.0) && !is(self, b, 0.0) {
                    return self.constant(0.0);
                }
                if a == b {
                    return self.constant(1.0);
                }
            }
            _ => {}
        }
        let (a, b) = if matches!(op, BinaryOp::Add | BinaryOp::Mul | BinaryOp::Hypot) && b < a {
            (b, a)
        } else {
            (a, b)
        };
        self.intern(Node::Binary(op, a, b))
    }

    /// `a + b`
    pub fn add(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Add, a, b)
    }

    /// `a − b`
    pub fn sub(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Sub, a, b)
    }

    /// `a · b`
    pub fn mul(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Mul, a, b)
    }

    /// `a / b`
    pub fn div(&mut self, a: NodeId, b: NodeId) -> NodeId {
        self.binary(BinaryOp::Div, a, b)
    }

    /// `−a`
    pub fn neg(&mut self, a: NodeId) -> NodeId {
        self.unary(UnaryOp::Neg, a)
    }

    /// `Σ terms` (`0` for no terms), summed left to right.
    pub fn sum(&mut self, terms: impl IntoIterator<Item = NodeId>) -> NodeId {
        let mut acc: Option<NodeId> = None;
        for t in terms {
            acc = Some(match acc {
                None => t,
                Some(s) => self.add(s, t),
            });
        }
        acc.unwrap_or_else(|| self.constant(0.0))
    }

    /// Every node reachable from `roots`, in ascending id (= topological) order.
    pub fn reachable(&self, roots: &[NodeId]) -> Vec<NodeId> {
        let mut seen = vec![false; self.nodes.len()];
        let mut stack: Vec<NodeId> = roots.to_vec();
        while let Some(id) = stack.pop() {
            if std::mem::replace(&mut seen[id.index()], true) {
                continue;
            }
            stack.extend(self.node(id).children());
        }
        seen.iter()
            .enumerate()
            .filter(|(_, &s)| s)
            .map(|(i, _)| NodeId(i as u32))
            .collect()
    }

    /// Number of distinct operations (unary and binary nodes) reachable from `roots`:
    /// the cost of evaluating all roots with every shared node computed once.
    pub fn op_count(&self, roots: &[NodeId]) -> usize {
        self.reachable(roots)
            .into_iter()
            .filter(|&id| self.node(id).is_op())
            .count()
    }

    /// Rebuilds `roots` with every node in `replace` swapped for its image, through the
    /// smart constructors (so folding applies to the result). Typical use: substitute
    /// input leaves by expressions, e.g. the stages of an RK4 step.
    pub fn substitute(
        &mut self,
        roots: &[NodeId],
        replace: &HashMap<NodeId, NodeId>,
    ) -> Vec<NodeId> {
        let mut image: HashMap<NodeId, NodeId> = replace.clone();
        for id in self.reachable(roots) {
            if image.contains_key(&id) {
                continue;
            }
            let new = match self.node(id) {
                Node::Const(_) | Node::Input(_) => id,
                Node::Unary(op, a) => {
                    let a2 = image[&a];
                    if a2 == a {
                        id
                    } else {
                        self.unary(op, a2)
                    }
                }
                Node::Binary(op, a, b) => {
                    let (a2, b2) = (image[&a], image[&b]);
                    if a2 == a && b2 == b {
                        id
                    } else {
                        self.binary(op, a2, b2)
                    }
                }
            };
            image.insert(id, new);
        }
        roots.iter().map(|r| image[r]).collect()
    }

    /// Copies the subgraph of `roots` from `other` into `self` (through [`Graph::intern`],
    /// so the copy is node-for-node) and returns the images of the roots.
    pub fn import(&mut self, other: &Graph, roots: &[NodeId]) -> Vec<NodeId> {
        let mut image: HashMap<NodeId, NodeId> = HashMap::new();
        for id in other.reachable(roots) {
            let node = match other.node(id) {
                n @ (Node::Const(_) | Node::Input(_)) => n,
                Node::Unary(op, a) => Node::Unary(op, image[&a]),
                Node::Binary(op, a, b) => Node::Binary(op, image[&a], image[&b]),
            };
            image.insert(id, self.intern(node));
        }
        roots.iter().map(|r| image[r]).collect()
    }

    /// A displayable S-expression of `id` (shared subterms are printed in full, so use it
    /// for small expressions: tests and debugging).
    pub fn display(&self, id: NodeId) -> impl fmt::Display + '_ {
        Display { graph: self, id }
    }
}

struct Display<'a> {
    graph: &'a Graph,
    id: NodeId,
}

impl fmt::Display for Display<'_> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let sub = |id| Display {
            graph: self.graph,
            id,
        };
        match self.graph.node(self.id) {
            Node::Const(c) => write!(f, "{}", c.value()),
            Node::Input(i) => match i {
                Input::State(k) => write!(f, "x{k}"),
                Input::Control(k) => write!(f, "u{k}"),
                Input::Param(k) => write!(f, "p{k}"),
                Input::Dt => write!(f, "dt"),
                Input::Sigma => write!(f, "sigma"),
                Input::DynamicsMultiplier(k) => write!(f, "mu{k}"),
                Input::ConstraintMultiplier(k) => write!(f, "nu{k}"),
            },
            Node::Unary(UnaryOp::Powi(n), a) => write!(f, "(powi {} {n})", sub(a)),
            Node::Unary(op, a) => write!(f, "({} {})", op.name(), sub(a)),
            Node::Binary(op, a, b) => write!(f, "({} {} {})", op.name(), sub(a), sub(b)),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hash_consing_shares_nodes_and_orders_commutative_arguments() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let u = g.input(Input::Control(0));
        let a = g.add(x, u);
        let b = g.add(u, x);
        assert_eq!(a, b);
        let s1 = g.unary(UnaryOp::Sin, a);
        let s2 = g.unary(UnaryOp::Sin, b);
        assert_eq!(s1, s2);
        assert_eq!(g.op_count(&[s1, s2]), 2);
    }

    #[test]
    fn folding_applies_identities_and_keeps_non_finite_results_symbolic() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let zero = g.constant(0.0);
        let one = g.constant(1.0);
        assert_eq!(g.add(x, zero), x);
        assert_eq!(g.mul(one, x), x);
        let x0 = g.mul(x, zero);
        assert!(g.is_const(x0, 0.0));
        let nx = g.neg(x);
        assert_eq!(g.neg(nx), x);
        let two = g.constant(2.0);
        let three = g.constant(3.0);
        let six = g.mul(two, three);
        assert!(g.is_const(six, 6.0));
        let inf = g.div(one, zero);
        assert!(g.const_value(inf).is_none(), "1/0 must stay symbolic");
        let m1 = g.constant(-1.0);
        let nan = g.unary(UnaryOp::Ln, m1);
        assert!(g.const_value(nan).is_none(), "ln(-1) must stay symbolic");
    }

    #[test]
    fn substitute_rebuilds_through_folding() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let u = g.input(Input::Control(0));
        let e = g.mul(x, u);
        let s = g.unary(UnaryOp::Sin, e);
        let zero = g.constant(0.0);
        let out = g.substitute(&[s, x], &HashMap::from([(u, zero)]));
        assert!(g.is_const(out[0], 0.0));
        assert_eq!(out[1], x);
        assert_eq!(format!("{}", g.display(s)), "(sin (* x0 u0))");
    }

    #[test]
    fn nodes_are_topologically_ordered() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let c = g.constant(2.5);
        let e = g.mul(c, x);
        let f = g.unary(UnaryOp::Exp, e);
        for (i, n) in g.nodes().iter().enumerate() {
            for ch in n.children() {
                assert!(ch.index() < i);
            }
        }
        assert_eq!(g.reachable(&[f]).len(), 4);
    }
}
