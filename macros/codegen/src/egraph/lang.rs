//! The e-graph's language: one e-node per IR node kind, carrying the IR's own operator
//! values ([`UnaryOp`], [`BinaryOp`]) instead of a second list of operators.
//!
//! `egg::define_language!` wants one enum variant per operator, which would duplicate the
//! operator table of [`crate::ir::op`]. [`Math`] instead wraps the table's enums, so a new
//! operator needs no change here: its name (for rule patterns), value (for constant folding)
//! and cost (for extraction) all come from the table.
//!
//! # Commutativity for free
//! For commutative operators (`BinaryOp::is_commutative`: `+`, `·`, `min`, `max`, `hypot`)
//! the two children are kept sorted by e-class id. egg canonicalises every e-node through
//! [`egg::Language::update_children`] (when adding, looking up and rebuilding), which
//! this implementation overrides to re-sort after renaming the children, so `a·b` and
//! `b·a` are always the same e-node and no commutativity rewrite is needed (it would
//! double those e-nodes). Rule patterns are matched modulo commutativity by expanding
//! their left-hand sides into every child order (see `rules`).

use std::fmt;

use egg::{FromOp, Id, Language};

use crate::ir::{BinaryOp, Constant, Input, Node, UnaryOp};

/// A constant e-node payload: the IR constant's bit pattern (ordered by bits, which is all
/// `egg` needs: a total order for sorting e-nodes, not a numeric one).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct ConstBits(u64);

impl ConstBits {
    /// The constant `v` (`−0` is stored as `0`, as in the IR).
    pub fn new(v: f64) -> Self {
        ConstBits(Constant::new(v).value().to_bits())
    }

    /// The value.
    pub fn value(self) -> f64 {
        f64::from_bits(self.0)
    }
}

/// An e-node: a constant, an input leaf, or an IR operator applied to e-classes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Math {
    /// A literal.
    Const(ConstBits),
    /// A kernel argument.
    Input(Input),
    /// `op(a)`.
    Unary(UnaryOp, [Id; 1]),
    /// `op(a, b)`; children sorted for commutative `op`.
    Binary(BinaryOp, [Id; 2]),
}

/// What two e-nodes must share to be "the same operator" for egg's matching.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Discriminant {
    /// A specific literal.
    Const(ConstBits),
    /// A specific input.
    Input(Input),
    /// A unary operator (including the exponent of `powi`).
    Unary(UnaryOp),
    /// A binary operator.
    Binary(BinaryOp),
}

impl Math {
    /// The constant `v`.
    pub fn constant(v: f64) -> Self {
        Math::Const(ConstBits::new(v))
    }

    /// The e-node of an IR node whose children are already mapped to e-classes by `child`.
    pub fn from_node(node: Node, mut child: impl FnMut(crate::ir::NodeId) -> Id) -> Self {
        match node {
            Node::Const(c) => Math::constant(c.value()),
            Node::Input(i) => Math::Input(i),
            Node::Unary(op, a) => Math::Unary(op, [child(a)]),
            Node::Binary(op, a, b) => {
                let mut n = Math::Binary(op, [child(a), child(b)]);
                n.sort_commutative();
                n
            }
        }
    }

    /// Puts the children of a commutative operator in ascending id order.
    fn sort_commutative(&mut self) {
        if let Math::Binary(op, ids) = self {
            if op.is_commutative() && ids[1] < ids[0] {
                ids.swap(0, 1);
            }
        }
    }

    /// The constant value of a `Const` e-node.
    pub fn const_value(&self) -> Option<f64> {
        match self {
            Math::Const(c) => Some(c.value()),
            _ => None,
        }
    }
}

impl Language for Math {
    type Discriminant = Discriminant;

    fn discriminant(&self) -> Discriminant {
        match *self {
            Math::Const(c) => Discriminant::Const(c),
            Math::Input(i) => Discriminant::Input(i),
            Math::Unary(op, _) => Discriminant::Unary(op),
            Math::Binary(op, _) => Discriminant::Binary(op),
        }
    }

    fn matches(&self, other: &Self) -> bool {
        self.discriminant() == other.discriminant()
    }

    fn children(&self) -> &[Id] {
        match self {
            Math::Const(_) | Math::Input(_) => &[],
            Math::Unary(_, ids) => ids,
            Math::Binary(_, ids) => ids,
        }
    }

    fn children_mut(&mut self) -> &mut [Id] {
        match self {
            Math::Const(_) | Math::Input(_) => &mut [],
            Math::Unary(_, ids) => ids,
            Math::Binary(_, ids) => ids,
        }
    }

    /// Renames the children, then restores the canonical order of commutative operators
    /// (see the [module documentation](self)).
    fn update_children<F: FnMut(Id) -> Id>(&mut self, mut f: F) {
        for id in self.children_mut() {
            *id = f(*id);
        }
        self.sort_commutative();
    }
}

/// Parses the names used in rule patterns: the operator table's names
/// ([`UnaryOp::name`], [`BinaryOp::name`]), `powiN` for `powi(·, N)`, numeric literals and
/// the input names of [`crate::ir::Graph::display`] (`x0`, `u1`, `p2`, `dt`, `sigma`,
/// `mu0`, `nu0`).
impl FromOp for Math {
    type Error = egg::FromOpError;

    fn from_op(op: &str, children: Vec<Id>) -> Result<Self, Self::Error> {
        let err = || egg::FromOpError::new(op, children.clone());
        let node = match children.len() {
            0 => {
                if let Some(i) = parse_input(op) {
                    Math::Input(i)
                } else if let Ok(v) = op.parse::<f64>() {
                    Math::constant(v)
                } else {
                    return Err(err());
                }
            }
            1 => {
                let unary = if let Some(n) = op.strip_prefix("powi") {
                    n.parse::<i32>().ok().map(UnaryOp::Powi)
                } else {
                    UnaryOp::ALL_PLAIN.into_iter().find(|u| u.name() == op)
                };
                Math::Unary(unary.ok_or_else(err)?, [children[0]])
            }
            2 => {
                let binary = BinaryOp::ALL.into_iter().find(|b| b.name() == op);
                let mut n = Math::Binary(binary.ok_or_else(err)?, [children[0], children[1]]);
                n.sort_commutative();
                n
            }
            _ => return Err(err()),
        };
        Ok(node)
    }
}

/// An input leaf from its displayed name.
fn parse_input(name: &str) -> Option<Input> {
    let index = |prefix: &str| name.strip_prefix(prefix)?.parse::<u32>().ok();
    match name {
        "dt" => Some(Input::Dt),
        "sigma" => Some(Input::Sigma),
        _ => None,
    }
    .or_else(|| index("mu").map(Input::DynamicsMultiplier))
    .or_else(|| index("nu").map(Input::ConstraintMultiplier))
    .or_else(|| index("x").map(Input::State))
    .or_else(|| index("u").map(Input::Control))
    .or_else(|| index("p").map(Input::Param))
}

/// The operator's pattern name (inverse of [`FromOp::from_op`]).
impl fmt::Display for Math {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Math::Const(c) => write!(f, "{}", c.value()),
            Math::Input(i) => match i {
                Input::State(k) => write!(f, "x{k}"),
                Input::Control(k) => write!(f, "u{k}"),
                Input::Param(k) => write!(f, "p{k}"),
                Input::Dt => write!(f, "dt"),
                Input::Sigma => write!(f, "sigma"),
                Input::DynamicsMultiplier(k) => write!(f, "mu{k}"),
                Input::ConstraintMultiplier(k) => write!(f, "nu{k}"),
            },
            Math::Unary(UnaryOp::Powi(n), _) => write!(f, "powi{n}"),
            Math::Unary(op, _) => write!(f, "{}", op.name()),
            Math::Binary(op, _) => write!(f, "{}", op.name()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_operator_round_trips_through_its_pattern_name() {
        let a = Id::from(3usize);
        let b = Id::from(1usize);
        let mut nodes: Vec<Math> = UnaryOp::ALL_PLAIN
            .into_iter()
            .chain([UnaryOp::Powi(2), UnaryOp::Powi(-3)])
            .map(|op| Math::Unary(op, [a]))
            .collect();
        nodes.extend(BinaryOp::ALL.into_iter().map(|op| {
            let mut n = Math::Binary(op, [a, b]);
            n.sort_commutative();
            n
        }));
        nodes.push(Math::constant(-2.5));
        nodes.push(Math::Input(Input::DynamicsMultiplier(4)));
        nodes.push(Math::Input(Input::Sigma));
        for node in nodes {
            let parsed = Math::from_op(&node.to_string(), node.children().to_vec()).unwrap();
            assert_eq!(parsed, node, "{node}");
        }
        // Commutative operators come out sorted, others keep their order.
        assert_eq!(
            Math::from_op("+", vec![a, b]).unwrap(),
            Math::Binary(BinaryOp::Add, [b, a])
        );
        assert_eq!(
            Math::from_op("-", vec![a, b]).unwrap(),
            Math::Binary(BinaryOp::Sub, [a, b])
        );
        assert!(Math::from_op("frobnicate", vec![a]).is_err());
    }

    #[test]
    fn renaming_children_keeps_commutative_nodes_sorted() {
        let (a, b, c) = (Id::from(1usize), Id::from(2usize), Id::from(0usize));
        let n = Math::Binary(BinaryOp::Mul, [a, b]).map_children(|id| if id == b { c } else { id });
        assert_eq!(n, Math::Binary(BinaryOp::Mul, [c, a]));
        let d = Math::Binary(BinaryOp::Div, [a, b]).map_children(|id| if id == b { c } else { id });
        assert_eq!(d, Math::Binary(BinaryOp::Div, [a, c]));
    }
}
