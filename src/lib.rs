//! nmpc: a code generator for nonlinear model predictive control.
//!
//! Write a model as ordinary Rust inside a module annotated with [`nmpc_model`]; the macro
//! generates exact, simplified derivatives and an implementation of [`Model`] that the
//! runtime's solvers use. `use nmpc::prelude::*;` brings the attribute and the runtime's
//! public types into scope. See the README for the model language. Stability certificates
//! (α_N, the shortest stabilising horizon, growth bounds estimated from samples) are the
//! crate `nmpc-certify`, which a controller does not need.
#![warn(missing_docs)]

pub use nmpc_macros::nmpc_model;
pub use nmpc_runtime::*;

/// The attribute and the runtime types a model file and a controller need.
pub mod prelude {
    pub use nmpc_macros::nmpc_model;
    pub use nmpc_runtime::{
        simulate, simulate_with_plant, ClarabelQp, ClosedLoopRecord, Model, Ocp, OcpError,
        RiccatiQp, Simulation, Solution, SolveError, SolveStatus, Sparsity, Sqp, SqpMode,
        SqpSettings, TimeDomain,
    };
}

/// The README's examples, compiled and run as doctests so that they stay correct.
#[doc = include_str!("../README.md")]
#[cfg(doctest)]
pub struct ReadmeDoctests;
