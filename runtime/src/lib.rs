//! Run-time side of nmpc: the [`Model`] trait that generated code implements, and (as the
//! runtime grows) the OCP description, the SQP solver, closed-loop simulation and the
//! stability certificates of the thesis.
#![warn(missing_docs)]

pub mod certificates;
pub mod model;

pub use model::{
    CodegenReport, KernelReport, Model, Sparsity, StageDerivatives, TerminalDerivatives, TimeDomain,
};

/// Special functions called by generated kernels (`sinc` and its derivatives).
pub mod special {
    pub use nmpc_special::{sign, sinc, sinc_d1, sinc_d2, sinc_d3, step};
}

pub use special::sinc;
