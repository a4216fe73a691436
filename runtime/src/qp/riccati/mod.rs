//! A structure-exploiting backend: a primal-dual interior-point method whose Newton systems
//! are solved by a Riccati recursion over the stages (the approach of HPIPM).
//!
//! # Method
//! The inequalities and equalities beyond the dynamics are *rows* `lo ≤ aᵀy_k ≤ hi` of one
//! stage each (`rows`): a row with `lo = hi` is an equality `aᵀy_k = e` with multiplier
//! `η`, every other row has one side `σaᵀy_k + s = b` per finite bound, with slack `s ≥ 0`
//! and multiplier `λ ≥ 0`. The equalities `E y = r` (initial condition and dynamics) have
//! multipliers `π`. Mehrotra's predictor-corrector method drives the residuals
//!
//! ```text
//! r_d = H y + g + Eᵀπ + Σ_rows a (Σ σλ + η),   r_e = E y − r,
//! r_i = σ aᵀy + s − b,   r_q = aᵀy − e,   r_c = s ∘ λ − σμ
//! ```
//!
//! to zero. Eliminating the rows' directions (`rows`) leaves the KKT system of an
//! equality-constrained OCP with stage Hessians `H̃_k = H_k + Σ w a aᵀ` and gradients
//! `q̃ = r_d + Σ γ a` (block diagonal, because every row involves one stage), which the
//! Riccati recursion (`crate::riccati`) solves in `O(N (NX+NU)³)`. It is factorised once per
//! iteration and reused for the corrector, whose right-hand side only needs the vector
//! sweeps. Each step goes a fraction of the way to the boundary of the positive orthant,
//! and, once the residuals are within their tolerances, no further than the minimum of `μ`
//! along the direction (`Rows::limit_to_complementarity_minimum`; without it Mehrotra's
//! method can cycle).
//! Every residual is evaluated from the iterate (not updated from the steps), so the
//! regularisations of the recursion (`dense::cholesky`'s pivot floor, the equality
//! rows' `δ`) only perturb the Newton directions, never the solution.
//!
//! # Limits
//! The QP must have a positive definite `M_uu = R̄` at every stage (true when each control
//! is penalised or bounded, and whenever the reduced Hessian is positive definite: the
//! Hessian blocks themselves may be indefinite); otherwise the solve reports
//! [`QpStatus::Failed`].
//! Infeasibility is detected from diverging multipliers that approach a Farkas certificate
//! (`Eᵀπ + Σ a (Σσλ + η) ≈ 0`, `rᵀπ + bᵀλ + eᵀη < 0`), a heuristic rather than clarabel's
//! homogeneous embedding. Bounds count as equal only when they are equal as numbers.

use crate::prelude::*;

use crate::dense;

mod rows;
mod soft;

use crate::clock::Instant;

use self::rows::{norm_inf, Rows, Step};
use super::{QpData, QpError, QpGuess, QpSolution, QpSolver, QpStatus, QpStructure};
use crate::layout::OcpDims;
use crate::model::Model;
use crate::riccati::{Pivots, Recursion, PIVOT_FLOOR};
use crate::shape::{Dynamic, Fixed, Shape};

/// Settings of the Riccati interior-point backend.
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSettings {
    /// Maximum interior-point iterations per QP.
    pub max_iter: u32,
    /// Tolerance on the complementarity `μ = sᵀλ/m`.
    ///
    /// The default `10⁻⁹` (with `tol_feas`) is a decade below the SQP's tightest default
    /// tolerance (`tol_primal = 10⁻⁸`), so the QP's accuracy does not limit the SQP's
    /// convergence test. Against `10⁻¹⁰`, measured along the benchmark loops
    /// (interior-point iterations per full SQP solve, `benches/profile.rs --riccati-tol`):
    /// sinusoid 11.66 → 10.68, square 20.10 → 17.40, ch. 4 robot 1.69 → 1.46 (SQP
    /// iterations 1.38 → 1.25); per real-time iteration on the sinusoid 9.93 → 9.09; the
    /// closed loops' Σ V_N changed by at most 5·10⁻¹³ relative in the full solves. At
    /// `10⁻¹⁰` the recursion also lost positive definiteness near the solution of one
    /// chapter-3 closed loop (N = 20, λ = 0.05, step 63).
    pub tol_gap: f64,
    /// Tolerance on the residuals `r_d`, `r_e`, `r_i`, `r_q`, relative to `1 +` the data's
    /// norm (default `10⁻⁹`, see `tol_gap`).
    pub tol_feas: f64,
    /// Fraction of the distance to the boundary of the positive orthant a step may go,
    /// at least; it is raised to `1 − μ` once `μ` is smaller than `1 − step_fraction`.
    pub step_fraction: f64,
    /// Dual regularisation `δ` of the equality rows (bounds or constraints with
    /// `lower = upper`), relative to `1 +` the largest diagonal entry of the Hessian: the
    /// rows weigh `1/δ` in the Newton system. Smaller is closer to an exact Newton step
    /// (fewer iterations for the equalities to settle), larger keeps the recursion better
    /// conditioned.
    pub equality_regularization: f64,
    /// Start from the multipliers offered by [`QpSolver::warm_start`] (the SQP's current
    /// ones) instead of the cold least-squares start, when they are not all zero.
    pub warm_start: bool,
    /// Interior-point iterations a warm start may take before the solve gives it up for
    /// the cold start (at most `max_iter`). A guess can leave the method badly centred:
    /// on the sinusoid's real-time iterations a few warm starts cycled (`μ` rising and
    /// falling around `10⁻⁴`, steps alternating between `0.01` and `0.5`) until the
    /// iteration limit, while every warm start that converges there takes at most ~60
    /// iterations and almost all fewer than 25.
    pub warm_start_max_iter: u32,
    /// The floor of a warm start: slacks and multipliers start with `sλ ≥ floor²`, slacks
    /// at least at `floor` where the guessed multiplier is below it, multipliers at least
    /// at `floor²/s` (see `Rows::warm_start`). A guess from the SQP is nearly the QP's
    /// solution (the previous iteration's, or the previous sample's shifted): starting
    /// its active slacks and inactive multipliers that close to zero saves most
    /// interior-point iterations. Measured along the benchmark loops, floor `10⁻²` →
    /// `10⁻⁶`, interior-point iterations per full SQP solve (with the lower limit on
    /// multipliers only): holonomic 4.8 → 2.9, ch. 4 robot 3.1 → 1.7, sinusoid 17.3 →
    /// 11.8, square 24.6 → 20.0, Newton–Euler arm 3.6 → 2.0, Lagrangian arm 8.1 → 4.1; per
    /// real-time iteration (with the symmetric limits of `Rows::warm_start`; with the
    /// multipliers' limit alone `10⁻⁶` had cost iterations there, 12.4 → 18.9 on the
    /// sinusoid): sinusoid 4.90 → 2.93, square 11.93 → 9.80, holonomic 2.08 → 1.10, ch. 4
    /// reduced 2.17 → 1.10, ch. 4 robot 2.29 → 1.18, free orientation 2.54 → 1.44,
    /// Newton–Euler arm 2.35 → 1.42, Lagrangian arm 2.07 → 1.07, with Σ V_N along the
    /// loops unchanged to 10⁻⁸ relative.
    pub warm_start_floor: f64,
    /// Re-centre a warm start that has stalled: once per solve, when a step is shorter
    /// than `0.1` right after one shorter than `0.5`, every slack and multiplier is raised
    /// to the iterate's largest relative residual (clamped to `[10⁻⁶, 1]`), keeping `y`
    /// and `π`. A guess whose slacks and multipliers sit on the boundary
    /// (`sλ = floor²`) while the new QP's residuals are of order one cannot move: its
    /// steps shrink to `10⁻⁷…10⁻¹³` for many iterations. A warm start whose short first
    /// step is followed by a full one (`α₁ ≈ 1`, as after most of the thesis loops' short
    /// first steps) is not touched. Measured (`benches/RESULTS.md`,
    /// "Re-centring a stalled warm start"): along the zoo's real-time iterations, QP
    /// iterations per step mean / worst, cart-pole 2.31 / 20 → 1.88 / 11, unicycle 3.29 /
    /// 30 → 2.55 / 15, quadrotor 1.17 / 14 → 1.10 / 7, chains and CSTR unchanged; along the
    /// thesis loops, per real-time iteration, holonomic 1.10 / 14 → 1.08 / 8, sinusoid
    /// 3.11 / 42 → 2.36 / 42, square 10.28 / 53 → 10.47 / 42, and per full solve sinusoid
    /// 2.56 → 2.47, square 11.48 / 81 → 12.32 / 75 (the one loop that takes more), with
    /// the same SQP iterations and Σ V_N to 10⁻¹¹ relative everywhere.
    pub recentre_stalled_warm_start: bool,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_gap: 1e-9,
            tol_feas: 1e-9,
            step_fraction: 0.995,
            equality_regularization: 1e-9,
            warm_start: true,
            warm_start_max_iter: 30,
            warm_start_floor: 1e-6,
            recentre_stalled_warm_start: true,
        }
    }
}

/// The Riccati interior-point backend; see the [module documentation](self).
#[derive(Clone, Debug)]
pub struct RiccatiQp {
    d: OcpDims,
    settings: RiccatiSettings,
    rows: Rows,
    recursion: Recursion,
    // Problem data (copied from `QpData` on update).
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    jacobian: Vec<f64>,
    residual: Vec<f64>,
    // Iterate, residuals and Newton directions of the stage variables and dynamics.
    y: Vec<f64>,
    pi: Vec<f64>,
    r_d: Vec<f64>,
    r_e: Vec<f64>,
    dy: Vec<f64>,
    dpi: Vec<f64>,
    q_tilde: Vec<f64>,
    scale_gradient: f64,
    scale_residual: f64,
    scale_rhs: f64,
    /// Whether `warm_start` left a usable guess for the next solve.
    warm: bool,
    /// [`dynamics_residuals`] for the backend's shape.
    dynamics_residuals: fn(&mut RiccatiQp),
}

/// The residual norms of the current iterate.
#[derive(Clone, Copy, Debug)]
struct Residuals {
    dual: f64,
    dynamics: f64,
    rows: f64,
    mu: f64,
    /// `max(‖λ‖∞, ‖η‖∞)` of the rows' multipliers.
    multiplier_scale: f64,
}

impl Residuals {
    fn finite(&self) -> bool {
        self.dual.is_finite()
            && self.dynamics.is_finite()
            && self.rows.is_finite()
            && self.mu.is_finite()
    }
}

fn hessian_block(d: &OcpDims, k: usize) -> core::ops::Range<usize> {
    let nz2 = d.nz() * d.nz();
    if k < d.horizon {
        OcpDims::block(k, nz2)
    } else {
        d.horizon * nz2..d.horizon * nz2 + d.nx * d.nx
    }
}

impl RiccatiQp {
    /// `r_d = H y + g + Eᵀπ + (rows)`, `r_e = E y − r`, and the rows' residuals
    /// (which set the predictor's `r_c = s∘λ`).
    fn residuals(&mut self) -> Residuals {
        let dynamics = self.dynamics_residuals;
        dynamics(self);
        let rows = self.rows.residuals(&self.y, &mut self.r_d);
        let (ri, rq) = (rows.sides, rows.equalities);
        Residuals {
            dual: norm_inf(&self.r_d).max(rows.soft_dual),
            dynamics: norm_inf(&self.r_e),
            rows: if ri.is_nan() || rq.is_nan() {
                f64::NAN
            } else {
                ri.max(rq)
            },
            mu: rows.mu,
            multiplier_scale: rows.multiplier_scale,
        }
    }

    /// Builds the Newton system for `step` (factorising it for [`Step::Factorize`]) and
    /// solves it into `dy, dpi` and the rows' directions. Returns `false` if a control
    /// block is not positive definite.
    fn newton(&mut self, step: Step) -> bool {
        let d = self.d;
        self.q_tilde.copy_from_slice(&self.r_d);
        self.rows.eliminate(step, &mut self.q_tilde);
        if step == Step::Factorize {
            for k in 0..=d.horizon {
                let ld = if k < d.horizon { d.nz() } else { d.nx };
                let block = self.recursion.block_mut(k);
                block.copy_from_slice(&self.hessian[hessian_block(&d, k)]);
                self.rows.add_weights(k, block, ld);
            }
            if self
                .recursion
                .factor(&self.jacobian, Pivots::Regularize(PIVOT_FLOOR))
                .is_err()
            {
                return false;
            }
        }
        self.recursion.solve(
            &self.jacobian,
            &self.q_tilde,
            &self.r_e,
            &mut self.dy,
            &mut self.dpi,
        );
        self.rows.recover(&self.dy);
        true
    }

    /// `y, π += α (Δy, Δπ)` and the rows' step.
    fn take_step(&mut self, alpha: f64) {
        dense::axpy(alpha, &self.dy, &mut self.y);
        dense::axpy(alpha, &self.dpi, &mut self.pi);
        self.rows.take_step(alpha);
    }

    /// Whether the primal and dual residuals are within `tol_feas` (relative to the data).
    fn feasible(&self, r: &Residuals) -> bool {
        let tol = self.settings.tol_feas;
        r.dual <= tol * self.scale_gradient
            && r.dynamics <= tol * self.scale_residual
            && r.rows <= tol * self.scale_rhs
    }

    fn converged(&self, r: &Residuals) -> bool {
        self.feasible(r) && r.mu <= self.settings.tol_gap
    }

    fn interior_point(&mut self, deadline: Option<Instant>, iterations: &mut u32) -> QpStatus {
        let m = self.rows.sides();
        if self.warm {
            // `π`, `λ`, `η` and `s` were set by `warm_start`.
            self.y.fill(0.0);
        } else if m > 0 && !self.initial_point() {
            return QpStatus::Failed;
        }
        if m == 0 && !self.warm {
            // Without inequalities the QP is a linear system: Newton steps from zero (one
            // if there are no equality rows, a few to settle their regularisation).
            self.y.fill(0.0);
            self.pi.fill(0.0);
            self.rows.unit_start();
        }
        let fraction = self.settings.step_fraction;
        let limit = if self.warm {
            self.settings
                .warm_start_max_iter
                .min(self.settings.max_iter)
        } else {
            self.settings.max_iter
        };
        // The previous step, and whether a stalled warm start has been re-centred (see
        // `RiccatiSettings::recentre_stalled_warm_start`).
        let mut previous_alpha = 1.0f64;
        let mut recentred = !(self.warm && self.settings.recentre_stalled_warm_start);
        for it in 0..limit {
            let r = self.residuals();
            if !r.finite() {
                return QpStatus::Failed;
            }
            if self.converged(&r) {
                return QpStatus::Solved;
            }
            if self.looks_infeasible(r.multiplier_scale) {
                return QpStatus::Infeasible;
            }
            if deadline.is_some_and(|t| Instant::now() >= t) {
                return QpStatus::MaxTime;
            }
            *iterations = it + 1;
            if m == 0 {
                if !self.newton(Step::Factorize) {
                    return QpStatus::Failed;
                }
                self.take_step(1.0);
                continue;
            }

            // Predictor (affine scaling): r_c = s∘λ (set by `residuals`).
            if !self.newton(Step::Factorize) {
                return QpStatus::Failed;
            }
            let alpha = self.rows.max_step();
            let sigma = (self.rows.mu_after(alpha) / r.mu).powi(3).clamp(0.0, 1.0);

            // Corrector: r_c = s∘λ + Δs_aff∘Δλ_aff − σμ, with the same factorisation.
            if !self.newton(Step::Correct(sigma * r.mu)) {
                return QpStatus::Failed;
            }
            // The fraction to the boundary tends to one with `μ` (Mehrotra's heuristic):
            // a fixed `0.995` caps the reduction of the residuals at about 200 per
            // iteration, which near the solution costs iterations that a longer step
            // saves (measured along the benchmark loops: QP iterations per full SQP
            // solve 7.5 -> 4.8 on the holonomic robot, 19.4 -> 9.2 on the Lagrangian arm).
            let alpha = (fraction.max(1.0 - r.mu) * self.rows.max_step()).min(1.0);
            // Once the residuals are within their tolerances, no further than the minimum
            // of `μ` along the direction (see `Rows::limit_to_complementarity_minimum`:
            // without it Mehrotra's method can cycle on a QP whose Hessian is small
            // against its barrier terms, as on 43 of the 600 cold solves from the CSTR
            // estimate's samples at k = 3, 4, 5). Only then: cutting every step at the
            // minimum also solves those, but costs iterations along the benchmark loops
            // (`benches/profile.rs`, interior-point iterations per full solve / per
            // real-time iteration: sinusoid 2.56 → 2.82 / 3.11 → 3.14, square 11.47 →
            // 12.51 / 9.84 → 10.44, ch. 4 robot with free orientation 1.94 → 2.06 / 1.44 →
            // 1.54, Newton–Euler arm 1.42 → 1.57 per real-time iteration), where cutting
            // once feasible changes only the square's full solves, 11.47 → 11.44, with
            // Σ V_N equal to 2·10⁻¹⁶ relative (benches/RESULTS.md).
            let alpha = if self.feasible(&r) {
                self.rows.limit_to_complementarity_minimum(alpha)
            } else {
                alpha
            };
            self.take_step(alpha);
            if !recentred && it >= 1 && alpha < 0.1 && previous_alpha < 0.5 {
                recentred = true;
                self.recentre();
            }
            previous_alpha = alpha;
        }
        // The last step may have converged.
        let r = self.residuals();
        if r.finite() && self.converged(&r) {
            return QpStatus::Solved;
        }
        QpStatus::Failed
    }

    /// Re-centres a stalled warm start (see
    /// `RiccatiSettings::recentre_stalled_warm_start`): every hard side's slack and
    /// multiplier is raised to the largest relative residual at the iterate, clamped to
    /// `[10⁻⁶, 1]`, so that the complementarity is no longer far below the infeasibility.
    fn recentre(&mut self) {
        let r = self.residuals();
        let residual = (r.dual / self.scale_gradient)
            .max(r.dynamics / self.scale_residual)
            .max(r.rows / self.scale_rhs);
        if residual.is_finite() {
            self.rows.raise_to(residual.clamp(1e-6, 1.0));
        }
    }

    /// The starting point of CVXOPT's `coneqp`: `y` minimises `½yᵀHy + gᵀy + ½‖Cy − b‖²`
    /// subject to `E y = r` and the equality rows (one Newton solve with unit weights), the
    /// slacks and multipliers are `s = b − Cy` and `λ = Cy − b`, each shifted into the
    /// positive orthant (by `1 − min` when its minimum is not positive). Compared with the
    /// trivial start `y = 0, λ = 1, s = max(b, 1)` this saves about a fifth of the
    /// iterations on the path-following benchmark and costs a tenth on the holonomic one
    /// (measured by iteration counts along the benchmark closed loops). Returns `false` if
    /// the solve fails.
    fn initial_point(&mut self) -> bool {
        self.y.fill(0.0);
        self.pi.fill(0.0);
        self.rows.unit_start();
        // With y = 0, λ = s = 1 and r_c = 2 the Newton system's gradient is g − Cᵀb.
        self.residuals();
        self.rows.set_complementarity(2.0);
        if !self.newton(Step::Factorize) {
            return false;
        }
        self.y.copy_from_slice(&self.dy);
        self.pi.copy_from_slice(&self.dpi);
        self.rows.finish_start(&self.y);
        true
    }

    /// Farkas test on the current (diverging) multipliers: `(π, λ, η)/scale` nearly
    /// satisfies `Eᵀπ + Σ a (Σσλ + η) = 0` with `rᵀπ + bᵀλ + eᵀη < 0`, which proves the
    /// constraints inconsistent.
    /// `multiplier_scale` is the rows' `max(‖λ‖∞, ‖η‖∞)`.
    fn looks_infeasible(&self, multiplier_scale: f64) -> bool {
        let scale = multiplier_scale.max(norm_inf(&self.pi));
        if scale < 1e6 {
            return false;
        }
        // Eᵀπ + (rows) = r_d − H y − g; its size relative to the multipliers.
        let d = self.d;
        let mut worst = 0.0f64;
        for k in 0..=d.horizon {
            let y = if k < d.horizon { d.z(k) } else { d.x(k) };
            let n = y.len();
            let h = &self.hessian[hessian_block(&d, k)];
            for i in 0..n {
                let hy = self.gradient[y.start + i]
                    + (0..n)
                        .map(|j| h[i + j * n] * self.y[y.start + j])
                        .sum::<f64>();
                worst = worst.max((self.r_d[y.start + i] - hy).abs());
            }
        }
        let farkas = dense::dot(&self.residual, &self.pi) + self.rows.farkas_value();
        worst <= 1e-6 * scale && farkas < -1e-6 * scale
    }

    fn fill(&mut self, data: &QpData<'_>) {
        self.hessian.copy_from_slice(data.hessian);
        self.gradient.copy_from_slice(data.gradient);
        self.jacobian.copy_from_slice(data.dynamics_jacobian);
        self.residual.copy_from_slice(data.residual);
        self.rows.fill(&self.d, data);
        let d = self.d;
        let mut diagonal = 0.0f64;
        for k in 0..=d.horizon {
            let n = if k < d.horizon { d.nz() } else { d.nx };
            let h = &self.hessian[hessian_block(&d, k)];
            for i in 0..n {
                diagonal = diagonal.max(h[i + i * n].abs());
            }
        }
        let delta = self.settings.equality_regularization / (1.0 + diagonal);
        self.rows.set_equality_regularization(delta);
        self.scale_gradient = 1.0 + norm_inf(&self.gradient).max(self.rows.soft_weight_scale());
        self.scale_residual = 1.0 + norm_inf(&self.residual);
        self.scale_rhs = self.rows.rhs_scale();
    }
}

impl RiccatiQp {
    /// The backend with kernels for shape `S` (see [`crate::shape`]).
    fn build<S: Shape>(
        s: &QpStructure,
        initial: &QpData<'_>,
        settings: &RiccatiSettings,
    ) -> Result<Self, QpError> {
        for (name, v) in [
            ("tol_gap", settings.tol_gap),
            ("tol_feas", settings.tol_feas),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(QpError(format!("{name} = {v} must be finite and positive")));
            }
        }
        let reg = settings.equality_regularization;
        if !(reg.is_finite() && reg > 0.0 && reg < 1.0) {
            return Err(QpError(format!(
                "equality_regularization = {reg} must lie in (0, 1)"
            )));
        }
        let floor = settings.warm_start_floor;
        if !(floor.is_finite() && floor > 0.0) {
            return Err(QpError(format!(
                "warm_start_floor = {floor} must be finite and positive"
            )));
        }
        if !(settings.step_fraction > 0.0 && settings.step_fraction < 1.0) {
            return Err(QpError("step_fraction must lie in (0, 1)".into()));
        }
        if settings.warm_start_max_iter == 0 {
            return Err(QpError("warm_start_max_iter must be positive".into()));
        }
        if settings.max_iter == 0 {
            return Err(QpError("max_iter must be at least 1".into()));
        }
        let d = s.dims;
        let n = d.n_variables();
        let ne = d.n_equalities();
        let mut qp = Self {
            d,
            settings: settings.clone(),
            rows: Rows::new(s),
            recursion: Recursion::new::<S>(&d),
            hessian: vec![0.0; d.hessian_len()],
            gradient: vec![0.0; n],
            jacobian: vec![0.0; d.horizon * d.nx * d.nz()],
            residual: vec![0.0; ne],
            y: vec![0.0; n],
            pi: vec![0.0; ne],
            r_d: vec![0.0; n],
            r_e: vec![0.0; ne],
            dy: vec![0.0; n],
            dpi: vec![0.0; ne],
            q_tilde: vec![0.0; n],
            scale_gradient: 1.0,
            scale_residual: 1.0,
            scale_rhs: 1.0,
            warm: false,
            dynamics_residuals: dynamics_residuals::<S>,
        };
        qp.fill(initial);
        Ok(qp)
    }
}

/// The stage part of [`RiccatiQp::residuals`] for shape `S`: `r_d = H y + g + Eᵀπ` and
/// `r_e = E y − r`.
fn dynamics_residuals<S: Shape>(qp: &mut RiccatiQp) {
    let d = qp.d;
    let shape = S::of(&d);
    let (n, nx, nz) = (d.horizon, shape.nx(), shape.nz());
    for k in 0..=n {
        let len = if k < n { nz } else { nx };
        let start = k * nz;
        let h = &qp.hessian[k * nz * nz..k * nz * nz + len * len];
        let y = &qp.y[start..start + len];
        let r = &mut qp.r_d[start..start + len];
        r.copy_from_slice(&qp.gradient[start..start + len]);
        dense::add_times(h, y, r, len);
    }
    for i in 0..nx {
        qp.r_d[i] += qp.pi[i];
        qp.r_e[i] = qp.y[i] - qp.residual[i];
    }
    for k in 0..n {
        let jac = &qp.jacobian[OcpDims::block(k, nx * nz)];
        let next = &qp.pi[OcpDims::block(k + 1, nx)];
        let start = k * nz;
        let rz = &mut qp.r_d[start..start + nz + nx];
        for c in 0..nz {
            rz[c] -= dense::dot(&jac[c * nx..(c + 1) * nx], next);
        }
        for c in 0..nx {
            rz[nz + c] += next[c];
        }
        let re = &mut qp.r_e[OcpDims::block(k + 1, nx)];
        let y = &qp.y[start..start + nz + nx];
        let r = &qp.residual[OcpDims::block(k + 1, nx)];
        for c in 0..nx {
            re[c] = y[nz + c] - r[c];
        }
        for c in 0..nz {
            dense::axpy(-y[c], &jac[c * nx..(c + 1) * nx], re);
        }
    }
}

impl QpSolver for RiccatiQp {
    type Settings = RiccatiSettings;

    /// Only the `M_uu` blocks of the recursion are factorised; the rows add positive
    /// semidefinite weights to them, so a QP with a positive definite reduced Hessian
    /// never fails here, whatever the inertia of its blocks.
    const CONVEX_BLOCKS_REQUIRED: bool = false;

    fn new(
        s: &QpStructure,
        initial: &QpData<'_>,
        settings: &RiccatiSettings,
    ) -> Result<Self, QpError> {
        Self::build::<Dynamic>(s, initial, settings)
    }

    fn for_model<M: Model>(
        s: &QpStructure,
        initial: &QpData<'_>,
        settings: &RiccatiSettings,
    ) -> Result<Self, QpError> {
        if (s.dims.nx, s.dims.nu) != (M::NX, M::NU) {
            return Err(QpError(format!(
                "the QP has NX = {}, NU = {} but model {} has NX = {}, NU = {}",
                s.dims.nx,
                s.dims.nu,
                M::NAME,
                M::NX,
                M::NU
            )));
        }
        Self::build::<Fixed<M>>(s, initial, settings)
    }

    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError> {
        self.fill(data);
        if !self.rows.soft_weights_valid() {
            return Err(QpError(
                "soft-constraint weights must be finite and non-negative".into(),
            ));
        }
        self.warm = false;
        Ok(())
    }

    fn warm_start(&mut self, guess: &QpGuess<'_>) {
        if !self.settings.warm_start {
            return;
        }
        let informative = self.rows.warm_start(
            guess.bounds,
            guess.path,
            guess.terminal,
            self.settings.warm_start_floor,
        );
        self.warm = informative && guess.equality.iter().all(|v| v.is_finite());
        if self.warm {
            self.pi.copy_from_slice(guess.equality);
        }
    }

    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError> {
        self.residual[..self.d.nx].copy_from_slice(r0);
        self.scale_residual = 1.0 + norm_inf(&self.residual);
        Ok(())
    }

    fn solve(&mut self, deadline: Option<Instant>, out: &mut QpSolution) -> QpStatus {
        out.iterations = 0;
        out.gap = 0.0;
        let mut status = self.interior_point(deadline, &mut out.iterations);
        if self.warm && status == QpStatus::Failed {
            // A guess far from the solution can stall the method (its slacks and
            // multipliers are badly centred); the cold start is the robust fallback.
            self.warm = false;
            let mut more = 0;
            status = self.interior_point(deadline, &mut more);
            out.iterations += more;
        }
        if status != QpStatus::Solved {
            return status;
        }
        if !(self.y.iter().chain(&self.pi).all(|v| v.is_finite()) && self.rows.finite()) {
            return QpStatus::Failed;
        }
        out.gap = self.rows.mu() * self.rows.pairs() as f64;
        out.step.copy_from_slice(&self.y);
        out.equality.copy_from_slice(&self.pi);
        out.bounds.fill(0.0);
        out.path.fill(0.0);
        out.terminal.fill(0.0);
        self.rows
            .output(&mut out.bounds, &mut out.path, &mut out.terminal);
        status
    }
}
