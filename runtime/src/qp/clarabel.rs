//! The general sparse backend: clarabel's interior-point method.
//!
//! The stage-structured QP is written in clarabel's conic form
//! `min ½xᵀPx + qᵀx  s.t.  Ax + s = b,  s ∈ {0}^{m_eq} × ℝ₊^{m_in}`:
//!
//! - `P` is the upper triangle of the block-diagonal Hessian, stage after stage;
//! - the first `(N+1)·NX` rows of `A` are the initial-value and dynamics equalities (zero
//!   cone), with `b = r`;
//! - then, stage after stage, one inequality row per *finite* side of every bound and
//!   constraint (non-negative cone): `a_iᵀΔ ≤ upper` as `+a_i`, `lower ≤ a_iᵀΔ` as `−a_i`.
//!   Rows for infinite sides are never created, so clarabel never sees an infinite (or
//!   huge) bound and never switches on its presolve, which would disable data updates.
//!
//! - a soft side ([`QpStructure::soft_lower`], `soft_upper`) gets a slack variable
//!   `t ≥ 0` after `Δw`: its row becomes `±a_iᵀΔ − t ≤ b_i`, one more non-negative row
//!   `−t ≤ 0` keeps the slack non-negative, and the objective gains `z t + ½ Z t²` (a
//!   diagonal entry of `P`, an entry of `q`). The slacks are explicit here, which makes
//!   this backend an independent check of the Riccati backend's elimination.
//!
//! The sparsity patterns of `P` and `A` are built once, from the [`QpStructure`], keeping
//! structural zeros; every later QP only overwrites values through clarabel's
//! `update_P` / `update_A` / `update_q` / `update_b`, which keep the symbolic factorisation.
//! Clarabel's dual `z` of a row is the multiplier of `a_iᵀΔ − b_i`, so an upper row gives
//! `ν = +z` and a lower row `ν = −z` (the signed convention of [`super`]).
//!
//! The deadline is enforced through a termination callback (checked once per interior-point
//! iteration, like clarabel's own `time_limit`), because changing `time_limit` would need a
//! full settings update, which allocates.

use crate::prelude::*;

use core::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::{QpData, QpError, QpSolution, QpSolver, QpStatus, QpStructure};

/// Settings of the clarabel backend (the rest of clarabel's settings are fixed: no
/// printing, no presolve, structural zeros kept).
#[derive(Clone, Debug, PartialEq)]
pub struct ClarabelSettings {
    /// Maximum interior-point iterations per QP.
    pub max_iter: u32,
    /// Absolute and relative duality-gap tolerance.
    pub tol_gap: f64,
    /// Primal and dual feasibility tolerance.
    pub tol_feas: f64,
    /// Tolerance of the primal / dual infeasibility certificates.
    pub tol_infeas: f64,
    /// Rescale the data (Ruiz equilibration, computed once from the first QP's values).
    pub equilibrate: bool,
    /// Relative tolerance of the iterative refinement of each KKT solve; larger values
    /// stop refining earlier (cheaper, less accurate directions).
    pub refinement_tol: f64,
    /// Maximum iterative-refinement steps per KKT solve (0 disables refinement).
    pub refinement_max_iter: u32,
}

impl Default for ClarabelSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_gap: 1e-10,
            tol_feas: 1e-10,
            tol_infeas: 1e-9,
            equilibrate: true,
            refinement_tol: 1e-13,
            refinement_max_iter: 10,
        }
    }
}

impl ClarabelSettings {
    fn to_clarabel(&self) -> Result<DefaultSettings<f64>, QpError> {
        for (name, v) in [
            ("tol_gap", self.tol_gap),
            ("tol_feas", self.tol_feas),
            ("tol_infeas", self.tol_infeas),
            ("refinement_tol", self.refinement_tol),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(QpError(format!("{name} = {v} must be finite and positive")));
            }
        }
        if self.max_iter == 0 {
            return Err(QpError("max_iter must be at least 1".into()));
        }
        Ok(DefaultSettings {
            verbose: false,
            presolve_enable: false,
            input_sparse_dropzeros: false,
            max_iter: self.max_iter,
            tol_gap_abs: self.tol_gap,
            tol_gap_rel: self.tol_gap,
            tol_feas: self.tol_feas,
            tol_infeas_abs: self.tol_infeas,
            tol_infeas_rel: self.tol_infeas,
            equilibrate_enable: self.equilibrate,
            iterative_refinement_enable: self.refinement_max_iter > 0,
            iterative_refinement_reltol: self.refinement_tol,
            iterative_refinement_max_iter: self.refinement_max_iter,
            ..DefaultSettings::default()
        })
    }
}

/// Where a non-zero of `P` or `A` takes its value from.
#[derive(Clone, Copy, Debug)]
enum Value {
    /// A constant (the identity blocks and bound rows).
    Constant(f64),
    /// `hessian[i]`.
    Hessian(usize),
    /// `scale · dynamics_jacobian[i]`.
    Dynamics(usize, f64),
    /// `scale · path_jacobian[i]`.
    Path(usize, f64),
    /// `scale · terminal_jacobian[i]`.
    Terminal(usize, f64),
    /// The quadratic weight of soft side `(row, upper)`.
    SoftQuadratic(usize, bool),
}

/// Where an entry of `b` takes its value from.
#[derive(Clone, Copy, Debug)]
enum Rhs {
    Residual(usize),
    Lower(usize),
    Upper(usize),
    PathLower(usize),
    PathUpper(usize),
    TerminalLower(usize),
    TerminalUpper(usize),
    /// A slack's non-negativity row.
    Zero,
}

/// Which multiplier a row's dual belongs to, and with which sign.
#[derive(Clone, Copy, Debug)]
enum Dual {
    Equality(usize),
    Bound(usize, f64),
    Path(usize, f64),
    Terminal(usize, f64),
    /// A slack's non-negativity row (its dual is not reported).
    Slack,
}

/// The clarabel backend; see the [module documentation](self).
pub struct ClarabelQp {
    solver: DefaultSolver<f64>,
    p_values: Vec<f64>,
    p_sources: Vec<Value>,
    a_values: Vec<f64>,
    a_sources: Vec<Value>,
    q_values: Vec<f64>,
    b_values: Vec<f64>,
    b_sources: Vec<Rhs>,
    duals: Vec<Dual>,
    /// Soft side `(row, upper)` of each slack variable.
    soft: Vec<(usize, bool)>,
    /// Length of `Δw`.
    n: usize,
    nx: usize,
    /// Deadline in nanoseconds after `clock`, or `u64::MAX` for none; read by the
    /// termination callback.
    deadline: Arc<AtomicU64>,
    clock: Instant,
    updates: u64,
}

impl core::fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ClarabelQp")
            .field("variables", &self.q_values.len())
            .field("rows", &self.b_values.len())
            .field("p_nnz", &self.p_values.len())
            .field("a_nnz", &self.a_values.len())
            .field("updates", &self.updates)
            .finish()
    }
}

const NO_DEADLINE: u64 = u64::MAX;

impl ClarabelQp {
    /// Whether clarabel accepts in-place data updates (it does unless presolve or zero
    /// dropping changed the problem, which this backend never enables).
    pub fn data_updates_allowed(&self) -> bool {
        self.solver.is_data_update_allowed()
    }

    /// Number of successful in-place data updates since construction.
    pub fn data_updates(&self) -> u64 {
        self.updates
    }

    /// Number of constraint rows `(equalities, inequalities)` passed to clarabel.
    pub fn rows(&self) -> (usize, usize) {
        let eq = self
            .duals
            .iter()
            .filter(|d| matches!(d, Dual::Equality(_)))
            .count();
        (eq, self.duals.len() - eq)
    }

    fn fill(&mut self, data: &QpData<'_>) {
        for (v, s) in self.p_values.iter_mut().zip(&self.p_sources) {
            *v = value(*s, data);
        }
        for (v, s) in self.a_values.iter_mut().zip(&self.a_sources) {
            *v = value(*s, data);
        }
        let n = self.n;
        self.q_values[..n].copy_from_slice(data.gradient);
        for (q, &(row, upper)) in self.q_values[n..].iter_mut().zip(&self.soft) {
            *q = if upper {
                data.soft_l1_upper[row]
            } else {
                data.soft_l1_lower[row]
            };
        }
        for (v, s) in self.b_values.iter_mut().zip(&self.b_sources) {
            *v = rhs(*s, data);
        }
    }
}

fn value(source: Value, d: &QpData<'_>) -> f64 {
    match source {
        Value::Constant(c) => c,
        Value::Hessian(i) => d.hessian[i],
        Value::Dynamics(i, s) => s * d.dynamics_jacobian[i],
        Value::Path(i, s) => s * d.path_jacobian[i],
        Value::Terminal(i, s) => s * d.terminal_jacobian[i],
        Value::SoftQuadratic(row, true) => d.soft_l2_upper[row],
        Value::SoftQuadratic(row, false) => d.soft_l2_lower[row],
    }
}

fn rhs(source: Rhs, d: &QpData<'_>) -> f64 {
    match source {
        Rhs::Residual(i) => d.residual[i],
        Rhs::Lower(i) => -d.lower[i],
        Rhs::Upper(i) => d.upper[i],
        Rhs::PathLower(i) => -d.path_lower[i],
        Rhs::PathUpper(i) => d.path_upper[i],
        Rhs::TerminalLower(i) => -d.terminal_lower[i],
        Rhs::TerminalUpper(i) => d.terminal_upper[i],
        Rhs::Zero => 0.0,
    }
}

/// Compressed-column storage of `entries` (row, column, value source): the matrix with
/// zero values and the value source of each stored non-zero, in storage order.
fn compress(
    m: usize,
    n: usize,
    mut entries: Vec<(usize, usize, Value)>,
) -> (CscMatrix<f64>, Vec<Value>) {
    entries.sort_by_key(|&(r, c, _)| (c, r));
    let mut colptr = vec![0usize; n + 1];
    for &(_, c, _) in &entries {
        colptr[c + 1] += 1;
    }
    for c in 0..n {
        colptr[c + 1] += colptr[c];
    }
    let rowval = entries.iter().map(|e| e.0).collect();
    let sources: Vec<Value> = entries.iter().map(|e| e.2).collect();
    let nzval = vec![0.0; sources.len()];
    (CscMatrix::new(m, n, colptr, rowval, nzval), sources)
}

/// The rows of `pattern` (a `rows × cols` pattern) whose row index is `row`.
fn row_entries(
    pattern: &[(usize, usize)],
    row: usize,
) -> impl Iterator<Item = (usize, usize)> + '_ {
    pattern.iter().copied().filter(move |&(r, _)| r == row)
}

impl QpSolver for ClarabelQp {
    type Settings = ClarabelSettings;

    fn new(
        s: &QpStructure,
        initial: &QpData<'_>,
        settings: &ClarabelSettings,
    ) -> Result<Self, QpError> {
        let d = s.dims;
        let (nx, nz, ng, ngt) = (d.nx, d.nz(), d.ng, d.ngt);
        let n = d.n_variables();

        // P: the upper triangle of every stage block, then of the terminal block.
        let mut p_entries = Vec::new();
        for k in 0..d.horizon {
            let off = d.z(k).start;
            for &(r, c) in &s.stage_hessian {
                p_entries.push((off + r, off + c, Value::Hessian(k * nz * nz + r + c * nz)));
            }
        }
        let off = d.x(d.horizon).start;
        let base = d.horizon * nz * nz;
        for &(r, c) in &s.terminal_hessian {
            p_entries.push((off + r, off + c, Value::Hessian(base + r + c * nx)));
        }

        // A and b: equalities first (zero cone), then the finite inequality sides.
        let mut a_entries = Vec::new();
        let mut b_sources = Vec::new();
        let mut duals = Vec::new();
        for i in 0..nx {
            a_entries.push((i, d.x(0).start + i, Value::Constant(1.0)));
            b_sources.push(Rhs::Residual(i));
            duals.push(Dual::Equality(i));
        }
        for k in 0..d.horizon {
            for i in 0..nx {
                let row = (k + 1) * nx + i;
                a_entries.push((row, d.x(k + 1).start + i, Value::Constant(1.0)));
                for (r, c) in row_entries(&s.dynamics_jacobian, i) {
                    let src = k * nx * nz + r + c * nx;
                    a_entries.push((row, d.z(k).start + c, Value::Dynamics(src, -1.0)));
                }
                b_sources.push(Rhs::Residual(row));
                duals.push(Dual::Equality(row));
            }
        }
        let n_eq = duals.len();
        let mut row = n_eq;
        // Soft sides in row order; slack `j` is variable `n + j`.
        let mut soft: Vec<(usize, bool)> = Vec::new();
        let mut slack =
            |a_entries: &mut Vec<(usize, usize, Value)>, qp_row: usize, upper: bool, row: usize| {
                if s.is_soft(qp_row, upper) {
                    a_entries.push((row, n + soft.len(), Value::Constant(-1.0)));
                    soft.push((qp_row, upper));
                }
            };
        let mut push_bound = |i: usize, upper: bool, row: &mut usize| {
            let sign = if upper { 1.0 } else { -1.0 };
            slack(&mut a_entries, i, upper, *row);
            a_entries.push((*row, i, Value::Constant(sign)));
            b_sources.push(if upper { Rhs::Upper(i) } else { Rhs::Lower(i) });
            duals.push(Dual::Bound(i, sign));
            *row += 1;
        };
        for k in 0..=d.horizon {
            let vars = if k < d.horizon { d.z(k) } else { d.x(k) };
            for i in vars {
                if s.upper_finite[i] {
                    push_bound(i, true, &mut row);
                }
                if s.lower_finite[i] {
                    push_bound(i, false, &mut row);
                }
            }
        }
        for k in 0..d.horizon {
            for j in 0..ng {
                let idx = k * ng + j;
                for (finite, sign) in [
                    (s.path_upper_finite[idx], 1.0),
                    (s.path_lower_finite[idx], -1.0),
                ] {
                    if !finite {
                        continue;
                    }
                    slack(&mut a_entries, n + idx, sign > 0.0, row);
                    for (r, c) in row_entries(&s.path_jacobian, j) {
                        let src = k * ng * nz + r + c * ng;
                        a_entries.push((row, d.z(k).start + c, Value::Path(src, sign)));
                    }
                    b_sources.push(if sign > 0.0 {
                        Rhs::PathUpper(idx)
                    } else {
                        Rhs::PathLower(idx)
                    });
                    duals.push(Dual::Path(idx, sign));
                    row += 1;
                }
            }
        }
        for j in 0..ngt {
            for (finite, sign) in [
                (s.terminal_upper_finite[j], 1.0),
                (s.terminal_lower_finite[j], -1.0),
            ] {
                if !finite {
                    continue;
                }
                slack(&mut a_entries, n + d.horizon * ng + j, sign > 0.0, row);
                for (r, c) in row_entries(&s.terminal_jacobian, j) {
                    let src = r + c * ngt;
                    a_entries.push((row, d.x(d.horizon).start + c, Value::Terminal(src, sign)));
                }
                b_sources.push(if sign > 0.0 {
                    Rhs::TerminalUpper(j)
                } else {
                    Rhs::TerminalLower(j)
                });
                duals.push(Dual::Terminal(j, sign));
                row += 1;
            }
        }
        let n_soft = soft.len();
        for (j, &(qp_row, upper)) in soft.iter().enumerate() {
            a_entries.push((row, n + j, Value::Constant(-1.0)));
            b_sources.push(Rhs::Zero);
            duals.push(Dual::Slack);
            p_entries.push((n + j, n + j, Value::SoftQuadratic(qp_row, upper)));
            row += 1;
        }
        let m = row;
        let n_all = n + n_soft;

        let (mut p, p_sources) = compress(n_all, n_all, p_entries);
        let (mut a, a_sources) = compress(m, n_all, a_entries);
        let this_values = |sources: &[Value]| -> Vec<f64> {
            sources
                .iter()
                .map(|&src| finite_or_zero(value(src, initial)))
                .collect()
        };
        p.nzval = this_values(&p_sources);
        a.nzval = this_values(&a_sources);
        let mut q: Vec<f64> = initial
            .gradient
            .iter()
            .map(|&v| finite_or_zero(v))
            .collect();
        q.extend(soft.iter().map(|&(row, upper)| {
            finite_or_zero(if upper {
                initial.soft_l1_upper[row]
            } else {
                initial.soft_l1_lower[row]
            })
        }));
        let b: Vec<f64> = b_sources
            .iter()
            .map(|&src| finite_or_zero(rhs(src, initial)))
            .collect();

        let mut cones = Vec::new();
        if n_eq > 0 {
            cones.push(SupportedConeT::ZeroConeT(n_eq));
        }
        if m > n_eq {
            cones.push(SupportedConeT::NonnegativeConeT(m - n_eq));
        }
        let mut solver = DefaultSolver::new(&p, &q, &a, &b, &cones, settings.to_clarabel()?)
            .map_err(|e| QpError(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(QpError(
                "clarabel refuses in-place data updates for this problem".into(),
            ));
        }
        let deadline = Arc::new(AtomicU64::new(NO_DEADLINE));
        let clock = Instant::now();
        {
            let deadline = Arc::clone(&deadline);
            solver.set_termination_callback(move |_info| {
                let d = deadline.load(Ordering::Relaxed);
                d != NO_DEADLINE && clock.elapsed() >= Duration::from_nanos(d)
            });
        }
        Ok(Self {
            solver,
            p_values: p.nzval,
            p_sources,
            a_values: a.nzval,
            a_sources,
            q_values: q,
            b_values: b,
            b_sources,
            duals,
            soft,
            n,
            nx,
            deadline,
            clock,
            updates: 0,
        })
    }

    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError> {
        self.fill(data);
        let refused = |e: clarabel::solver::DataUpdateError| QpError(e.to_string());
        self.solver.update_P(&self.p_values).map_err(refused)?;
        self.solver.update_A(&self.a_values).map_err(refused)?;
        self.solver.update_q(&self.q_values).map_err(refused)?;
        self.solver.update_b(&self.b_values).map_err(refused)?;
        self.updates += 1;
        Ok(())
    }

    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError> {
        // The initial-value rows are the first NX rows of b (see `new`).
        self.b_values[..self.nx].copy_from_slice(r0);
        self.solver
            .update_b(&self.b_values)
            .map_err(|e| QpError(e.to_string()))?;
        self.updates += 1;
        Ok(())
    }

    fn solve(&mut self, deadline: Option<Instant>, out: &mut QpSolution) -> QpStatus {
        let nanos = match deadline {
            None => NO_DEADLINE,
            Some(t) => {
                let ns = t.saturating_duration_since(self.clock).as_nanos();
                u64::try_from(ns).unwrap_or(NO_DEADLINE - 1)
            }
        };
        self.deadline.store(nanos, Ordering::Relaxed);
        self.solver.solve();
        self.deadline.store(NO_DEADLINE, Ordering::Relaxed);
        let sol = &self.solver.solution;
        out.iterations = sol.iterations;
        let status = match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => QpStatus::Solved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::Infeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::Unbounded
            }
            SolverStatus::MaxTime | SolverStatus::CallbackTerminated => QpStatus::MaxTime,
            _ => QpStatus::Failed,
        };
        if status != QpStatus::Solved {
            return status;
        }
        out.step.copy_from_slice(&sol.x[..self.n]);
        out.bounds.fill(0.0);
        out.path.fill(0.0);
        out.terminal.fill(0.0);
        for (&z, dual) in sol.z.iter().zip(&self.duals) {
            match *dual {
                Dual::Equality(i) => out.equality[i] = z,
                Dual::Bound(i, s) => out.bounds[i] += s * z,
                Dual::Path(i, s) => out.path[i] += s * z,
                Dual::Terminal(i, s) => out.terminal[i] += s * z,
                Dual::Slack => {}
            }
        }
        status
    }
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}
