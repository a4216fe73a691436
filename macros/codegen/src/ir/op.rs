//! The operator table: for every operator, its value, its partial derivatives, its cost and
//! its Rust syntax, side by side (CasADi's calculus table is the model). Adding an operator
//! means adding a variant and filling in each `match` below; nothing else in the engine
//! matches on individual operators except the e-graph's rewrite rules.
//!
//! # Non-smooth operators
//! Derivatives of non-smooth functions follow one-sided conventions, chosen so that a
//! derivative is always finite where the function is:
//! - `abs(a)`: `∂/∂a = sign(a)` with `sign(0) = 0` (the midpoint of the subdifferential).
//! - `min(a, b)`: `∂/∂a = step(b − a)`, `∂/∂b = 1 − step(b − a)`, where `step(t) = 1` for
//!   `t ≥ 0` and `0` otherwise: at a tie the derivative is that of the first argument.
//! - `max(a, b)`: `∂/∂a = step(a − b)`, `∂/∂b = 1 − step(a − b)` (ties: first argument).
//! - `sign` and `step` are piecewise constant: their derivative is `0` everywhere
//!   (the Dirac mass at the jump is dropped).

use super::graph::{Graph, NodeId};

/// Operators with one argument.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum UnaryOp {
    /// `−a`
    Neg,
    /// `sin a`
    Sin,
    /// `cos a`
    Cos,
    /// `tan a`
    Tan,
    /// `exp a`
    Exp,
    /// Natural logarithm `ln a`.
    Ln,
    /// `√a`
    Sqrt,
    /// `|a|`
    Abs,
    /// `tanh a`
    Tanh,
    /// `sin(a)/a`, `1` at `a = 0` (see `nmpc_special::sinc`).
    Sinc,
    /// First derivative of `sinc`.
    SincD1,
    /// Second derivative of `sinc`.
    SincD2,
    /// Third derivative of `sinc`.
    SincD3,
    /// `sign(a)` with `sign(0) = 0`.
    Sign,
    /// `step(a) = 1` if `a ≥ 0`, else `0`.
    Step,
    /// `a^n` for a constant integer `n`.
    Powi(i32),
}

/// Operators with two arguments.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum BinaryOp {
    /// `a + b`
    Add,
    /// `a − b`
    Sub,
    /// `a · b`
    Mul,
    /// `a / b`
    Div,
    /// `a^b` for real `b` (defined for `a > 0`).
    Powf,
    /// `atan2(a, b)`: the angle of the point `(b, a)`, as `f64::atan2` (`a.atan2(b)`).
    Atan2,
    /// `min(a, b)`
    Min,
    /// `max(a, b)`
    Max,
    /// `√(a² + b²)`
    Hypot,
}

/// How an operator is written in Rust; the emitter turns this into tokens.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Syntax {
    /// A prefix operator: `-a`.
    Prefix(&'static str),
    /// An infix operator: `a + b`.
    Infix(&'static str),
    /// A method of `f64`: `a.sin()`, `a.atan2(b)`.
    Method(&'static str),
    /// `a.powi(n)`.
    MethodWithInt(&'static str),
    /// A function of the runtime's `special` module: `special::sinc(a)`.
    Special(&'static str),
}

/// Relative cost of each operation, in "flops", for e-graph extraction and reports.
///
/// Values are rough latencies on a current x86-64 core relative to an addition; what matters
/// is the ordering (transcendental ≫ division > multiplication ≈ addition), not the numbers.
pub mod cost {
    /// Addition, subtraction, negation, multiplication.
    pub const CHEAP: f64 = 1.0;
    /// Division.
    pub const DIVISION: f64 = 4.0;
    /// Square root.
    pub const SQRT: f64 = 6.0;
    /// `min`, `max`, `abs`, `sign`, `step` (a compare and a select).
    pub const SELECT: f64 = 2.0;
    /// Calls to libm-class functions: sin, cos, exp, ln, tan, tanh, atan2, powf, hypot.
    pub const TRANSCENDENTAL: f64 = 20.0;
    /// `sinc` and its derivatives (a branch and a short series or a sin/cos pair).
    pub const SPECIAL: f64 = 25.0;
}

impl UnaryOp {
    /// All unary operators without parameters (for tables and tests); `Powi` is separate.
    pub const ALL_PLAIN: [UnaryOp; 15] = [
        UnaryOp::Neg,
        UnaryOp::Sin,
        UnaryOp::Cos,
        UnaryOp::Tan,
        UnaryOp::Exp,
        UnaryOp::Ln,
        UnaryOp::Sqrt,
        UnaryOp::Abs,
        UnaryOp::Tanh,
        UnaryOp::Sinc,
        UnaryOp::SincD1,
        UnaryOp::SincD2,
        UnaryOp::SincD3,
        UnaryOp::Sign,
        UnaryOp::Step,
    ];

    /// Short lower-case name (also the e-graph symbol; `Powi` is `"powi"`).
    pub fn name(self) -> &'static str {
        match self {
            UnaryOp::Neg => "neg",
            UnaryOp::Sin => "sin",
            UnaryOp::Cos => "cos",
            UnaryOp::Tan => "tan",
            UnaryOp::Exp => "exp",
            UnaryOp::Ln => "ln",
            UnaryOp::Sqrt => "sqrt",
            UnaryOp::Abs => "abs",
            UnaryOp::Tanh => "tanh",
            UnaryOp::Sinc => "sinc",
            UnaryOp::SincD1 => "sinc_d1",
            UnaryOp::SincD2 => "sinc_d2",
            UnaryOp::SincD3 => "sinc_d3",
            UnaryOp::Sign => "sign",
            UnaryOp::Step => "step",
            UnaryOp::Powi(_) => "powi",
        }
    }

    /// The value `op(a)`.
    pub fn eval(self, a: f64) -> f64 {
        match self {
            UnaryOp::Neg => -a,
            UnaryOp::Sin => a.sin(),
            UnaryOp::Cos => a.cos(),
            UnaryOp::Tan => a.tan(),
            UnaryOp::Exp => a.exp(),
            UnaryOp::Ln => a.ln(),
            UnaryOp::Sqrt => a.sqrt(),
            UnaryOp::Abs => a.abs(),
            UnaryOp::Tanh => a.tanh(),
            UnaryOp::Sinc => nmpc_special::sinc(a),
            UnaryOp::SincD1 => nmpc_special::sinc_d1(a),
            UnaryOp::SincD2 => nmpc_special::sinc_d2(a),
            UnaryOp::SincD3 => nmpc_special::sinc_d3(a),
            UnaryOp::Sign => nmpc_special::sign(a),
            UnaryOp::Step => nmpc_special::step(a),
            UnaryOp::Powi(n) => a.powi(n),
        }
    }

    /// The derivative `d op(a) / da`, built in `g`; `value` is the node of `op(a)` itself
    /// (several derivatives reuse it, e.g. `exp′ = exp`).
    ///
    /// Returns `None` for the one operator whose derivative the engine does not provide
    /// (`sinc_d3`: third derivatives of sinc are never needed for a Hessian).
    pub fn derivative(self, g: &mut Graph, a: NodeId, value: NodeId) -> Option<NodeId> {
        Some(match self {
            UnaryOp::Neg => g.constant(-1.0),
            UnaryOp::Sin => g.unary(UnaryOp::Cos, a),
            UnaryOp::Cos => {
                let s = g.unary(UnaryOp::Sin, a);
                g.neg(s)
            }
            // tan′ = 1 + tan²
            UnaryOp::Tan => {
                let sq = g.mul(value, value);
                let one = g.constant(1.0);
                g.add(one, sq)
            }
            UnaryOp::Exp => value,
            UnaryOp::Ln => {
                let one = g.constant(1.0);
                g.div(one, a)
            }
            // (√a)′ = 1 / (2√a)
            UnaryOp::Sqrt => {
                let half = g.constant(0.5);
                g.div(half, value)
            }
            UnaryOp::Abs => g.unary(UnaryOp::Sign, a),
            // tanh′ = 1 − tanh²
            UnaryOp::Tanh => {
                let sq = g.mul(value, value);
                let one = g.constant(1.0);
                g.sub(one, sq)
            }
            UnaryOp::Sinc => g.unary(UnaryOp::SincD1, a),
            UnaryOp::SincD1 => g.unary(UnaryOp::SincD2, a),
            UnaryOp::SincD2 => g.unary(UnaryOp::SincD3, a),
            UnaryOp::SincD3 => return None,
            UnaryOp::Sign | UnaryOp::Step => g.constant(0.0),
            // (aⁿ)′ = n·aⁿ⁻¹
            UnaryOp::Powi(n) => {
                let k = g.constant(f64::from(n));
                let p = g.unary(UnaryOp::Powi(n - 1), a);
                g.mul(k, p)
            }
        })
    }

    /// Relative cost (see [`cost`]); `powi(n)` costs its multiplications by squaring.
    pub fn cost(self) -> f64 {
        match self {
            UnaryOp::Neg => cost::CHEAP,
            UnaryOp::Sin
            | UnaryOp::Cos
            | UnaryOp::Tan
            | UnaryOp::Exp
            | UnaryOp::Ln
            | UnaryOp::Tanh => cost::TRANSCENDENTAL,
            UnaryOp::Sqrt => cost::SQRT,
            UnaryOp::Abs | UnaryOp::Sign | UnaryOp::Step => cost::SELECT,
            UnaryOp::Sinc | UnaryOp::SincD1 | UnaryOp::SincD2 | UnaryOp::SincD3 => cost::SPECIAL,
            UnaryOp::Powi(n) => {
                let m = n.unsigned_abs().max(1);
                let squarings = 31 - m.leading_zeros();
                let multiplies = squarings + m.count_ones() - 1;
                let reciprocal = if n < 0 { cost::DIVISION } else { 0.0 };
                f64::from(multiplies.max(1)) * cost::CHEAP + reciprocal
            }
        }
    }

    /// How the operator is written in Rust.
    pub fn syntax(self) -> Syntax {
        match self {
            UnaryOp::Neg => Syntax::Prefix("-"),
            UnaryOp::Sin => Syntax::Method("sin"),
            UnaryOp::Cos => Syntax::Method("cos"),
            UnaryOp::Tan => Syntax::Method("tan"),
            UnaryOp::Exp => Syntax::Method("exp"),
            UnaryOp::Ln => Syntax::Method("ln"),
            UnaryOp::Sqrt => Syntax::Method("sqrt"),
            UnaryOp::Abs => Syntax::Method("abs"),
            UnaryOp::Tanh => Syntax::Method("tanh"),
            UnaryOp::Sinc => Syntax::Special("sinc"),
            UnaryOp::SincD1 => Syntax::Special("sinc_d1"),
            UnaryOp::SincD2 => Syntax::Special("sinc_d2"),
            UnaryOp::SincD3 => Syntax::Special("sinc_d3"),
            UnaryOp::Sign => Syntax::Special("sign"),
            UnaryOp::Step => Syntax::Special("step"),
            UnaryOp::Powi(_) => Syntax::MethodWithInt("powi"),
        }
    }
}

impl BinaryOp {
    /// All binary operators (for tables and tests).
    pub const ALL: [BinaryOp; 9] = [
        BinaryOp::Add,
        BinaryOp::Sub,
        BinaryOp::Mul,
        BinaryOp::Div,
        BinaryOp::Powf,
        BinaryOp::Atan2,
        BinaryOp::Min,
        BinaryOp::Max,
        BinaryOp::Hypot,
    ];

    /// Short lower-case name (also the e-graph symbol).
    pub fn name(self) -> &'static str {
        match self {
            BinaryOp::Add => "+",
            BinaryOp::Sub => "-",
            BinaryOp::Mul => "*",
            BinaryOp::Div => "/",
            BinaryOp::Powf => "powf",
            BinaryOp::Atan2 => "atan2",
            BinaryOp::Min => "min",
            BinaryOp::Max => "max",
            BinaryOp::Hypot => "hypot",
        }
    }

    /// Whether `op(a, b) = op(b, a)` for all `a, b`.
    pub fn is_commutative(self) -> bool {
        matches!(
            self,
            BinaryOp::Add | BinaryOp::Mul | BinaryOp::Min | BinaryOp::Max | BinaryOp::Hypot
        )
    }

    /// The value `op(a, b)`.
    pub fn eval(self, a: f64, b: f64) -> f64 {
        match self {
            BinaryOp::Add => a + b,
            BinaryOp::Sub => a - b,
            BinaryOp::Mul => a * b,
            BinaryOp::Div => a / b,
            BinaryOp::Powf => a.powf(b),
            BinaryOp::Atan2 => a.atan2(b),
            BinaryOp::Min => a.min(b),
            BinaryOp::Max => a.max(b),
            BinaryOp::Hypot => a.hypot(b),
        }
    }

    /// The partial derivatives `[∂op/∂a, ∂op/∂b]`, built in `g`; `value` is the node of
    /// `op(a, b)`.
    pub fn partials(self, g: &mut Graph, a: NodeId, b: NodeId, value: NodeId) -> [NodeId; 2] {
        match self {
            BinaryOp::Add => [g.constant(1.0), g.constant(1.0)],
            BinaryOp::Sub => [g.constant(1.0), g.constant(-1.0)],
            BinaryOp::Mul => [b, a],
            // ∂(a/b)/∂a = 1/b, ∂(a/b)/∂b = −(a/b)/b
            BinaryOp::Div => {
                let one = g.constant(1.0);
                let da = g.div(one, b);
                let q = g.div(value, b);
                let db = g.neg(q);
                [da, db]
            }
            // ∂(a^b)/∂a = b·a^(b−1), ∂(a^b)/∂b = ln(a)·a^b
            BinaryOp::Powf => {
                let one = g.constant(1.0);
                let bm1 = g.sub(b, one);
                let p = g.binary(BinaryOp::Powf, a, bm1);
                let da = g.mul(b, p);
                let ln = g.unary(UnaryOp::Ln, a);
                let db = g.mul(ln, value);
                [da, db]
            }
            // atan2(a, b): ∂/∂a = b/(a²+b²), ∂/∂b = −a/(a²+b²)
            BinaryOp::Atan2 => {
                let aa = g.mul(a, a);
                let bb = g.mul(b, b);
                let r2 = g.add(aa, bb);
                let da = g.div(b, r2);
                let q = g.div(a, r2);
                let db = g.neg(q);
                [da, db]
            }
            BinaryOp::Min => {
                let d = g.sub(b, a);
                let s = g.unary(UnaryOp::Step, d);
                let one = g.constant(1.0);
                let t = g.sub(one, s);
                [s, t]
            }
            BinaryOp::Max => {
                let d = g.sub(a, b);
                let s = g.unary(UnaryOp::Step, d);
                let one = g.constant(1.0);
                let t = g.sub(one, s);
                [s, t]
            }
            // hypot: ∂/∂a = a/h, ∂/∂b = b/h
            BinaryOp::Hypot => [g.div(a, value), g.div(b, value)],
        }
    }

    /// Relative cost (see [`cost`]).
    pub fn cost(self) -> f64 {
        match self {
            BinaryOp::Add | BinaryOp::Sub | BinaryOp::Mul => cost::CHEAP,
            BinaryOp::Div => cost::DIVISION,
            BinaryOp::Min | BinaryOp::Max => cost::SELECT,
            BinaryOp::Powf | BinaryOp::Atan2 | BinaryOp::Hypot => cost::TRANSCENDENTAL,
        }
    }

    /// How the operator is written in Rust.
    pub fn syntax(self) -> Syntax {
        match self {
            BinaryOp::Add => Syntax::Infix("+"),
            BinaryOp::Sub => Syntax::Infix("-"),
            BinaryOp::Mul => Syntax::Infix("*"),
            BinaryOp::Div => Syntax::Infix("/"),
            BinaryOp::Powf => Syntax::Method("powf"),
            BinaryOp::Atan2 => Syntax::Method("atan2"),
            BinaryOp::Min => Syntax::Method("min"),
            BinaryOp::Max => Syntax::Method("max"),
            BinaryOp::Hypot => Syntax::Method("hypot"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{evaluate, Graph, Input, Inputs};

    /// Central difference of `f` at `a` with a step scaled to `a`.
    fn central(f: impl Fn(f64) -> f64, a: f64) -> f64 {
        let h = 1e-6 * a.abs().max(1.0);
        (f(a + h) - f(a - h)) / (2.0 * h)
    }

    fn close(got: f64, want: f64) -> bool {
        (got - want).abs() <= 1e-6 * want.abs().max(1.0)
    }

    #[test]
    fn unary_derivatives_match_central_differences() {
        let mut ops: Vec<UnaryOp> = UnaryOp::ALL_PLAIN.to_vec();
        ops.extend([UnaryOp::Powi(3), UnaryOp::Powi(-2), UnaryOp::Powi(0)]);
        for op in ops {
            for &a in &[0.37, 1.9, 2.6, -0.8] {
                // Stay inside each function's smooth domain.
                if matches!(op, UnaryOp::Ln | UnaryOp::Sqrt) && a <= 0.0 {
                    continue;
                }
                let mut g = Graph::new();
                let x = g.input(Input::State(0));
                let value = g.unary(op, x);
                let Some(d) = op.derivative(&mut g, x, value) else {
                    assert_eq!(op, UnaryOp::SincD3);
                    continue;
                };
                let xs = [a];
                let got = evaluate(
                    &g,
                    &[d],
                    &Inputs {
                        x: &xs,
                        ..Default::default()
                    },
                )[0];
                let want = central(|t| op.eval(t), a);
                assert!(close(got, want), "{op:?} at {a}: {got} vs {want}");
            }
        }
    }

    #[test]
    fn binary_partials_match_central_differences() {
        for op in BinaryOp::ALL {
            for &(a, b) in &[(0.7, 1.3), (2.1, -0.4), (-1.5, 0.6)] {
                if op == BinaryOp::Powf && a <= 0.0 {
                    continue;
                }
                let mut g = Graph::new();
                let x = g.input(Input::State(0));
                let y = g.input(Input::State(1));
                let value = g.binary(op, x, y);
                let [da, db] = op.partials(&mut g, x, y, value);
                let xs = [a, b];
                let got = evaluate(
                    &g,
                    &[da, db],
                    &Inputs {
                        x: &xs,
                        ..Default::default()
                    },
                );
                let want_a = central(|t| op.eval(t, b), a);
                let want_b = central(|t| op.eval(a, t), b);
                assert!(
                    close(got[0], want_a),
                    "{op:?} d/da at ({a},{b}): {} vs {want_a}",
                    got[0]
                );
                assert!(
                    close(got[1], want_b),
                    "{op:?} d/db at ({a},{b}): {} vs {want_b}",
                    got[1]
                );
            }
        }
    }

    #[test]
    fn non_smooth_conventions_at_ties_and_zero() {
        let mut g = Graph::new();
        let x = g.input(Input::State(0));
        let y = g.input(Input::State(1));
        let mn = g.binary(BinaryOp::Min, x, y);
        let [da, db] = BinaryOp::Min.partials(&mut g, x, y, mn);
        let ab = g.unary(UnaryOp::Abs, x);
        let dabs = UnaryOp::Abs.derivative(&mut g, x, ab).unwrap();
        let xs = [0.0, 0.0];
        let v = evaluate(
            &g,
            &[da, db, dabs],
            &Inputs {
                x: &xs,
                ..Default::default()
            },
        );
        assert_eq!(v, vec![1.0, 0.0, 0.0]);
    }

    #[test]
    fn powi_cost_counts_multiplications_by_squaring() {
        assert_eq!(UnaryOp::Powi(2).cost(), 1.0);
        assert_eq!(UnaryOp::Powi(3).cost(), 2.0);
        assert_eq!(UnaryOp::Powi(4).cost(), 2.0);
        assert_eq!(UnaryOp::Powi(-1).cost(), 1.0 + cost::DIVISION);
    }
}
