//! What is known about the value of an expression, computed bottom-up from its operands:
//! its constant value (constant folding) and a range with a "provably nonzero" flag (for
//! guarded rules and for the cost model's penalty on divisions that can vanish).
//!
//! The same transfer functions serve the e-graph analysis ([`FactsAnalysis`]) and plain
//! [`Graph`]s ([`graph_facts`]), so the cost of a simplified result and of its input are
//! judged by the same rules.
//!
//! # Meaning of the facts
//! For an expression `e` over the real inputs, `Facts { lo, hi, nonzero, .. }` claims that
//! at every input where `e` evaluates to a finite number `v`, `lo ≤ v ≤ hi` and, if
//! `nonzero`, `v ≠ 0`. Claims are over-approximations built by interval arithmetic; libm
//! results are widened by a few ulps so that rounding cannot make a claim false.
//!
//! In the e-graph all members of an e-class are equal where they are finite, so the class
//! keeps the intersection of its members' ranges and the disjunction of their `nonzero`
//! flags. The rewrite rules keep this sound: a rule may extend the domain of an expression
//! (e.g. `sin(k·u)/u → k·sinc(k·u)` is also finite at `u = 0`) only when its left side's
//! facts say nothing on the extension (a quotient by something that can vanish has the
//! full range), so no claim is carried over to points where only the right side is finite.

use egg::{Analysis, DidMerge, EGraph, Id, Language};

use super::lang::Math;
use crate::ir::{BinaryOp, Graph, Node, NodeId, UnaryOp};

/// Facts about one expression; see the [module documentation](self).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Facts {
    /// The value, if the expression is a constant (always finite).
    pub constant: Option<f64>,
    /// Lower bound of every finite value (may be `−∞`).
    pub lo: f64,
    /// Upper bound of every finite value (may be `+∞`).
    pub hi: f64,
    /// Every finite value is nonzero.
    pub nonzero: bool,
}

/// Relative widening of bounds computed by libm functions (a few ulps).
const WIDEN: f64 = 8.0 * f64::EPSILON;

impl Facts {
    /// Nothing known.
    pub const UNKNOWN: Facts = Facts {
        constant: None,
        lo: f64::NEG_INFINITY,
        hi: f64::INFINITY,
        nonzero: false,
    };

    /// The constant `c`.
    pub fn constant(c: f64) -> Facts {
        if !c.is_finite() {
            // A non-finite literal (which the model wrote itself) is never folded into.
            return Facts::UNKNOWN;
        }
        Facts {
            constant: Some(c),
            lo: c,
            hi: c,
            nonzero: c != 0.0,
        }
    }

    /// Values in `[lo, hi]`, nonzero if `nonzero` or if the range excludes `0`.
    fn range(lo: f64, hi: f64, nonzero: bool) -> Facts {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return Facts {
                nonzero,
                ..Facts::UNKNOWN
            };
        }
        Facts {
            constant: None,
            lo,
            hi,
            nonzero: nonzero || lo > 0.0 || hi < 0.0,
        }
    }

    /// `[lo, hi]` widened outwards by [`WIDEN`] (for bounds computed by libm).
    fn widened(lo: f64, hi: f64, nonzero: bool) -> Facts {
        Facts::range(lo - lo.abs() * WIDEN, hi + hi.abs() * WIDEN, nonzero)
    }

    /// Whether `0` may be a value.
    pub fn may_vanish(&self) -> bool {
        !self.nonzero
    }

    /// Whether every finite value is `≥ 0`.
    pub fn nonnegative(&self) -> bool {
        self.lo >= 0.0
    }

    /// Whether every finite value is `> 0`.
    pub fn positive(&self) -> bool {
        self.lo > 0.0 || (self.lo >= 0.0 && self.nonzero)
    }

    /// Whether the range contains `0` (the closed interval, ignoring `nonzero`).
    fn straddles_zero(&self) -> bool {
        self.lo <= 0.0 && self.hi >= 0.0
    }

    /// Facts of the intersection of two descriptions of the same value.
    fn meet(&self, other: &Facts) -> Facts {
        let constant = self.constant.or(other.constant);
        if let Some(c) = constant {
            return Facts::constant(c);
        }
        let (lo, hi) = (self.lo.max(other.lo), self.hi.min(other.hi));
        let nonzero = self.nonzero || other.nonzero;
        if lo > hi {
            // Inconsistent claims can only come from rounding at the edge of a range;
            // keep the first description rather than an empty range.
            return *self;
        }
        Facts::range(lo, hi, nonzero)
    }
}

/// The products of two intervals' end points: the hull of `a·b`.
fn mul_range(a: &Facts, b: &Facts) -> (f64, f64) {
    let p = [a.lo * b.lo, a.lo * b.hi, a.hi * b.lo, a.hi * b.hi];
    if p.iter().any(|v| v.is_nan()) {
        // 0·∞: an unbounded factor times one that can be 0.
        return (f64::NEG_INFINITY, f64::INFINITY);
    }
    let lo = p.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = p.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// `a + b`
fn add(a: &Facts, b: &Facts) -> Facts {
    let same_sign_nonzero =
        (a.nonzero || b.nonzero) && ((a.lo >= 0.0 && b.lo >= 0.0) || (a.hi <= 0.0 && b.hi <= 0.0));
    Facts::range(a.lo + b.lo, a.hi + b.hi, same_sign_nonzero)
}

/// `−a`
fn neg(a: &Facts) -> Facts {
    Facts::range(-a.hi, -a.lo, a.nonzero)
}

/// Facts of `op(a)`, without constant folding.
pub fn unary(op: UnaryOp, a: &Facts) -> Facts {
    match op {
        UnaryOp::Neg => neg(a),
        UnaryOp::Sin | UnaryOp::Cos => Facts::range(-1.0, 1.0, false),
        UnaryOp::Tan => Facts::UNKNOWN,
        // exp is monotone and positive (it may underflow to 0 only below −745, where its
        // value is 0 only in floating point; the claim is about the real function).
        UnaryOp::Exp => Facts::widened(a.lo.exp(), a.hi.exp(), true),
        UnaryOp::Ln => {
            let lo = if a.lo > 0.0 {
                a.lo.ln()
            } else {
                f64::NEG_INFINITY
            };
            let hi = if a.hi > 0.0 {
                a.hi.ln()
            } else {
                f64::NEG_INFINITY
            };
            Facts::widened(lo, hi, a.lo > 1.0 || a.hi < 1.0)
        }
        UnaryOp::Sqrt => Facts::widened(a.lo.max(0.0).sqrt(), a.hi.max(0.0).sqrt(), a.nonzero),
        UnaryOp::Abs => {
            let (lo, hi) = if a.lo >= 0.0 {
                (a.lo, a.hi)
            } else if a.hi <= 0.0 {
                (-a.hi, -a.lo)
            } else {
                (0.0, a.hi.max(-a.lo))
            };
            Facts::range(lo, hi, a.nonzero)
        }
        UnaryOp::Tanh => Facts::widened(a.lo.tanh(), a.hi.tanh(), a.nonzero),
        // The global minimum of sin(z)/z is about −0.2172 (at z ≈ 4.49).
        UnaryOp::Sinc => Facts::range(-0.2173, 1.0, false),
        UnaryOp::SincD1 | UnaryOp::SincD2 | UnaryOp::SincD3 => Facts::UNKNOWN,
        UnaryOp::Sign => {
            if a.positive() {
                Facts::constant(1.0)
            } else if a.hi < 0.0 || (a.hi <= 0.0 && a.nonzero) {
                Facts::constant(-1.0)
            } else {
                Facts::range(-1.0, 1.0, a.nonzero)
            }
        }
        UnaryOp::Step => {
            if a.lo >= 0.0 {
                Facts::constant(1.0)
            } else if a.hi < 0.0 {
                Facts::constant(0.0)
            } else {
                Facts::range(0.0, 1.0, false)
            }
        }
        UnaryOp::Powi(n) => powi(a, n),
    }
}

/// Facts of `aⁿ`.
fn powi(a: &Facts, n: i32) -> Facts {
    if n == 0 {
        return Facts::constant(1.0);
    }
    let lo_n = a.lo.powi(n.abs());
    let hi_n = a.hi.powi(n.abs());
    // Range of a^|n| first.
    let (lo, hi) = if n % 2 != 0 {
        (lo_n, hi_n)
    } else if a.straddles_zero() {
        (0.0, lo_n.max(hi_n))
    } else {
        (lo_n.min(hi_n), lo_n.max(hi_n))
    };
    if n > 0 {
        return Facts::widened(lo, hi, a.nonzero);
    }
    // a^−|n| = 1/a^|n|: finite only where a ≠ 0, and then never 0.
    if lo > 0.0 || hi < 0.0 {
        Facts::widened(1.0 / hi, 1.0 / lo, true)
    } else if lo >= 0.0 {
        Facts::range(0.0, f64::INFINITY, true)
    } else {
        Facts::range(f64::NEG_INFINITY, f64::INFINITY, true)
    }
}

/// Facts of `op(a, b)`, without constant folding; `same` says that both operands are the
/// same expression (so that `a·a` is known to be a square).
pub fn binary(op: BinaryOp, a: &Facts, b: &Facts, same: bool) -> Facts {
    use std::f64::consts::PI;
    match op {
        BinaryOp::Mul if same => powi(a, 2),
        BinaryOp::Add => add(a, b),
        BinaryOp::Sub => add(a, &neg(b)),
        BinaryOp::Mul => {
            let (lo, hi) = mul_range(a, b);
            Facts::range(lo, hi, a.nonzero && b.nonzero)
        }
        BinaryOp::Div => {
            // Where a/b is finite, b ≠ 0, so a/b = 0 exactly when a = 0.
            if b.straddles_zero() {
                Facts {
                    nonzero: a.nonzero,
                    ..Facts::UNKNOWN
                }
            } else {
                let inv = Facts::range(1.0 / b.hi, 1.0 / b.lo, true);
                let (lo, hi) = mul_range(a, &inv);
                Facts::range(lo, hi, a.nonzero)
            }
        }
        BinaryOp::Powf => {
            if a.lo >= 0.0 {
                Facts::range(0.0, f64::INFINITY, a.nonzero)
            } else {
                Facts {
                    nonzero: a.nonzero,
                    ..Facts::UNKNOWN
                }
            }
        }
        // atan2(a, b) = 0 only if a = 0.
        BinaryOp::Atan2 => Facts::widened(-PI, PI, a.nonzero),
        BinaryOp::Min => Facts::range(a.lo.min(b.lo), a.hi.min(b.hi), false),
        BinaryOp::Max => Facts::range(a.lo.max(b.lo), a.hi.max(b.hi), false),
        BinaryOp::Hypot => {
            let abs = |f: &Facts| unary(UnaryOp::Abs, f);
            let (x, y) = (abs(a), abs(b));
            Facts::widened(x.lo.hypot(y.lo), x.hi.hypot(y.hi), a.nonzero || b.nonzero)
        }
    }
}

/// Facts of an operator node, folding it to a constant when all operands are constants
/// and the result is finite (a non-finite result stays symbolic).
fn fold_or(facts: Facts, value: Option<f64>) -> Facts {
    match value {
        Some(v) if v.is_finite() => Facts::constant(v),
        _ => facts,
    }
}

/// Facts of `op(a)`, folded.
pub fn unary_folded(op: UnaryOp, a: &Facts) -> Facts {
    fold_or(unary(op, a), a.constant.map(|x| op.eval(x)))
}

/// Facts of `op(a, b)`, folded (`same` as in [`binary`]).
pub fn binary_folded(op: BinaryOp, a: &Facts, b: &Facts, same: bool) -> Facts {
    let value = match (a.constant, b.constant) {
        (Some(x), Some(y)) => Some(op.eval(x, y)),
        _ => None,
    };
    fold_or(binary(op, a, b, same), value)
}

/// Facts of every node of `graph` (indexed by node id).
pub fn graph_facts(graph: &Graph) -> Vec<Facts> {
    let mut out: Vec<Facts> = Vec::with_capacity(graph.len());
    for &node in graph.nodes() {
        let f = match node {
            Node::Const(c) => Facts::constant(c.value()),
            Node::Input(_) => Facts::UNKNOWN,
            Node::Unary(op, a) => unary_folded(op, &out[a.index()]),
            Node::Binary(op, a, b) => binary_folded(op, &out[a.index()], &out[b.index()], a == b),
        };
        out.push(f);
    }
    out
}

/// The facts of `id` in `facts` (from [`graph_facts`]).
pub fn of(facts: &[Facts], id: NodeId) -> &Facts {
    &facts[id.index()]
}

/// The e-graph analysis: [`Facts`] per e-class, with constant folding. A class with a
/// constant value gets the literal added and is pruned to its leaves, so that rules and
/// extraction see the literal only.
#[derive(Clone, Copy, Debug, Default)]
pub struct FactsAnalysis;

impl Analysis<Math> for FactsAnalysis {
    type Data = Facts;

    fn make(egraph: &mut EGraph<Math, Self>, enode: &Math, _id: Id) -> Facts {
        let d = |id: &Id| egraph[*id].data;
        match enode {
            Math::Const(c) => Facts::constant(c.value()),
            Math::Input(_) => Facts::UNKNOWN,
            Math::Unary(op, [a]) => unary_folded(*op, &d(a)),
            Math::Binary(op, [a, b]) => binary_folded(*op, &d(a), &d(b), a == b),
        }
    }

    /// Keeps one constant when both sides have one: equivalent forms may fold to values
    /// that differ in the last bits, and either is a correct value of the class.
    fn merge(&mut self, a: &mut Facts, b: Facts) -> DidMerge {
        let merged = a.meet(&b);
        let changed_a = merged != *a;
        let changed_b = merged != b;
        *a = merged;
        DidMerge(changed_a, changed_b)
    }

    fn modify(egraph: &mut EGraph<Math, Self>, id: Id) {
        if let Some(c) = egraph[id].data.constant {
            let literal = egraph.add(Math::constant(c));
            egraph.union(id, literal);
            egraph[id].nodes.retain(|n| n.children().is_empty());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::Input;

    #[test]
    fn ranges_prove_the_nonzero_denominators_the_cost_model_relies_on() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let two = g.constant(2.0);
        let sq = g.mul(x, x);
        let p2 = g.unary(UnaryOp::Powi(2), x);
        let two_plus_sq = g.add(two, sq);
        let two_plus_p2 = g.add(p2, two);
        let e = g.unary(UnaryOp::Exp, x);
        let c = g.unary(UnaryOp::Cos, x);
        let c2 = g.add(c, two);
        let c1 = g.sub(c, two);
        let half = g.constant(0.5);
        let c_half = g.add(c, half);
        let facts = graph_facts(&g);
        let nz = |id| of(&facts, id).nonzero;
        assert!(!nz(x) && !nz(sq) && !nz(c) && !nz(c_half));
        assert!(nz(two_plus_p2) && nz(e) && nz(c2) && nz(c1) && nz(two));
        // x·x is recognised as a square, so 2 + x·x ≥ 2.
        assert!(nz(two_plus_sq));
        assert!(of(&facts, p2).nonnegative() && of(&facts, sq).nonnegative());
    }

    #[test]
    fn folding_never_produces_non_finite_constants() {
        let zero = Facts::constant(0.0);
        let one = Facts::constant(1.0);
        assert_eq!(
            binary_folded(BinaryOp::Div, &one, &zero, false).constant,
            None
        );
        assert_eq!(
            unary_folded(UnaryOp::Ln, &Facts::constant(-1.0)).constant,
            None
        );
        assert_eq!(
            binary_folded(
                BinaryOp::Mul,
                &Facts::constant(3.0),
                &Facts::constant(0.5),
                false
            )
            .constant,
            Some(1.5)
        );
    }
}
