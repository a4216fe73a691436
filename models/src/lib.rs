//! The thesis' systems written with `#[nmpc_model]`, one module per chapter, each with its
//! closed-loop scenarios (used by the scenario tests in `tests/`, by `nmpc demo` and by the
//! benchmarks). Every model's documentation cites the thesis equations it implements and
//! every choice made where the thesis is silent or inconsistent.
#![warn(missing_docs)]

//!
//! | module | thesis | models |
//! |---|---|---|
//! | [`point_stabilization`] | ch. 3 | holonomic robot, exact discretisation (2.47)-(2.48) |
//! | [`acceleration`] | ch. 4 | acceleration-controlled robot (2.45) and double integrator (4.6) |
//! | [`path_following`] | ch. 5 | augmented path-following model (2.52)-(2.54) |
//! | [`arm`] | ch. 6 | planar 3R arm: Newton-Euler (6.2)-(6.11) and Lagrangian (6.22)-(6.29) |
//! | [`zoo`] | — | standard problems from the literature: cart-pole, chain of masses, quadrotor, unicycle among obstacles, CSTR; the unicycle kicked out of a corridor, hard and soft |
//!
//! Each chapter module exposes `cases() -> Vec<Case>`: its closed-loop runs, each returning a
//! [`ScenarioRun`].

pub mod acceleration;
pub mod arm;
pub mod path_following;
pub mod point_stabilization;
pub mod scenario;
pub mod zoo;

pub use scenario::{Aim, Case, Metric, RunLength, ScenarioError, ScenarioRun, Series};
