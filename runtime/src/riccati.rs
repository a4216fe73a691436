//! The Riccati recursion: factorisation and solution of the stage-structured Newton
//! system of an equality-constrained OCP,
//!
//! ```text
//! min ½ Σ_k Δy_kᵀ H̃_k Δy_k + q̃ᵀΔy   s.t.  Δx_0 = −r_e,0,  Δx_{k+1} = J_k Δz_k − r_e,k+1,
//! ```
//!
//! with `J_k = [A_k | B_k]` and multipliers `Δπ` of the equalities. It is the linear algebra
//! of the OCP's stage structure rather than of one QP method, so it lives here, beside
//! [`crate::dense`], and has two users: the Riccati interior-point backend
//! ([`crate::qp::riccati`], whose Newton systems it solves, small pivots regularised) and the
//! SQP's test of the reduced Hessian (`sqp::reduced_hessian`, which only factorises, with
//! strict pivots). With `P_{k+1}` and `p_{k+1}` the quadratic and linear terms of the
//! cost-to-go (`P_N = H̃_N`, `p_N = q̃_N`), stage `k` forms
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
//! NU²·NX/2 + NX²·NU/2` multiply-adds. Both products run as matrix–vector products down
//! contiguous columns (`J_kᵀ` is transposed once per stage for the second), four columns
//! at a time (`crate::dense`). The kernels are written once, generic over the stage
//! [`Shape`] (constant dimensions where the model type is known, see [`crate::shape`]),
//! compiled a second time for AVX2, and the instantiation is picked once, when
//! [`Recursion::new`] builds the storage, AVX2 where the CPU running the solver has it.

use crate::prelude::*;

pub use crate::dense::Pivots;
use crate::dense::{
    add_matrix_vector, add_times, add_transpose_times, axpy, cholesky, dot, mirror_lower, mul,
    transpose, Lower, BLOCKED_FROM,
};
use crate::layout::OcpDims;
use crate::shape::Shape;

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
    /// `J_kᵀ` (`NZ × NX`), so that `J_kᵀ (P_{k+1} J_k)` runs down contiguous columns.
    jt: Vec<f64>,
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

impl Kernels {
    /// The kernels for shape `S`, compiled for the widest vector instructions the CPU
    /// running the solver has (see [`wide`]).
    fn for_shape<S: Shape>() -> Self {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::arch::is_x86_feature_detected!("avx2") {
            return Self {
                factor: wide::factor::<S>,
                solve: wide::solve::<S>,
            };
        }
        Self {
            factor: factor::<S>,
            solve: solve::<S>,
        }
    }
}

/// The recursion compiled for 256-bit vectors (AVX2), chosen at run time.
///
/// A Rust build for `x86_64` targets SSE2 unless told otherwise (two `f64` per vector
/// instruction); most CPUs that run a controller have AVX2 (four). The kernels' summation
/// order is fixed by the code (see `crate::dense`), so both versions compute the same
/// bits; only the instruction count differs.
#[cfg(all(feature = "std", target_arch = "x86_64"))]
mod wide {
    use super::{Pivots, Recursion, Shape};

    /// [`super::factor`] with AVX2.
    pub fn factor<S: Shape>(rec: &mut Recursion, jac: &[f64], pivots: Pivots) -> Result<(), usize> {
        // SAFETY: `Kernels::for_shape` selects this function only on CPUs with AVX2.
        unsafe { factor_avx2::<S>(rec, jac, pivots) }
    }

    /// [`super::solve`] with AVX2.
    pub fn solve<S: Shape>(
        rec: &mut Recursion,
        jac: &[f64],
        q: &[f64],
        r_e: &[f64],
        dy: &mut [f64],
        dpi: &mut [f64],
    ) {
        // SAFETY: as in `factor`.
        unsafe { solve_avx2::<S>(rec, jac, q, r_e, dy, dpi) }
    }

    #[target_feature(enable = "avx2")]
    fn factor_avx2<S: Shape>(
        rec: &mut Recursion,
        jac: &[f64],
        pivots: Pivots,
    ) -> Result<(), usize> {
        super::factor::<S>(rec, jac, pivots)
    }

    #[target_feature(enable = "avx2")]
    fn solve_avx2<S: Shape>(
        rec: &mut Recursion,
        jac: &[f64],
        q: &[f64],
        r_e: &[f64],
        dy: &mut [f64],
        dpi: &mut [f64],
    ) {
        super::solve::<S>(rec, jac, q, r_e, dy, dpi)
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
            jt: vec![0.0; nz * nx],
            t: vec![0.0; nx],
            v: vec![0.0; nz],
            kernels: Kernels::for_shape::<S>(),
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

/// [`Recursion::factor`] for shape `S`, inlined into each instruction-set version (see
/// `wide`).
#[inline(always)]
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
        // M += Jᵀ (P J), lower triangle: entry (r, c) is `J[:, r] · (P J)[:, c]`; from
        // `BLOCKED_FROM` states on, column c from the diagonal down runs as the product
        // `Jᵀ[c.., :] (P J)[:, c]` with the transposed Jacobian (see `crate::dense`).
        mul(p_next, j, pj, nx, nx);
        if nx < BLOCKED_FROM {
            for c in 0..nz {
                let pjc = &pj[c * nx..(c + 1) * nx];
                let col = &mut mk[c * nz..(c + 1) * nz];
                for r in c..nz {
                    col[r] += dot(&j[r * nx..(r + 1) * nx], pjc);
                }
            }
        } else {
            let jt = &mut rec.jt[..nz * nx];
            transpose(j, nx, nz, jt);
            for c in 0..nz {
                add_matrix_vector(
                    &jt[c..],
                    nz,
                    nz - c,
                    &pj[c * nx..(c + 1) * nx],
                    &mut mk[c * nz + c..(c + 1) * nz],
                );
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

/// [`Recursion::solve`] for shape `S`, inlined into each instruction-set version (see
/// `wide`).
#[inline(always)]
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dense::tests::values;
    use crate::shape::Dynamic;

    /// `(NX, NU)` on both sides of `BLOCKED_FROM`.
    const SHAPES: [(usize, usize); 2] = [(4, 1), (13, 3)];

    /// Dimensions of a five-stage problem without constraints.
    fn dims((nx, nu): (usize, usize)) -> OcpDims {
        OcpDims {
            horizon: 5,
            nx,
            nu,
            np: 0,
            ng: 0,
            ngt: 0,
        }
    }

    /// A random convex stage-structured system: the full symmetric blocks `H̃_k` (`NZ × NZ`,
    /// then `NX × NX`: `(len + 1)·I` plus a small symmetric part), the Jacobians, `q` and
    /// `r_e`.
    struct System {
        hessian: Vec<Vec<f64>>,
        jac: Vec<f64>,
        q: Vec<f64>,
        r_e: Vec<f64>,
    }

    fn system(d: &OcpDims) -> System {
        let (n, nx, nz) = (d.horizon, d.nx, d.nz());
        let hessian = (0..=n)
            .map(|k| {
                let len = if k < n { nz } else { nx };
                let noise = values(len * len, 11 + k as u64);
                let mut h = vec![0.0; len * len];
                for c in 0..len {
                    for r in 0..len {
                        let diagonal = if r == c { len as f64 + 1.0 } else { 0.0 };
                        h[r + c * len] = diagonal + 0.1 * (noise[r + c * len] + noise[c + r * len]);
                    }
                }
                h
            })
            .collect();
        System {
            hessian,
            jac: values(n * nx * nz, 5),
            q: values(n * nz + nx, 6),
            r_e: values((n + 1) * nx, 7),
        }
    }

    /// Factorises and solves `s` with the given kernels; returns `(Δy, Δπ)`.
    fn factor_and_solve(d: &OcpDims, s: &System, kernels: Kernels) -> (Vec<f64>, Vec<f64>) {
        let (n, nx, nz) = (d.horizon, d.nx, d.nz());
        let mut rec = Recursion::new::<Dynamic>(d);
        rec.kernels = kernels;
        for (k, h) in s.hessian.iter().enumerate() {
            rec.block_mut(k).copy_from_slice(h);
        }
        rec.factor(&s.jac, Pivots::Regularize(PIVOT_FLOOR)).unwrap();
        let (mut dy, mut dpi) = (vec![0.0; n * nz + nx], vec![0.0; (n + 1) * nx]);
        rec.solve(&s.jac, &s.q, &s.r_e, &mut dy, &mut dpi);
        (dy, dpi)
    }

    /// `Δy` of `s` from its dense KKT system `[H Eᵀ; E 0] (Δy, ν) = (−q, −r_e)`, with
    /// `E` the rows `Δx_0 = −r_e,0`, `Δx_{k+1} − J_k Δz_k = −r_e,k+1` (nalgebra's LU).
    fn dense_oracle(d: &OcpDims, s: &System) -> Vec<f64> {
        let (n, nx, nz) = (d.horizon, d.nx, d.nz());
        let (nv, ne) = (n * nz + nx, (n + 1) * nx);
        let mut kkt = nalgebra::DMatrix::<f64>::zeros(nv + ne, nv + ne);
        let mut rhs = nalgebra::DVector::<f64>::zeros(nv + ne);
        for (k, h) in s.hessian.iter().enumerate() {
            let len = if k < n { nz } else { nx };
            for c in 0..len {
                for r in 0..len {
                    kkt[(k * nz + r, k * nz + c)] = h[r + c * len];
                }
            }
        }
        let mut put = |row: usize, col: usize, v: f64| {
            kkt[(nv + row, col)] = v;
            kkt[(col, nv + row)] = v;
        };
        for i in 0..nx {
            put(i, i, 1.0);
        }
        for k in 0..n {
            for i in 0..nx {
                put((k + 1) * nx + i, (k + 1) * nz + i, 1.0);
                for c in 0..nz {
                    put(
                        (k + 1) * nx + i,
                        k * nz + c,
                        -s.jac[k * nx * nz + i + c * nx],
                    );
                }
            }
        }
        for i in 0..nv {
            rhs[i] = -s.q[i];
        }
        for i in 0..ne {
            rhs[nv + i] = -s.r_e[i];
        }
        let sol = kkt.lu().solve(&rhs).expect("regular KKT matrix");
        sol.as_slice()[..nv].to_vec()
    }

    #[test]
    fn the_recursion_solves_the_dense_kkt_system() {
        for d in SHAPES.map(dims) {
            let s = system(&d);
            let (dy, _) = factor_and_solve(&d, &s, Kernels::for_shape::<Dynamic>());
            let want = dense_oracle(&d, &s);
            let scale = want.iter().fold(1.0f64, |a, v| a.max(v.abs()));
            for (i, (a, b)) in dy.iter().zip(&want).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-10 * scale,
                    "nx = {}, Δy_{i}: {a} vs {b}",
                    d.nx
                );
            }
        }
    }

    #[test]
    fn every_instruction_set_computes_the_same_bits() {
        for d in SHAPES.map(dims) {
            let portable = Kernels {
                factor: factor::<Dynamic>,
                solve: solve::<Dynamic>,
            };
            let s = system(&d);
            let (dy, dpi) = factor_and_solve(&d, &s, portable);
            assert!(dy.iter().chain(&dpi).all(|v| v.is_finite()));
            let (dy_chosen, dpi_chosen) = factor_and_solve(&d, &s, Kernels::for_shape::<Dynamic>());
            assert_eq!((&dy, &dpi), (&dy_chosen, &dpi_chosen), "nx = {}", d.nx);
        }
    }
}
