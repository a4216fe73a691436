//! Run-time side of nmpc: the [`Model`] trait that generated code implements, the optimal
//! control problem ([`Ocp`]), the multiple-shooting SQP solver ([`Sqp`]) with its QP
//! backends ([`qp`]), closed-loop simulation ([`closed_loop`]) and the stability
//! certificates of the thesis.
//!
//! ```text
//! Model ──> Ocp (horizon, bounds, per-stage parameters)
//!       ──> Sqp (QP pattern, buffers, backend built once)
//!       ──> solve(x̂) / prepare() + feedback(x̂) ──> Solution (status, V_N, x, u, λ, stats)
//!       ──> closed_loop::simulate (records V_N and ℓ per step for the stability monitor)
//! ```
#![warn(missing_docs)]

pub mod certificates;
pub mod closed_loop;
pub mod layout;
pub mod linalg;
pub mod model;
pub mod ocp;
pub mod qp;
pub mod solution;
pub mod sqp;

pub use closed_loop::{simulate, simulate_with_plant, ClosedLoopRecord, Simulation, StopReason};
pub use layout::OcpDims;
pub use model::{
    CodegenReport, KernelReport, Model, Sparsity, StageDerivatives, TerminalDerivatives, TimeDomain,
};
pub use ocp::{Ocp, OcpError};
pub use qp::{ClarabelQp, ClarabelSettings, QpSolver, RiccatiQp, RiccatiSettings};
pub use solution::{
    KktResiduals, Multipliers, OwnedSolution, Solution, SolveError, SolveStatus, Timing,
};
pub use sqp::{
    Globalization, HessianApproximation, Regularization, SettingsError, SetupError, Sqp, SqpMode,
    SqpSettings, WarmStart,
};

/// Special functions called by generated kernels (`sinc` and its derivatives).
pub mod special {
    pub use nmpc_special::{sign, sinc, sinc_d1, sinc_d2, sinc_d3, step};
}

pub use special::sinc;
