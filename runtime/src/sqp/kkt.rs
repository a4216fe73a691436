//! Constraint violation (for the merit function) and KKT residuals (for termination).
//!
//! With equality constraints `c(w) = 0` — the initial condition `x_0 − x̂` and the
//! defects `x_{k+1} − f(x_k, u_k)` — and two-sided inequalities `lo ≤ h(w) ≤ hi` — the
//! variable bounds, `g(x_k, u_k)` and `g_T(x_N)` — the Lagrangian is
//! `L = J + λᵀc + Σ ν_i h_i` with signed `ν` (see [`crate::qp`]).

use crate::layout::OcpDims;
use crate::solution::KktResiduals;

use super::evaluation::{Linearization, Values};
use super::iterate::{Bounds, Iterate};

/// `(ℓ1 norm, ∞ norm)` of the constraint violation at `w`, given the model values there.
/// The initial condition `x_0 = x̂` is counted only when `x0` is given.
pub fn violation(d: &OcpDims, w: &[f64], x0: Option<&[f64]>, v: &Values, b: &Bounds) -> (f64, f64) {
    let mut l1 = 0.0;
    let mut linf = 0.0f64;
    let mut add = |e: f64| {
        l1 += e;
        linf = linf.max(e);
    };
    if let Some(x0) = x0 {
        for (x, xh) in w[d.x(0)].iter().zip(x0) {
            add((x - xh).abs());
        }
    }
    for k in 0..d.horizon {
        let f = &v.dynamics[OcpDims::block(k, d.nx)];
        for (fi, xi) in f.iter().zip(&w[d.x(k + 1)]) {
            add((fi - xi).abs());
        }
    }
    for ((x, lo), hi) in w.iter().zip(&b.lower).zip(&b.upper) {
        add(outside(*x, *lo, *hi));
    }
    for ((g, lo), hi) in v.constraints.iter().zip(&b.path_lower).zip(&b.path_upper) {
        add(outside(*g, *lo, *hi));
    }
    for ((g, lo), hi) in v
        .terminal_constraints
        .iter()
        .zip(&b.terminal_lower)
        .zip(&b.terminal_upper)
    {
        add(outside(*g, *lo, *hi));
    }
    (l1, linf)
}

/// Distance of `x` from `[lo, hi]`.
fn outside(x: f64, lo: f64, hi: f64) -> f64 {
    (lo - x).max(x - hi).max(0.0)
}

/// `|ν| · |slack of the active side|`, zero for sides that do not exist.
fn complementarity(nu: f64, x: f64, lo: f64, hi: f64) -> f64 {
    if nu > 0.0 && hi.is_finite() {
        nu * (hi - x).abs()
    } else if nu < 0.0 && lo.is_finite() {
        -nu * (x - lo).abs()
    } else {
        0.0
    }
}

/// KKT residuals at the linearised iterate. Also sets `λ_0` (whose only role is to make
/// `∇_{x_0} L` vanish) to `−∇_{x_0}(L − λ_0ᵀx_0)`, i.e. `λ_0 = −∇V_N(x̂)` at a solution.
/// `grad` is scratch space of `w`'s length.
pub fn residuals(
    d: &OcpDims,
    it: &mut Iterate,
    x0: Option<&[f64]>,
    lin: &Linearization,
    b: &Bounds,
    grad: &mut [f64],
) -> KktResiduals {
    let (nx, nz, ng, ngt) = (d.nx, d.nz(), d.ng, d.ngt);
    // ∇L = ∇J + Σ_k (e_{x_{k+1}} − [A_k B_k]ᵀ) λ_{k+1} + Σ G_kᵀν_k + G_Tᵀν_T + ν_bounds.
    grad.copy_from_slice(&lin.gradient);
    for (g, nu) in grad.iter_mut().zip(&it.bounds) {
        *g += nu;
    }
    for k in 0..d.horizon {
        let lambda = &it.equality[OcpDims::block(k + 1, nx)];
        for (g, l) in grad[d.x(k + 1)].iter_mut().zip(lambda) {
            *g += l;
        }
        let jac = &lin.dynamics_jacobian[OcpDims::block(k, nx * nz)];
        let gjac = &lin.constraints_jacobian[OcpDims::block(k, ng * nz)];
        let nu = &it.path[OcpDims::block(k, ng)];
        let gz = &mut grad[d.z(k)];
        for (c, gc) in gz.iter_mut().enumerate() {
            let mut s = 0.0;
            for (r, l) in lambda.iter().enumerate() {
                s -= jac[r + c * nx] * l;
            }
            for (r, n) in nu.iter().enumerate() {
                s += gjac[r + c * ng] * n;
            }
            *gc += s;
        }
    }
    let gn = &mut grad[d.x(d.horizon)];
    for (c, gc) in gn.iter_mut().enumerate() {
        for (r, n) in it.terminal.iter().enumerate() {
            *gc += lin.terminal_jacobian[r + c * ngt] * n;
        }
    }
    for (l, g) in it.equality[..nx].iter_mut().zip(&grad[..nx]) {
        *l = -g;
    }
    let stationarity = grad[nx..].iter().fold(0.0f64, |m, g| m.max(g.abs()));

    let (_, primal_feasibility) = violation(d, &it.w, x0, &lin.values, b);

    let mut comp = 0.0f64;
    for (((nu, x), lo), hi) in it.bounds.iter().zip(&it.w).zip(&b.lower).zip(&b.upper) {
        comp = comp.max(complementarity(*nu, *x, *lo, *hi));
    }
    for (((nu, g), lo), hi) in it
        .path
        .iter()
        .zip(&lin.values.constraints)
        .zip(&b.path_lower)
        .zip(&b.path_upper)
    {
        comp = comp.max(complementarity(*nu, *g, *lo, *hi));
    }
    for (((nu, g), lo), hi) in it
        .terminal
        .iter()
        .zip(&lin.values.terminal_constraints)
        .zip(&b.terminal_lower)
        .zip(&b.terminal_upper)
    {
        comp = comp.max(complementarity(*nu, *g, *lo, *hi));
    }
    KktResiduals {
        stationarity,
        primal_feasibility,
        complementarity: comp,
    }
}
