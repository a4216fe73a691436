//! The extraction cost model: weighted flops from the operator table, plus a penalty for
//! every operation that is singular where the expression could be finite.
//!
//! - An operation costs `op.cost()` of [`crate::ir::op`] (addition 1, division 4,
//!   transcendental call 20, sinc 25, …); constants and inputs cost nothing.
//! - A division `a/b` whose denominator `b` may vanish, and a negative power `aⁿ` (`n < 0`)
//!   whose base may vanish, cost [`SINGULAR_PENALTY`] on top. "May vanish" means the
//!   analysis cannot prove the value nonzero (see `facts`: a nonzero constant, `exp(·)`, a
//!   positive constant plus a square, `cos(·) + 2` are provably nonzero; an input is not).
//! - The penalty is larger than the flop cost of any kernel the engine handles (10⁹ flops),
//!   so among equivalent forms extraction always takes one with the fewest singular
//!   operations, and only then the cheapest.
//!
//! Costs are integers in units of 1/1000 flop, so that the DAG extractor's incremental
//! totals are exact and its choices do not depend on the order of floating-point sums.

use super::facts::{self, Facts};
use super::lang::Math;
use crate::ir::{BinaryOp, Graph, Node, NodeId, UnaryOp};

/// Cost units per flop.
pub const UNITS_PER_FLOP: f64 = 1000.0;

/// Extra cost of an operation that is singular where its operands may be finite, in units.
pub const SINGULAR_PENALTY: u64 = 1_000_000_000 * UNITS_PER_FLOP as u64;

/// `flops` in cost units.
fn units(flops: f64) -> u64 {
    (flops * UNITS_PER_FLOP).round() as u64
}

/// Whether `op(a)` is singular somewhere `a` is finite and not provably excluded.
fn unary_singular(op: UnaryOp, a: &Facts) -> bool {
    matches!(op, UnaryOp::Powi(n) if n < 0) && a.may_vanish()
}

/// Whether `op(a, b)` is singular somewhere its operands are finite and not provably
/// excluded.
fn binary_singular(op: BinaryOp, b: &Facts) -> bool {
    op == BinaryOp::Div && b.may_vanish()
}

/// The cost of one e-node given the facts of its children's classes.
pub fn enode_cost(node: &Math, child: impl Fn(usize) -> Facts) -> u64 {
    match *node {
        Math::Const(_) | Math::Input(_) => 0,
        Math::Unary(op, _) => {
            units(op.cost()) + u64::from(unary_singular(op, &child(0))) * SINGULAR_PENALTY
        }
        Math::Binary(op, _) => {
            units(op.cost()) + u64::from(binary_singular(op, &child(1))) * SINGULAR_PENALTY
        }
    }
}

/// The cost of evaluating `roots` of `graph` with every shared node computed once.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub struct DagCost {
    /// Operations that may be singular (penalised).
    pub singular: u64,
    /// Weighted flops, in cost units.
    pub units: u64,
}

impl DagCost {
    /// The total in cost units (penalties included), the extraction objective.
    pub fn total(&self) -> u64 {
        self.singular * SINGULAR_PENALTY + self.units
    }

    /// The weighted flops.
    pub fn flops(&self) -> f64 {
        self.units as f64 / UNITS_PER_FLOP
    }
}

/// The DAG cost of `roots` in `graph`.
pub fn graph_cost(graph: &Graph, roots: &[NodeId]) -> DagCost {
    let f = facts::graph_facts(graph);
    let mut cost = DagCost {
        singular: 0,
        units: 0,
    };
    for id in graph.reachable(roots) {
        match graph.node(id) {
            Node::Const(_) | Node::Input(_) => {}
            Node::Unary(op, a) => {
                cost.units += units(op.cost());
                cost.singular += u64::from(unary_singular(op, facts::of(&f, a)));
            }
            Node::Binary(op, _, b) => {
                cost.units += units(op.cost());
                cost.singular += u64::from(binary_singular(op, facts::of(&f, b)));
            }
        }
    }
    cost
}
