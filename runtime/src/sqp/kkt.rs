//! Constraint violation (for the merit function) and KKT residuals (for termination).
//!
//! With equality constraints `c(w) = 0` — the initial condition `x_0 − x̂` and the
//! defects `x_{k+1} − f(x_k, u_k)` — and two-sided inequalities `lo ≤ h(w) ≤ hi` — the
//! variable bounds, `g(x_k, u_k)` and `g_T(x_N)` — the Lagrangian is
//! `L = J + λᵀc + Σ ν_i h_i` with signed `ν` (see [`crate::qp`]).
//!
//! # Soft sides
//! A soft side `h_i ≤ hi_i + t_i`, `t_i ≥ 0`, with cost `q_i(t) = z_i t + ½ Z_i t²` (see
//! [`crate::ocp`]) has the optimal slack `t_i = max(0, h_i − hi_i)` at every `w`, so the
//! NLP solved is `min J + P` over the hard constraints, `P(w) = Σ_soft q_i(t_i(w))`
//! ([`objective`]); the violation `θ` of the merit function and the filter counts the hard
//! constraints only ([`violation`]). The KKT conditions in `(w, t)` add, per soft side,
//! `∂L/∂t_i = z_i + Z_i t_i − |ν_i| − κ_i = 0` with `κ_i ≥ 0`, `κ_i t_i = 0`: the
//! multiplier is clipped, `|ν_i| ≤ z_i + Z_i t_i`, with equality where the side is
//! violated. [`residuals`] measures them with `κ_i = max(0, z_i + Z_i t_i − |ν_i|)`:
//! `max(0, |ν_i| − z_i − Z_i t_i)` joins the stationarity, `κ_i t_i` and
//! `|ν_i| · max(0, hi_i − h_i)` (the slack of the softened side) the complementarity.

use crate::prelude::*;

use crate::layout::OcpDims;
use crate::ocp::BoundKind;
use crate::solution::{KktResiduals, Side, Violation};

use super::evaluation::{Linearization, Values};
use super::iterate::{Bounds, Iterate};

/// Calls `f(row, value, lower, upper)` for every constraint row ([`OcpDims::n_rows`]):
/// the variables, the path constraints, the terminal constraints.
#[inline]
fn for_each_row(
    d: &OcpDims,
    w: &[f64],
    v: &Values,
    b: &Bounds,
    mut f: impl FnMut(usize, f64, f64, f64),
) {
    let n = w.len();
    for (i, ((x, lo), hi)) in w.iter().zip(&b.lower).zip(&b.upper).enumerate() {
        f(i, *x, *lo, *hi);
    }
    let path = v.constraints.iter().zip(&b.path_lower).zip(&b.path_upper);
    for (i, ((g, lo), hi)) in path.enumerate() {
        f(n + i, *g, *lo, *hi);
    }
    let np = d.horizon * d.ng;
    let terminal = v
        .terminal_constraints
        .iter()
        .zip(&b.terminal_lower)
        .zip(&b.terminal_upper);
    for (i, ((g, lo), hi)) in terminal.enumerate() {
        f(n + np + i, *g, *lo, *hi);
    }
}

/// `z t + ½ Z t²` for the violation `t ≥ 0` of side `upper` of row `row`.
#[inline]
fn penalty(b: &Bounds, row: usize, upper: bool, t: f64) -> f64 {
    let side = usize::from(upper);
    t * (b.soft[side][row] + 0.5 * b.soft[2 + side][row] * t)
}

/// The soft penalty `P(w) = Σ_soft z_i t_i + ½ Z_i t_i²`, `t_i = max(0, violation_i)`.
pub fn soft_penalty(d: &OcpDims, w: &[f64], v: &Values, b: &Bounds) -> f64 {
    let mut p = 0.0;
    if !b.any_soft {
        return p;
    }
    for_each_row(d, w, v, b, |row, x, lo, hi| {
        if b.is_soft(row, false) && lo.is_finite() {
            p += penalty(b, row, false, (lo - x).max(0.0));
        }
        if b.is_soft(row, true) && hi.is_finite() {
            p += penalty(b, row, true, (x - hi).max(0.0));
        }
    });
    p
}

/// The NLP objective `J(w) + P(w)` (model costs and the soft penalty).
pub fn objective(d: &OcpDims, w: &[f64], v: &Values, b: &Bounds) -> f64 {
    v.objective() + soft_penalty(d, w, v, b)
}

/// An upper bound on the directional derivative of the soft penalty `P` at `w` along
/// `step`: `Σ_soft q_i(t_i⁺) − q_i(t_i)`, where `t_i⁺` is the violation of the linearised
/// constraint at the full step (`h_i + ∇h_iᵀΔw`). Each `q_i(max(0, ·))` is convex along
/// the linearised constraint, so its difference quotient over `[0, 1]` bounds the
/// derivative at `0` from above.
pub fn soft_slope(d: &OcpDims, w: &[f64], step: &[f64], lin: &Linearization, b: &Bounds) -> f64 {
    let (nz, ng, ngt) = (d.nz(), d.ng, d.ngt);
    let n = w.len();
    let mut slope = 0.0;
    if !b.any_soft {
        return slope;
    }
    let mut side = |row: usize, x: f64, dx: f64, lo: f64, hi: f64| {
        if b.is_soft(row, false) && lo.is_finite() {
            slope += penalty(b, row, false, (lo - x - dx).max(0.0))
                - penalty(b, row, false, (lo - x).max(0.0));
        }
        if b.is_soft(row, true) && hi.is_finite() {
            slope += penalty(b, row, true, (x + dx - hi).max(0.0))
                - penalty(b, row, true, (x - hi).max(0.0));
        }
    };
    for i in 0..n {
        if b.is_soft(i, false) || b.is_soft(i, true) {
            side(i, w[i], step[i], b.lower[i], b.upper[i]);
        }
    }
    for k in 0..d.horizon {
        let jac = &lin.constraints_jacobian[OcpDims::block(k, ng * nz)];
        let dz = &step[d.z(k)];
        for j in 0..ng {
            let i = k * ng + j;
            let row = n + i;
            if !(b.is_soft(row, false) || b.is_soft(row, true)) {
                continue;
            }
            let dg: f64 = (0..nz).map(|c| jac[j + c * ng] * dz[c]).sum();
            let g = lin.values.constraints[i];
            side(row, g, dg, b.path_lower[i], b.path_upper[i]);
        }
    }
    let dx = &step[d.x(d.horizon)];
    for j in 0..ngt {
        let row = n + d.horizon * ng + j;
        if !(b.is_soft(row, false) || b.is_soft(row, true)) {
            continue;
        }
        let dg: f64 = (0..d.nx)
            .map(|c| lin.terminal_jacobian[j + c * ngt] * dx[c])
            .sum();
        let g = lin.values.terminal_constraints[j];
        side(row, g, dg, b.terminal_lower[j], b.terminal_upper[j]);
    }
    slope
}

/// `(ℓ1 norm, ∞ norm)` of the violation of the *hard* constraints at `w`, given the model
/// values there (soft sides are priced by [`soft_penalty`] instead).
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
    for_each_row(d, w, v, b, |row, x, lo, hi| {
        let lo = if b.is_soft(row, false) {
            f64::NEG_INFINITY
        } else {
            lo
        };
        let hi = if b.is_soft(row, true) {
            f64::INFINITY
        } else {
            hi
        };
        add(outside(x, lo, hi));
    });
    (l1, linf)
}

/// Distance of `x` from `[lo, hi]`.
fn outside(x: f64, lo: f64, hi: f64) -> f64 {
    (lo - x).max(x - hi).max(0.0)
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
    let mut stationarity = grad[nx..].iter().fold(0.0f64, |m, g| m.max(g.abs()));

    let (_, primal_feasibility) = violation(d, &it.w, x0, &lin.values, b);

    let n = d.n_variables();
    let np = d.horizon * d.ng;
    let mut comp = 0.0f64;
    for_each_row(d, &it.w, &lin.values, b, |row, x, lo, hi| {
        let nu = if row < n {
            it.bounds[row]
        } else if row < n + np {
            it.path[row - n]
        } else {
            it.terminal[row - n - np]
        };
        let upper = nu > 0.0;
        let (bound, slack) = if upper { (hi, hi - x) } else { (lo, x - lo) };
        if nu == 0.0 || !bound.is_finite() {
            return;
        }
        if b.is_soft(row, upper) {
            // The softened side `h ≤ hi + t` with `t = max(0, h − hi)`, and `∂L/∂t`.
            let side = usize::from(upper);
            let t = (-slack).max(0.0);
            let cap = b.soft[side][row] + b.soft[2 + side][row] * t;
            stationarity = stationarity.max(nu.abs() - cap);
            comp = comp
                .max(nu.abs() * slack.max(0.0))
                .max((cap - nu.abs()).max(0.0) * t);
        } else {
            comp = comp.max(nu.abs() * slack.abs());
        }
    });
    KktResiduals {
        stationarity,
        primal_feasibility,
        complementarity: comp,
    }
}

/// The sides of bounds and constraints that `w` violates by more than `tol`, into `out`
/// (cleared first; its capacity, the number of finite sides, is reserved at set-up, so
/// this does not allocate); returns the largest violation of any side.
pub fn violations(
    d: &OcpDims,
    w: &[f64],
    v: &Values,
    b: &Bounds,
    tol: f64,
    out: &mut Vec<Violation>,
) -> f64 {
    out.clear();
    let n = d.n_variables();
    let np = d.horizon * d.ng;
    let nz = d.nz();
    let mut largest = 0.0f64;
    for_each_row(d, w, v, b, |row, x, lo, hi| {
        let (kind, stage, index) = if row < n {
            let (k, i) = (row / nz, row % nz);
            if i < d.nx {
                (BoundKind::State, k, i)
            } else {
                (BoundKind::Control, k, i - d.nx)
            }
        } else if row < n + np {
            (BoundKind::Path, (row - n) / d.ng, (row - n) % d.ng)
        } else {
            (BoundKind::Terminal, 0, row - n - np)
        };
        for (side, amount, upper) in [(Side::Lower, lo - x, false), (Side::Upper, x - hi, true)] {
            if amount.is_nan() || amount <= 0.0 {
                continue;
            }
            largest = largest.max(amount);
            if amount > tol && out.len() < out.capacity() {
                out.push(Violation {
                    kind,
                    stage,
                    index,
                    side,
                    amount,
                    soft: b.is_soft(row, upper),
                });
            }
        }
    });
    largest
}
