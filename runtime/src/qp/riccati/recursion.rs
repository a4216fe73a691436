//! The Riccati recursion: factorisation and solution of the stage-structured Newton
//! system of the interior-point method,
//!
//! ```text
//! min ½ Σ_k Δy_kᵀ H̃_k Δy_k + q̃ᵀΔy   s.t.  Δx_0 = −r_e,0,  Δx_{k+1} = J_k Δz_k − r_e,k+1,
//! ```
//!
//! with `J_k = [A_k | B_k]` and multipliers `Δπ` of the equalities. With `P_{k+1}` and
//! `p_{k+1}` the quadratic and linear terms of the cost-to-go (`P_N = H̃_N`, `p_N = q̃_N`),
//! stage `k` forms
//!
//! ```text
//! M = H̃_k + J_kᵀ P_{k+1} J_k,   t = p_{k+1} − P_{k+1} r_e,k+1,   v = q̃_k + J_kᵀ t,
//! ```
//!
//! factorises the control block `M_uu = L Lᵀ`, and eliminates the controls:
//! `Y = L⁻¹ M_ux`, `P_k = M_xx − YᵀY`, `z = L⁻¹ v_u`, `p_k = v_x − Yᵀ z`. The forward sweep
//! then gives `Δu_k = −L⁻ᵀ(Y Δx_k + z)`, `Δx_{k+1} = J_k Δz_k − r_e,k+1` and
//! `Δπ_k = −(P_k Δx_k + p_k)` (the stationarity of `x_k`). This is the square-root form of
//! `K = −M_uu⁻¹ M_ux`, `P_k = M_xx + M_xu K`: `P_k` is symmetric by construction and no
//! solve for `K` is needed.
//!
//! `M` is built and factorised in place, lower triangle only: one `(NX+NU)²` block per
//! stage, holding `L` in its control block and `Y` below the state columns' diagonal block.
//! The factorisation is done once per interior-point iteration; the predictor and the
//! corrector reuse it through [`Recursion::solve`]. Cost per stage: about
//! `NX²·NZ` (for `P_{k+1} J_k`, less with structural zeros of `J_k`) `+ NX·NZ²/2 + NU³/6 +
//! NU²·NX/2 + NX²·NU/2` multiply-adds.

use crate::prelude::*;

pub use super::dense::Pivots;
use super::dense::{add_times, add_transpose_times, axpy, cholesky, dot, mirror_lower, mul, Lower};
use super::shape::Shape;
use crate::layout::OcpDims;

/// Smallest pivot of the control block's Cholesky factor in the interior-point method,
/// relative to its diagonal entry (see [`Pivots::Regularize`]).
pub const PIVOT_FLOOR: f64 = 1e-13;

/// Storage of the recursion, sized at set-up.
#[derive(Clone, Debug)]
pub struct Recursion {
    d: OcpDims,
    /// `N` blocks `M_k` (`NZ × NZ`).
    m: Vec<f64>,
    /// `N + 1` blocks `P_k` (`NX × NX`, full symmetric after the factorisation).
    p: Vec<f64>,
    /// `N + 1` vectors `p_k`.
    pv: Vec<f64>,
    /// `N` vectors `z_k`.
    z: Vec<f64>,
    /// `N` vectors `1 / L_jj` of the control blocks' factors (see [`Lower`]).
    inverse_diagonal: Vec<f64>,
    /// `P_{k+1} J_k` (`NX × NZ`).
    pj: Vec<f64>,
    t: Vec<f64>,
    v: Vec<f64>,
    kernels: Kernels,
}

/// [`Recursion::solve`]'s signature: `(jac, q, r_e, dy, dpi)`.
type SolveKernel = fn(&mut Recursion, &[f64], &[f64], &[f64], &mut [f64], &mut [f64]);

/// The recursion's kernels, instantiated for one [`Shape`].
#[derive(Clone, Copy)]
struct Kernels {
    factor: fn(&mut Recursion, &[f64], Pivots) -> Result<(), usize>,
    solve: SolveKernel,
}

impl core::fmt::Debug for Kernels {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("Kernels")
    }
}

impl Recursion {
    /// Storage for problems of dimensions `d`, with kernels for shape `S` (which must
    /// agree with `d`).
    pub fn new<S: Shape>(d: &OcpDims) -> Self {
        let (n, nx, nu, nz) = (d.horizon, d.nx, d.nu, d.nz());
        Self {
            d: *d,
            m: vec![0.0; n * nz * nz],
            p: vec![0.0; (n + 1) * nx * nx],
            pv: vec![0.0; (n + 1) * nx],
            z: vec![0.0; n * nu],
            inverse_diagonal: vec![0.0; n * nu],
            pj: vec![0.0; nx * nz],
            t: vec![0.0; nx],
            v: vec![0.0; nz],
            kernels: Kernels {
                factor: factor::<S>,
                solve: solve::<S>,
            },
        }
    }

    /// The block that [`Recursion::factor`] expects to hold the lower triangle of `H̃_k`:
    /// `M_k` (`NZ × NZ`) for `k < N`, `P_N` (`NX × NX`) for `k = N`.
    pub fn block_mut(&mut self, k: usize) -> &mut [f64] {
        let d = &self.d;
        if k < d.horizon {
            &mut self.m[OcpDims::block(k, d.nz() * d.nz())]
        } else {
            &mut self.p[OcpDims::block(k, d.nx * d.nx)]
        }
    }

    /// Backward factorisation with the Jacobians `jac` (`N` blocks `NX × NZ`); the blocks
    /// must hold `H̃_k` (see [`Recursion::block_mut`]). Returns `Err(k)` if stage `k`'s
    /// control block `M_uu,k` is not positive definite (the stages after `k` passed), small
    /// pivots treated as `pivots` says (see [`cholesky`]).
    pub fn factor(&mut self, jac: &[f64], pivots: Pivots) -> Result<(), usize> {
        let factor = self.kernels.factor;
        factor(self, jac, pivots)
    }

    /// Solves the factorised system for the gradient `q` (stacked like `y`) and the
    /// equality residuals `r_e` (`(N+1)·NX`), writing `Δy` and `Δπ`.
    pub fn solve(&mut self, jac: &[f64], q: &[f64], r_e: &[f64], dy: &mut [f64], dpi: &mut [f64]) {
        let solve = self.kernels.solve;
        solve(self, jac, q, r_e, dy, dpi)
    }
}

/// [`Recursion::factor`] for shape `S`.
fn factor<S: Shape>(rec: &mut Recursion, jac: &[f64], pivots: Pivots) -> Result<(), usize> {
    let shape = S::of(&rec.d);
    let (n, nx, nu, nz) = (rec.d.horizon, shape.nx(), shape.nu(), shape.nz());
    mirror_lower(&mut rec.p[OcpDims::block(n, nx * nx)], nx);
    for k in (0..n).rev() {
        let j = &jac[OcpDims::block(k, nx * nz)];
        let (p_head, p_tail) = rec.p.split_at_mut((k + 1) * nx * nx);
        let p_next = &p_tail[..nx * nx];
        let p_k = &mut p_head[k * nx * nx..(k + 1) * nx * nx];
        let mk = &mut rec.m[OcpDims::block(k, nz * nz)];
        let pj = &mut rec.pj[..nx * nz];
        // M += Jᵀ (P J), lower triangle.
        mul(p_next, j, pj, nx, nx);
        for c in 0..nz {
            let pjc = &pj[c * nx..(c + 1) * nx];
            let col = &mut mk[c * nz..(c + 1) * nz];
            for r in c..nz {
                col[r] += dot(&j[r * nx..(r + 1) * nx], pjc);
            }
        }
        let inverse_diagonal = &mut rec.inverse_diagonal[OcpDims::block(k, nu)];
        if !cholesky(mk, nz, nx, nu, pivots, inverse_diagonal) {
            return Err(k);
        }
        // Y = L⁻¹ M_ux in the state columns' control rows; P_k = M_xx − YᵀY.
        let (x_cols, u_cols) = mk.split_at_mut(nx * nz);
        let l = Lower {
            a: u_cols,
            ld: nz,
            start: nx,
            n: nu,
            inverse_diagonal,
        };
        for c in 0..nx {
            l.solve(&mut x_cols[c * nz + nx..(c + 1) * nz]);
        }
        for c in 0..nx {
            let yc = &x_cols[c * nz + nx..(c + 1) * nz];
            for r in c..nx {
                let yr = &x_cols[r * nz + nx..(r + 1) * nz];
                p_k[r + c * nx] = x_cols[r + c * nz] - dot(yr, yc);
            }
        }
        mirror_lower(p_k, nx);
    }
    Ok(())
}

/// [`Recursion::solve`] for shape `S`.
fn solve<S: Shape>(
    rec: &mut Recursion,
    jac: &[f64],
    q: &[f64],
    r_e: &[f64],
    dy: &mut [f64],
    dpi: &mut [f64],
) {
    let d = rec.d;
    let shape = S::of(&d);
    let (n, nx, nu, nz) = (d.horizon, shape.nx(), shape.nu(), shape.nz());
    rec.pv[OcpDims::block(n, nx)].copy_from_slice(&q[n * nz..n * nz + nx]);
    for k in (0..n).rev() {
        let j = &jac[OcpDims::block(k, nx * nz)];
        let mk = &rec.m[OcpDims::block(k, nz * nz)];
        let p_next = &rec.p[OcpDims::block(k + 1, nx * nx)];
        // t = p_{k+1} − P_{k+1} r_e,k+1.
        let t = &mut rec.t[..nx];
        t.copy_from_slice(&rec.pv[OcpDims::block(k + 1, nx)]);
        let e = &r_e[OcpDims::block(k + 1, nx)];
        for c in 0..nx {
            axpy(-e[c], &p_next[c * nx..(c + 1) * nx], t);
        }
        // v = q_k + Jᵀ t, z = L⁻¹ v_u, p_k = v_x − Yᵀ z.
        let v = &mut rec.v[..nz];
        v.copy_from_slice(&q[OcpDims::block(k, nz)]);
        add_transpose_times(j, t, v, nx);
        let z = &mut rec.z[OcpDims::block(k, nu)];
        z.copy_from_slice(&v[nx..]);
        Lower {
            a: mk,
            ld: nz,
            start: nx + nx * nz,
            n: nu,
            inverse_diagonal: &rec.inverse_diagonal[OcpDims::block(k, nu)],
        }
        .solve(z);
        let pk = &mut rec.pv[OcpDims::block(k, nx)];
        for c in 0..nx {
            pk[c] = v[c] - dot(&mk[c * nz + nx..(c + 1) * nz], z);
        }
    }
    for (x, e) in dy[..nx].iter_mut().zip(&r_e[..nx]) {
        *x = -e;
    }
    for k in 0..=n {
        let x0 = k * nz;
        // Δπ_k = −(P_k Δx_k + p_k).
        let dp = &mut dpi[OcpDims::block(k, nx)];
        dp.copy_from_slice(&rec.pv[OcpDims::block(k, nx)]);
        add_times(&rec.p[OcpDims::block(k, nx * nx)], &dy[x0..x0 + nx], dp, nx);
        for v in dp.iter_mut() {
            *v = -*v;
        }
        if k == n {
            break;
        }
        // Δu_k = −L⁻ᵀ(z + Y Δx_k).
        let mk = &rec.m[OcpDims::block(k, nz * nz)];
        let (head, tail) = dy.split_at_mut(x0 + nx);
        let dx = &head[x0..x0 + nx];
        let du = &mut tail[..nu];
        du.copy_from_slice(&rec.z[OcpDims::block(k, nu)]);
        for c in 0..nx {
            axpy(dx[c], &mk[c * nz + nx..(c + 1) * nz], du);
        }
        Lower {
            a: mk,
            ld: nz,
            start: nx + nx * nz,
            n: nu,
            inverse_diagonal: &rec.inverse_diagonal[OcpDims::block(k, nu)],
        }
        .solve_transpose(du);
        for v in du.iter_mut() {
            *v = -*v;
        }
        // Δx_{k+1} = J_k Δz_k − r_e,k+1.
        let j = &jac[OcpDims::block(k, nx * nz)];
        let (head, tail) = dy.split_at_mut(x0 + nz);
        let dz = &head[x0..x0 + nz];
        let dx_next = &mut tail[..nx];
        for (x, e) in dx_next.iter_mut().zip(&r_e[OcpDims::block(k + 1, nx)]) {
            *x = -e;
        }
        add_times(j, dz, dx_next, nx);
    }
}
