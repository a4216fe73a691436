//! The optimal control problem: a [`Model`] over a horizon, with bounds and parameters.
//!
//! [`Ocp`] describes the multiple-shooting problem of thesis eq. 2.10 / 3.4, extended by a
//! terminal cost and terminal constraints:
//!
//! ```text
//! V_N(x̂) = min  Σ_{k=0}^{N−1} ℓ(x_k, u_k, p_k) + F(x_N, p_N)
//!          s.t. x_0 = x̂,
//!               x_{k+1} = f(x_k, u_k, p_k)                 k = 0..N−1
//!               x_lo,k ≤ x_k ≤ x_hi,k                     k = 1..N
//!               u_lo,k ≤ u_k ≤ u_hi,k                     k = 0..N−1
//!               g_lo,k ≤ g(x_k, u_k, p_k) ≤ g_hi,k        k = 0..N−1
//!               gT_lo ≤ g_T(x_N, p_N) ≤ gT_hi
//! ```
//!
//! # Cost convention
//! The running cost is summed over `k = 0..N−1`, exactly as in the thesis (eq. 3.3:
//! `J_N = Σ_{n=k}^{k+N−1} ℓ`), and the terminal cost `F` is added on top. The thesis uses no
//! terminal cost; a model without one has `F ≡ 0` (the [`Model`] default), so the objective
//! reported by the solver is then exactly the thesis' value function `V_N`. (Eq. 2.5 and
//! 5.7 write the sum up to `N`; since `u_N` is not a decision variable there, we read those
//! as the same convention with `F = ℓ(·, 0)` folded away, and follow eq. 3.3.)
//!
//! # Bounds
//! Bounds default to "none" (`±∞`). An infinite bound, or one of magnitude at least
//! [`INFINITE_BOUND`], means "no bound": the QP layer drops that row instead of passing a
//! huge number to the QP solver. Bounds on `x_0` do not exist: `x_0` is fixed to the
//! measured state `x̂`. Path constraints `g` without bounds are not enforced, so a model
//! with path constraints needs [`Ocp::path_bounds`].
//!
//! # Soft constraints
//! State bounds, path constraints and terminal constraints may be declared *soft*, per
//! constraint, per side and per stage ([`Ocp::soft`], [`Ocp::soft_at`], [`SoftWeights`]):
//! a soft side `h_i(w) ≤ hi_i` becomes `h_i(w) ≤ hi_i + t_i`, `t_i ≥ 0`, and the objective
//! gains `z_i t_i + ½ Z_i t_i²` (acados' `zu, Zu`; `zl, Zl` on lower sides). At a solution
//! `t_i = max(0, h_i − hi_i)`, so the problem solved is
//!
//! ```text
//! min  J(w) + Σ_soft z_i max(0, viol_i(w)) + ½ Z_i max(0, viol_i(w))²
//! ```
//!
//! subject to the hard constraints only. A disturbance that pushes the state out of its
//! set then costs a penalty instead of making the problem infeasible. The ℓ1 part is an
//! *exact* penalty: when `z_i` exceeds the magnitude of the multiplier the hard problem has
//! on that side, and the hard problem is feasible, both have the same solution. Control
//! bounds stay hard (they are actuator limits, and the solver projects onto them).
//!
//! # Parameters
//! Each stage `k = 0..=N` has its own parameter vector `p_k` (stage `N` is the terminal
//! stage), zero by default. They may be changed between solves with
//! [`Ocp::set_stage_params`] (or the same method on the solver) without rebuilding anything.

use crate::prelude::*;

use core::fmt;

use crate::layout::OcpDims;
use crate::model::{Model, TimeDomain};

/// Bounds of this magnitude or larger are treated as absent (the same threshold above which
/// clarabel treats a bound as infinite).
pub const INFINITE_BOUND: f64 = 1e20;

/// Why an [`Ocp`] could not be built or changed.
#[derive(Clone, Debug, PartialEq)]
pub enum OcpError {
    /// The horizon `N` must be at least 1.
    ZeroHorizon,
    /// A model without states cannot be controlled.
    NoStates,
    /// A vector has the wrong length.
    Length {
        /// What the vector is (e.g. `"state lower bound"`).
        what: &'static str,
        /// The required length.
        expected: usize,
        /// The length passed.
        got: usize,
    },
    /// A value is NaN (bounds) or not finite (parameters, sampling time).
    NotFinite {
        /// What the vector is.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// A lower bound exceeds its upper bound, or is `+∞` (or an upper bound is `−∞`).
    EmptyInterval {
        /// What the bound is.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// The lower bound.
        lower: f64,
        /// The upper bound.
        upper: f64,
    },
    /// A stage index is outside the range the quantity exists on.
    StageOutOfRange {
        /// What was being set.
        what: &'static str,
        /// The stage passed.
        stage: usize,
        /// First valid stage.
        first: usize,
        /// Last valid stage.
        last: usize,
    },
    /// The sampling time must be finite and positive.
    InvalidDt(f64),
    /// A continuous-time model needs a sampling time ([`Ocp::dt`]).
    MissingDt,
    /// A soft-constraint weight is negative, or both weights of a soft side are zero (a
    /// soft side needs a positive weight, or it would not constrain at all).
    InvalidWeight {
        /// What the weights are.
        what: &'static str,
        /// Index of the offending entry.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// Control bounds cannot be soft (they are actuator limits; the solver projects its
    /// iterates onto them).
    SoftControlBounds,
    /// A bound update of a built solver would change which bounds are finite (or which
    /// rows are equalities' candidates): the QP's structure is fixed at set-up
    /// ([`crate::Sqp::set_bounds`]).
    BoundStructure {
        /// What the bound is.
        what: &'static str,
        /// Index of the offending entry (within one stage's block).
        index: usize,
    },
}

impl fmt::Display for OcpError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            OcpError::ZeroHorizon => write!(f, "the horizon N must be at least 1"),
            OcpError::NoStates => write!(f, "the model has no states (NX = 0)"),
            OcpError::Length {
                what,
                expected,
                got,
            } => write!(f, "{what}: expected {expected} values, got {got}"),
            OcpError::NotFinite { what, index, value } => {
                write!(f, "{what}: entry {index} is {value}, which is not allowed")
            }
            OcpError::EmptyInterval {
                what,
                index,
                lower,
                upper,
            } => write!(
                f,
                "{what}: entry {index} has lower bound {lower} above upper bound {upper}"
            ),
            OcpError::StageOutOfRange {
                what,
                stage,
                first,
                last,
            } => write!(
                f,
                "{what}: stage {stage} is out of range (valid stages are {first}..={last})"
            ),
            OcpError::InvalidDt(dt) => {
                write!(f, "sampling time dt = {dt} must be finite and positive")
            }
            OcpError::MissingDt => write!(
                f,
                "the model is continuous-time: set the sampling time with Ocp::dt"
            ),
            OcpError::InvalidWeight { what, index, value } => write!(
                f,
                "{what}: entry {index} is {value}; weights must be non-negative, and a soft \
                 side needs one positive weight"
            ),
            OcpError::SoftControlBounds => {
                write!(
                    f,
                    "control bounds cannot be soft (they are actuator limits)"
                )
            }
            OcpError::BoundStructure { what, index } => write!(
                f,
                "{what}: entry {index} would change between finite and infinite, which is \
                 fixed when the solver is built (build a new solver for that)"
            ),
        }
    }
}

impl core::error::Error for OcpError {}

/// Which bounds [`Ocp::set_bounds`] and [`crate::Sqp::set_bounds`] replace (on every stage
/// they exist on).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BoundKind {
    /// `x_1 … x_N` (`NX` entries).
    State,
    /// `u_0 … u_{N−1}` (`NU`).
    Control,
    /// `g(x_k, u_k, p_k)`, `k = 0 … N−1` (`NG`).
    Path,
    /// `g_T(x_N, p_N)` (`NGT`).
    Terminal,
}

/// The optimal control problem over a [`Model`]; see the [module documentation](self).
#[derive(Clone, Debug)]
pub struct Ocp<M: Model> {
    model: M,
    dims: OcpDims,
    dt: Option<f64>,
    /// `(N+1)·NX` entries; the stage-0 block is always `−∞` (no bounds on `x_0`).
    state_lower: Vec<f64>,
    state_upper: Vec<f64>,
    control_lower: Vec<f64>,
    control_upper: Vec<f64>,
    path_lower: Vec<f64>,
    path_upper: Vec<f64>,
    terminal_lower: Vec<f64>,
    terminal_upper: Vec<f64>,
    /// `(N+1)·NP` entries, stage `N` being the terminal stage.
    params: Vec<f64>,
    /// Soft-constraint weights per constraint row ([`OcpDims::n_rows`]): `[z_lower,
    /// z_upper, Z_lower, Z_upper]`, `+∞` on hard sides (in both weights).
    soft: [Vec<f64>; 4],
}

/// Soft-constraint weights of the constraints of one kind on one stage (`n` entries per
/// vector, `n` the number of constraints of that kind): the ℓ1 weights `z` and the
/// quadratic weights `Z` of each lower and upper side (acados' `zl, zu, Zl, Zu`; see the
/// [module documentation](self)).
///
/// A side is soft when both its weights are finite; `+∞` in either makes it hard (the
/// penalty of an infinite ℓ1 weight *is* the hard constraint). Weights must be
/// non-negative, not NaN, and a soft side needs at least one positive weight. Soft sides on
/// absent (infinite) bounds are ignored.
#[derive(Clone, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct SoftWeights {
    /// ℓ1 weights `z_l` of the lower sides.
    pub l1_lower: Vec<f64>,
    /// ℓ1 weights `z_u` of the upper sides.
    pub l1_upper: Vec<f64>,
    /// Quadratic weights `Z_l` of the lower sides.
    pub l2_lower: Vec<f64>,
    /// Quadratic weights `Z_u` of the upper sides.
    pub l2_upper: Vec<f64>,
}

impl SoftWeights {
    /// `n` hard constraints (every weight `+∞`).
    pub fn hard(n: usize) -> Self {
        Self::uniform(n, f64::INFINITY, f64::INFINITY)
    }

    /// `n` constraints soft on both sides, each with weights `l1` and `l2`.
    pub fn uniform(n: usize, l1: f64, l2: f64) -> Self {
        Self {
            l1_lower: vec![l1; n],
            l1_upper: vec![l1; n],
            l2_lower: vec![l2; n],
            l2_upper: vec![l2; n],
        }
    }

    /// Checks lengths (`n`) and values; see the type's documentation.
    pub fn validate(&self, what: &'static str, n: usize) -> Result<(), OcpError> {
        let sides = [
            (&self.l1_lower, &self.l2_lower),
            (&self.l1_upper, &self.l2_upper),
        ];
        for (l1, l2) in sides {
            check_len(what, l1, n)?;
            check_len(what, l2, n)?;
            for (index, (&a, &b)) in l1.iter().zip(l2.iter()).enumerate() {
                for value in [a, b] {
                    if value.is_nan() {
                        return Err(OcpError::NotFinite { what, index, value });
                    }
                    if value < 0.0 {
                        return Err(OcpError::InvalidWeight { what, index, value });
                    }
                }
                if a == 0.0 && b == 0.0 {
                    return Err(OcpError::InvalidWeight {
                        what,
                        index,
                        value: 0.0,
                    });
                }
            }
        }
        Ok(())
    }
}

impl<M: Model> Ocp<M> {
    /// A problem over `horizon` intervals without bounds, with zero parameters.
    pub fn new(model: M, horizon: usize) -> Result<Self, OcpError> {
        if horizon == 0 {
            return Err(OcpError::ZeroHorizon);
        }
        if M::NX == 0 {
            return Err(OcpError::NoStates);
        }
        let dims = OcpDims::of::<M>(horizon);
        let n = horizon;
        Ok(Self {
            model,
            dims,
            dt: None,
            state_lower: vec![f64::NEG_INFINITY; (n + 1) * dims.nx],
            state_upper: vec![f64::INFINITY; (n + 1) * dims.nx],
            control_lower: vec![f64::NEG_INFINITY; n * dims.nu],
            control_upper: vec![f64::INFINITY; n * dims.nu],
            path_lower: vec![f64::NEG_INFINITY; n * dims.ng],
            path_upper: vec![f64::INFINITY; n * dims.ng],
            terminal_lower: vec![f64::NEG_INFINITY; dims.ngt],
            terminal_upper: vec![f64::INFINITY; dims.ngt],
            params: vec![0.0; (n + 1) * dims.np],
            soft: core::array::from_fn(|_| vec![f64::INFINITY; dims.n_rows()]),
        })
    }

    /// Declares the `kind` constraints of every stage they exist on soft (or hard) with
    /// `weights` ([`SoftWeights`], `n` entries each for the `n` constraints of the kind;
    /// [`BoundKind::Control`] is refused).
    pub fn soft(mut self, kind: BoundKind, weights: &SoftWeights) -> Result<Self, OcpError> {
        self.set_soft(kind, weights)?;
        Ok(self)
    }

    /// Declares the `kind` constraints of stage `k` soft (or hard) with `weights`; stages as
    /// for the bounds (`1..=N` for states, `0..N−1` for path constraints, `0` for the
    /// terminal constraints).
    pub fn soft_at(
        mut self,
        kind: BoundKind,
        k: usize,
        weights: &SoftWeights,
    ) -> Result<Self, OcpError> {
        self.set_soft_at(kind, k, weights)?;
        Ok(self)
    }

    /// [`Ocp::soft`] in place; on `Err` nothing changes.
    pub fn set_soft(&mut self, kind: BoundKind, weights: &SoftWeights) -> Result<(), OcpError> {
        let (_, stages, _) = self.bound_layout(kind);
        self.check_soft(kind, stages.start, weights)?;
        for k in stages {
            self.set_soft_at(kind, k, weights)?;
        }
        Ok(())
    }

    /// [`Ocp::soft_at`] in place; on `Err` nothing changes.
    pub fn set_soft_at(
        &mut self,
        kind: BoundKind,
        k: usize,
        weights: &SoftWeights,
    ) -> Result<(), OcpError> {
        self.check_soft(kind, k, weights)?;
        let rows = self.soft_rows(kind, k);
        let sides = [
            (&weights.l1_lower, &weights.l2_lower, 0),
            (&weights.l1_upper, &weights.l2_upper, 1),
        ];
        for (l1, l2, side) in sides {
            for (i, row) in rows.clone().enumerate() {
                let soft = l1[i].is_finite() && l2[i].is_finite();
                let (a, b) = if soft {
                    (l1[i], l2[i])
                } else {
                    (f64::INFINITY, f64::INFINITY)
                };
                self.soft[side][row] = a;
                self.soft[2 + side][row] = b;
            }
        }
        Ok(())
    }

    fn check_soft(&self, kind: BoundKind, k: usize, weights: &SoftWeights) -> Result<(), OcpError> {
        if kind == BoundKind::Control {
            return Err(OcpError::SoftControlBounds);
        }
        let (what, stages, n) = self.bound_layout(kind);
        check_stage(what, k, stages.start, stages.end - 1)?;
        weights.validate("soft-constraint weights", n)
    }

    /// The constraint rows ([`OcpDims::n_rows`]) of the `kind` constraints of stage `k`.
    pub(crate) fn soft_rows(&self, kind: BoundKind, k: usize) -> core::ops::Range<usize> {
        let d = self.dims;
        let n = d.n_variables();
        match kind {
            BoundKind::State => d.x(k),
            BoundKind::Control => d.u(k),
            BoundKind::Path => {
                let start = n + k * d.ng;
                start..start + d.ng
            }
            BoundKind::Terminal => {
                let start = n + d.horizon * d.ng;
                start..start + d.ngt
            }
        }
    }

    /// The soft-constraint weights per constraint row ([`OcpDims::n_rows`]): `[z_lower,
    /// z_upper, Z_lower, Z_upper]`, `+∞` on hard sides.
    pub fn soft_weights(&self) -> [&[f64]; 4] {
        [&self.soft[0], &self.soft[1], &self.soft[2], &self.soft[3]]
    }

    /// Sets the interval length `dt` passed to every stage kernel (required for
    /// continuous-time models; discrete models receive it but ignore it).
    pub fn dt(mut self, dt: f64) -> Result<Self, OcpError> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(OcpError::InvalidDt(dt));
        }
        self.dt = Some(dt);
        Ok(self)
    }

    /// Bounds `lower ≤ x_k ≤ upper` on every state `x_1..x_N`.
    pub fn state_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, OcpError> {
        for k in 1..=self.dims.horizon {
            self = self.state_bounds_at(k, lower, upper)?;
        }
        Ok(self)
    }

    /// Bounds on the state `x_k` of one stage `k = 1..=N`.
    pub fn state_bounds_at(
        mut self,
        k: usize,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<Self, OcpError> {
        check_stage(
            "state bounds (x_0 is fixed to the measured state)",
            k,
            1,
            self.dims.horizon,
        )?;
        let r = OcpDims::block(k, self.dims.nx);
        set_bounds(
            "state bounds",
            lower,
            upper,
            &mut self.state_lower[r.clone()],
            &mut self.state_upper[r],
        )?;
        Ok(self)
    }

    /// Bounds `lower ≤ u_k ≤ upper` on every control `u_0..u_{N−1}`.
    pub fn control_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, OcpError> {
        for k in 0..self.dims.horizon {
            self = self.control_bounds_at(k, lower, upper)?;
        }
        Ok(self)
    }

    /// Bounds on the control `u_k` of one stage `k = 0..N−1`.
    pub fn control_bounds_at(
        mut self,
        k: usize,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<Self, OcpError> {
        check_stage("control bounds", k, 0, self.dims.horizon - 1)?;
        let r = OcpDims::block(k, self.dims.nu);
        set_bounds(
            "control bounds",
            lower,
            upper,
            &mut self.control_lower[r.clone()],
            &mut self.control_upper[r],
        )?;
        Ok(self)
    }

    /// Bounds `lower ≤ g(x_k, u_k, p_k) ≤ upper` on the path constraints of every stage.
    pub fn path_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, OcpError> {
        for k in 0..self.dims.horizon {
            self = self.path_bounds_at(k, lower, upper)?;
        }
        Ok(self)
    }

    /// Bounds on the path constraints of one stage `k = 0..N−1`.
    pub fn path_bounds_at(
        mut self,
        k: usize,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<Self, OcpError> {
        check_stage("path constraint bounds", k, 0, self.dims.horizon - 1)?;
        let r = OcpDims::block(k, self.dims.ng);
        set_bounds(
            "path constraint bounds",
            lower,
            upper,
            &mut self.path_lower[r.clone()],
            &mut self.path_upper[r],
        )?;
        Ok(self)
    }

    /// Bounds `lower ≤ g_T(x_N, p_N) ≤ upper` on the terminal constraints.
    pub fn terminal_bounds(mut self, lower: &[f64], upper: &[f64]) -> Result<Self, OcpError> {
        set_bounds(
            "terminal constraint bounds",
            lower,
            upper,
            &mut self.terminal_lower,
            &mut self.terminal_upper,
        )?;
        Ok(self)
    }

    /// Replaces the `kind` bounds of every stage they exist on by `lower ≤ · ≤ upper`
    /// (magnitudes of at least [`INFINITE_BOUND`] mean `±∞`). On `Err` nothing changes.
    pub fn set_bounds(
        &mut self,
        kind: BoundKind,
        lower: &[f64],
        upper: &[f64],
    ) -> Result<(), OcpError> {
        let (what, stages, n) = self.bound_layout(kind);
        check_bounds(what, lower, upper, n)?;
        for k in stages {
            let (lo, hi) = self.bounds_mut(kind, k);
            set_bounds(what, lower, upper, lo, hi)?;
        }
        Ok(())
    }

    /// The name, the stages and the width of the `kind` bounds.
    pub(crate) fn bound_layout(
        &self,
        kind: BoundKind,
    ) -> (&'static str, core::ops::Range<usize>, usize) {
        let d = self.dims;
        match kind {
            BoundKind::State => ("state bounds", 1..d.horizon + 1, d.nx),
            BoundKind::Control => ("control bounds", 0..d.horizon, d.nu),
            BoundKind::Path => ("path constraint bounds", 0..d.horizon, d.ng),
            BoundKind::Terminal => ("terminal constraint bounds", 0..1, d.ngt),
        }
    }

    /// The `kind` bounds of stage `k` (for [`BoundKind::Terminal`], `k = 0`).
    pub(crate) fn bounds_of(&self, kind: BoundKind, k: usize) -> (&[f64], &[f64]) {
        match kind {
            BoundKind::State => self.state_bounds_of(k),
            BoundKind::Control => self.control_bounds_of(k),
            BoundKind::Path => self.path_bounds_of(k),
            BoundKind::Terminal => self.terminal_bounds_of(),
        }
    }

    fn bounds_mut(&mut self, kind: BoundKind, k: usize) -> (&mut [f64], &mut [f64]) {
        let d = self.dims;
        let (lo, hi, n) = match kind {
            BoundKind::State => (&mut self.state_lower, &mut self.state_upper, d.nx),
            BoundKind::Control => (&mut self.control_lower, &mut self.control_upper, d.nu),
            BoundKind::Path => (&mut self.path_lower, &mut self.path_upper, d.ng),
            BoundKind::Terminal => (&mut self.terminal_lower, &mut self.terminal_upper, d.ngt),
        };
        let r = OcpDims::block(k, n);
        (&mut lo[r.clone()], &mut hi[r])
    }

    /// Sets the same parameter vector on every stage `k = 0..=N`.
    pub fn params(mut self, p: &[f64]) -> Result<Self, OcpError> {
        self.set_params(p)?;
        Ok(self)
    }

    /// Sets the parameter vector of stage `k = 0..=N` (builder form of
    /// [`Ocp::set_stage_params`]).
    pub fn stage_params(mut self, k: usize, p: &[f64]) -> Result<Self, OcpError> {
        self.set_stage_params(k, p)?;
        Ok(self)
    }

    /// Sets the same parameter vector on every stage `k = 0..=N`.
    pub fn set_params(&mut self, p: &[f64]) -> Result<(), OcpError> {
        for k in 0..=self.dims.horizon {
            self.set_stage_params(k, p)?;
        }
        Ok(())
    }

    /// Sets the parameter vector `p_k` of stage `k = 0..=N` (stage `N` is passed to the
    /// terminal kernels). Takes effect at the next solve; allocation-free.
    pub fn set_stage_params(&mut self, k: usize, p: &[f64]) -> Result<(), OcpError> {
        check_stage("stage parameters", k, 0, self.dims.horizon)?;
        check_len("stage parameters", p, self.dims.np)?;
        if let Some(index) = p.iter().position(|v| !v.is_finite()) {
            return Err(OcpError::NotFinite {
                what: "stage parameters",
                index,
                value: p[index],
            });
        }
        self.params[OcpDims::block(k, self.dims.np)].copy_from_slice(p);
        Ok(())
    }

    /// Checks what can only be checked once the problem is complete (the sampling time of
    /// continuous models).
    pub fn validate(&self) -> Result<(), OcpError> {
        if matches!(M::TIME_DOMAIN, TimeDomain::Continuous { .. }) && self.dt.is_none() {
            return Err(OcpError::MissingDt);
        }
        Ok(())
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The problem dimensions.
    pub fn dims(&self) -> OcpDims {
        self.dims
    }

    /// The horizon `N`.
    pub fn horizon(&self) -> usize {
        self.dims.horizon
    }

    /// The interval length passed to the stage kernels: the value set with [`Ocp::dt`], or
    /// `0` for a discrete model without one (discrete kernels ignore it).
    pub fn interval(&self) -> f64 {
        self.dt.unwrap_or(0.0)
    }

    /// The parameters `p_k` of stage `k = 0..=N`.
    pub fn stage_params_of(&self, k: usize) -> &[f64] {
        &self.params[OcpDims::block(k, self.dims.np)]
    }

    /// Lower and upper bounds of `x_k` (`±∞` where unbounded; always `±∞` for `k = 0`).
    pub fn state_bounds_of(&self, k: usize) -> (&[f64], &[f64]) {
        let r = OcpDims::block(k, self.dims.nx);
        (&self.state_lower[r.clone()], &self.state_upper[r])
    }

    /// Lower and upper bounds of `u_k`.
    pub fn control_bounds_of(&self, k: usize) -> (&[f64], &[f64]) {
        let r = OcpDims::block(k, self.dims.nu);
        (&self.control_lower[r.clone()], &self.control_upper[r])
    }

    /// Lower and upper bounds of `g(x_k, u_k, p_k)`.
    pub fn path_bounds_of(&self, k: usize) -> (&[f64], &[f64]) {
        let r = OcpDims::block(k, self.dims.ng);
        (&self.path_lower[r.clone()], &self.path_upper[r])
    }

    /// Lower and upper bounds of `g_T(x_N, p_N)`.
    pub fn terminal_bounds_of(&self) -> (&[f64], &[f64]) {
        (&self.terminal_lower, &self.terminal_upper)
    }

    /// Lower and upper bounds of the whole stacked variable `w` (see [`crate::layout`]).
    pub(crate) fn variable_bounds(&self, lower: &mut [f64], upper: &mut [f64]) {
        let d = self.dims;
        for k in 0..=d.horizon {
            let (xl, xu) = self.state_bounds_of(k);
            lower[d.x(k)].copy_from_slice(xl);
            upper[d.x(k)].copy_from_slice(xu);
            if k < d.horizon {
                let (ul, uu) = self.control_bounds_of(k);
                lower[d.u(k)].copy_from_slice(ul);
                upper[d.u(k)].copy_from_slice(uu);
            }
        }
    }
}

fn check_stage(
    what: &'static str,
    stage: usize,
    first: usize,
    last: usize,
) -> Result<(), OcpError> {
    if stage < first || stage > last {
        return Err(OcpError::StageOutOfRange {
            what,
            stage,
            first,
            last,
        });
    }
    Ok(())
}

fn check_len(what: &'static str, v: &[f64], expected: usize) -> Result<(), OcpError> {
    if v.len() != expected {
        return Err(OcpError::Length {
            what,
            expected,
            got: v.len(),
        });
    }
    Ok(())
}

/// Validates `lower ≤ upper` entry by entry and stores the bounds, mapping magnitudes of at
/// least [`INFINITE_BOUND`] to `±∞`. Nothing is stored unless every entry is valid.
fn set_bounds(
    what: &'static str,
    lower: &[f64],
    upper: &[f64],
    lower_out: &mut [f64],
    upper_out: &mut [f64],
) -> Result<(), OcpError> {
    check_bounds(what, lower, upper, lower_out.len())?;
    for (index, (&lo, &hi)) in lower.iter().zip(upper).enumerate() {
        lower_out[index] = saturate(lo);
        upper_out[index] = saturate(hi);
    }
    Ok(())
}

/// Checks that `lower` and `upper` have `n` entries, none NaN, and that every interval
/// (after [`saturate`]) is non-empty.
pub(crate) fn check_bounds(
    what: &'static str,
    lower: &[f64],
    upper: &[f64],
    n: usize,
) -> Result<(), OcpError> {
    check_len(what, lower, n)?;
    check_len(what, upper, n)?;
    for (index, (&lo, &hi)) in lower.iter().zip(upper).enumerate() {
        for value in [lo, hi] {
            if value.is_nan() {
                return Err(OcpError::NotFinite { what, index, value });
            }
        }
        let (lo, hi) = (saturate(lo), saturate(hi));
        if lo > hi || lo == f64::INFINITY || hi == f64::NEG_INFINITY {
            return Err(OcpError::EmptyInterval {
                what,
                index,
                lower: lo,
                upper: hi,
            });
        }
    }
    Ok(())
}

/// Maps magnitudes of at least [`INFINITE_BOUND`] to the infinity of the same sign.
fn saturate(bound: f64) -> f64 {
    if bound.abs() >= INFINITE_BOUND {
        f64::INFINITY.copysign(bound)
    } else {
        bound
    }
}
