//! Multiple-shooting SQP over a [`Model`], with QPs solved by a [`QpSolver`].
//!
//! # Algorithm
//! Each iteration, at the primal-dual iterate `(w, λ, ν)`:
//! 1. **Linearise**: one fused `stage_derivatives` call per stage and one
//!    `terminal_derivatives` call give values, Jacobians, cost gradients and the Hessian of
//!    the Lagrangian (exact with multipliers `μ_k = −λ_{k+1}`, `ν_k`, or cost-only).
//! 2. **Check termination** on the KKT residuals ([`KktResiduals`]), `max_iter` and
//!    `max_time`.
//! 3. **Convexify** each Hessian block ([`Regularization`]) and load the QP of
//!    [`crate::qp`] into the backend (values only; the pattern was fixed at [`Sqp::new`]).
//! 4. **Solve the QP** for the step `Δw` and new multipliers, with the remaining time as
//!    deadline.
//! 5. **Globalise** ([`Globalization`]): backtracking on the ℓ1 merit function, or with
//!    a filter, or the full step, then
//!    `w ← w + αΔw`, multipliers `← (1−α)·old + α·QP`.
//!
//! `max_time` is checked before every QP, inside the QP (once per interior-point
//! iteration) and between line-search trials; the overshoot is at most one model sweep
//! plus one interior-point iteration.
//!
//! # Warm start and real-time iteration
//! Each solve starts from the previous primal-dual solution shifted by one stage
//! ([`WarmStart`]). In [`SqpMode::RealTimeIteration`] every solve is one SQP iteration
//! split as in acados' SQP-RTI: [`Sqp::prepare`] shifts, linearises at the shifted
//! trajectory (whose `x_0` is the previous prediction of the current state) and loads the
//! QP, before the new state is known; [`Sqp::feedback`] only writes `r_0 = x̂ − x_0`,
//! solves the QP and applies the full step.
//!
//! # Where the code is
//! This module holds the solver's state, its set-up and what both modes share (the warm
//! start, loading the QP, the QP-status mapping); `full.rs` reads the full SQP loop top
//! down, `rti.rs` the two phases of the real-time iteration; the globalisation strategies
//! are behind `globalization::Globalizer`.
//!
//! # Memory
//! Every buffer is sized in [`Sqp::new`]; solving allocates nothing itself (the clarabel
//! backend allocates a little inside its solve, see the allocation test).

use crate::prelude::*;

mod convexify;
mod correction;
mod evaluation;
mod filter;
mod full;
mod globalization;
mod iterate;
mod kkt;
mod line_search;
mod prepared;
mod reduced_hessian;
mod rti;
mod settings;

use crate::clock::Instant;
use core::fmt;

pub use self::prepared::PreparedQp;
pub use self::settings::{
    Globalization, HessianApproximation, Regularization, SettingsError, SqpMode, SqpSettings,
    WarmStart,
};

use self::convexify::{decouple_fixed, with_diagonal, BlockConvexifier};
use self::evaluation::{Linearization, Values};
use self::globalization::Globalizer;
use self::iterate::{Bounds, Iterate, Tail};
use self::line_search::Trial;
use self::reduced_hessian::ReducedHessian;
use crate::layout::OcpDims;
use crate::model::{Model, Sparsity};
use crate::ocp::{BoundKind, Ocp, OcpError};
use crate::qp::{DefaultQp, QpData, QpError, QpGuess, QpSolution, QpSolver, QpStatus, QpStructure};
use crate::solution::{
    KktResiduals, Multipliers, Solution, SolveError, SolveStatus, Timing, Violation,
};

/// Why an [`Sqp`] could not be built.
#[derive(Clone, Debug, PartialEq)]
pub enum SetupError {
    /// A setting is out of range.
    Settings(SettingsError),
    /// The problem is incomplete (e.g. a continuous model without `dt`).
    Ocp(OcpError),
    /// A sparsity pattern of the model lists an entry outside its matrix.
    Pattern {
        /// Which pattern.
        what: &'static str,
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// The QP backend could not be built.
    Qp(QpError),
}

impl fmt::Display for SetupError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SetupError::Settings(e) => e.fmt(f),
            SetupError::Ocp(e) => e.fmt(f),
            SetupError::Pattern { what, row, col } => {
                write!(
                    f,
                    "model sparsity {what} lists entry ({row}, {col}) outside the matrix"
                )
            }
            SetupError::Qp(e) => e.fmt(f),
        }
    }
}

impl core::error::Error for SetupError {}

impl From<SettingsError> for SetupError {
    fn from(e: SettingsError) -> Self {
        SetupError::Settings(e)
    }
}

impl From<OcpError> for SetupError {
    fn from(e: OcpError) -> Self {
        SetupError::Ocp(e)
    }
}

/// Where the solver is between calls.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    /// No iterate yet (or reset): the next sample starts cold.
    Fresh,
    /// A solve or feedback finished: the next sample starts from its (shifted) result.
    Finished,
    /// The iterate is initialised for the coming sample but not linearised.
    Ready,
    /// Linearised and loaded into the QP backend, waiting for `feedback`.
    Prepared,
}

/// What the last preparation produced.
#[derive(Clone, Copy, Debug)]
struct Preparation {
    status: Result<(), SolveStatus>,
    timing: Timing,
    residuals: KktResiduals,
}

/// The scalar results of the last solve.
#[derive(Clone, Copy, Debug)]
struct Report {
    status: SolveStatus,
    objective: f64,
    iterations: usize,
    qp_iterations: u32,
    residuals: KktResiduals,
    timing: Timing,
    max_violation: f64,
}

/// Right-hand sides and step bounds of the QP, relative to the iterate.
#[derive(Clone, Debug)]
struct QpBuffers {
    residual: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    path_lower: Vec<f64>,
    path_upper: Vec<f64>,
    terminal_lower: Vec<f64>,
    terminal_upper: Vec<f64>,
}

impl QpBuffers {
    fn new(d: &OcpDims) -> Self {
        Self {
            residual: vec![0.0; d.n_equalities()],
            lower: vec![0.0; d.n_variables()],
            upper: vec![0.0; d.n_variables()],
            path_lower: vec![0.0; d.horizon * d.ng],
            path_upper: vec![0.0; d.horizon * d.ng],
            terminal_lower: vec![0.0; d.ngt],
            terminal_upper: vec![0.0; d.ngt],
        }
    }

    /// `r_0 = x̂ − x_0` (zero without `x̂`), `r_{k+1} = f_k − x_{k+1}`, and every bound
    /// minus the current value.
    fn fill(
        &mut self,
        d: &OcpDims,
        w: &[f64],
        x0: Option<&[f64]>,
        lin: &Linearization,
        b: &Bounds,
    ) {
        let nx = d.nx;
        match x0 {
            Some(x0) => {
                for ((r, xh), x) in self.residual[..nx].iter_mut().zip(x0).zip(&w[d.x(0)]) {
                    *r = xh - x;
                }
            }
            None => self.residual[..nx].fill(0.0),
        }
        for k in 0..d.horizon {
            let f = &lin.values.dynamics[OcpDims::block(k, nx)];
            let r = &mut self.residual[OcpDims::block(k + 1, nx)];
            for ((r, f), x) in r.iter_mut().zip(f).zip(&w[d.x(k + 1)]) {
                *r = f - x;
            }
        }
        relative(&mut self.lower, &b.lower, w);
        relative(&mut self.upper, &b.upper, w);
        relative(&mut self.path_lower, &b.path_lower, &lin.values.constraints);
        relative(&mut self.path_upper, &b.path_upper, &lin.values.constraints);
        let gt = &lin.values.terminal_constraints;
        relative(&mut self.terminal_lower, &b.terminal_lower, gt);
        relative(&mut self.terminal_upper, &b.terminal_upper, gt);
    }

    fn data<'a>(&'a self, lin: &'a Linearization, b: &'a Bounds) -> QpData<'a> {
        QpData {
            hessian: &lin.hessian,
            gradient: &lin.gradient,
            dynamics_jacobian: &lin.dynamics_jacobian,
            residual: &self.residual,
            lower: &self.lower,
            upper: &self.upper,
            path_jacobian: &lin.constraints_jacobian,
            path_lower: &self.path_lower,
            path_upper: &self.path_upper,
            terminal_jacobian: &lin.terminal_jacobian,
            terminal_lower: &self.terminal_lower,
            terminal_upper: &self.terminal_upper,
            soft_l1_lower: &b.soft[0],
            soft_l1_upper: &b.soft[1],
            soft_l2_lower: &b.soft[2],
            soft_l2_upper: &b.soft[3],
        }
    }
}

/// `out = bound − value` (infinite bounds stay infinite).
fn relative(out: &mut [f64], bound: &[f64], value: &[f64]) {
    for ((o, b), v) in out.iter_mut().zip(bound).zip(value) {
        *o = relative_bound(*b, *v);
    }
}

/// `bound − value`, an infinite bound kept: a QP step bound relative to the iterate.
fn relative_bound(bound: f64, value: f64) -> f64 {
    if bound.is_finite() {
        bound - value
    } else {
        bound
    }
}

fn past(deadline: Option<Instant>) -> bool {
    deadline.is_some_and(|t| Instant::now() >= t)
}

/// What a QP solve means for the SQP (full and real-time alike): `Ok` to take the step, or
/// the status the solve ends with. A "solved" QP whose step is not finite is a failure.
fn qp_outcome(status: QpStatus, solution: &QpSolution) -> Result<(), SolveStatus> {
    match status {
        QpStatus::Solved if solution.step.iter().all(|v| v.is_finite()) => Ok(()),
        QpStatus::Solved | QpStatus::Unbounded | QpStatus::Failed => Err(SolveStatus::QpFailure),
        QpStatus::Infeasible => Err(SolveStatus::Infeasible),
        QpStatus::MaxTime => Err(SolveStatus::MaxTime),
    }
}

const NAN_RESIDUALS: KktResiduals = KktResiduals {
    stationarity: f64::NAN,
    primal_feasibility: f64::NAN,
    complementarity: f64::NAN,
};

/// The multiple-shooting SQP solver; see the [module documentation](self).
///
/// ```
/// use nmpc_runtime::{Model, Ocp, Sqp, SqpSettings, TimeDomain};
///
/// /// x⁺ = x + u, ℓ = x² + u².
/// struct Integrator;
/// impl Model for Integrator {
///     const NAME: &'static str = "integrator";
///     const NX: usize = 1;
///     const NU: usize = 1;
///     const NP: usize = 0;
///     const NG: usize = 0;
///     const NGT: usize = 0;
///     const TIME_DOMAIN: TimeDomain = TimeDomain::Discrete;
///     fn dynamics(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
///         out[0] = x[0] + u[0];
///     }
///     fn dynamics_jacobian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
///         out.copy_from_slice(&[1.0, 1.0]);
///     }
///     fn stage_cost(&self, x: &[f64], u: &[f64], _: &[f64], _: f64) -> f64 {
///         x[0] * x[0] + u[0] * u[0]
///     }
///     fn stage_cost_gradient(&self, x: &[f64], u: &[f64], _: &[f64], _: f64, out: &mut [f64]) {
///         out.copy_from_slice(&[2.0 * x[0], 2.0 * u[0]]);
///     }
///     fn lagrangian_hessian(&self, _: &[f64], _: &[f64], _: &[f64], _: f64, sigma: f64,
///                           _: &[f64], _: &[f64], out: &mut [f64]) {
///         out.copy_from_slice(&[2.0 * sigma, 0.0, 0.0, 2.0 * sigma]);
///     }
/// }
///
/// let ocp = Ocp::new(Integrator, 10)?.control_bounds(&[-0.5], &[0.5])?;
/// let mut sqp = Sqp::new(ocp, SqpSettings::default())?;
/// let sol = sqp.solve(&[3.0])?;
/// assert!(sol.status.is_solved());
/// assert!((sol.u(0)[0] + 0.5).abs() < 1e-8); // the bound is active
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct Sqp<M: Model, Q: QpSolver = DefaultQp> {
    ocp: Ocp<M>,
    settings: SqpSettings,
    dims: OcpDims,
    bounds: Bounds,
    /// The structure the backend was built with.
    structure: QpStructure,
    qp: Q,
    qp_solution: QpSolution,
    qp_buffers: QpBuffers,
    /// The second-order correction's QP (see [`correction`]).
    correction_solution: QpSolution,
    correction_buffers: QpBuffers,
    stage_convexifier: BlockConvexifier,
    terminal_convexifier: BlockConvexifier,
    reduced_hessian: ReducedHessian,
    it: Iterate,
    lin: Linearization,
    trial: Trial,
    globalizer: Globalizer,
    gradient_scratch: Vec<f64>,
    state_scratch: Vec<f64>,
    x0: Vec<f64>,
    guess: Option<Vec<f64>>,
    phase: Phase,
    preparation: Preparation,
    report: Report,
    /// The violated sides of the last solve, in storage for every finite side.
    violations: Vec<Violation>,
}

impl<M: Model, Q: QpSolver> fmt::Debug for Sqp<M, Q> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Sqp")
            .field("model", &M::NAME)
            .field("dims", &self.dims)
            .field("settings", &self.settings)
            .field("phase", &self.phase)
            .finish_non_exhaustive()
    }
}

impl<M: Model> Sqp<M, DefaultQp> {
    /// A solver for `ocp` with the [`DefaultQp`] backend (the Riccati interior point) at
    /// its default settings.
    pub fn new(ocp: Ocp<M>, settings: SqpSettings) -> Result<Self, SetupError> {
        Self::with_qp_settings(ocp, settings, Default::default())
    }
}

/// Collects a pattern and checks that it fits an `rows × cols` matrix.
fn pattern(
    what: &'static str,
    p: &Sparsity,
    rows: usize,
    cols: usize,
    symmetric: bool,
) -> Result<Vec<(usize, usize)>, SetupError> {
    let entries: Vec<(usize, usize)> = p.entries(rows, cols, symmetric).collect();
    if let Some(&(row, col)) = entries.iter().find(|&&(r, c)| r >= rows || c >= cols) {
        return Err(SetupError::Pattern { what, row, col });
    }
    Ok(entries)
}

impl<M: Model, Q: QpSolver> Sqp<M, Q> {
    /// A solver for `ocp` with QP backend `Q` and its settings. Sizes every buffer,
    /// builds the QP sparsity pattern, and builds the backend with the QP at the initial
    /// guess (states and controls zero, projected onto the bounds).
    pub fn with_qp_settings(
        ocp: Ocp<M>,
        settings: SqpSettings,
        qp_settings: Q::Settings,
    ) -> Result<Self, SetupError> {
        settings.validate()?;
        ocp.validate()?;
        let d = ocp.dims();
        let (nx, nz) = (d.nx, d.nz());

        // The Hessian patterns are used through the convexifiers below; check them first.
        pattern(
            "LAGRANGIAN_HESSIAN_SPARSITY",
            &M::LAGRANGIAN_HESSIAN_SPARSITY,
            nz,
            nz,
            true,
        )?;
        pattern(
            "TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY",
            &M::TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY,
            nx,
            nx,
            true,
        )?;
        let dynamics_jacobian = pattern(
            "DYNAMICS_JACOBIAN_SPARSITY",
            &M::DYNAMICS_JACOBIAN_SPARSITY,
            nx,
            nz,
            false,
        )?;
        let path_jacobian = pattern(
            "PATH_CONSTRAINTS_JACOBIAN_SPARSITY",
            &M::PATH_CONSTRAINTS_JACOBIAN_SPARSITY,
            d.ng,
            nz,
            false,
        )?;
        let terminal_jacobian = pattern(
            "TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY",
            &M::TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY,
            d.ngt,
            nx,
            false,
        )?;

        let stage_convexifier = BlockConvexifier::new(&M::LAGRANGIAN_HESSIAN_SPARSITY, nz);
        let terminal_convexifier =
            BlockConvexifier::new(&M::TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY, nx);
        // A regularised component becomes dense, so the QP reserves the component closure
        // of the model's Hessian pattern; without regularisation the pattern plus the
        // diagonal suffices.
        let (stage_hessian, terminal_hessian) = if settings.regularization == Regularization::None {
            (
                with_diagonal(&M::LAGRANGIAN_HESSIAN_SPARSITY, nz),
                with_diagonal(&M::TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY, nx),
            )
        } else {
            (
                stage_convexifier.components().closure(),
                terminal_convexifier.components().closure(),
            )
        };

        let bounds = Bounds::of(&ocp);
        let finite = |v: &[f64]| v.iter().map(|b| b.is_finite()).collect::<Vec<bool>>();
        let structure = QpStructure {
            dims: d,
            stage_hessian,
            terminal_hessian,
            dynamics_jacobian,
            path_jacobian,
            terminal_jacobian,
            lower_finite: finite(&bounds.lower),
            upper_finite: finite(&bounds.upper),
            path_lower_finite: finite(&bounds.path_lower),
            path_upper_finite: finite(&bounds.path_upper),
            terminal_lower_finite: finite(&bounds.terminal_lower),
            terminal_upper_finite: finite(&bounds.terminal_upper),
            soft_lower: (0..d.n_rows()).map(|r| bounds.is_soft(r, false)).collect(),
            soft_upper: (0..d.n_rows()).map(|r| bounds.is_soft(r, true)).collect(),
        };

        // A representative QP for backends that scale their data: the linearisation at
        // the zero guess (non-finite values are zeroed by the backend).
        let mut it = Iterate::new(&d);
        bounds.clamp(&mut it.w);
        let mut lin = Linearization::new(&d);
        let mut stage_convexifier = stage_convexifier;
        let mut terminal_convexifier = terminal_convexifier;
        if lin.evaluate(&ocp, &it, settings.hessian) {
            convexify(
                &d,
                &mut lin,
                &bounds,
                &mut stage_convexifier,
                &mut terminal_convexifier,
                None,
                &settings,
                0.0,
            );
        }
        let mut qp_buffers = QpBuffers::new(&d);
        qp_buffers.fill(&d, &it.w, None, &lin, &bounds);
        let qp = Q::for_model::<M>(&structure, &qp_buffers.data(&lin, &bounds), &qp_settings)
            .map_err(SetupError::Qp)?;

        let empty = Report {
            status: SolveStatus::MaxIterations,
            objective: f64::NAN,
            iterations: 0,
            qp_iterations: 0,
            residuals: NAN_RESIDUALS,
            timing: Timing::default(),
            max_violation: f64::NAN,
        };
        let finite_sides = [
            &structure.lower_finite,
            &structure.upper_finite,
            &structure.path_lower_finite,
            &structure.path_upper_finite,
            &structure.terminal_lower_finite,
            &structure.terminal_upper_finite,
        ]
        .iter()
        .map(|v| v.iter().filter(|f| **f).count())
        .sum();
        Ok(Self {
            violations: Vec::with_capacity(finite_sides),
            globalizer: Globalizer::new(settings.max_iter),
            settings,
            dims: d,
            qp,
            qp_solution: QpSolution::new(&d),
            correction_solution: QpSolution::new(&d),
            correction_buffers: qp_buffers.clone(),
            qp_buffers,
            stage_convexifier,
            terminal_convexifier,
            reduced_hessian: ReducedHessian::for_model::<M>(&d),
            it,
            lin,
            trial: Trial {
                w: vec![0.0; d.n_variables()],
                values: Values::new(&d),
            },
            gradient_scratch: vec![0.0; d.n_variables()],
            state_scratch: vec![0.0; nx],
            x0: vec![0.0; nx],
            guess: None,
            phase: Phase::Fresh,
            preparation: Preparation {
                status: Err(SolveStatus::QpFailure),
                timing: Timing::default(),
                residuals: NAN_RESIDUALS,
            },
            report: empty,
            bounds,
            structure,
            ocp,
        })
    }

    /// The problem.
    pub fn ocp(&self) -> &Ocp<M> {
        &self.ocp
    }

    /// The settings.
    pub fn settings(&self) -> &SqpSettings {
        &self.settings
    }

    /// Replaces the settings. Switching `regularization` between `None` and a
    /// regularising rule would change the QP pattern and is refused, as are invalid
    /// settings.
    pub fn set_settings(&mut self, settings: SqpSettings) -> Result<(), SettingsError> {
        settings.validate()?;
        let none = |s: &SqpSettings| s.regularization == Regularization::None;
        if none(&settings) != none(&self.settings) {
            return Err(SettingsError {
                field: "regularization",
                requirement: "cannot switch between None and a regularising rule after set-up",
            });
        }
        if settings.max_iter > self.settings.max_iter {
            self.globalizer = Globalizer::new(settings.max_iter);
        }
        self.settings = settings;
        if self.phase == Phase::Prepared {
            self.phase = Phase::Ready;
        }
        Ok(())
    }

    /// The QP backend (for inspection).
    pub fn qp(&self) -> &Q {
        &self.qp
    }

    /// Sets the parameters `p_k` of stage `k = 0..=N` for the next solve (a pending
    /// real-time preparation is redone at the next feedback).
    pub fn set_stage_params(&mut self, k: usize, p: &[f64]) -> Result<(), OcpError> {
        self.ocp.set_stage_params(k, p)?;
        if self.phase == Phase::Prepared {
            self.phase = Phase::Ready;
        }
        Ok(())
    }

    /// Sets the same parameters on every stage.
    pub fn set_params(&mut self, p: &[f64]) -> Result<(), OcpError> {
        self.ocp.set_params(p)?;
        if self.phase == Phase::Prepared {
            self.phase = Phase::Ready;
        }
        Ok(())
    }

    /// Replaces the `kind` bounds of every stage they exist on for the next solve (a
    /// pending real-time preparation is redone at the next feedback); allocation-free.
    ///
    /// Which entries are finite is part of the QP's structure, fixed at set-up: an update
    /// may move a finite bound anywhere (also onto the other side, making an equality) but
    /// not make it infinite or finite (`Err(OcpError::BoundStructure)`, nothing changes).
    /// The iterate is projected onto the new bounds at the next solve.
    pub fn set_bounds(
        &mut self,
        kind: BoundKind,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), OcpError> {
        let (what, stages, n) = self.ocp.bound_layout(kind);
        crate::ocp::check_bounds(what, lower, upper, n)?;
        let finite = |v: f64| v.abs() < crate::ocp::INFINITE_BOUND;
        for k in stages {
            let (lo, hi) = self.ocp.bounds_of(kind, k);
            if let Some(index) = (0..n).find(|&i| {
                finite(lower[i]) != lo[i].is_finite() || finite(upper[i]) != hi[i].is_finite()
            }) {
                return Err(OcpError::BoundStructure { what, index });
            }
        }
        self.ocp.set_bounds(kind, lower, upper)?;
        self.bounds.refresh(&self.ocp);
        if self.phase == Phase::Prepared {
            self.phase = Phase::Ready;
        }
        Ok(())
    }

    /// Replaces the soft-constraint weights of the `kind` constraints of every stage for
    /// the next solve ([`Ocp::set_soft`]); allocation-free. Which sides are soft is part of
    /// the QP's structure, fixed at set-up: the weights may change, but a soft side may not
    /// become hard or a hard one soft (`Err(OcpError::BoundStructure)`, nothing changes).
    pub fn set_soft(
        &mut self,
        kind: BoundKind,
        weights: &crate::ocp::SoftWeights,
    ) -> Result<(), OcpError> {
        let (what, stages, n) = self.ocp.bound_layout(kind);
        if kind == BoundKind::Control {
            return Err(OcpError::SoftControlBounds);
        }
        weights.validate("soft-constraint weights", n)?;
        let soft = |l1: f64, l2: f64| l1.is_finite() && l2.is_finite();
        for k in stages {
            let rows = self.ocp.soft_rows(kind, k);
            for (i, row) in rows.enumerate() {
                if soft(weights.l1_lower[i], weights.l2_lower[i]) != self.bounds.is_soft(row, false)
                    || soft(weights.l1_upper[i], weights.l2_upper[i])
                        != self.bounds.is_soft(row, true)
                {
                    return Err(OcpError::BoundStructure { what, index: i });
                }
            }
        }
        self.ocp.set_soft(kind, weights)?;
        self.bounds.refresh(&self.ocp);
        if self.phase == Phase::Prepared {
            self.phase = Phase::Ready;
        }
        Ok(())
    }

    /// Sets the initial guess of the next solve (which then starts cold from it) and of
    /// every [`WarmStart::Cold`] solve: `x` holds `x_0..x_N` (`(N+1)·NX`, `x_0` is
    /// replaced by the measured state), `u` holds `u_0..u_{N−1}`.
    pub fn set_initial_guess(&mut self, x: &[f64], u: &[f64]) -> Result<(), SolveError> {
        let d = self.dims;
        for (what, v, expected) in [
            ("state guess", x, (d.horizon + 1) * d.nx),
            ("control guess", u, d.horizon * d.nu),
        ] {
            if v.len() != expected {
                return Err(SolveError::GuessLength {
                    what,
                    expected,
                    got: v.len(),
                });
            }
            if let Some(index) = v.iter().position(|v| !v.is_finite()) {
                return Err(SolveError::GuessNotFinite { what, index });
            }
        }
        let mut w = vec![0.0; d.n_variables()];
        for k in 0..=d.horizon {
            w[d.x(k)].copy_from_slice(&x[OcpDims::block(k, d.nx)]);
            if k < d.horizon {
                w[d.u(k)].copy_from_slice(&u[OcpDims::block(k, d.nu)]);
            }
        }
        self.guess = Some(w);
        self.phase = Phase::Fresh;
        Ok(())
    }

    /// Forgets the previous solution: the next solve starts cold.
    pub fn reset(&mut self) {
        self.phase = Phase::Fresh;
    }

    /// The result of the last solve or feedback, if any.
    pub fn last_solution(&self) -> Option<Solution<'_>> {
        (self.phase != Phase::Fresh).then(|| self.solution())
    }

    fn solution(&self) -> Solution<'_> {
        let r = &self.report;
        Solution {
            status: r.status,
            objective: r.objective,
            iterations: r.iterations,
            qp_iterations: r.qp_iterations,
            residuals: r.residuals,
            timing: r.timing,
            max_violation: r.max_violation,
            violations: &self.violations,
            dims: self.dims,
            w: &self.it.w,
            multipliers: Multipliers {
                dims: self.dims,
                equality: &self.it.equality,
                bounds: &self.it.bounds,
                path: &self.it.path,
                terminal: &self.it.terminal,
            },
        }
    }

    fn check_x0(&self, x0: &[f64]) -> Result<(), SolveError> {
        if x0.len() != self.dims.nx {
            return Err(SolveError::InitialStateLength {
                expected: self.dims.nx,
                got: x0.len(),
            });
        }
        if let Some(index) = x0.iter().position(|v| !v.is_finite()) {
            return Err(SolveError::InitialStateNotFinite {
                index,
                value: x0[index],
            });
        }
        Ok(())
    }

    /// Initialises the iterate for a new sample, unless that was done already.
    fn ensure_ready(&mut self) {
        if !matches!(self.phase, Phase::Fresh | Phase::Finished) {
            return;
        }
        let d = self.dims;
        match (self.phase, self.settings.warm_start) {
            (Phase::Finished, WarmStart::ShiftPropagate) => {
                self.it
                    .shift(&self.ocp, Tail::Propagate, &mut self.state_scratch)
            }
            (Phase::Finished, WarmStart::ShiftRepeatPenultimate) => {
                self.it
                    .shift(&self.ocp, Tail::RepeatPenultimate, &mut self.state_scratch)
            }
            (Phase::Finished, WarmStart::ShiftDuplicate) => {
                self.it
                    .shift(&self.ocp, Tail::Duplicate, &mut self.state_scratch)
            }
            (Phase::Finished, WarmStart::Previous) => {}
            _ => match &self.guess {
                Some(g) => {
                    self.it.w.copy_from_slice(g);
                    self.it.clear_multipliers();
                }
                None => self.it.cold(&d, &self.x0),
            },
        }
        self.it.sanitize(&d, &self.bounds);
        self.bounds.clamp(&mut self.it.w);
        self.phase = Phase::Ready;
    }

    /// Records the violated sides at the iterate, whose model values are `values` (the
    /// linearisation's, or the trial's after a real-time step); NaN without values.
    fn record_violations(&mut self, trial: bool, finite: bool) -> f64 {
        if !finite {
            self.violations.clear();
            return f64::NAN;
        }
        let values = if trial {
            &self.trial.values
        } else {
            &self.lin.values
        };
        kkt::violations(
            &self.dims,
            &self.it.w,
            values,
            &self.bounds,
            self.settings.tol_primal,
            &mut self.violations,
        )
    }

    fn converged(&self, r: &KktResiduals) -> bool {
        r.stationarity <= self.settings.tol_stationarity
            && r.primal_feasibility <= self.settings.tol_primal
            && r.complementarity <= self.settings.tol_complementarity
    }

    /// The Levenberg–Marquardt shift of the QP at an iterate with KKT residuals `r`:
    /// `μ = c · min(1, ‖∇L‖∞)` in [`SqpMode::Full`] (`c` = [`SqpSettings::damping`]), 0 in
    /// a real-time iteration. It fades with the stationarity residual, so the step tends to
    /// the Newton step (and its local quadratic convergence) as the iterate converges.
    fn damping(&self, r: &KktResiduals) -> f64 {
        match self.settings.mode {
            SqpMode::Full => self.settings.damping * r.stationarity.min(1.0),
            SqpMode::RealTimeIteration => 0.0,
        }
    }

    /// Convexifies the Hessian, fills the QP data at the iterate and loads it, with the
    /// iterate's multipliers as the backend's guess ([`QpGuess`]). With
    /// `with_x0` (full SQP), `r_0 = x̂ − x_0`; without (preparation of a real-time
    /// iteration), `r_0 = 0`.
    ///
    /// `damping` is the Levenberg–Marquardt shift `μ ≥ 0` added to every Hessian diagonal
    /// before the convexity test (see [`SqpSettings::damping`]).
    fn load_qp(&mut self, with_x0: bool, damping: f64) -> Result<(), QpError> {
        // A real-time iteration takes one full step per sample, never iterating to
        // convergence: it keeps the convexified, more conservative model.
        let s = &self.settings;
        let test =
            (s.reduced_hessian_test && !Q::CONVEX_BLOCKS_REQUIRED && s.mode == SqpMode::Full)
                .then_some(&mut self.reduced_hessian);
        convexify(
            &self.dims,
            &mut self.lin,
            &self.bounds,
            &mut self.stage_convexifier,
            &mut self.terminal_convexifier,
            test,
            &self.settings,
            damping,
        );
        let x0 = with_x0.then_some(&self.x0[..]);
        self.qp_buffers
            .fill(&self.dims, &self.it.w, x0, &self.lin, &self.bounds);
        self.qp
            .update(&self.qp_buffers.data(&self.lin, &self.bounds))?;
        self.qp.warm_start(&QpGuess {
            equality: &self.it.equality,
            bounds: &self.it.bounds,
            path: &self.it.path,
            terminal: &self.it.terminal,
        });
        Ok(())
    }
}

/// Convexifies the Hessian blocks of `lin` in place: all of them without `reduced`; with
/// it (the reduced-Hessian test, see [`reduced_hessian`]) none if the QP is convex as it
/// stands, else those of the stages from the first one that fails the backward recursion
/// on, and the earlier ones too only if the test still fails. The QP keeps the exact
/// curvature wherever the recursion allows it. Measured along the sinusoid loop (full
/// solves; the first QP after the shift fails the test in about half the solves, mostly
/// at stages 23–25 of 28), against convexifying every block on failure: see
/// `benches/RESULTS.md`.
///
/// A variable fixed by equal bounds (`lower = upper`) has its QP step `Δw_i = lower − w_i`
/// fixed, so its row and column of the block never shape the other variables' steps; they
/// only set its own bound multiplier. Its couplings are therefore dropped (off-diagonal
/// entries zeroed, diagonal `|H_ii|`) before the block is convexified: otherwise negative
/// curvature between a fixed and a free variable (e.g. a fixed orientation θ against the
/// velocities in `cos θ v₁ − sin θ v₂`, weighted by its dynamics multiplier) would be
/// mirrored into the free variables' block, making the steps inexact where the problem
/// restricted to the free variables is convex, and the SQP only linearly convergent.
/// Dropping the couplings makes the multiplier of the fixed variable lag the free steps
/// by one iteration, which vanishes with them.
#[allow(clippy::too_many_arguments)]
fn convexify(
    d: &OcpDims,
    lin: &mut Linearization,
    bounds: &Bounds,
    stage: &mut BlockConvexifier,
    terminal: &mut BlockConvexifier,
    reduced: Option<&mut ReducedHessian>,
    s: &SqpSettings,
    damping: f64,
) {
    let nz = d.nz();
    let nz2 = nz * nz;
    if damping > 0.0 {
        for k in 0..d.horizon {
            let h = &mut lin.hessian[OcpDims::block(k, nz2)];
            for i in 0..nz {
                h[i * nz + i] += damping;
            }
        }
        let h = &mut lin.hessian[d.horizon * nz2..];
        for i in 0..d.nx {
            h[i * d.nx + i] += damping;
        }
    }
    let fixed = |i: usize| bounds.hard_lower[i] == bounds.hard_upper[i];
    for k in 0..d.horizon {
        decouple_fixed(&mut lin.hessian[OcpDims::block(k, nz2)], nz, |i| {
            fixed(k * nz + i)
        });
    }
    decouple_fixed(&mut lin.hessian[d.horizon * nz2..], d.nx, |i| {
        fixed(d.horizon * nz + i)
    });
    if s.regularization == Regularization::None {
        return;
    }
    // Blocks `range` of stages `0..N` and the terminal one (`N`).
    let mut convexify_blocks = |range: core::ops::Range<usize>, h: &mut [f64]| {
        for k in range.start..range.end.min(d.horizon) {
            stage.apply(
                &mut h[OcpDims::block(k, nz2)],
                s.regularization,
                s.min_eigenvalue,
            );
        }
        if range.end > d.horizon {
            terminal.apply(
                &mut h[d.horizon * nz2..],
                s.regularization,
                s.min_eigenvalue,
            );
        }
    };
    match reduced {
        Some(test) => test.convexify_where_needed(
            &mut lin.hessian,
            &lin.dynamics_jacobian,
            fixed,
            s.min_eigenvalue,
            convexify_blocks,
        ),
        None => convexify_blocks(0..d.horizon + 1, &mut lin.hessian),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bounds(lower: Vec<f64>, upper: Vec<f64>) -> Bounds {
        let n = lower.len();
        Bounds {
            hard_lower: lower.clone(),
            hard_upper: upper.clone(),
            soft: core::array::from_fn(|_| vec![f64::INFINITY; n]),
            any_soft: false,
            lower,
            upper,
            path_lower: Vec::new(),
            path_upper: Vec::new(),
            terminal_lower: Vec::new(),
            terminal_upper: Vec::new(),
        }
    }

    #[test]
    fn fixed_variables_are_decoupled_before_convexification() {
        // H = [[1, 2, 0], [2, −3, 1], [0, 1, 4]] with w₁ fixed (lower = upper = 0.5): the
        // free block {0, 2} = diag(1, 4) is convex and must come out unchanged, the fixed
        // row and column reduce to the diagonal |−3| = 3.
        let mut h = vec![1.0, 2.0, 0.0, 2.0, -3.0, 1.0, 0.0, 1.0, 4.0];
        let inf = f64::INFINITY;
        let b = bounds(vec![-inf, 0.5, -1.0], vec![inf, 0.5, 1.0]);
        decouple_fixed(&mut h, 3, |i| b.lower[i] == b.upper[i]);
        assert_eq!(h, vec![1.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0]);
        let mut conv = BlockConvexifier::new(&Sparsity::Dense, 3);
        assert!(!conv.apply(&mut h, Regularization::Mirror, 1e-8));
        // Without the fixed variable the whole block would have been mirrored: its
        // determinant is negative, so it has a negative eigenvalue.
        let mut coupled = vec![1.0, 2.0, 0.0, 2.0, -3.0, 1.0, 0.0, 1.0, 4.0];
        assert!(conv.apply(&mut coupled, Regularization::Mirror, 1e-8));
        assert!(
            (coupled[0] - 1.0).abs() > 1e-3,
            "the free block changed: {coupled:?}"
        );
        // An offset addresses the variables of later stages.
        let mut g = vec![2.0, -1.0, -1.0, 2.0];
        let b = bounds(vec![0.0, 0.0, 1.0, -inf], vec![1.0, 1.0, 1.0, inf]);
        decouple_fixed(&mut g, 2, |i| b.lower[2 + i] == b.upper[2 + i]);
        assert_eq!(g, vec![2.0, 0.0, 0.0, 2.0]);
    }
}
