//! A model-independent NMPC controller: the optimal control problem of a
//! [`ControllerConfig`] over any [`Model`], solved by [`Sqp`] with any [`QpSolver`] backend,
//! one [`Controller::step`] per sample.
//!
//! ```text
//! ControllerConfig (horizon, dt, bounds, parameters, SqpSettings)
//!   ──Controller::new──> Ocp + Sqp<M, Q> (every buffer sized here)
//!   ──step(x̂, p, &mut u)──> u = u*(0) of the optimal sequence, StepReport (status, V_N, …)
//! ```
//!
//! Every deployment target wraps this one type: the crate `nmpc export` writes (a type
//! alias and a configuration), its C ABI and its tests. A step allocates nothing (the
//! solver's buffers are sized by [`Controller::new`]); bad input is an `Err`, never a
//! panic, and a solve that does not converge is not an error but a [`SolveStatus`].

use crate::prelude::*;

use core::fmt;
use core::time::Duration;

use crate::model::{Model, TimeDomain};
use crate::ocp::{BoundKind, Ocp, OcpError, SoftWeights};
use crate::qp::QpSolver;
use crate::solution::{KktResiduals, SolveError, SolveStatus, Violation};
use crate::sqp::{SetupError, Sqp, SqpSettings};

/// The bounds of a [`ControllerConfig`], the same on every stage. An absent vector leaves
/// its side unbounded (`±∞`); `±∞` entries do so per entry.
///
/// The state bounds hold on `x_1 … x_N` (the measured `x_0` is given), the control and path
/// bounds on every stage `0 … N−1`, the terminal bounds on `g_T(x_N, p)`.
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Bounds {
    /// Lower bounds of the states (`NX`).
    pub state_lower: Option<Vec<f64>>,
    /// Upper bounds of the states.
    pub state_upper: Option<Vec<f64>>,
    /// Lower bounds of the controls (`NU`).
    pub control_lower: Option<Vec<f64>>,
    /// Upper bounds of the controls.
    pub control_upper: Option<Vec<f64>>,
    /// Lower bounds of the path constraints `g(x, u, p)` (`NG`).
    pub path_lower: Option<Vec<f64>>,
    /// Upper bounds of the path constraints.
    pub path_upper: Option<Vec<f64>>,
    /// Lower bounds of the terminal constraints `g_T(x_N, p)` (`NGT`).
    pub terminal_lower: Option<Vec<f64>>,
    /// Upper bounds of the terminal constraints.
    pub terminal_upper: Option<Vec<f64>>,
}

/// A side of a bound as a full vector of length `n` (`fill` when absent).
fn side(v: &Option<Vec<f64>>, n: usize, fill: f64) -> Vec<f64> {
    v.clone().unwrap_or_else(|| vec![fill; n])
}

impl Bounds {
    /// `(lower, upper)` of the states, controls, path and terminal constraints as full
    /// vectors for a model with `NX`, `NU`, `NG`, `NGT` entries, absent sides `∓∞`.
    #[allow(clippy::type_complexity)]
    pub fn resolve<M: Model>(&self) -> [(Vec<f64>, Vec<f64>); 4] {
        let (lo, hi) = (f64::NEG_INFINITY, f64::INFINITY);
        [
            (
                side(&self.state_lower, M::NX, lo),
                side(&self.state_upper, M::NX, hi),
            ),
            (
                side(&self.control_lower, M::NU, lo),
                side(&self.control_upper, M::NU, hi),
            ),
            (
                side(&self.path_lower, M::NG, lo),
                side(&self.path_upper, M::NG, hi),
            ),
            (
                side(&self.terminal_lower, M::NGT, lo),
                side(&self.terminal_upper, M::NGT, hi),
            ),
        ]
    }
}

/// The soft constraints of a [`ControllerConfig`] (`[soft.state]`, `[soft.path]`,
/// `[soft.terminal]`): per kind the [`SoftWeights`] of its constraints, the same on every
/// stage; an absent kind stays hard. Control bounds are always hard.
///
/// ```toml
/// [soft.state]            # x_1 … x_N may leave their bounds, at a price
/// l1_lower = [100.0, 100.0, inf]
/// l1_upper = [100.0, 100.0, inf]
/// l2_lower = [10.0, 10.0, inf]
/// l2_upper = [10.0, 10.0, inf]
/// ```
#[derive(Clone, Debug, Default, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct SoftConstraints {
    /// Weights of the state bounds (`NX` per vector).
    pub state: Option<SoftWeights>,
    /// Weights of the path constraints (`NG`).
    pub path: Option<SoftWeights>,
    /// Weights of the terminal constraints (`NGT`).
    pub terminal: Option<SoftWeights>,
}

/// Everything a [`Controller`] is built from. Lengths are checked against the model by
/// [`Controller::new`] ([`OcpError`] names the offender).
///
/// With the `serde` feature it reads a TOML (or JSON, …) document of these keys: `horizon`
/// and `dt` required, `params`, `[bounds]` and `[solver]` (see [`SqpSettings`]) optional,
/// `[soft]` (see [`SoftConstraints`]) optional, unknown keys refused.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct ControllerConfig {
    /// Prediction horizon `N` (intervals), at least 1.
    pub horizon: usize,
    /// Interval length (s). Continuous-time models integrate over it; discrete-time models
    /// ignore it (a plant simulation may still use it).
    pub dt: f64,
    /// Parameters of every stage until the first [`Controller::step`] (`None`: zeros).
    #[cfg_attr(feature = "serde", serde(default))]
    pub params: Option<Vec<f64>>,
    /// Bounds on states, controls, path and terminal constraints.
    #[cfg_attr(feature = "serde", serde(default))]
    pub bounds: Bounds,
    /// SQP settings.
    #[cfg_attr(feature = "serde", serde(default))]
    pub solver: SqpSettings,
    /// Soft constraints (none by default: every constraint hard).
    #[cfg_attr(feature = "serde", serde(default))]
    pub soft: SoftConstraints,
}

impl ControllerConfig {
    /// Horizon `horizon`, interval `dt`, no bounds, zero parameters, default settings.
    pub fn new(horizon: usize, dt: f64) -> Self {
        ControllerConfig {
            horizon,
            dt,
            params: None,
            bounds: Bounds::default(),
            solver: SqpSettings::default(),
            soft: SoftConstraints::default(),
        }
    }

    /// The optimal control problem this configuration describes over `model`.
    pub fn ocp<M: Model>(&self, model: M) -> Result<Ocp<M>, OcpError> {
        let [(xl, xu), (ul, uu), (gl, gu), (tl, tu)] = self.bounds.resolve::<M>();
        let mut ocp = Ocp::new(model, self.horizon)?
            .state_bounds(&xl, &xu)?
            .control_bounds(&ul, &uu)?
            .path_bounds(&gl, &gu)?
            .terminal_bounds(&tl, &tu)?;
        if let Some(p) = &self.params {
            ocp = ocp.params(p)?;
        }
        for (kind, weights) in [
            (BoundKind::State, &self.soft.state),
            (BoundKind::Path, &self.soft.path),
            (BoundKind::Terminal, &self.soft.terminal),
        ] {
            if let Some(w) = weights {
                ocp = ocp.soft(kind, w)?;
            }
        }
        if !matches!(M::TIME_DOMAIN, TimeDomain::Discrete) {
            ocp = ocp.dt(self.dt)?;
        }
        Ok(ocp)
    }
}

/// What one [`Controller::step`] reports besides the control.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepReport {
    /// How the solve ended. Only [`SolveStatus::Solved`] (and, in real-time-iteration
    /// mode, [`SolveStatus::RealTimeIteration`]) certify the control; on any other status
    /// it is the first control of the solver's last accepted iterate.
    pub status: SolveStatus,
    /// The value function `V_N(x̂)` (the objective at the returned iterate, with the soft
    /// penalty).
    pub objective: f64,
    /// SQP iterations.
    pub iterations: usize,
    /// QP-backend iterations summed over the SQP iterations.
    pub qp_iterations: u32,
    /// KKT residuals at the returned iterate.
    pub residuals: KktResiduals,
    /// Wall-clock time of the solve.
    pub solve_time: Duration,
    /// The largest violation of a bound or constraint side, soft or hard, at the returned
    /// iterate (see [`crate::Solution::max_violation`]; `0` when every side holds).
    pub max_violation: f64,
    /// How many sides the returned iterate violates by more than `tol_primal`: the length
    /// of [`Controller::violations`], which lists them.
    pub violations: usize,
    /// How many of those [`StepReport::violations`] are soft (allowed, at a price: a
    /// solved step may have them). The others are hard: the iterate is infeasible, which
    /// only an unsolved step can be.
    pub soft_violations: usize,
}

/// Invalid set-up or input. A solve that does not converge is not an error: see
/// [`StepReport::status`].
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerError {
    /// The problem could not be built, or parameters have the wrong length or are not finite.
    Ocp(OcpError),
    /// The solver could not be set up (bad settings, unsupported structure).
    Setup(SetupError),
    /// The measured state has the wrong length or is not finite.
    Solve(SolveError),
    /// The control buffer passed to [`Controller::step`] does not have `NU` entries.
    ControlLength {
        /// `NU`.
        expected: usize,
        /// The length passed.
        got: usize,
    },
    /// The parameters passed to [`Controller::step_with_stage_params`] are not `N + 1`
    /// blocks of `NP`.
    StageParamsLength {
        /// `(N + 1)·NP`.
        expected: usize,
        /// The length passed.
        got: usize,
    },
}

impl fmt::Display for ControllerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerError::Ocp(e) => write!(f, "invalid problem: {e}"),
            ControllerError::Setup(e) => write!(f, "solver set-up failed: {e}"),
            ControllerError::Solve(e) => write!(f, "invalid input: {e}"),
            ControllerError::ControlLength { expected, got } => write!(
                f,
                "invalid input: the control buffer needs {expected} entries, got {got}"
            ),
            ControllerError::StageParamsLength { expected, got } => write!(
                f,
                "invalid input: the stage parameters need (N + 1)·NP = {expected} entries, \
                 got {got}"
            ),
        }
    }
}

impl core::error::Error for ControllerError {}

impl From<OcpError> for ControllerError {
    fn from(e: OcpError) -> Self {
        ControllerError::Ocp(e)
    }
}

impl From<SetupError> for ControllerError {
    fn from(e: SetupError) -> Self {
        ControllerError::Setup(e)
    }
}

impl From<SolveError> for ControllerError {
    fn from(e: SolveError) -> Self {
        ControllerError::Solve(e)
    }
}

/// The NMPC controller: an SQP solver for the configured problem, warm-started from its
/// previous solution at every step (as [`SqpSettings::warm_start`] says).
pub struct Controller<M: Model, Q: QpSolver> {
    sqp: Sqp<M, Q>,
}

impl<M: Model, Q: QpSolver> Controller<M, Q> {
    /// A controller for `config` over `model` with the backend's default settings.
    pub fn new(model: M, config: &ControllerConfig) -> Result<Self, ControllerError>
    where
        Q::Settings: Default,
    {
        Self::with_qp_settings(model, config, Default::default())
    }

    /// A controller for `config` over `model` with backend settings `qp`; every buffer is
    /// sized here, so that [`Controller::step`] allocates nothing.
    pub fn with_qp_settings(
        model: M,
        config: &ControllerConfig,
        qp: Q::Settings,
    ) -> Result<Self, ControllerError> {
        let ocp = config.ocp(model)?;
        let sqp = Sqp::with_qp_settings(ocp, config.solver.clone(), qp)?;
        Ok(Controller { sqp })
    }

    /// Solves the problem from the measured state `x` with parameters `params` on every
    /// stage and writes the first optimal control `u*(0)` into `u` (`NU` entries).
    ///
    /// On `Err` nothing was solved and `u` is unchanged. On `Ok` check
    /// [`StepReport::status`]: without a usable iterate (e.g. [`SolveStatus::Infeasible`])
    /// `u` holds the first control of the last accepted iterate.
    pub fn step(
        &mut self,
        x: &[f64],
        params: &[f64],
        u: &mut [f64],
    ) -> Result<StepReport, ControllerError> {
        Self::check_control(u)?;
        self.sqp.set_params(params)?;
        self.solve_into(x, u)
    }

    /// [`Controller::step`] with parameters that differ between the stages (a reference
    /// that moves along the horizon, a path's local approximations): `stage_params` holds
    /// `p_0, p_1, …, p_N` one after the other, `NP` each (`p_N` is the terminal stage's).
    /// Allocation-free; on `Err` nothing was solved and neither the parameters nor `u`
    /// changed.
    pub fn step_with_stage_params(
        &mut self,
        x: &[f64],
        stage_params: &[f64],
        u: &mut [f64],
    ) -> Result<StepReport, ControllerError> {
        Self::check_control(u)?;
        let stages = self.sqp.ocp().horizon() + 1;
        if stage_params.len() != stages * M::NP {
            return Err(ControllerError::StageParamsLength {
                expected: stages * M::NP,
                got: stage_params.len(),
            });
        }
        if let Some(index) = stage_params.iter().position(|v| !v.is_finite()) {
            return Err(ControllerError::Ocp(OcpError::NotFinite {
                what: "stage parameters",
                index,
                value: stage_params[index],
            }));
        }
        for k in 0..stages {
            self.sqp
                .set_stage_params(k, &stage_params[k * M::NP..(k + 1) * M::NP])?;
        }
        self.solve_into(x, u)
    }

    fn check_control(u: &[f64]) -> Result<(), ControllerError> {
        if u.len() == M::NU {
            Ok(())
        } else {
            Err(ControllerError::ControlLength {
                expected: M::NU,
                got: u.len(),
            })
        }
    }

    /// Solves from `x` with the parameters set and writes `u*(0)` to `u`.
    fn solve_into(&mut self, x: &[f64], u: &mut [f64]) -> Result<StepReport, ControllerError> {
        let sol = self.sqp.solve(x)?;
        u.copy_from_slice(sol.u(0));
        let violated = sol.violations();
        Ok(StepReport {
            status: sol.status,
            objective: sol.objective,
            iterations: sol.iterations,
            qp_iterations: sol.qp_iterations,
            residuals: sol.residuals,
            solve_time: sol.timing.total,
            max_violation: sol.max_violation,
            violations: violated.len(),
            soft_violations: violated.iter().filter(|v| v.soft).count(),
        })
    }

    /// Replaces the `kind` bounds for the next steps (see [`Sqp::set_bounds`]: which
    /// entries are finite is fixed when the controller is built); allocation-free. On
    /// `Err` nothing changes.
    pub fn set_bounds(
        &mut self,
        kind: BoundKind,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), ControllerError> {
        Ok(self.sqp.set_bounds(kind, lower, upper)?)
    }

    /// Replaces the soft-constraint weights of the `kind` constraints for the next steps
    /// (see [`Sqp::set_soft`]: which sides are soft is fixed when the controller is
    /// built); allocation-free. On `Err` nothing changes.
    pub fn set_soft(
        &mut self,
        kind: BoundKind,
        weights: &SoftWeights,
    ) -> Result<(), ControllerError> {
        Ok(self.sqp.set_soft(kind, weights)?)
    }

    /// The sides of bounds and constraints that the last step's iterate violates by more
    /// than `tol_primal` (see [`crate::Solution::violations`]: kind, stage, index, side,
    /// amount, soft or hard), as counted by its [`StepReport::violations`]. Empty before
    /// the first step and after [`Controller::reset`]; a step that returned `Err` leaves
    /// the previous step's list.
    pub fn violations(&self) -> &[Violation] {
        self.sqp.last_solution().map_or(&[], |s| s.violations())
    }

    /// Forgets the previous solution: the next step starts cold.
    pub fn reset(&mut self) {
        self.sqp.reset();
    }

    /// The underlying solver (its last solution, settings, the problem).
    pub fn solver(&self) -> &Sqp<M, Q> {
        &self.sqp
    }

    /// The underlying solver, e.g. to change per-stage parameters or settings.
    pub fn solver_mut(&mut self) -> &mut Sqp<M, Q> {
        &mut self.sqp
    }
}
