//! Names that do not belong to the module: `use` imports, the f64 constants of `std`, the
//! f64 methods and `nmpc::sinc`.
//!
//! A path is resolved by trying it as written, then with its first segment expanded through
//! the module's named imports (`use std::f64::consts::PI;` makes `PI` mean
//! `std::f64::consts::PI`), then behind each glob import (`use std::f64::consts::*;`).
//! Imports of anything else (`use nmpc::prelude::*;`, `use super::*;`) are accepted and
//! ignored: they cannot name anything the model language could use.

use std::collections::HashMap;

use crate::ir::{BinaryOp, UnaryOp};

use super::ast::Builtin;

/// The module's `use` items, flattened.
#[derive(Default)]
pub struct Imports {
    /// Local name -> full path.
    named: HashMap<String, Vec<String>>,
    /// Prefixes of glob imports.
    globs: Vec<Vec<String>>,
}

impl Imports {
    /// Records the imports of one `use` item.
    pub fn add(&mut self, item: &syn::ItemUse) {
        self.add_tree(&mut Vec::new(), &item.tree);
    }

    fn add_tree(&mut self, prefix: &mut Vec<String>, tree: &syn::UseTree) {
        match tree {
            syn::UseTree::Path(p) => {
                prefix.push(p.ident.to_string());
                self.add_tree(prefix, &p.tree);
                prefix.pop();
            }
            syn::UseTree::Name(n) => {
                let name = n.ident.to_string();
                if name == "self" {
                    // `use std::f64::consts::{self};` imports the last segment.
                    if let Some(last) = prefix.last().cloned() {
                        self.named.insert(last, prefix.clone());
                    }
                } else {
                    let mut full = prefix.clone();
                    full.push(name.clone());
                    self.named.insert(name, full);
                }
            }
            syn::UseTree::Rename(r) => {
                let mut full = prefix.clone();
                if r.ident != "self" {
                    full.push(r.ident.to_string());
                }
                self.named.insert(r.rename.to_string(), full);
            }
            syn::UseTree::Glob(_) => self.globs.push(prefix.clone()),
            syn::UseTree::Group(g) => {
                for t in &g.items {
                    self.add_tree(prefix, t);
                }
            }
        }
    }

    /// Whether `name` is imported by name (whatever it refers to).
    pub fn imports_name(&self, name: &str) -> bool {
        self.named.contains_key(name)
    }

    /// The paths `path` may stand for: as written, through a named import of its first
    /// segment, and behind each glob import.
    fn candidates(&self, path: &[String]) -> Vec<Vec<String>> {
        let mut out = vec![path.to_vec()];
        if let Some(full) = path.first().and_then(|first| self.named.get(first)) {
            let mut p = full.clone();
            p.extend_from_slice(&path[1..]);
            out.push(p);
        }
        for g in &self.globs {
            let mut p = g.clone();
            p.extend_from_slice(path);
            out.push(p);
        }
        out
    }

    /// The f64 constant `path` names, if any (`std::f64::consts::PI`, `f64::EPSILON`, ...).
    pub fn value(&self, path: &[String]) -> Option<f64> {
        self.candidates(path).iter().find_map(|p| builtin_value(p))
    }

    /// The builtin function `path` names, if any, with its number of arguments
    /// (`nmpc::sinc`, `f64::sin`, ...).
    pub fn function(&self, path: &[String]) -> Option<(Builtin, usize)> {
        self.candidates(path)
            .iter()
            .find_map(|p| builtin_function(p))
    }
}

/// `std::f64::consts::NAME`, `core::f64::consts::NAME`, `f64::consts::NAME`, and the
/// associated constants `f64::EPSILON`, `f64::MAX`, `f64::MIN`, `f64::MIN_POSITIVE`.
fn builtin_value(path: &[String]) -> Option<f64> {
    let p: Vec<&str> = path.iter().map(String::as_str).collect();
    let consts_name = match p.as_slice() {
        ["std" | "core", "f64", "consts", name] | ["f64", "consts", name] => Some(*name),
        _ => None,
    };
    if let Some(name) = consts_name {
        use std::f64::consts as c;
        return Some(match name {
            "PI" => c::PI,
            "TAU" => c::TAU,
            "E" => c::E,
            "FRAC_PI_2" => c::FRAC_PI_2,
            "FRAC_PI_3" => c::FRAC_PI_3,
            "FRAC_PI_4" => c::FRAC_PI_4,
            "FRAC_PI_6" => c::FRAC_PI_6,
            "FRAC_PI_8" => c::FRAC_PI_8,
            "FRAC_1_PI" => c::FRAC_1_PI,
            "FRAC_2_PI" => c::FRAC_2_PI,
            "FRAC_2_SQRT_PI" => c::FRAC_2_SQRT_PI,
            "SQRT_2" => c::SQRT_2,
            "FRAC_1_SQRT_2" => c::FRAC_1_SQRT_2,
            "LN_2" => c::LN_2,
            "LN_10" => c::LN_10,
            "LOG2_E" => c::LOG2_E,
            "LOG2_10" => c::LOG2_10,
            "LOG10_E" => c::LOG10_E,
            "LOG10_2" => c::LOG10_2,
            _ => return None,
        });
    }
    match p.as_slice() {
        ["f64", "EPSILON"] => Some(f64::EPSILON),
        ["f64", "MAX"] => Some(f64::MAX),
        ["f64", "MIN"] => Some(f64::MIN),
        ["f64", "MIN_POSITIVE"] => Some(f64::MIN_POSITIVE),
        _ => None,
    }
}

/// `nmpc::sinc` (also through `nmpc::special`, `nmpc_runtime` and `nmpc_special`, the
/// crates that export it) and `f64::METHOD` in function-call syntax (`f64::sin(x)`,
/// `f64::atan2(y, x)`), whose first argument is the receiver.
fn builtin_function(path: &[String]) -> Option<(Builtin, usize)> {
    let p: Vec<&str> = path.iter().map(String::as_str).collect();
    match p.as_slice() {
        ["nmpc" | "nmpc_runtime", "sinc"]
        | ["nmpc" | "nmpc_runtime", "special", "sinc"]
        | ["nmpc_special", "sinc"] => Some((Builtin::Unary(UnaryOp::Sinc), 1)),
        ["f64", name] => method(name).map(|(b, n)| (b, n + 1)),
        _ => None,
    }
}

/// The f64 method `name` (and `len` of arrays), with its number of arguments besides the
/// receiver.
pub fn method(name: &str) -> Option<(Builtin, usize)> {
    Some(match name {
        "sin" => (Builtin::Unary(UnaryOp::Sin), 0),
        "cos" => (Builtin::Unary(UnaryOp::Cos), 0),
        "tan" => (Builtin::Unary(UnaryOp::Tan), 0),
        "exp" => (Builtin::Unary(UnaryOp::Exp), 0),
        "ln" => (Builtin::Unary(UnaryOp::Ln), 0),
        "sqrt" => (Builtin::Unary(UnaryOp::Sqrt), 0),
        "abs" => (Builtin::Unary(UnaryOp::Abs), 0),
        "tanh" => (Builtin::Unary(UnaryOp::Tanh), 0),
        "powi" => (Builtin::Powi, 1),
        "powf" => (Builtin::Binary(BinaryOp::Powf), 1),
        "atan2" => (Builtin::Binary(BinaryOp::Atan2), 1),
        "min" => (Builtin::Binary(BinaryOp::Min), 1),
        "max" => (Builtin::Binary(BinaryOp::Max), 1),
        "hypot" => (Builtin::Binary(BinaryOp::Hypot), 1),
        "len" => (Builtin::Len, 0),
        _ => return None,
    })
}

/// The list of supported methods, for error messages.
pub const METHODS: &str = "`sin`, `cos`, `tan`, `exp`, `ln`, `sqrt`, `powi`, `powf`, `abs`, \
`tanh`, `atan2`, `min`, `max`, `hypot` on f64, and `len` on arrays";

/// A hint for a method that is not supported but has a supported equivalent.
pub fn method_hint(name: &str) -> Option<&'static str> {
    Some(match name {
        "log" | "log10" | "log2" => "write the logarithm with `ln()`, e.g. `x.ln() / 10f64.ln()`",
        "pow" => "use `powi(n)` for an integer power or `powf(y)` for a real one",
        "rev" | "step_by" => {
            "`.rev()` and `.step_by(k)` are supported on the range of a `for` loop"
        }
        "iter" | "into_iter" | "map" | "sum" | "fold" | "zip" | "iter_mut" | "enumerate" => {
            "arrays support indexing and `.len()` only: loop with `for i in 0..N`"
        }
        "clone" | "to_owned" => "arrays are values: copy one with `let b = a;`",
        "sin_cos" => "call `sin()` and `cos()` separately (the code generator shares them)",
        "clamp" => "write `x.max(lo).min(hi)`",
        "recip" => "write `1.0 / x`",
        "mul_add" => "write `x * a + b`",
        "atan" => "write `x.atan2(1.0)`",
        "to_radians" => "multiply by `std::f64::consts::PI / 180.0`",
        "to_degrees" => "multiply by `180.0 / std::f64::consts::PI`",
        "sinh" | "cosh" => "write it with `exp()`, e.g. `0.5 * (x.exp() - (-x).exp())`",
        "cbrt" => "for x > 0 write `x.powf(1.0 / 3.0)`",
        _ => return None,
    })
}
