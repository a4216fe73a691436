//! The compile-time side of nmpc: the symbolic engine behind `#[nmpc_model]`.
//!
//! ```text
//! model source (Rust subset)
//!   -> front:      syn AST -> typed model definition, every error collected with its span
//!   -> symbolic:   unroll constant loops, inline helpers, arrays -> scalar DAG (ir::ModelIr)
//!   -> egraph:     pass 1 on the model outputs (normal forms, removable singularities)
//!   -> (RK4 discretisation of continuous models)
//!   -> diff:       Jacobians and Lagrangian Hessians on the DAG, structural non-zeros only
//!   -> egraph:     pass 2, all outputs of one kernel under one root, flop-cost extraction
//!   -> lower:      straight-line instruction lists, chunked
//!   -> emit:       `impl Model for Model` with quote!, next to the original items
//! ```
//!
//! The proc-macro crate `nmpc-macros` only forwards its tokens to [`expand`]; the exporter
//! CLI calls the same functions on a source file.
#![warn(missing_docs)]

pub mod diff;
pub mod discretize;
pub mod egraph;
pub mod emit;
pub mod ir;
pub mod kernels;
pub mod lower;
pub mod options;
pub mod pipeline;

pub use options::Options;

use proc_macro2::TokenStream;

/// Expands `#[nmpc_model(attr)] item`: the original module with the generated `Model`
/// added, or the module with `compile_error!`s for every problem found.
pub fn expand(attr: TokenStream, item: TokenStream) -> TokenStream {
    let _ = attr;
    let error = syn::Error::new(
        proc_macro2::Span::call_site(),
        "nmpc_model: the code generation pipeline is not assembled yet",
    );
    let mut out = error.to_compile_error();
    out.extend(item);
    out
}
