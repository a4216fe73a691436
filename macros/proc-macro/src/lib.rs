//! `#[nmpc_model]`: turns a module of ordinary Rust model functions into an implementation
//! of `nmpc::Model` with exact, simplified derivatives.
//!
//! This crate only forwards tokens: all the work (parsing, symbolic evaluation,
//! differentiation, simplification, emission, error reporting) happens in the library crate
//! `nmpc-codegen`, so that it can be tested and reused (by the exporter) without a macro
//! context. See the `nmpc` crate and its README for the model language.
#![warn(missing_docs)]

use proc_macro::TokenStream;

/// Generates `pub struct Model;` and its `nmpc::Model` implementation inside the annotated
/// module, keeping the module's items unchanged (minus the kernel attributes).
///
/// Optional argument: `#[nmpc_model(crate = path)]` names the crate that provides the
/// `Model` trait and the special functions (default `::nmpc`; `::nmpc_runtime` works too).
#[proc_macro_attribute]
pub fn nmpc_model(attr: TokenStream, item: TokenStream) -> TokenStream {
    nmpc_codegen::expand(attr.into(), item.into()).into()
}
