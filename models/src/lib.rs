//! The thesis' systems written with `#[nmpc_model]`, one module per chapter, each with its
//! closed-loop scenarios (used by the scenario tests in `tests/`, by `nmpc demo` and by the
//! benchmarks). Every model's documentation cites the thesis equations it implements and
//! every choice made where the thesis is silent or inconsistent.
#![warn(missing_docs)]

pub mod scenario;

pub use scenario::{Metric, ScenarioRun, Series};
