//! The QP of the first SQP iteration of a warm-started solve, built outside the solver so
//! that a backend can be timed on it alone.
//!
//! After solve `n` of a recorded loop, the next solve starts from the previous primal-dual
//! solution shifted by one stage as the scenario's settings say
//! ([`nmpc::WarmStart::ShiftPropagate`]: the last control duplicated, the last state
//! `f(x_{N−1}, u_{N−1})`; or [`nmpc::WarmStart::ShiftRepeatPenultimate`]), with `x_0 = x̂ = x(n+1)` and the
//! iterate projected onto the bounds; its first QP is the linearisation there (see
//! `nmpc::qp` for the problem):
//!
//! ```text
//! H_k = ∇²(ℓ_k − λ_{k+1}ᵀ f_k + ν_kᵀ g_k), fixed variables decoupled, convexified per
//!       component of its pattern, where the backend takes the reduced-Hessian test
//!       (`nmpc::sqp::ReducedHessian`) only from its first failing stage on (and the
//!       earlier stages if it still fails),
//! g = ∇ℓ, [A_k | B_k] = ∂f_k/∂(x, u), r_0 = 0, r_{k+1} = f_k − x_{k+1},
//! bounds and constraint bounds relative to the iterate.
//! ```
//!
//! This module rebuilds that QP from the public API (model kernels, `linalg`, the
//! components of `nmpc::sqp::Components`, the reduced-Hessian test), following the solver's
//! conventions; it differs
//! from the solver's own QP only where the solver sanitises multipliers of absent bound
//! sides (which do not enter the QP).

use nmpc::layout::OcpDims;
use nmpc::linalg::{is_positive_definite, reconstruct, symmetric_eigen};
use nmpc::qp::{QpData, QpSolution, QpStructure};
use nmpc::sqp::{decouple_fixed, Components, ReducedHessian};
use nmpc::{
    HessianApproximation, Model, Ocp, QpSolver, Regularization, Solution, SqpSettings,
    StageDerivatives, TerminalDerivatives, WarmStart,
};

/// Owned values of one QP (see [`QpData`] for the meaning of each field).
#[derive(Clone, Debug)]
pub struct OwnedQp {
    /// Structure for the backend's constructor.
    pub structure: QpStructure,
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    dynamics_jacobian: Vec<f64>,
    residual: Vec<f64>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    path_jacobian: Vec<f64>,
    path_lower: Vec<f64>,
    path_upper: Vec<f64>,
    terminal_jacobian: Vec<f64>,
    terminal_lower: Vec<f64>,
    terminal_upper: Vec<f64>,
    /// The soft-constraint weights per constraint row (`ocp.soft_weights()`).
    soft: [Vec<f64>; 4],
}

impl OwnedQp {
    /// The values as a [`QpData`].
    pub fn data(&self) -> QpData<'_> {
        QpData {
            hessian: &self.hessian,
            gradient: &self.gradient,
            dynamics_jacobian: &self.dynamics_jacobian,
            residual: &self.residual,
            lower: &self.lower,
            upper: &self.upper,
            path_jacobian: &self.path_jacobian,
            path_lower: &self.path_lower,
            path_upper: &self.path_upper,
            terminal_jacobian: &self.terminal_jacobian,
            terminal_lower: &self.terminal_lower,
            terminal_upper: &self.terminal_upper,
            soft_l1_lower: &self.soft[0],
            soft_l1_upper: &self.soft[1],
            soft_l2_lower: &self.soft[2],
            soft_l2_upper: &self.soft[3],
        }
    }

    /// Zeroed solution storage of the QP's size.
    pub fn solution(&self) -> QpSolution {
        QpSolution::new(&self.structure.dims)
    }
}

/// Convexifies one symmetric `n × n` block in place as the solver does
/// ([`Regularization`]): per connected component of the pattern, untouched if positive
/// (semi)definite, else rebuilt from its eigen-decomposition with modified eigenvalues.
fn convexify(block: &mut [f64], n: usize, components: &Components, s: &SqpSettings) {
    if s.regularization == Regularization::None {
        return;
    }
    for members in components.iter() {
        let m = members.len();
        let mut sub = vec![0.0; m * m];
        for (j, &gj) in members.iter().enumerate() {
            for (i, &gi) in members.iter().enumerate() {
                sub[i + j * m] = block[gi + gj * n];
            }
        }
        let mut scratch = vec![0.0; m * m];
        if is_positive_definite(&sub, m, &mut scratch) {
            continue;
        }
        let (mut v, mut lambda, mut work) = (vec![0.0; m * m], vec![0.0; m], vec![0.0; m]);
        if !symmetric_eigen(&sub, m, &mut v, &mut lambda, &mut work) {
            continue;
        }
        let scale = sub.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        if lambda.iter().all(|&l| l >= -64.0 * f64::EPSILON * scale) {
            continue;
        }
        for l in &mut lambda {
            *l = match s.regularization {
                Regularization::Mirror => l.abs().max(s.min_eigenvalue),
                Regularization::Clip => l.max(s.min_eigenvalue),
                Regularization::None => *l,
            };
        }
        reconstruct(&v, &lambda, m, &mut scratch);
        for (j, &gj) in members.iter().enumerate() {
            for (i, &gi) in members.iter().enumerate() {
                block[gi + gj * n] = scratch[i + j * m];
            }
        }
    }
}

/// `bound − value` for finite bounds, the bound itself otherwise.
fn relative(bound: &[f64], value: &[f64]) -> Vec<f64> {
    bound
        .iter()
        .zip(value)
        .map(|(b, v)| if b.is_finite() { b - v } else { *b })
        .collect()
}

/// The first QP of the solve from `x_hat` that follows `previous` (the solution of the
/// previous solve) on `ocp` (with the parameters of the new solve), as the solver builds
/// it for backend `Q`; see the module docs.
pub fn first_qp<M: Model, Q: QpSolver>(
    ocp: &Ocp<M>,
    settings: &SqpSettings,
    previous: &Solution<'_>,
    x_hat: &[f64],
) -> OwnedQp {
    let d: OcpDims = ocp.dims();
    let (nx, nu, nz, ng, n) = (d.nx, d.nu, d.nz(), d.ng, d.horizon);
    let (model, dt) = (ocp.model(), ocp.interval());

    // The shifted primal iterate, x_0 = x̂, projected onto the bounds. New stage k takes
    // the control and the multipliers of old stage `src(k)`; the states from
    // `propagated` on are propagated through the model (the old x_N where that fails).
    let repeat = match settings.warm_start {
        WarmStart::ShiftPropagate => false,
        WarmStart::ShiftRepeatPenultimate => n >= 2,
        other => panic!("first_qp rebuilds the shift warm starts only, not {other:?}"),
    };
    let src = |k: usize| {
        if repeat && k + 2 >= n {
            k
        } else {
            (k + 1).min(n - 1)
        }
    };
    let propagated = if repeat { n - 1 } else { n };
    let mut w = vec![0.0; d.n_variables()];
    for k in 0..n {
        w[d.u(k)].copy_from_slice(previous.u(src(k)));
        if k < propagated {
            w[d.x(k)].copy_from_slice(previous.x(k + 1));
        }
    }
    let mut next = vec![0.0; nx];
    for k in propagated..=n {
        model.dynamics(
            &w[d.x(k - 1)],
            &w[d.u(k - 1)],
            ocp.stage_params_of(k - 1),
            dt,
            &mut next,
        );
        if next.iter().all(|v| v.is_finite()) {
            w[d.x(k)].copy_from_slice(&next);
        } else {
            w[d.x(k)].copy_from_slice(previous.x(n));
        }
    }
    w[d.x(0)].copy_from_slice(x_hat);
    let mut lower = vec![f64::NEG_INFINITY; d.n_variables()];
    let mut upper = vec![f64::INFINITY; d.n_variables()];
    for k in 0..=n {
        let (lo, hi) = ocp.state_bounds_of(k);
        lower[d.x(k)].copy_from_slice(lo);
        upper[d.x(k)].copy_from_slice(hi);
        if k < n {
            let (lo, hi) = ocp.control_bounds_of(k);
            lower[d.u(k)].copy_from_slice(lo);
            upper[d.u(k)].copy_from_slice(hi);
        }
    }
    for ((v, lo), hi) in w.iter_mut().zip(&lower).zip(&upper) {
        *v = v.clamp(*lo, *hi);
    }

    // Shifted multipliers: λ_{k+1} and ν_k of stage k come from stage `src(k)`; the
    // terminal ones stay.
    let exact = settings.hessian == HessianApproximation::Exact;
    let m = previous.multipliers;
    let mut hessian = vec![0.0; d.hessian_len()];
    let mut gradient = vec![0.0; d.n_variables()];
    let mut dynamics_jacobian = vec![0.0; n * nx * nz];
    let mut path_jacobian = vec![0.0; n * ng * nz];
    let mut dynamics = vec![0.0; n * nx];
    let mut constraints = vec![0.0; n * ng];
    for k in 0..n {
        let src = src(k);
        let mu: Vec<f64> = m
            .dynamics(src)
            .iter()
            .map(|l| if exact { -l } else { 0.0 })
            .collect();
        let nu_k: Vec<f64> = if exact {
            m.path(src).to_vec()
        } else {
            vec![0.0; ng]
        };
        let z = w[d.z(k)].to_vec();
        model.stage_derivatives(
            &z[..nx],
            &z[nx..nx + nu],
            ocp.stage_params_of(k),
            dt,
            1.0,
            &mu,
            &nu_k,
            StageDerivatives {
                dynamics: &mut dynamics[OcpDims::block(k, nx)],
                dynamics_jacobian: &mut dynamics_jacobian[OcpDims::block(k, nx * nz)],
                cost_gradient: &mut gradient[d.z(k)],
                constraints: &mut constraints[OcpDims::block(k, ng)],
                constraints_jacobian: &mut path_jacobian[OcpDims::block(k, ng * nz)],
                lagrangian_hessian: &mut hessian[OcpDims::block(k, nz * nz)],
            },
        );
    }
    let mut terminal_constraints = vec![0.0; d.ngt];
    let mut terminal_jacobian = vec![0.0; d.ngt * nx];
    let nu_t: Vec<f64> = if exact {
        m.terminal().to_vec()
    } else {
        vec![0.0; d.ngt]
    };
    let x_n = w[d.x(n)].to_vec();
    model.terminal_derivatives(
        &x_n,
        ocp.stage_params_of(n),
        1.0,
        &nu_t,
        TerminalDerivatives {
            cost_gradient: &mut gradient[d.x(n)],
            constraints: &mut terminal_constraints,
            constraints_jacobian: &mut terminal_jacobian,
            lagrangian_hessian: &mut hessian[n * nz * nz..],
        },
    );

    // Variables fixed by equal bounds lose their couplings (diagonal |H_ii|).
    let fixed = |i: usize| lower[i] == upper[i];
    for k in 0..=n {
        let (block, m) = if k < n {
            (&mut hessian[OcpDims::block(k, nz * nz)], nz)
        } else {
            (&mut hessian[n * nz * nz..], nx)
        };
        decouple_fixed(block, m, |i| fixed(k * nz + i));
    }
    let stage_components = Components::of(&M::LAGRANGIAN_HESSIAN_SPARSITY, nz);
    let terminal_components = Components::of(&M::TERMINAL_LAGRANGIAN_HESSIAN_SPARSITY, nx);
    // Blocks `k ∈ range` (`k = N`: the terminal one), as the solver convexifies them.
    let convexify_blocks = |range: std::ops::Range<usize>, hessian: &mut [f64]| {
        for k in range {
            if k < n {
                let block = &mut hessian[OcpDims::block(k, nz * nz)];
                convexify(block, nz, &stage_components, settings);
            } else {
                convexify(
                    &mut hessian[n * nz * nz..],
                    nx,
                    &terminal_components,
                    settings,
                );
            }
        }
    };
    let test = settings.regularization != Regularization::None
        && settings.reduced_hessian_test
        && !Q::CONVEX_BLOCKS_REQUIRED;
    if test {
        ReducedHessian::new(&d).convexify_where_needed(
            &mut hessian,
            &dynamics_jacobian,
            fixed,
            settings.min_eigenvalue,
            convexify_blocks,
        );
    } else {
        convexify_blocks(0..n + 1, &mut hessian);
    }

    let mut residual = vec![0.0; d.n_equalities()];
    for k in 0..n {
        for i in 0..nx {
            residual[(k + 1) * nx + i] = dynamics[k * nx + i] - w[d.x(k + 1)][i];
        }
    }
    let mut path_lower = Vec::new();
    let mut path_upper = Vec::new();
    for k in 0..n {
        let (lo, hi) = ocp.path_bounds_of(k);
        path_lower.extend_from_slice(lo);
        path_upper.extend_from_slice(hi);
    }
    let (terminal_lo, terminal_hi) = ocp.terminal_bounds_of();
    let finite = |v: &[f64]| v.iter().map(|b| b.is_finite()).collect::<Vec<bool>>();
    let pattern = |p: &nmpc::Sparsity, rows: usize, cols: usize, sym: bool| {
        p.entries(rows, cols, sym).collect::<Vec<_>>()
    };
    let structure = QpStructure {
        dims: d,
        stage_hessian: stage_components.closure(),
        terminal_hessian: terminal_components.closure(),
        dynamics_jacobian: pattern(&M::DYNAMICS_JACOBIAN_SPARSITY, nx, nz, false),
        path_jacobian: pattern(&M::PATH_CONSTRAINTS_JACOBIAN_SPARSITY, ng, nz, false),
        terminal_jacobian: pattern(&M::TERMINAL_CONSTRAINTS_JACOBIAN_SPARSITY, d.ngt, nx, false),
        lower_finite: finite(&lower),
        upper_finite: finite(&upper),
        path_lower_finite: finite(&path_lower),
        path_upper_finite: finite(&path_upper),
        terminal_lower_finite: finite(terminal_lo),
        terminal_upper_finite: finite(terminal_hi),
        soft_lower: ocp.soft_weights()[0]
            .iter()
            .map(|w| w.is_finite())
            .collect(),
        soft_upper: ocp.soft_weights()[1]
            .iter()
            .map(|w| w.is_finite())
            .collect(),
    };
    OwnedQp {
        structure,
        hessian,
        gradient,
        dynamics_jacobian,
        residual,
        lower: relative(&lower, &w),
        upper: relative(&upper, &w),
        path_lower: relative(&path_lower, &constraints),
        path_upper: relative(&path_upper, &constraints),
        terminal_jacobian,
        terminal_lower: relative(terminal_lo, &terminal_constraints),
        terminal_upper: relative(terminal_hi, &terminal_constraints),
        path_jacobian,
        soft: ocp.soft_weights().map(<[f64]>::to_vec),
    }
}
