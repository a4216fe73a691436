//! What a solve returns: status, value function, trajectories, multipliers, statistics.

use crate::prelude::*;

use core::fmt;
use core::time::Duration;

use crate::layout::OcpDims;
use crate::ocp::BoundKind;

/// How a solve (or one real-time iteration) ended.
///
/// Only invalid input is an `Err` ([`SolveError`]); every numerical outcome is one of
/// these, and the returned trajectories are always the solver's last accepted iterate.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SolveStatus {
    /// The KKT residuals are below all three tolerances.
    Solved,
    /// One real-time iteration was performed: the QP was solved and its full step applied
    /// (optimality is not checked; see the residuals and [`Solution::residuals`]).
    RealTimeIteration,
    /// `max_iter` QPs were solved without meeting the tolerances.
    MaxIterations,
    /// `max_time` ran out.
    MaxTime,
    /// A QP subproblem was infeasible: the linearised constraints admit no point. For
    /// linear dynamics and constraints this proves that the OCP itself is infeasible.
    Infeasible,
    /// A QP subproblem could not be solved (iteration limit, numerical failure, unbounded
    /// objective) or the backend refused the data.
    QpFailure,
    /// The line search found no acceptable step length.
    LineSearchFailure,
    /// A model kernel returned NaN or an infinity at an iterate.
    NonFiniteModel,
}

impl SolveStatus {
    /// Every status, in the order of their [`SolveStatus::code`]s.
    pub const ALL: [SolveStatus; 8] = [
        SolveStatus::Solved,
        SolveStatus::RealTimeIteration,
        SolveStatus::MaxIterations,
        SolveStatus::MaxTime,
        SolveStatus::Infeasible,
        SolveStatus::QpFailure,
        SolveStatus::LineSearchFailure,
        SolveStatus::NonFiniteModel,
    ];

    /// The status's number in foreign interfaces (the C ABI of an exported controller):
    /// its index in [`SolveStatus::ALL`]. Stable: new statuses get new numbers.
    pub const fn code(self) -> i32 {
        match self {
            SolveStatus::Solved => 0,
            SolveStatus::RealTimeIteration => 1,
            SolveStatus::MaxIterations => 2,
            SolveStatus::MaxTime => 3,
            SolveStatus::Infeasible => 4,
            SolveStatus::QpFailure => 5,
            SolveStatus::LineSearchFailure => 6,
            SolveStatus::NonFiniteModel => 7,
        }
    }

    /// Whether the iterate is a KKT point to the tolerances.
    pub fn is_solved(self) -> bool {
        self == SolveStatus::Solved
    }

    /// Whether the solver produced a usable new iterate: [`SolveStatus::Solved`],
    /// [`SolveStatus::RealTimeIteration`] or [`SolveStatus::MaxIterations`].
    pub fn has_iterate(self) -> bool {
        matches!(
            self,
            SolveStatus::Solved | SolveStatus::RealTimeIteration | SolveStatus::MaxIterations
        )
    }
}

impl fmt::Display for SolveStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self, f)
    }
}

/// Invalid input to a solve.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// The initial state has the wrong length.
    InitialStateLength {
        /// `NX`.
        expected: usize,
        /// The length passed.
        got: usize,
    },
    /// The initial state has a NaN or infinite entry.
    InitialStateNotFinite {
        /// Index of the entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// An initial guess has the wrong length.
    GuessLength {
        /// Which guess.
        what: &'static str,
        /// Required length.
        expected: usize,
        /// Length passed.
        got: usize,
    },
    /// An initial guess has a NaN or infinite entry.
    GuessNotFinite {
        /// Which guess.
        what: &'static str,
        /// Index of the entry.
        index: usize,
    },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SolveError::InitialStateLength { expected, got } => {
                write!(f, "initial state: expected {expected} values, got {got}")
            }
            SolveError::InitialStateNotFinite { index, value } => {
                write!(f, "initial state: entry {index} is {value}")
            }
            SolveError::GuessLength {
                what,
                expected,
                got,
            } => write!(f, "{what}: expected {expected} values, got {got}"),
            SolveError::GuessNotFinite { what, index } => {
                write!(f, "{what}: entry {index} is not finite")
            }
        }
    }
}

impl core::error::Error for SolveError {}

/// Infinity norms of the KKT conditions of the OCP at the returned iterate.
///
/// With the Lagrangian `L = J + λᵀc + Σ ν_i h_i` (equalities `c`, two-sided inequalities
/// `h` with signed multipliers, see [`Multipliers`]):
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KktResiduals {
    /// `‖∇_w L‖∞` over every variable except `x_0` (whose multiplier `λ_0` is defined
    /// by its stationarity), and for each soft side how far its multiplier exceeds its
    /// cap, `max(0, |ν| − z − Z t)`.
    pub stationarity: f64,
    /// Largest violation of the initial condition, the dynamics, and the hard bounds and
    /// constraints (a soft side may be violated: see [`Solution::violations`]).
    pub primal_feasibility: f64,
    /// `max_i |ν_i| · |slack of the side ν_i belongs to|`; for a soft side the slack of
    /// the softened side and `κ t` (see `sqp::kkt`).
    pub complementarity: f64,
}

/// Where the time of a solve went.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Timing {
    /// Wall time of the call.
    pub total: Duration,
    /// Model kernels (derivatives for the QPs, values for the objective).
    pub model: Duration,
    /// Hessian regularisation and loading the QP data into the backend.
    pub qp_assembly: Duration,
    /// The QP backend's solves.
    pub qp_solve: Duration,
    /// Line search (including its model evaluations) and step updates.
    pub globalization: Duration,
    /// Real-time iteration: duration of the preparation phase that built this QP (zero for
    /// full SQP solves).
    pub preparation: Duration,
}

/// Which side of a bound or constraint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Side {
    /// `lower ≤ h`.
    Lower,
    /// `h ≤ upper`.
    Upper,
}

/// One violated side of a bound or constraint at the returned iterate (see
/// [`Solution::violations`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Violation {
    /// What is violated: a state or control bound, a path or the terminal constraint.
    pub kind: BoundKind,
    /// The stage (`0` for the terminal constraints).
    pub stage: usize,
    /// The index within the stage's block of that kind.
    pub index: usize,
    /// Which side.
    pub side: Side,
    /// By how much (positive).
    pub amount: f64,
    /// Whether the side is soft (a violation the problem allows, at a price) or hard (the
    /// iterate is not feasible, e.g. after a failed solve).
    pub soft: bool,
}

/// Multipliers of the OCP at the returned iterate, borrowed from the solver.
///
/// Conventions: the Lagrangian is `J + λ_0ᵀ(x_0 − x̂) + Σ_k λ_{k+1}ᵀ(x_{k+1} − f_k) +
/// Σ ν_i h_i`. Each bound or constraint with two sides has one signed multiplier: positive
/// when its upper side is active, negative when the lower side is. `λ_0 = −∇V_N(x̂)` is the
/// sensitivity of the optimal value to the initial state.
#[derive(Clone, Copy, Debug)]
pub struct Multipliers<'a> {
    pub(crate) dims: OcpDims,
    pub(crate) equality: &'a [f64],
    pub(crate) bounds: &'a [f64],
    pub(crate) path: &'a [f64],
    pub(crate) terminal: &'a [f64],
}

impl<'a> Multipliers<'a> {
    /// `λ_0`, the multiplier of `x_0 = x̂`.
    pub fn initial(&self) -> &'a [f64] {
        &self.equality[..self.dims.nx]
    }

    /// `λ_{k+1}`, the multiplier of `x_{k+1} = f(x_k, u_k, p_k)`, for `k = 0..N−1`.
    pub fn dynamics(&self, k: usize) -> &'a [f64] {
        &self.equality[OcpDims::block(k + 1, self.dims.nx)]
    }

    /// Signed multipliers of the bounds on `x_k`, `k = 0..=N` (zero at `k = 0`).
    pub fn state_bounds(&self, k: usize) -> &'a [f64] {
        &self.bounds[self.dims.x(k)]
    }

    /// Signed multipliers of the bounds on `u_k`, `k = 0..N−1`.
    pub fn control_bounds(&self, k: usize) -> &'a [f64] {
        &self.bounds[self.dims.u(k)]
    }

    /// Signed multipliers of the path constraints of stage `k = 0..N−1`.
    pub fn path(&self, k: usize) -> &'a [f64] {
        &self.path[OcpDims::block(k, self.dims.ng)]
    }

    /// Signed multipliers of the terminal constraints.
    pub fn terminal(&self) -> &'a [f64] {
        self.terminal
    }
}

/// The result of a solve, borrowed from the solver (so that solving does not allocate).
/// Use [`OwnedSolution::from`] to keep it past the next solve.
#[derive(Clone, Copy, Debug)]
pub struct Solution<'a> {
    /// How the solve ended.
    pub status: SolveStatus,
    /// `Σ_{k=0}^{N−1} ℓ(x_k, u_k, p_k) + F(x_N, p_N)` at the returned iterate, plus the
    /// penalty `Σ z t + ½ Z t²` of the violated soft sides (see [`crate::ocp`]): the value
    /// function `V_N(x̂)` when solved (NaN if the model was not finite there).
    pub objective: f64,
    /// SQP iterations (QPs solved and steps taken).
    pub iterations: usize,
    /// Interior-point (or other backend) iterations summed over the QPs.
    pub qp_iterations: u32,
    /// KKT residuals at the returned iterate. For a real-time iteration they are those
    /// of the linearisation point its QP was built at (the shifted previous iterate),
    /// without the initial-value row, which is unknown at preparation time: they measure
    /// how far the controller is from the optimal trajectory, one sample late.
    pub residuals: KktResiduals,
    /// Time split.
    pub timing: Timing,
    /// The largest violation of a bound or constraint side, soft or hard, at the returned
    /// iterate (`0` when every one holds; the initial condition and the dynamics are not
    /// included, see [`KktResiduals::primal_feasibility`]).
    pub max_violation: f64,
    pub(crate) violations: &'a [Violation],
    pub(crate) dims: OcpDims,
    pub(crate) w: &'a [f64],
    /// Multipliers at the returned iterate.
    pub multipliers: Multipliers<'a>,
}

impl<'a> Solution<'a> {
    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.dims.horizon
    }

    /// The predicted state `x_k`, `k = 0..=N` (`x_0` is the initial state).
    pub fn x(&self, k: usize) -> &'a [f64] {
        &self.w[self.dims.x(k)]
    }

    /// The control `u_k`, `k = 0..N−1`; `u(0)` is the MPC feedback.
    pub fn u(&self, k: usize) -> &'a [f64] {
        &self.w[self.dims.u(k)]
    }

    /// Every side of a bound or constraint violated by more than the solver's
    /// `tol_primal` at the returned iterate, in the order state and control bounds by
    /// stage, path constraints by stage, terminal constraints. With soft constraints a
    /// solved problem may list soft sides here; a hard one means the iterate is
    /// infeasible.
    pub fn violations(&self) -> &'a [Violation] {
        self.violations
    }

    /// The stacked variable `w = (x_0, u_0, …, x_N)` (see [`crate::layout`]).
    pub fn variables(&self) -> &'a [f64] {
        self.w
    }

    /// The states `x_0..x_N`.
    pub fn states(&self) -> impl Iterator<Item = &'a [f64]> + '_ {
        (0..=self.dims.horizon).map(|k| self.x(k))
    }

    /// The controls `u_0..u_{N−1}`.
    pub fn controls(&self) -> impl Iterator<Item = &'a [f64]> + '_ {
        (0..self.dims.horizon).map(|k| self.u(k))
    }
}

/// An owned copy of a [`Solution`].
#[derive(Clone, Debug, PartialEq)]
pub struct OwnedSolution {
    /// How the solve ended.
    pub status: SolveStatus,
    /// See [`Solution::objective`].
    pub objective: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// Backend iterations.
    pub qp_iterations: u32,
    /// KKT residuals.
    pub residuals: KktResiduals,
    /// Time split.
    pub timing: Timing,
    /// See [`Solution::max_violation`].
    pub max_violation: f64,
    /// See [`Solution::violations`].
    pub violations: Vec<Violation>,
    /// States `x_0..x_N`.
    pub x: Vec<Vec<f64>>,
    /// Controls `u_0..u_{N−1}`.
    pub u: Vec<Vec<f64>>,
}

impl From<Solution<'_>> for OwnedSolution {
    fn from(s: Solution<'_>) -> Self {
        Self {
            status: s.status,
            objective: s.objective,
            iterations: s.iterations,
            qp_iterations: s.qp_iterations,
            residuals: s.residuals,
            timing: s.timing,
            max_violation: s.max_violation,
            violations: s.violations.to_vec(),
            x: s.states().map(<[f64]>::to_vec).collect(),
            u: s.controls().map(<[f64]>::to_vec).collect(),
        }
    }
}
