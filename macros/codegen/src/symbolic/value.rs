//! Values and types of symbolic evaluation.
//!
//! An f64 is a node of the expression DAG (a constant node when it is known at compile
//! time). Integers (usize) and bools are always compile-time constants: the only run-time
//! inputs of a model are its f64 arrays, and the language has no way to turn an input into
//! an integer (an `as usize` cast needs a constant). Arrays are values, copied on
//! assignment and when passed to a function, exactly as `[f64; N]` in Rust.

use std::fmt;

use crate::ir::NodeId;

/// A value during symbolic evaluation.
#[derive(Clone, Debug, PartialEq)]
pub enum Value {
    /// An f64 expression.
    Real(NodeId),
    /// A usize constant.
    Int(u64),
    /// A bool constant.
    Bool(bool),
    /// An array (`[T; N]`).
    Array(Vec<Value>),
    /// A tuple (`(A, B, ...)`, at least one element).
    Tuple(Vec<Value>),
    /// `()`, the value of statements and of blocks without a trailing expression.
    Unit,
    /// The value of an expression whose error was already reported: every operation on it
    /// gives `Poison` again without a further message, so that evaluation can go on and
    /// find independent errors.
    Poison,
}

/// A type of the language.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Ty {
    /// `f64`
    F64,
    /// `usize`
    Usize,
    /// `bool`
    Bool,
    /// `[T; N]`
    Array(Box<Ty>, usize),
    /// `(A, B, ...)`, at least one element.
    Tuple(Vec<Ty>),
    /// `()`
    Unit,
    /// The type of [`Value::Poison`] (and of the elements of an empty array): compatible
    /// with every type.
    Unknown,
}

impl Value {
    /// The value's type.
    pub fn ty(&self) -> Ty {
        match self {
            Value::Real(_) => Ty::F64,
            Value::Int(_) => Ty::Usize,
            Value::Bool(_) => Ty::Bool,
            Value::Array(items) => {
                let elem = items
                    .iter()
                    .map(Value::ty)
                    .find(|t| *t != Ty::Unknown)
                    .unwrap_or(Ty::Unknown);
                Ty::Array(Box::new(elem), items.len())
            }
            Value::Tuple(items) => Ty::Tuple(items.iter().map(Value::ty).collect()),
            Value::Unit => Ty::Unit,
            Value::Poison => Ty::Unknown,
        }
    }

    /// Whether the value contains [`Value::Poison`] anywhere.
    pub fn is_poisoned(&self) -> bool {
        match self {
            Value::Poison => true,
            Value::Array(items) | Value::Tuple(items) => items.iter().any(Value::is_poisoned),
            _ => false,
        }
    }

    /// The f64 nodes of a value of type `f64` or `[f64; N]`, in order.
    pub fn reals(&self) -> Option<Vec<NodeId>> {
        match self {
            Value::Real(r) => Some(vec![*r]),
            Value::Array(items) => items
                .iter()
                .map(|v| match v {
                    Value::Real(r) => Some(*r),
                    _ => None,
                })
                .collect(),
            _ => None,
        }
    }
}

impl Ty {
    /// Whether a value of type `self` may stand where `other` is expected (equal, up to
    /// [`Ty::Unknown`] parts).
    pub fn fits(&self, other: &Ty) -> bool {
        match (self, other) {
            (Ty::Unknown, _) | (_, Ty::Unknown) => true,
            (Ty::Array(a, n), Ty::Array(b, m)) => n == m && a.fits(b),
            (Ty::Tuple(a), Ty::Tuple(b)) => {
                a.len() == b.len() && a.iter().zip(b).all(|(x, y)| x.fits(y))
            }
            (a, b) => a == b,
        }
    }

    /// Number of scalars in a value of this type.
    pub fn scalars(&self) -> usize {
        match self {
            Ty::Array(elem, n) => elem.scalars().saturating_mul(*n),
            Ty::Tuple(items) => items.iter().map(Ty::scalars).fold(0, usize::saturating_add),
            Ty::Unit => 0,
            _ => 1,
        }
    }

    /// The length of a one-dimensional `[f64; N]`.
    pub fn f64_array_len(&self) -> Option<usize> {
        match self {
            Ty::Array(elem, n) if **elem == Ty::F64 || (**elem == Ty::Unknown && *n == 0) => {
                Some(*n)
            }
            _ => None,
        }
    }
}

impl fmt::Display for Ty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Ty::F64 => write!(f, "f64"),
            Ty::Usize => write!(f, "usize"),
            Ty::Bool => write!(f, "bool"),
            Ty::Array(elem, n) => write!(f, "[{elem}; {n}]"),
            Ty::Tuple(items) => {
                write!(f, "(")?;
                for (k, t) in items.iter().enumerate() {
                    if k > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{t}")?;
                }
                if items.len() == 1 {
                    write!(f, ",")?;
                }
                write!(f, ")")
            }
            Ty::Unit => write!(f, "()"),
            Ty::Unknown => write!(f, "_"),
        }
    }
}

/// The message for a value of type `found` where `expected` is needed, with a hint for the
/// common confusions (integer literal for f64, arrays of another length).
pub fn mismatch(what: &str, expected: &Ty, found: &Ty) -> String {
    let mut msg = format!("mismatched types: {what} expects `{expected}`, found `{found}`");
    match (expected, found) {
        (Ty::F64, Ty::Usize) => msg.push_str(
            " (write f64 literals with a decimal point, `2.0`, or convert with `as f64`)",
        ),
        (Ty::Array(_, n), Ty::Array(_, m)) if n != m => msg.push_str(&format!(
            " (array length mismatch: {n} elements expected, {m} found)"
        )),
        _ => {}
    }
    msg
}
