//! Run-time side of nmpc: the [`Model`] trait that generated code implements, the optimal
//! control problem ([`Ocp`]), the multiple-shooting SQP solver ([`Sqp`]) with its QP
//! backends ([`qp`]) and closed-loop simulation ([`closed_loop`]). Stability certificates
//! (α_N, estimated growth bounds, the closed-loop monitor) are the crate `nmpc-certify`.
//!
//! ```text
//! Model ──> Ocp (horizon, bounds, per-stage parameters)
//!       ──> Sqp (QP pattern, buffers, backend built once)
//!       ──> solve(x̂) / prepare() + feedback(x̂) ──> Solution (status, V_N, x, u, λ, stats)
//!       ──> closed_loop::simulate (records V_N and ℓ per step for the stability monitor)
//! ```
//!
//! Two QP backends implement [`QpSolver`]: `ClarabelQp` (cargo feature `clarabel`, on by
//! default; a general sparse interior-point solver with infeasibility certificates) and
//! [`RiccatiQp`] (an interior-point method that solves its Newton systems by a Riccati
//! recursion over the stages; several times faster on small-state problems and
//! allocation-free), chosen by the solver's type. [`DefaultQp`], the backend of
//! [`Sqp::new`], is the Riccati backend; without the `clarabel` feature no proc-macro crate
//! is anywhere in the runtime's dependency tree.
//!
//! Without its default feature `std` the runtime is `#![no_std]` (it needs `alloc`, used
//! when a solver is built and never during a solve): `f64`'s elementary functions then come
//! from libm ([`special::FloatMath`]) and there is no clock ([`clock`]: timings are zero and
//! time limits are refused). The Riccati backend, [`Controller`] and the closed loop work
//! either way; `clarabel` and `serde` imply `std` (as does `nmpc-certify`, the certificates).
//!
//!
//! ```
//! # use nmpc_runtime::*;
//! # struct Integrator;
//! # impl Model for Integrator {
//! #     const NAME: &'static str = "integrator";
//! #     const NX: usize = 1;
//! #     const NU: usize = 1;
//! #     const NP: usize = 0;
//! #     const NG: usize = 0;
//! #     const NGT: usize = 0;
//! #     const TIME_DOMAIN: TimeDomain = TimeDomain::Discrete;
//! #     fn dynamics(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
//! #         out[0] = x[0] + u[0];
//! #     }
//! #     fn dynamics_jacobian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
//! #         out.copy_from_slice(&[1.0, 1.0]);
//! #     }
//! #     fn stage_cost(&self, x: &[f64], u: &[f64], _: &[f64], _: f64) -> f64 {
//! #         x[0] * x[0] + u[0] * u[0]
//! #     }
//! #     fn stage_cost_gradient(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
//! #         out.copy_from_slice(&[2.0 * x[0], 2.0 * u[0]]);
//! #     }
//! #     fn lagrangian_hessian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, s: f64,
//! #                           _: &[f64], _: &[f64], out: &mut [f64]) {
//! #         out.copy_from_slice(&[2.0 * s, 0.0, 0.0, 2.0 * s]);
//! #     }
//! # }
//! // x⁺ = x + u, ℓ = x² + u², |u| ≤ 0.5, over 10 intervals.
//! let ocp = Ocp::new(Integrator, 10)?.control_bounds(&[-0.5], &[0.5])?;
//! let mut sqp = Sqp::<_, RiccatiQp>::with_qp_settings(
//!     ocp,
//!     SqpSettings::default(),
//!     RiccatiSettings::default(),
//! )?;
//! // Ten closed-loop steps from x = 3 with the model as plant.
//! let options = Simulation { max_steps: 10, stop_on_failure: true };
//! let record = simulate(&mut sqp, &[3.0], &options, |_, x| x[0].abs() < 1e-3)?;
//! assert!(record.status.iter().all(|s| s.is_solved()));
//! assert!((record.u(0)[0] + 0.5).abs() < 1e-8); // the bound is active at first
//! assert!(record.value_function.windows(2).all(|v| v[1] < v[0]));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![warn(missing_docs)]

extern crate alloc;

mod prelude;

mod dense;
mod riccati;
mod shape;

pub mod clock;
pub mod closed_loop;
pub mod controller;
pub mod layout;
pub(crate) mod linalg;
pub mod model;
pub mod ocp;
pub mod qp;
pub mod solution;
pub mod sqp;

pub use closed_loop::{
    simulate, simulate_with_plant, simulate_with_update, ClosedLoopRecord, Simulation, StopReason,
};
pub use controller::{
    Bounds, Controller, ControllerConfig, ControllerError, SoftConstraints, StepReport,
};
pub use layout::OcpDims;
pub use model::{
    CodegenReport, KernelReport, Model, SimplificationBudget, Sparsity, StageDerivatives,
    TerminalDerivatives, TimeDomain,
};
pub use ocp::{BoundKind, Ocp, OcpError, SoftWeights};
#[cfg(feature = "clarabel")]
pub use qp::{ClarabelQp, ClarabelSettings};
pub use qp::{DefaultQp, QpSolver, RiccatiQp, RiccatiSettings};
pub use solution::{
    KktResiduals, Multipliers, OwnedSolution, Side, Solution, SolveError, SolveStatus, Timing,
    Violation,
};
pub use sqp::{
    Globalization, HessianApproximation, PreparedQp, Regularization, SettingsError, SetupError,
    Sqp, SqpMode, SqpSettings, WarmStart,
};

/// Special functions called by generated kernels (`sinc` and its derivatives), and
/// [`FloatMath`](special::FloatMath), `f64`'s elementary functions with or without `std`.
pub mod special {
    pub use nmpc_special::{sign, sinc, sinc_d1, sinc_d2, sinc_d3, step, FloatMath};
}

pub use special::sinc;
