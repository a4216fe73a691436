//! The front end: reads an `#[nmpc_model]` module and returns the model as scalar
//! expressions ([`ModelIr`]), or every error it contains, each spanned at the offending code.
//!
//! # The model language
//!
//! A model is a module of ordinary Rust over `f64` that also compiles (and can be called)
//! as plain Rust. The macro reads it symbolically: loops are unrolled, helper functions
//! inlined, arrays split into scalars, and every kernel becomes a set of scalar expressions
//! of the inputs `x`, `u` and `p`.
//!
//! ```ignore
//! use nmpc::prelude::*;
//!
//! #[nmpc_model]
//! pub mod unicycle {
//!     use std::f64::consts::PI;
//!
//!     pub const NX: usize = 3;
//!     pub const TAU: f64 = 0.1;
//!     const Q: [f64; NX] = [1.0, 1.0, 0.1];
//!
//!     /// Forward-Euler unicycle: x⁺ = x + τ·(v cos θ, v sin θ, ω).
//!     #[dynamics(discrete)]
//!     pub fn f(x: [f64; NX], u: [f64; 2], _p: [f64; 0]) -> [f64; NX] {
//!         let mut next = x;
//!         next[0] += TAU * u[0] * x[2].cos();
//!         next[1] += TAU * u[0] * x[2].sin();
//!         next[2] += TAU * u[1];
//!         next
//!     }
//!
//!     fn weighted_square(v: &[f64; NX], w: &[f64; NX]) -> f64 {
//!         let mut s = 0.0;
//!         for i in 0..NX {
//!             s += w[i] * v[i].powi(2);
//!         }
//!         s
//!     }
//!
//!     #[stage_cost]
//!     pub fn l(x: [f64; NX], u: [f64; 2], _p: [f64; 0]) -> f64 {
//!         weighted_square(&x, &Q) + 0.01 * (u[0] * u[0] + u[1] * u[1])
//!     }
//!
//!     #[terminal_cost]
//!     pub fn terminal(x: [f64; NX], _p: [f64; 0]) -> f64 {
//!         10.0 * weighted_square(&x, &Q)
//!     }
//!
//!     /// |θ| ≤ π, bounds given at run time.
//!     #[path_constraint]
//!     pub fn g(x: [f64; NX], _u: [f64; 2], _p: [f64; 0]) -> [f64; 1] {
//!         [x[2] / PI]
//!     }
//! }
//! ```
//!
//! ## Items
//! - `const` items of type `f64`, `usize`, `bool` or arrays of them. Initialisers may use
//!   other constants (in any order), arithmetic, `as f64` / `as usize` casts, the f64
//!   methods, array literals, and the f64 constants `std::f64::consts::PI` and friends
//!   (also spelled `core::f64::consts::PI`, `f64::consts::PI`, or imported by `use`), and
//!   `f64::EPSILON`, `f64::MAX`, `f64::MIN`, `f64::MIN_POSITIVE`. A constant must evaluate to
//!   finite numbers; a cycle between constants is an error.
//! - Helper `fn`s: inlined at every call; they may call each other in any order; direct or
//!   mutual recursion is an error. They take and return `f64`, `usize`, `bool`, arrays
//!   (`[f64; N]`, `[[f64; M]; N]`, ...) and tuples of these (`(Mat3, [f64; 3])`); `&T`
//!   parameters and `&e` arguments are accepted as transparent borrows (and `*e` as a
//!   transparent dereference). A `usize` (or `bool`) parameter receives a compile-time
//!   constant, e.g. a loop index. Parameters may be `mut` (the function changes its own
//!   copy). `const fn` is accepted. A helper must return a value.
//! - Kernel `fn`s, marked by one attribute each (below).
//! - `type` aliases of supported types (`type Mat3 = [[f64; 3]; 3];`).
//! - `use` items: accepted; they matter only for the names they bring in (`PI`, `sinc`),
//!   everything else they import is ignored.
//! - Items marked `#[cfg(test)]` (typically `mod tests`) and `#[test]` functions are
//!   ignored: they are test code, not part of the model. Any other `#[cfg]` is an error,
//!   because the generator cannot see the build configuration.
//! - Anything else (struct, enum, impl, trait, static, macro, nested module, ...) is an
//!   error naming what is allowed. The name `Model` is reserved for the generated type.
//!
//! ## Kernels
//! | attribute | signature | meaning |
//! |---|---|---|
//! | `#[dynamics(discrete)]` | `fn(x: [f64; NX], u: [f64; NU], p: [f64; NP]) -> [f64; NX]` | `x⁺ = f(x, u, p)` (required: this or the next) |
//! | `#[dynamics(continuous, rk4_steps = K)]` | same | `ẋ = f_c(x, u, p)`, discretised by `K` RK4 steps per interval |
//! | `#[stage_cost]` | `fn(x, u, p) -> f64` | `ℓ(x, u, p)`; for continuous models the running cost (required) |
//! | `#[terminal_cost]` | `fn(x: [f64; NX], p: [f64; NP]) -> f64` | `F(x, p)` (optional) |
//! | `#[path_constraint]` | `fn(x, u, p) -> [f64; NG]` | `g(x, u, p)`, bounds at run time (optional) |
//! | `#[terminal_constraint]` | `fn(x, p) -> [f64; NGT]` | `g_T(x, p)`, bounds at run time (optional) |
//!
//! The attributes are written as bare names (they are removed by `#[nmpc_model]` before
//! the module is compiled). The parameters are positional (any names, `_p` for an unused
//! one) and may be written as borrows (`x: &[f64; NX]`); `p` is always present,
//! `[f64; 0]` when unused. Array lengths are literals or usize constant expressions
//! (`[f64; NX]`, `[f64; 2 * N]`). All kernels must agree on `NX`, `NU`, `NP`. `K` in
//! `rk4_steps = K` is a positive integer literal or a usize `const` of the module (at most
//! [`Limits::max_rk4_steps`]). Each role appears at most once, and one function has at most
//! one role. Kernels may also be called like helpers.
//!
//! ## Statements and expressions
//! - `let` and `let mut`, with an optional type annotation (checked), and destructuring of
//!   arrays and tuples, `let [a, b, c] = v;`, `let (r, p) = t;` (`_` ignores a part).
//!   Shadowing and block scoping follow Rust.
//! - Assignment and compound assignment (`= += -= *= /=`, and `%=` on usize) to variables
//!   and array elements (`a[i][j] += e`). Arrays are values: `let b = a;` copies.
//! - `for i in a..b`, `a..=b`, with `.rev()` and `.step_by(k)` in any order, over
//!   compile-time constant bounds: the loop is unrolled. `break` and `continue` (without
//!   labels) work, as they are always reached under constant conditions.
//! - `if` / `else if` / `else`, as a statement or an expression, on compile-time constant
//!   conditions: comparisons `< <= > >= == !=` of usize values or of f64 values that fold
//!   to constants, combined with `&& || !` (short-circuiting). Only the taken branch is
//!   evaluated, so `if i > 0 { a[i - 1] } else { 0.0 }` is fine.
//! - Arithmetic `+ - * /` on f64 and on usize (checked: overflow, underflow and division by
//!   zero are errors), `%` on usize, unary `-` on f64.
//! - Literals: f64 (`1.0`, `2e-3`, `1f64`), usize integers (`3`, `3usize`), `true`/`false`.
//!   An integer literal is a usize: write `2.0`, not `2`, for an f64. Other numeric types
//!   (`f32`, `i32`, `u8`, ...) are not part of the language.
//! - Names: local variables and parameters, the module's constants (`N`, `self::N`), and
//!   the f64 constants listed under Items.
//! - Casts: `n as f64` (usize to f64), `e as usize` of a compile-time constant, and
//!   `n as i32` in the exponent of `powi`.
//! - Indexing `a[i]` with compile-time usize indices (checked against the length).
//! - Array literals `[a, b, c]`, `[e; N]` with a constant `N`, and `a.len()`; tuple
//!   expressions `(a, b)` and fields `t.0` (read only: assign the whole tuple).
//! - Blocks, parentheses, calls of module functions (`f(x)`, `self::f(x)`), `return e`
//!   (anywhere in a function).
//! - The f64 methods `sin cos tan exp ln sqrt powi powf abs tanh atan2 min max hypot`
//!   (`a.atan2(b)` is `atan2(a, b)`, the angle of the point `(b, a)`); they are also accepted
//!   in function-call syntax, `f64::sin(x)`, `f64::atan2(y, x)`. `min` and `max` also apply
//!   to usize constants. `powi` needs a constant integer exponent (negative allowed).
//! - `nmpc::sinc(x)` (`sin x / x`, 1 at 0), also as `::nmpc::sinc`, `nmpc::special::sinc`,
//!   `nmpc_runtime::sinc`, or `sinc(x)` after `use nmpc::sinc;`.
//!
//! Everything else is a compile error spanned at the offending code, saying what is allowed:
//! `while`, `loop`, `match`, closures, macros, structs, references `&mut`, method
//! calls other than the above (e.g. `.iter()` on arrays), data-dependent conditions (use
//! `min`, `max`, `abs`), non-constant indices or loop bounds, out-of-range indices, type
//! and array-length mismatches, undefined names, assignments to immutable bindings,
//! recursion, and missing, duplicate or mis-signed kernels. All errors of a model are
//! reported at once: lowering continues past an error, and evaluation turns an erroneous
//! value into a silent "poison" value so that independent errors are still found.
//!
//! Syntax and name errors are found in every function; value errors (types, lengths,
//! indices, constness) in the code that the kernels reach, including kernels whose
//! signature is wrong for their role (they are evaluated with placeholder arguments of
//! their declared types). Helpers that no kernel calls, and branches that are not taken,
//! are checked by rustc alone, as plain Rust.
//!
//! ## Limits
//! Reading a model never hangs: it is bounded by [`Limits`], and exceeding a bound is a
//! compile error naming it. The defaults: 100 000 iterations per `for` loop (checked before
//! unrolling), 10 000 000 evaluation steps per kernel, 500 000 DAG nodes, calls nested 64
//! deep, 100 000 scalars per array, expressions nested 256 deep (500 levels of evaluation
//! across calls), `rk4_steps` at most 1 000.

pub mod ast;
pub mod calls;
pub mod diag;
pub mod items;
pub mod kernels;
pub mod lower;
pub mod names;

#[cfg(test)]
mod tests;

use crate::ir::ModelIr;
use crate::symbolic::eval::Evaluator;
pub use crate::symbolic::Limits;

use diag::Diagnostics;

/// Reads an `#[nmpc_model]` module: validates items and kernel signatures, evaluates the
/// kernels symbolically, and returns the model as scalar expressions. All errors found in
/// the module are returned together (syn::Error::combine), each spanned at the offending code.
pub fn parse_model(module: &syn::ItemMod) -> Result<ModelIr, syn::Error> {
    parse_model_with_limits(module, &Limits::default())
}

/// [`parse_model`] with explicit evaluation limits.
pub fn parse_model_with_limits(
    module: &syn::ItemMod,
    limits: &Limits,
) -> Result<ModelIr, syn::Error> {
    let Some((_, items)) = &module.content else {
        return Err(syn::Error::new_spanned(
            module,
            "#[nmpc_model] needs the model inline: `mod name { ... }`, not `mod name;`",
        ));
    };
    let mut diag = Diagnostics::new();
    let mut def = items::lower_module(module, items, &mut diag, limits.max_nesting);
    calls::check_recursion(&mut def, &mut diag);
    let ir = {
        let mut ev = Evaluator::new(&def, &mut diag, limits.clone());
        ev.check_consts();
        let sigs = kernels::check(&def, &mut ev);
        crate::symbolic::build_model(&def, &mut ev, &sigs)
    };
    match (diag.into_error(), ir) {
        (Some(e), _) => Err(e),
        (None, Some(ir)) => Ok(ir),
        (None, None) => Err(syn::Error::new_spanned(
            &module.ident,
            "internal error of nmpc: the model was read without errors but is incomplete",
        )),
    }
}

/// Removes the kernel attributes (`#[dynamics(..)]`, `#[stage_cost]`, `#[terminal_cost]`,
/// `#[path_constraint]`, `#[terminal_constraint]`) so the items compile as plain Rust.
pub fn strip_nmpc_attributes(module: &mut syn::ItemMod) {
    let Some((_, items)) = &mut module.content else {
        return;
    };
    for item in items {
        let attrs = match item {
            syn::Item::Const(i) => &mut i.attrs,
            syn::Item::Fn(i) => &mut i.attrs,
            syn::Item::Type(i) => &mut i.attrs,
            syn::Item::Use(i) => &mut i.attrs,
            syn::Item::Static(i) => &mut i.attrs,
            syn::Item::Struct(i) => &mut i.attrs,
            syn::Item::Enum(i) => &mut i.attrs,
            syn::Item::Mod(i) => &mut i.attrs,
            syn::Item::Impl(i) => &mut i.attrs,
            syn::Item::Trait(i) => &mut i.attrs,
            syn::Item::Macro(i) => &mut i.attrs,
            syn::Item::Union(i) => &mut i.attrs,
            _ => continue,
        };
        attrs.retain(|a| items::kernel_role(a).is_none());
    }
}
