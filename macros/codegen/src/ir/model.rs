//! [`ModelIr`]: what the front end hands to the rest of the pipeline.

use super::graph::{Graph, NodeId};

/// Sizes of a model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Dims {
    /// States.
    pub nx: usize,
    /// Controls.
    pub nu: usize,
    /// Parameters per stage.
    pub np: usize,
    /// Path constraints.
    pub ng: usize,
    /// Terminal constraints.
    pub ngt: usize,
}

/// The kind of `#[dynamics(...)]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TimeDomain {
    /// `#[dynamics(discrete)]`: the function returns `x⁺`.
    Discrete,
    /// `#[dynamics(continuous, rk4_steps = K)]`: the function returns `ẋ`.
    Continuous {
        /// `K`, the number of RK4 steps per interval.
        rk4_steps: usize,
    },
}

/// A model after symbolic evaluation: every kernel function of the module as scalar
/// expressions over the input leaves, all in one shared [`Graph`].
///
/// Stage expressions (`dynamics`, `stage_cost`, `path_constraints`) read
/// `Input::State`, `Input::Control` and `Input::Param`; terminal ones read `Input::State`
/// and `Input::Param`. For a continuous model `dynamics` is `ẋ` and `stage_cost` is the
/// running cost `ℓ_c`, both not yet discretised (no `Input::Dt` appears anywhere).
#[derive(Clone)]
pub struct ModelIr {
    /// The module's name.
    pub name: String,
    /// Sizes.
    pub dims: Dims,
    /// Discrete or continuous.
    pub time_domain: TimeDomain,
    /// All expressions.
    pub graph: Graph,
    /// `f(x, u, p)` (or `ẋ`), `dims.nx` roots.
    pub dynamics: Vec<NodeId>,
    /// `ℓ(x, u, p)` (or the running cost of a continuous model).
    pub stage_cost: NodeId,
    /// `g(x, u, p)`, `dims.ng` roots (empty without `#[path_constraint]`).
    pub path_constraints: Vec<NodeId>,
    /// `F(x, p)`, if the model has a `#[terminal_cost]`.
    pub terminal_cost: Option<NodeId>,
    /// `g_T(x, p)`, `dims.ngt` roots (empty without `#[terminal_constraint]`).
    pub terminal_constraints: Vec<NodeId>,
}
