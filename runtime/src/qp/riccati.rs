//! A structure-exploiting backend: a primal-dual interior-point method whose Newton systems
//! are solved by a Riccati recursion over the stages (the approach of HPIPM).
//!
//! # Method
//! Write the inequalities of stage `k` as `C_k y_k ≤ d_k` (`y_k = Δz_k`, or `Δx_N` for the
//! terminal stage; one row per finite side: `±e_iᵀ` for a bound, `±G_k[j, :]` for a
//! constraint) with slacks `s ≥ 0` and multipliers `λ ≥ 0`, and the equalities as
//! `E y = r` with multipliers `π`. Mehrotra's predictor-corrector method drives the
//! residuals
//!
//! ```text
//! r_d = H y + g + Eᵀπ + Cᵀλ,   r_e = E y − r,   r_i = C y + s − d,   r_c = s ∘ λ − σμ
//! ```
//!
//! to zero. Eliminating `Δs = −r_i − CΔy` and `Δλ = S⁻¹(Λ r_i − r_c + ΛCΔy)` leaves the KKT
//! system of an equality-constrained OCP with stage Hessians `H_k + C_kᵀ (Λ/S) C_k` and
//! gradients `r_d + Cᵀ S⁻¹(Λ r_i − r_c)` (block diagonal, because every inequality
//! involves one stage), which the Riccati recursion solves in `O(N (NX+NU)³)`:
//!
//! ```text
//! P_N = H̃_N, p_N = q̃_N;   for k = N−1 … 0, with P = P_{k+1}, p = p_{k+1}, b = −r_e,k+1:
//!   R̄ = R + BᵀPB = L Lᵀ,  S̄ = S + BᵀPA,  Q̄ = Q + AᵀPA,  Y = L⁻¹S̄,  P_k = Q̄ − YᵀY
//!   t = Pb + p,  z = L⁻¹(r + Bᵀt),  p_k = q + Aᵀt − Yᵀz
//! Δx_0 = −r_e,0,  Δu_k = −L⁻ᵀ(YΔx_k + z),  Δx_{k+1} = AΔx_k + BΔu_k + b,
//! Δπ_k = −(P_kΔx_k + p_k)
//! ```
//!
//! This is the square-root form of `K = −R̄⁻¹S̄`, `P_k = Q̄ + S̄ᵀK` (it keeps `P_k`
//! symmetric by construction and needs no solves for `K`). The factorisation (`L`, `Y`,
//! `P`) is computed once per iteration and reused for the corrector, whose right-hand side
//! only needs the vector recursion.
//!
//! # Limits
//! The QP must have a positive definite `R̄` at every stage (true when each control is
//! penalised or bounded); otherwise the solve reports [`QpStatus::Failed`]. Infeasibility
//! is detected from diverging multipliers that approach a Farkas certificate
//! (`Eᵀπ + Cᵀλ ≈ 0`, `rᵀπ + dᵀλ < 0`), a heuristic rather than clarabel's homogeneous
//! embedding.

use std::time::Instant;

use super::{QpData, QpError, QpSolution, QpSolver, QpStatus, QpStructure};
use crate::layout::OcpDims;

/// Settings of the Riccati interior-point backend.
#[derive(Clone, Debug, PartialEq)]
pub struct RiccatiSettings {
    /// Maximum interior-point iterations per QP.
    pub max_iter: u32,
    /// Tolerance on the complementarity `μ = sᵀλ/m`.
    pub tol_gap: f64,
    /// Tolerance on the residuals `r_d`, `r_e`, `r_i`, relative to `1 +` the data's norm.
    pub tol_feas: f64,
    /// Fraction of the distance to the boundary of the positive orthant a step may go.
    pub step_fraction: f64,
}

impl Default for RiccatiSettings {
    fn default() -> Self {
        Self {
            max_iter: 100,
            tol_gap: 1e-10,
            tol_feas: 1e-10,
            step_fraction: 0.995,
        }
    }
}

/// Which multiplier an inequality row's `λ` belongs to (signed, see [`super`]).
#[derive(Clone, Copy, Debug)]
enum Target {
    Bound(usize),
    Path(usize),
    Terminal(usize),
}

/// Where the coefficients of an inequality row come from.
#[derive(Clone, Copy, Debug)]
enum Coefficients {
    /// `sign · e_var` (a variable bound); `var` is local to the stage.
    Unit(usize),
    /// `sign · G[row, :]`, stored densely at `offset` in the stage's coefficient buffer.
    General { offset: usize, row: usize },
}

#[derive(Clone, Copy, Debug)]
struct Row {
    coefficients: Coefficients,
    sign: f64,
    target: Target,
    /// Index into `d`'s source (global variable, path or terminal index).
    source: usize,
}

/// Per-stage storage of the Riccati recursion.
#[derive(Clone, Debug)]
struct Stage {
    /// Length of `y_k`: `NX+NU`, or `NX` for the terminal stage.
    n: usize,
    /// Offset of `y_k` in the stacked vector.
    offset: usize,
    /// First and one-past-last inequality row.
    rows: (usize, usize),
    /// Dense coefficients of the general rows, `n` per row.
    coefficients: Vec<f64>,
}

/// The Riccati interior-point backend; see the [module documentation](self).
#[derive(Clone, Debug)]
pub struct RiccatiQp {
    d: OcpDims,
    settings: RiccatiSettings,
    stages: Vec<Stage>,
    rows: Vec<Row>,
    // Problem data (copied from `QpData` on update).
    hessian: Vec<f64>,
    gradient: Vec<f64>,
    jacobian: Vec<f64>,
    residual: Vec<f64>,
    rhs: Vec<f64>,
    // Iterate.
    y: Vec<f64>,
    pi: Vec<f64>,
    s: Vec<f64>,
    lambda: Vec<f64>,
    // Residuals.
    r_d: Vec<f64>,
    r_e: Vec<f64>,
    r_i: Vec<f64>,
    r_c: Vec<f64>,
    // Newton directions.
    dy: Vec<f64>,
    dpi: Vec<f64>,
    ds: Vec<f64>,
    dlambda: Vec<f64>,
    ds_aff: Vec<f64>,
    dlambda_aff: Vec<f64>,
    // Riccati storage.
    h_tilde: Vec<f64>,
    q_tilde: Vec<f64>,
    p_mat: Vec<f64>,
    p_vec: Vec<f64>,
    r_chol: Vec<f64>,
    y_mat: Vec<f64>,
    z_vec: Vec<f64>,
    scratch_pa: Vec<f64>,
    scratch_pb: Vec<f64>,
    scratch_x: Vec<f64>,
    w: Vec<f64>,
    inv_s: Vec<f64>,
    scale_gradient: f64,
    scale_residual: f64,
    scale_rhs: f64,
}

impl RiccatiQp {
    /// `out = C_k y_k` (row values) for every row.
    fn c_times(&self, y: &[f64], out: &mut [f64]) {
        for st in &self.stages {
            let yk = &y[st.offset..st.offset + st.n];
            for (i, row) in self.rows[st.rows.0..st.rows.1].iter().enumerate() {
                out[st.rows.0 + i] = match row.coefficients {
                    Coefficients::Unit(v) => row.sign * yk[v],
                    Coefficients::General { offset, .. } => {
                        let c = &st.coefficients[offset..offset + st.n];
                        c.iter().zip(yk).map(|(a, b)| a * b).sum()
                    }
                };
            }
        }
    }

    /// `out += Cᵀ v`.
    fn add_c_transpose(&self, v: &[f64], out: &mut [f64]) {
        for st in &self.stages {
            let ok = &mut out[st.offset..st.offset + st.n];
            for (i, row) in self.rows[st.rows.0..st.rows.1].iter().enumerate() {
                let vi = v[st.rows.0 + i];
                match row.coefficients {
                    Coefficients::Unit(var) => ok[var] += row.sign * vi,
                    Coefficients::General { offset, .. } => {
                        let c = &st.coefficients[offset..offset + st.n];
                        for (o, a) in ok.iter_mut().zip(c) {
                            *o += a * vi;
                        }
                    }
                }
            }
        }
    }

    /// `r_d = H y + g + Eᵀπ + Cᵀλ`, `r_e = E y − r`, `r_i = C y + s − d`.
    fn residuals(&mut self) {
        let d = self.d;
        let (nx, nz) = (d.nx, d.nz());
        // H y + g, stage by stage (full symmetric blocks).
        for (k, st) in self.stages.iter().enumerate() {
            let n = st.n;
            let h = &self.hessian[hessian_block(&d, k)];
            let yk = &self.y[st.offset..st.offset + n];
            for i in 0..n {
                let mut acc = self.gradient[st.offset + i];
                for j in 0..n {
                    acc += h[i + j * n] * yk[j];
                }
                self.r_d[st.offset + i] = acc;
            }
        }
        // Eᵀπ and E y − r.
        for i in 0..nx {
            self.r_d[i] += self.pi[i];
            self.r_e[i] = self.y[i] - self.residual[i];
        }
        for k in 0..d.horizon {
            let jac = &self.jacobian[OcpDims::block(k, nx * nz)];
            let next = &self.pi[OcpDims::block(k + 1, nx)];
            let zk = d.z(k);
            for c in 0..nz {
                let mut acc = 0.0;
                for r in 0..nx {
                    acc += jac[r + c * nx] * next[r];
                }
                self.r_d[zk.start + c] -= acc;
            }
            let xn = d.x(k + 1);
            for r in 0..nx {
                self.r_d[xn.start + r] += next[r];
                let mut acc = self.y[xn.start + r] - self.residual[(k + 1) * nx + r];
                for c in 0..nz {
                    acc -= jac[r + c * nx] * self.y[zk.start + c];
                }
                self.r_e[(k + 1) * nx + r] = acc;
            }
        }
        // Cᵀλ and C y + s − d.
        let mut r_i = std::mem::take(&mut self.r_i);
        self.c_times(&self.y, &mut r_i);
        for (i, v) in r_i.iter_mut().enumerate() {
            *v += self.s[i] - self.rhs[i];
        }
        self.r_i = r_i;
        let mut r_d = std::mem::take(&mut self.r_d);
        self.add_c_transpose(&self.lambda, &mut r_d);
        self.r_d = r_d;
    }

    // Several equally long vectors are combined entry by entry: index loops read best.
    #[allow(clippy::needless_range_loop)]
    /// Factorises the Newton system for the weights `w = λ/s` and solves it for the
    /// current `r_c`: fills `dy, dpi, ds, dlambda`. Returns `false` if `R̄` is not positive
    /// definite at some stage.
    fn newton(&mut self, factorize: bool) -> bool {
        let d = self.d;
        let (nx, nu, nz) = (d.nx, d.nu, d.nz());
        // q̃ = r_d + Cᵀ((λ∘r_i − r_c)/s); `inv_s = 1/s` is computed once per iteration.
        let m = self.rows.len();
        if factorize {
            for (inv, s) in self.inv_s.iter_mut().zip(&self.s) {
                *inv = 1.0 / s;
            }
        }
        for i in 0..m {
            self.w[i] = (self.lambda[i] * self.r_i[i] - self.r_c[i]) * self.inv_s[i];
        }
        self.q_tilde.copy_from_slice(&self.r_d);
        let mut q = std::mem::take(&mut self.q_tilde);
        self.add_c_transpose(&self.w, &mut q);
        self.q_tilde = q;
        if factorize {
            // H̃ = H + Cᵀ diag(λ/s) C: the rank-one terms of general rows are added to
            // the upper triangle and mirrored once per stage.
            self.h_tilde.copy_from_slice(&self.hessian);
            for (k, st) in self.stages.iter().enumerate() {
                let n = st.n;
                let hb = hessian_block(&d, k);
                let h = &mut self.h_tilde[hb];
                let mut general = false;
                for (i, row) in self.rows[st.rows.0..st.rows.1].iter().enumerate() {
                    let wi = self.lambda[st.rows.0 + i] * self.inv_s[st.rows.0 + i];
                    match row.coefficients {
                        Coefficients::Unit(v) => h[v + v * n] += wi,
                        Coefficients::General { offset, .. } => {
                            general = true;
                            let c = &st.coefficients[offset..offset + n];
                            for (j, cj) in c.iter().enumerate() {
                                let cj = wi * cj;
                                if cj != 0.0 {
                                    axpy(cj, &c[..=j], &mut h[j * n..j * n + j + 1]);
                                }
                            }
                        }
                    }
                }
                if general {
                    for j in 0..n {
                        for i in j + 1..n {
                            h[i + j * n] = h[j + i * n];
                        }
                    }
                }
            }
        }

        // Backward recursion.
        let n_h = d.horizon;
        let hn = hessian_block(&d, n_h);
        if factorize {
            self.p_mat[OcpDims::block(n_h, nx * nx)].copy_from_slice(&self.h_tilde[hn]);
        }
        self.p_vec[OcpDims::block(n_h, nx)].copy_from_slice(&self.q_tilde[d.x(n_h)]);
        for k in (0..n_h).rev() {
            let jac = &self.jacobian[OcpDims::block(k, nx * nz)];
            let (a, b) = jac.split_at(nx * nx);
            let (p_head, p_tail) = self.p_mat.split_at_mut((k + 1) * nx * nx);
            let p_next = &p_tail[..nx * nx];
            let p_k = &mut p_head[k * nx * nx..];
            let (pv_head, pv_tail) = self.p_vec.split_at_mut((k + 1) * nx);
            let pv_next = &pv_tail[..nx];
            let pv_k = &mut pv_head[k * nx..];
            let h = &self.h_tilde[hessian_block(&d, k)];
            let q = &self.q_tilde[d.z(k)];
            let chol = &mut self.r_chol[OcpDims::block(k, nu * nu)];
            let y_mat = &mut self.y_mat[OcpDims::block(k, nu * nx)];
            let z_vec = &mut self.z_vec[OcpDims::block(k, nu)];
            if factorize {
                let pa = &mut self.scratch_pa;
                let pb = &mut self.scratch_pb;
                mat_mul(p_next, a, pa, nx);
                mat_mul(p_next, b, pb, nx);
                // R̄ = R + BᵀPB, S̄ = S + BᵀPA (nu × nx, into Y), Q̄ = Q + AᵀPA (into P_k).
                for j in 0..nu {
                    copy_block(h, nz, nx, nx + j, &mut chol[j * nu..(j + 1) * nu]);
                }
                add_at_b(b, pb, chol, nx);
                for j in 0..nx {
                    copy_block(h, nz, nx, j, &mut y_mat[j * nu..(j + 1) * nu]);
                }
                add_at_b(b, pa, y_mat, nx);
                for j in 0..nx {
                    copy_block(h, nz, 0, j, &mut p_k[j * nx..(j + 1) * nx]);
                }
                add_at_b(a, pa, p_k, nx);
                if !cholesky(chol, nu) {
                    return false;
                }
                // Y = L⁻¹ S̄, P_k = Q̄ − YᵀY.
                for col in y_mat.chunks_exact_mut(nu) {
                    forward_substitute(chol, col, nu);
                }
                for j in 0..nx {
                    let yj = &y_mat[j * nu..(j + 1) * nu];
                    for i in 0..nx {
                        p_k[i + j * nx] -= dot(&y_mat[i * nu..(i + 1) * nu], yj);
                    }
                }
            }
            // t = Pb + p with b = −r_e,{k+1}; z = L⁻¹(r + Bᵀt); p_k = q + Aᵀt − Yᵀz.
            let t = &mut self.scratch_x;
            t.copy_from_slice(pv_next);
            let bvec = &self.r_e[OcpDims::block(k + 1, nx)];
            for (j, bj) in bvec.iter().enumerate() {
                axpy(-bj, &p_next[j * nx..(j + 1) * nx], t);
            }
            for (i, zi) in z_vec.iter_mut().enumerate() {
                *zi = q[nx + i] + dot(&b[i * nx..(i + 1) * nx], t);
            }
            forward_substitute(chol, z_vec, nu);
            for (i, pi) in pv_k[..nx].iter_mut().enumerate() {
                *pi = q[i] + dot(&a[i * nx..(i + 1) * nx], t)
                    - dot(&y_mat[i * nu..(i + 1) * nu], z_vec);
            }
        }

        // Forward recursion.
        for i in 0..nx {
            self.dy[i] = -self.r_e[i];
        }
        for k in 0..=n_h {
            let xk = d.x(k);
            // Δπ_k = −(P_k Δx_k + p_k).
            let p_k = &self.p_mat[OcpDims::block(k, nx * nx)];
            let dpi = &mut self.dpi[OcpDims::block(k, nx)];
            dpi.copy_from_slice(&self.p_vec[OcpDims::block(k, nx)]);
            for (j, xj) in self.dy[xk.clone()].iter().enumerate() {
                axpy(*xj, &p_k[j * nx..(j + 1) * nx], dpi);
            }
            for v in dpi.iter_mut() {
                *v = -*v;
            }
            if k == n_h {
                break;
            }
            // Δu_k = −L⁻ᵀ(Y Δx_k + z).
            let y_mat = &self.y_mat[OcpDims::block(k, nu * nx)];
            let chol = &self.r_chol[OcpDims::block(k, nu * nu)];
            let (head, tail) = self.dy.split_at_mut(xk.end);
            let dx = &head[xk.start..];
            let du = &mut tail[..nu];
            du.copy_from_slice(&self.z_vec[OcpDims::block(k, nu)]);
            for (j, xj) in dx.iter().enumerate() {
                axpy(*xj, &y_mat[j * nu..(j + 1) * nu], du);
            }
            backward_substitute(chol, du, nu);
            for v in du.iter_mut() {
                *v = -*v;
            }
            // Δx_{k+1} = A Δx_k + B Δu_k − r_e,{k+1}.
            let jac = &self.jacobian[OcpDims::block(k, nx * nz)];
            let zk = d.z(k);
            let (head, tail) = self.dy.split_at_mut(zk.end);
            let dz = &head[zk.start..];
            let dx_next = &mut tail[..nx];
            for (r, v) in dx_next.iter_mut().enumerate() {
                *v = -self.r_e[(k + 1) * nx + r];
            }
            for (c, zc) in dz.iter().enumerate() {
                axpy(*zc, &jac[c * nx..(c + 1) * nx], dx_next);
            }
        }

        // Δs = −r_i − CΔy, Δλ = (−r_c − λ∘Δs)/s.
        let mut ds = std::mem::take(&mut self.ds);
        self.c_times(&self.dy, &mut ds);
        for i in 0..m {
            ds[i] = -self.r_i[i] - ds[i];
            self.dlambda[i] = (-self.r_c[i] - self.lambda[i] * ds[i]) * self.inv_s[i];
        }
        self.ds = ds;
        true
    }

    /// Largest `α ∈ (0, 1]` keeping `v + α dv ≥ 0`.
    fn max_step(v: &[f64], dv: &[f64]) -> f64 {
        v.iter()
            .zip(dv)
            .filter(|(_, d)| **d < 0.0)
            .fold(1.0f64, |a, (v, d)| a.min(-v / d))
    }

    fn norm_inf(v: &[f64]) -> f64 {
        v.iter().fold(0.0f64, |m, x| m.max(x.abs()))
    }

    fn fill(&mut self, data: &QpData<'_>) {
        let d = self.d;
        self.hessian.copy_from_slice(data.hessian);
        self.gradient.copy_from_slice(data.gradient);
        self.jacobian.copy_from_slice(data.dynamics_jacobian);
        self.residual.copy_from_slice(data.residual);
        let (nz, ng, ngt) = (d.nz(), d.ng, d.ngt);
        for (k, st) in self.stages.iter_mut().enumerate() {
            for row in &self.rows[st.rows.0..st.rows.1] {
                if let Coefficients::General { offset, row: j } = row.coefficients {
                    let c = &mut st.coefficients[offset..offset + st.n];
                    for (col, cv) in c.iter_mut().enumerate() {
                        *cv = row.sign
                            * if k < d.horizon {
                                data.path_jacobian[k * ng * nz + j + col * ng]
                            } else {
                                data.terminal_jacobian[j + col * ngt]
                            };
                    }
                }
            }
        }
        for (i, row) in self.rows.iter().enumerate() {
            let (lo, hi) = match row.target {
                Target::Bound(_) => (data.lower[row.source], data.upper[row.source]),
                Target::Path(_) => (data.path_lower[row.source], data.path_upper[row.source]),
                Target::Terminal(_) => (
                    data.terminal_lower[row.source],
                    data.terminal_upper[row.source],
                ),
            };
            self.rhs[i] = if row.sign > 0.0 { hi } else { -lo };
        }
        self.scale_gradient = 1.0 + Self::norm_inf(&self.gradient);
        self.scale_residual = 1.0 + Self::norm_inf(&self.residual);
        self.scale_rhs = 1.0 + Self::norm_inf(&self.rhs);
    }

    /// The equality-constrained case: one Newton step from zero solves it exactly.
    fn solve_equality_only(&mut self) -> bool {
        self.y.fill(0.0);
        self.pi.fill(0.0);
        self.residuals();
        if !self.newton(true) {
            return false;
        }
        for (y, d) in self.y.iter_mut().zip(&self.dy) {
            *y += d;
        }
        for (p, d) in self.pi.iter_mut().zip(&self.dpi) {
            *p += d;
        }
        true
    }
}

fn hessian_block(d: &OcpDims, k: usize) -> std::ops::Range<usize> {
    let nz2 = d.nz() * d.nz();
    if k < d.horizon {
        OcpDims::block(k, nz2)
    } else {
        d.horizon * nz2..d.horizon * nz2 + d.nx * d.nx
    }
}

/// `Σ a_i b_i`.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `y += α x`.
fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += alpha * xi;
    }
}

/// `out = a b` for column-major `a` (`m × m`) and `b` (`m × n`, `n` = `b.len() / m`).
fn mat_mul(a: &[f64], b: &[f64], out: &mut [f64], m: usize) {
    for (bj, oj) in b.chunks_exact(m).zip(out.chunks_exact_mut(m)) {
        oj.fill(0.0);
        for (r, br) in bj.iter().enumerate() {
            axpy(*br, &a[r * m..(r + 1) * m], oj);
        }
    }
}

/// `out += aᵀ b` for column-major `a` (`m × p`) and `b` (`m × q`); `out` is `p × q`.
fn add_at_b(a: &[f64], b: &[f64], out: &mut [f64], m: usize) {
    let p = a.len() / m;
    for (bj, oj) in b.chunks_exact(m).zip(out.chunks_exact_mut(p)) {
        for (ai, o) in a.chunks_exact(m).zip(oj.iter_mut()) {
            *o += dot(ai, bj);
        }
    }
}

/// Copies rows `first..first + out.len()` of column `col` of the `n × n` matrix `h`.
fn copy_block(h: &[f64], n: usize, first: usize, col: usize, out: &mut [f64]) {
    let start = first + col * n;
    out.copy_from_slice(&h[start..start + out.len()]);
}

/// Solves `L x = b` in place (`L` lower triangular, column-major `n × n`).
fn forward_substitute(l: &[f64], x: &mut [f64], n: usize) {
    for k in 0..n {
        let xk = x[k] / l[k + k * n];
        x[k] = xk;
        axpy(-xk, &l[k * n + k + 1..(k + 1) * n], &mut x[k + 1..n]);
    }
}

/// Solves `Lᵀ x = b` in place.
fn backward_substitute(l: &[f64], x: &mut [f64], n: usize) {
    for i in (0..n).rev() {
        let s = x[i] - dot(&l[i * n + i + 1..(i + 1) * n], &x[i + 1..n]);
        x[i] = s / l[i + i * n];
    }
}

/// In-place Cholesky factorisation `A = L Lᵀ` (lower triangle of `a`, column-major);
/// `false` unless `A` is positive definite.
fn cholesky(a: &mut [f64], n: usize) -> bool {
    for j in 0..n {
        let mut dj = a[j + j * n];
        for k in 0..j {
            dj -= a[j + k * n] * a[j + k * n];
        }
        if dj.is_nan() || dj <= 0.0 {
            return false;
        }
        let dj = dj.sqrt();
        a[j + j * n] = dj;
        for i in j + 1..n {
            let mut s = a[i + j * n];
            for k in 0..j {
                s -= a[i + k * n] * a[j + k * n];
            }
            a[i + j * n] = s / dj;
        }
    }
    true
}

impl QpSolver for RiccatiQp {
    type Settings = RiccatiSettings;

    fn new(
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
        if !(settings.step_fraction > 0.0 && settings.step_fraction < 1.0) {
            return Err(QpError("step_fraction must lie in (0, 1)".into()));
        }
        if settings.max_iter == 0 {
            return Err(QpError("max_iter must be at least 1".into()));
        }
        let d = s.dims;
        let (nx, nu, nz, ng, ngt) = (d.nx, d.nu, d.nz(), d.ng, d.ngt);
        let n = d.n_variables();
        let mut stages = Vec::with_capacity(d.horizon + 1);
        let mut rows = Vec::new();
        for k in 0..=d.horizon {
            let (len, vars) = if k < d.horizon {
                (nz, d.z(k))
            } else {
                (nx, d.x(k))
            };
            let first = rows.len();
            for (local, var) in vars.clone().enumerate() {
                for (finite, sign) in [(s.upper_finite[var], 1.0), (s.lower_finite[var], -1.0)] {
                    if finite {
                        rows.push(Row {
                            coefficients: Coefficients::Unit(local),
                            sign,
                            target: Target::Bound(var),
                            source: var,
                        });
                    }
                }
            }
            let mut general = 0;
            let constraints = if k < d.horizon { ng } else { ngt };
            for j in 0..constraints {
                let (upper, lower, target) = if k < d.horizon {
                    let idx = k * ng + j;
                    (
                        s.path_upper_finite[idx],
                        s.path_lower_finite[idx],
                        Target::Path(idx),
                    )
                } else {
                    (
                        s.terminal_upper_finite[j],
                        s.terminal_lower_finite[j],
                        Target::Terminal(j),
                    )
                };
                for (finite, sign) in [(upper, 1.0), (lower, -1.0)] {
                    if finite {
                        rows.push(Row {
                            coefficients: Coefficients::General {
                                offset: general * len,
                                row: j,
                            },
                            sign,
                            target,
                            source: match target {
                                Target::Path(i) | Target::Terminal(i) | Target::Bound(i) => i,
                            },
                        });
                        general += 1;
                    }
                }
            }
            stages.push(Stage {
                n: len,
                offset: vars.start,
                rows: (first, rows.len()),
                coefficients: vec![0.0; general * len],
            });
        }
        let m = rows.len();
        let ne = d.n_equalities();
        let mut qp = Self {
            d,
            settings: settings.clone(),
            stages,
            rows,
            hessian: vec![0.0; d.hessian_len()],
            gradient: vec![0.0; n],
            jacobian: vec![0.0; d.horizon * nx * nz],
            residual: vec![0.0; ne],
            rhs: vec![0.0; m],
            y: vec![0.0; n],
            pi: vec![0.0; ne],
            s: vec![0.0; m],
            lambda: vec![0.0; m],
            r_d: vec![0.0; n],
            r_e: vec![0.0; ne],
            r_i: vec![0.0; m],
            r_c: vec![0.0; m],
            dy: vec![0.0; n],
            dpi: vec![0.0; ne],
            ds: vec![0.0; m],
            dlambda: vec![0.0; m],
            ds_aff: vec![0.0; m],
            dlambda_aff: vec![0.0; m],
            h_tilde: vec![0.0; d.hessian_len()],
            q_tilde: vec![0.0; n],
            p_mat: vec![0.0; (d.horizon + 1) * nx * nx],
            p_vec: vec![0.0; (d.horizon + 1) * nx],
            r_chol: vec![0.0; d.horizon * nu * nu],
            y_mat: vec![0.0; d.horizon * nu * nx],
            z_vec: vec![0.0; d.horizon * nu],
            scratch_pa: vec![0.0; nx * nx],
            scratch_pb: vec![0.0; nx * nu],
            scratch_x: vec![0.0; nx],
            w: vec![0.0; m],
            inv_s: vec![0.0; m],
            scale_gradient: 1.0,
            scale_residual: 1.0,
            scale_rhs: 1.0,
        };
        qp.fill(initial);
        Ok(qp)
    }

    fn update(&mut self, data: &QpData<'_>) -> Result<(), QpError> {
        self.fill(data);
        Ok(())
    }

    fn update_initial_residual(&mut self, r0: &[f64]) -> Result<(), QpError> {
        self.residual[..self.d.nx].copy_from_slice(r0);
        self.scale_residual = 1.0 + Self::norm_inf(&self.residual);
        Ok(())
    }

    fn solve(&mut self, deadline: Option<Instant>, out: &mut QpSolution) -> QpStatus {
        let m = self.rows.len();
        out.iterations = 0;
        let status = if m == 0 {
            out.iterations = 1;
            if self.solve_equality_only() {
                QpStatus::Solved
            } else {
                QpStatus::Failed
            }
        } else {
            self.interior_point(deadline, &mut out.iterations)
        };
        if status != QpStatus::Solved {
            return status;
        }
        if !self
            .y
            .iter()
            .chain(&self.pi)
            .chain(&self.lambda)
            .all(|v| v.is_finite())
        {
            return QpStatus::Failed;
        }
        out.step.copy_from_slice(&self.y);
        out.equality.copy_from_slice(&self.pi);
        out.bounds.fill(0.0);
        out.path.fill(0.0);
        out.terminal.fill(0.0);
        for (row, &l) in self.rows.iter().zip(&self.lambda) {
            match row.target {
                Target::Bound(i) => out.bounds[i] += row.sign * l,
                Target::Path(i) => out.path[i] += row.sign * l,
                Target::Terminal(i) => out.terminal[i] += row.sign * l,
            }
        }
        status
    }
}

impl RiccatiQp {
    fn interior_point(&mut self, deadline: Option<Instant>, iterations: &mut u32) -> QpStatus {
        let m = self.rows.len();
        let mf = m as f64;
        if !self.initial_point() {
            return QpStatus::Failed;
        }
        let tol = &self.settings;
        let (tol_feas, tol_gap, fraction) = (tol.tol_feas, tol.tol_gap, tol.step_fraction);
        for it in 0..self.settings.max_iter {
            self.residuals();
            let mu = self
                .s
                .iter()
                .zip(&self.lambda)
                .map(|(s, l)| s * l)
                .sum::<f64>()
                / mf;
            let rd = Self::norm_inf(&self.r_d);
            let re = Self::norm_inf(&self.r_e);
            let ri = Self::norm_inf(&self.r_i);
            if !(rd.is_finite() && re.is_finite() && ri.is_finite() && mu.is_finite()) {
                return QpStatus::Failed;
            }
            if rd <= tol_feas * self.scale_gradient
                && re <= tol_feas * self.scale_residual
                && ri <= tol_feas * self.scale_rhs
                && mu <= tol_gap
            {
                return QpStatus::Solved;
            }
            if self.looks_infeasible() {
                return QpStatus::Infeasible;
            }
            if deadline.is_some_and(|t| Instant::now() >= t) {
                return QpStatus::MaxTime;
            }
            *iterations = it + 1;

            // Predictor (affine scaling): r_c = s∘λ.
            for i in 0..m {
                self.r_c[i] = self.s[i] * self.lambda[i];
            }
            if !self.newton(true) {
                return QpStatus::Failed;
            }
            let alpha =
                Self::max_step(&self.s, &self.ds).min(Self::max_step(&self.lambda, &self.dlambda));
            let mu_aff = self
                .s
                .iter()
                .zip(&self.ds)
                .zip(self.lambda.iter().zip(&self.dlambda))
                .map(|((s, ds), (l, dl))| (s + alpha * ds) * (l + alpha * dl))
                .sum::<f64>()
                / mf;
            let sigma = (mu_aff / mu).powi(3).clamp(0.0, 1.0);
            self.ds_aff.copy_from_slice(&self.ds);
            self.dlambda_aff.copy_from_slice(&self.dlambda);

            // Corrector: r_c = s∘λ + Δs_aff∘Δλ_aff − σμ, with the same factorisation.
            for i in 0..m {
                self.r_c[i] =
                    self.s[i] * self.lambda[i] + self.ds_aff[i] * self.dlambda_aff[i] - sigma * mu;
            }
            if !self.newton(false) {
                return QpStatus::Failed;
            }
            let alpha = (fraction
                * Self::max_step(&self.s, &self.ds)
                    .min(Self::max_step(&self.lambda, &self.dlambda)))
            .min(1.0);
            for (y, d) in self.y.iter_mut().zip(&self.dy) {
                *y += alpha * d;
            }
            for (p, d) in self.pi.iter_mut().zip(&self.dpi) {
                *p += alpha * d;
            }
            for i in 0..m {
                self.s[i] += alpha * self.ds[i];
                self.lambda[i] += alpha * self.dlambda[i];
            }
        }
        QpStatus::Failed
    }

    /// The starting point of CVXOPT's `coneqp`: `y` minimises `½yᵀHy + gᵀy + ½‖Cy − d‖²`
    /// subject to `E y = r` (one Newton solve with unit weights), the slacks and
    /// multipliers are `s = d − Cy` and `λ = Cy − d`, each shifted into the positive
    /// orthant (by `1 − min` when its minimum is not positive). Compared with the trivial
    /// start `y = 0, λ = 1, s = max(d, 1)` this saves about a fifth of the iterations on
    /// the path-following benchmark and costs a tenth on the holonomic one (measured by
    /// iteration counts along the benchmark closed loops). Returns `false` if the solve
    /// fails.
    fn initial_point(&mut self) -> bool {
        self.y.fill(0.0);
        self.pi.fill(0.0);
        self.lambda.fill(1.0);
        self.s.fill(1.0);
        // With y = 0, λ = s = 1 and r_c = 2 the Newton system's gradient is g − Cᵀd.
        self.residuals();
        self.r_c.fill(2.0);
        if !self.newton(true) {
            return false;
        }
        self.y.copy_from_slice(&self.dy);
        self.pi.copy_from_slice(&self.dpi);
        let mut cy = std::mem::take(&mut self.ds);
        self.c_times(&self.y, &mut cy);
        for ((s, l), (c, d)) in self
            .s
            .iter_mut()
            .zip(&mut self.lambda)
            .zip(cy.iter().zip(&self.rhs))
        {
            *s = d - c;
            *l = c - d;
        }
        self.ds = cy;
        for v in [&mut self.s, &mut self.lambda] {
            let min = v.iter().fold(f64::INFINITY, |m, x| m.min(*x));
            if min <= 0.0 {
                for x in v.iter_mut() {
                    *x += 1.0 - min;
                }
            }
        }
        true
    }

    /// Farkas test on the current (diverging) multipliers: `(π, λ)/‖λ‖` nearly satisfies
    /// `Eᵀπ + Cᵀλ = 0` with `rᵀπ + dᵀλ < 0`, which proves `{E y = r, C y ≤ d}` empty.
    fn looks_infeasible(&self) -> bool {
        let scale = Self::norm_inf(&self.lambda).max(Self::norm_inf(&self.pi));
        if scale < 1e6 {
            return false;
        }
        // Eᵀπ + Cᵀλ = r_d − H y − g; its size relative to the multipliers.
        let d = self.d;
        let mut worst = 0.0f64;
        for (k, st) in self.stages.iter().enumerate() {
            let n = st.n;
            let h = &self.hessian[hessian_block(&d, k)];
            for i in 0..n {
                let mut hy = self.gradient[st.offset + i];
                for j in 0..n {
                    hy += h[i + j * n] * self.y[st.offset + j];
                }
                worst = worst.max((self.r_d[st.offset + i] - hy).abs());
            }
        }
        let farkas = self
            .residual
            .iter()
            .zip(&self.pi)
            .map(|(r, p)| r * p)
            .sum::<f64>()
            + self
                .rhs
                .iter()
                .zip(&self.lambda)
                .map(|(d, l)| d * l)
                .sum::<f64>();
        worst <= 1e-6 * scale && farkas < -1e-6 * scale
    }
}
