//! Rust tokens of lowered expressions, with exactly the parentheses precedence requires (so
//! the output is also free of `unused_parens`). Every operator is written as its
//! [`Syntax`] in the operator table says.

use std::str::FromStr;

use proc_macro2::{Literal, TokenStream};
use quote::{format_ident, quote};
use syn::Path;

use crate::ir::{Input, Syntax};
use crate::lower::{Expr, Operand};

/// Binding strength of an expression, weakest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Prec {
    /// `a + b`, `a - b`
    Sum,
    /// `a * b`, `a / b`
    Product,
    /// `-a`
    Prefix,
    /// Literals, names, `a[i]`, `a.f()`, `f(a)`, `(…)`.
    Postfix,
}

/// The tokens of `expr`; `krate` is the path of the crate providing `special`.
pub fn tokens(expr: &Expr, krate: &Path) -> TokenStream {
    build(expr, krate).0
}

fn operand_prec(op: &Operand) -> (TokenStream, Prec) {
    match *op {
        Operand::Const(v) => constant(v),
        Operand::Input(input) => (input_tokens(input), Prec::Postfix),
        Operand::Local(l) => {
            let name = format_ident!("t{}", l);
            (quote!(#name), Prec::Postfix)
        }
        Operand::Cross(s) => {
            let s = Literal::usize_unsuffixed(s as usize);
            (quote!(w[#s]), Prec::Postfix)
        }
    }
}

/// A read of a kernel argument.
pub fn input_tokens(input: Input) -> TokenStream {
    let indexed = |name: &str, i: u32| {
        let name = format_ident!("{}", name);
        let i = Literal::usize_unsuffixed(i as usize);
        quote!(#name[#i])
    };
    match input {
        Input::State(i) => indexed("x", i),
        Input::Control(i) => indexed("u", i),
        Input::Param(i) => indexed("p", i),
        Input::Dt => quote!(dt),
        Input::Sigma => quote!(sigma),
        Input::DynamicsMultiplier(i) => indexed("mu", i),
        Input::ConstraintMultiplier(i) => indexed("nu", i),
    }
}

/// An `f64` literal in its shortest round-trip form (`0.025_f64`, `1e-7_f64`), so neither
/// precision nor readability lints fire; negative values are a prefix minus, non-finite
/// ones the `f64` constants.
fn constant(v: f64) -> (TokenStream, Prec) {
    if v.is_nan() {
        return (quote!(f64::NAN), Prec::Postfix);
    }
    if v.is_infinite() {
        return if v > 0.0 {
            (quote!(f64::INFINITY), Prec::Postfix)
        } else {
            (quote!(f64::NEG_INFINITY), Prec::Postfix)
        };
    }
    let text = format!("{:?}_f64", v.abs());
    let lit = Literal::from_str(&text).expect("a finite f64 in Debug form is a valid literal");
    if v.is_sign_negative() && v != 0.0 {
        (quote!(-#lit), Prec::Prefix)
    } else {
        (quote!(#lit), Prec::Postfix)
    }
}

/// Wraps `tokens` in parentheses if it binds weaker than `need`.
fn at_least(built: (TokenStream, Prec), need: Prec) -> TokenStream {
    let (t, p) = built;
    if p >= need {
        t
    } else {
        quote!((#t))
    }
}

fn build(expr: &Expr, krate: &Path) -> (TokenStream, Prec) {
    match expr {
        Expr::Operand(op) => operand_prec(op),
        Expr::Unary(op, a) => {
            let arg = build(a, krate);
            match op.syntax() {
                Syntax::Prefix(symbol) => {
                    // The operand must be postfix-strong: `-(-a)` rather than `--a`.
                    let a = at_least(arg, Prec::Postfix);
                    let sym: TokenStream = symbol.parse().expect("operator symbol");
                    (quote!(#sym #a), Prec::Prefix)
                }
                Syntax::Method(name) => {
                    let a = at_least(arg, Prec::Postfix);
                    let m = format_ident!("{}", name);
                    (quote!(#a.#m()), Prec::Postfix)
                }
                Syntax::MethodWithInt(name) => {
                    let a = at_least(arg, Prec::Postfix);
                    let m = format_ident!("{}", name);
                    let n = match op {
                        crate::ir::UnaryOp::Powi(n) => *n,
                        _ => unreachable!("only powi takes an integer"),
                    };
                    let lit = Literal::i32_unsuffixed(n.abs());
                    let n = if n < 0 { quote!(-#lit) } else { quote!(#lit) };
                    (quote!(#a.#m(#n)), Prec::Postfix)
                }
                Syntax::Special(name) => {
                    let a = arg.0;
                    let f = format_ident!("{}", name);
                    (quote!(#krate::special::#f(#a)), Prec::Postfix)
                }
                Syntax::Infix(_) => {
                    unreachable!("operator table: unary operator with infix syntax")
                }
            }
        }
        Expr::Binary(op, a, b) => {
            let (left, right) = (build(a, krate), build(b, krate));
            match op.syntax() {
                Syntax::Infix(symbol) => {
                    let level = match symbol {
                        "+" | "-" => Prec::Sum,
                        _ => Prec::Product,
                    };
                    let l = at_least(left, level);
                    // Left-associative: the right operand must bind strictly tighter.
                    let r = at_least(
                        right,
                        match level {
                            Prec::Sum => Prec::Product,
                            _ => Prec::Prefix,
                        },
                    );
                    let sym: TokenStream = symbol.parse().expect("operator symbol");
                    (quote!(#l #sym #r), level)
                }
                Syntax::Method(name) => {
                    let l = at_least(left, Prec::Postfix);
                    let r = right.0;
                    let m = format_ident!("{}", name);
                    (quote!(#l.#m(#r)), Prec::Postfix)
                }
                Syntax::Special(name) => {
                    let (l, r) = (left.0, right.0);
                    let f = format_ident!("{}", name);
                    (quote!(#krate::special::#f(#l, #r)), Prec::Postfix)
                }
                Syntax::Prefix(_) | Syntax::MethodWithInt(_) => {
                    unreachable!("operator table: binary operator with unary syntax")
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::{BinaryOp, UnaryOp};

    fn leaf(i: u32) -> Expr {
        Expr::Operand(Operand::Input(Input::State(i)))
    }

    fn bin(op: BinaryOp, a: Expr, b: Expr) -> Expr {
        Expr::Binary(op, Box::new(a), Box::new(b))
    }

    fn un(op: UnaryOp, a: Expr) -> Expr {
        Expr::Unary(op, Box::new(a))
    }

    fn text(e: &Expr) -> String {
        tokens(e, &syn::parse_quote!(::nmpc)).to_string()
    }

    #[test]
    fn parentheses_exactly_where_precedence_needs_them() {
        let s = bin(BinaryOp::Add, leaf(0), leaf(1));
        let d = bin(BinaryOp::Sub, leaf(0), leaf(1));
        assert_eq!(
            text(&bin(BinaryOp::Mul, s.clone(), leaf(2))),
            "(x [0] + x [1]) * x [2]"
        );
        assert_eq!(
            text(&bin(BinaryOp::Sub, leaf(2), d.clone())),
            "x [2] - (x [0] - x [1])"
        );
        assert_eq!(
            text(&bin(BinaryOp::Sub, d.clone(), leaf(2))),
            "x [0] - x [1] - x [2]"
        );
        assert_eq!(
            text(&un(UnaryOp::Sin, s.clone())),
            "(x [0] + x [1]) . sin ()"
        );
        assert_eq!(text(&un(UnaryOp::Neg, s)), "- (x [0] + x [1])");
        let n = un(UnaryOp::Neg, leaf(0));
        assert_eq!(text(&un(UnaryOp::Neg, n.clone())), "- (- x [0])");
        assert_eq!(
            text(&bin(BinaryOp::Mul, leaf(1), n.clone())),
            "x [1] * - x [0]"
        );
        assert_eq!(text(&un(UnaryOp::Powi(-2), n)), "(- x [0]) . powi (- 2)");
        let q = bin(BinaryOp::Div, leaf(0), bin(BinaryOp::Mul, leaf(1), leaf(2)));
        assert_eq!(text(&q), "x [0] / (x [1] * x [2])");
        assert_eq!(
            text(&bin(BinaryOp::Atan2, d, leaf(2))),
            "(x [0] - x [1]) . atan2 (x [2])"
        );
        assert_eq!(
            text(&un(UnaryOp::Sinc, leaf(0))),
            ":: nmpc :: special :: sinc (x [0])"
        );
    }

    #[test]
    fn literals_round_trip_and_negatives_are_prefix() {
        let c = |v: f64| text(&Expr::Operand(Operand::Const(v)));
        assert_eq!(c(0.025), "0.025_f64");
        assert_eq!(c(2.0), "2.0_f64");
        assert_eq!(c(-0.5), "- 0.5_f64");
        assert_eq!(c(1e-300), "1e-300_f64");
        assert_eq!(c(f64::INFINITY), "f64 :: INFINITY");
        let e = un(UnaryOp::Ln, Expr::Operand(Operand::Const(-1.0)));
        assert_eq!(text(&e), "(- 1.0_f64) . ln ()");
        for v in [std::f64::consts::PI, 1.0 / 3.0, 6.02214076e23, 5e-324] {
            let t = c(v);
            let back: f64 = t.trim_end_matches("_f64").parse().unwrap();
            assert_eq!(back.to_bits(), v.to_bits(), "{t}");
        }
    }
}
