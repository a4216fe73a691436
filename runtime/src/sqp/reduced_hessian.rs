//! Whether the QP is convex as it stands: the test of its reduced Hessian.
//!
//! The QP of an SQP iteration (see [`crate::qp`]) restricts `Δw` to the affine set of its
//! dynamics, `Δx_0 = r_0`, `Δx_{k+1} = A_k Δx_k + B_k Δu_k + r_{k+1}`, on which the states
//! are functions of the controls. Its objective is strictly convex there exactly when the
//! *reduced Hessian* (the Hessian of the objective as a function of `Δu_0, …, Δu_{N−1}`)
//! is positive definite, which the Riccati recursion of dynamic programming decides
//! without forming it:
//!
//! ```text
//! P_N = H_N,   M_k = H_k + J_kᵀ P_{k+1} J_k,   J_k = [A_k | B_k],
//! M_uu,k ≻ 0 for every k,   P_k = M_xx,k − M_xu,k M_uu,k⁻¹ M_ux,k
//! ```
//!
//! (the reduced Hessian is positive definite if and only if every `M_uu,k` is, the
//! cost-to-go `½ΔxᵀP_kΔx` of stage `k` being the minimum over the later controls; the
//! blocks `H_k`, `P_k` themselves may be indefinite). Bounds, path and terminal
//! constraints only shrink the feasible set further, so the QP is then convex on it, and
//! a backend that factorises only the `M_uu,k` (plus positive semidefinite barrier or
//! penalty weights, like [`crate::RiccatiQp`]) solves it as it is. The SQP then keeps the
//! exact Hessian instead of convexifying its blocks: that is Newton's method on the KKT
//! conditions (locally quadratic convergence), and it saves the eigen-decompositions.
//!
//! A control fixed by equal bounds is not a degree of freedom: its row and column of
//! `M_k` are left out of the test. A state fixed by equal bounds is kept free, which can
//! only make the test stricter.

use crate::prelude::*;

use crate::layout::OcpDims;
use crate::model::Model;
use crate::riccati::{Pivots, Recursion};
#[cfg(test)]
use crate::shape::Dynamic;
use crate::shape::{Fixed, Shape};

/// The test's storage, sized at set-up: the factorisation is the Riccati recursion
/// ([`crate::riccati`], the one the Riccati backend solves its Newton systems with) with
/// strict pivots, so the test costs one of that backend's factorisations; [`ReducedHessian::is_positive_definite`] does not
/// allocate.
#[derive(Clone, Debug)]
pub struct ReducedHessian {
    d: OcpDims,
    recursion: Recursion,
    /// The dynamics Jacobians with the columns of fixed controls zeroed (filled only when
    /// there are fixed controls).
    jacobian: Vec<f64>,
}

impl ReducedHessian {
    /// Storage for problems of dimensions `d`.
    #[cfg(test)]
    pub fn new(d: &OcpDims) -> Self {
        Self::with_shape::<Dynamic>(d)
    }

    /// Storage for the problems of model `M` over `d.horizon` stages, with the recursion's
    /// kernels specialised for `M`'s dimensions.
    pub fn for_model<M: Model>(d: &OcpDims) -> Self {
        Self::with_shape::<Fixed<M>>(d)
    }

    fn with_shape<S: Shape>(d: &OcpDims) -> Self {
        Self {
            d: *d,
            recursion: Recursion::new::<S>(d),
            jacobian: vec![0.0; d.horizon * d.nx * d.nz()],
        }
    }

    /// Whether the reduced Hessian of the QP with the full-storage, column-major Hessian
    /// blocks `hessian` (`N` blocks `NZ × NZ`, then `NX × NX`) and dynamics Jacobians
    /// `jacobian` (`N` blocks `NX × NZ`) is positive definite, with every Cholesky pivot
    /// `d_j` of every `M_uu,k` above `max(floor, 10⁻⁸·(M_uu,k)_jj)`. `fixed(i)` says
    /// whether variable `w_i` (stage `k`'s control `j` is `w_{k·NZ+NX+j}`) is fixed.
    /// Non-finite data fails the test.
    #[cfg(test)]
    pub fn is_positive_definite(
        &mut self,
        hessian: &[f64],
        jacobian: &[f64],
        fixed: impl Fn(usize) -> bool,
        floor: f64,
    ) -> bool {
        self.failing_stage(hessian, jacobian, fixed, floor)
            .is_none()
    }

    /// Makes the QP convex on its dynamics where the test says it is not, keeping the
    /// exact blocks wherever it can: nothing if the test passes, else `convexify(k..N + 1,
    /// hessian)` from its [failing stage](ReducedHessian::failing_stage) `k` on (block
    /// `N` is the terminal one), and `convexify(0..k, hessian)` too if the test still
    /// fails. `convexify(range, hessian)` must make the blocks in `range` positive
    /// definite; the arguments are those of [`ReducedHessian::is_positive_definite`].
    pub fn convexify_where_needed(
        &mut self,
        hessian: &mut [f64],
        jacobian: &[f64],
        fixed: impl Fn(usize) -> bool,
        floor: f64,
        mut convexify: impl FnMut(core::ops::Range<usize>, &mut [f64]),
    ) {
        let Some(k) = self.failing_stage(hessian, jacobian, &fixed, floor) else {
            return;
        };
        convexify(k..self.d.horizon + 1, hessian);
        if self
            .failing_stage(hessian, jacobian, &fixed, floor)
            .is_some()
        {
            convexify(0..k, hessian);
        }
    }

    /// [`ReducedHessian::is_positive_definite`], reporting where it fails: `Some(k)` if
    /// `M_uu,k` is the first control block of the backward recursion that is not positive
    /// definite (so the stages after `k` pass; the test says nothing about those before).
    /// Convexifying the blocks `H_k, …, H_N` makes every `P_j`, `j ≥ k`, positive
    /// semidefinite and those stages pass.
    pub fn failing_stage(
        &mut self,
        hessian: &[f64],
        jacobian: &[f64],
        fixed: impl Fn(usize) -> bool,
        floor: f64,
    ) -> Option<usize> {
        let d = self.d;
        let (n, nx, nz) = (d.horizon, d.nx, d.nz());
        // The Jacobians are copied only if a fixed control needs its column zeroed.
        let mut copied = false;
        for k in 0..=n {
            let m = if k < n { nz } else { nx };
            let block = self.recursion.block_mut(k);
            block.copy_from_slice(&hessian[k * nz * nz..k * nz * nz + m * m]);
            if k == n {
                break;
            }
            // A fixed control leaves the test: no coupling (its column of `B_k` and its
            // row and column of `H_k` zeroed), unit curvature.
            for i in (nx..nz).filter(|&i| fixed(k * nz + i)) {
                for j in 0..nz {
                    block[i + j * nz] = 0.0;
                    block[j + i * nz] = 0.0;
                }
                block[i + i * nz] = 1.0;
                if !copied {
                    self.jacobian.copy_from_slice(&jacobian[..n * nx * nz]);
                    copied = true;
                }
                self.jacobian[k * nx * nz + i * nx..k * nx * nz + (i + 1) * nx].fill(0.0);
            }
        }
        let jacobian = if copied { &self.jacobian[..] } else { jacobian };
        self.recursion
            .factor(jacobian, Pivots::Require(floor))
            .err()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::symmetric_eigen;

    /// A small deterministic generator (xorshift), values in `[-1, 1)`.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }
    }

    fn dims(horizon: usize, nx: usize, nu: usize) -> OcpDims {
        OcpDims {
            horizon,
            nx,
            nu,
            np: 0,
            ng: 0,
            ngt: 0,
        }
    }

    /// Random symmetric blocks with the diagonal shifted by `shift` and random Jacobians.
    fn problem(d: &OcpDims, rng: &mut Rng, shift: f64) -> (Vec<f64>, Vec<f64>) {
        let (n, nx, nz) = (d.horizon, d.nx, d.nz());
        let mut hessian = vec![0.0; n * nz * nz + nx * nx];
        for k in 0..=n {
            let (start, m) = if k < n {
                (k * nz * nz, nz)
            } else {
                (n * nz * nz, nx)
            };
            for c in 0..m {
                for r in 0..=c {
                    let v = rng.next() + if r == c { shift } else { 0.0 };
                    hessian[start + r + c * m] = v;
                    hessian[start + c + r * m] = v;
                }
            }
        }
        let jacobian = (0..n * nx * nz).map(|_| rng.next()).collect();
        (hessian, jacobian)
    }

    /// The oracle: the reduced Hessian `Zᵀ H Z` formed explicitly, with `Z` the map from
    /// the free controls to all variables (`Δx_0 = 0`, `Δx_{k+1} = J_k Δz_k`), and its
    /// smallest eigenvalue.
    fn smallest_reduced_eigenvalue(
        d: &OcpDims,
        hessian: &[f64],
        jacobian: &[f64],
        fixed: &[usize],
    ) -> f64 {
        let (n, nx, nu, nz) = (d.horizon, d.nx, d.nu, d.nz());
        let nw = n * nz + nx;
        let free: Vec<usize> = (0..n * nu)
            .filter(|&c| !fixed.contains(&((c / nu) * nz + nx + c % nu)))
            .collect();
        let nf = free.len();
        // Column `c` of Z: the trajectory of a unit step in free control `free[c]`.
        let mut z = vec![0.0; nw * nf];
        for (col, &c) in free.iter().enumerate() {
            let w = &mut z[col * nw..(col + 1) * nw];
            let (ks, j) = (c / nu, c % nu);
            w[ks * nz + nx + j] = 1.0;
            for k in ks..n {
                let jk = &jacobian[k * nx * nz..(k + 1) * nx * nz];
                let next: Vec<f64> = (0..nx)
                    .map(|r| (0..nz).map(|cc| jk[r + cc * nx] * w[k * nz + cc]).sum())
                    .collect();
                let start = (k + 1) * nz;
                w[start..start + nx].copy_from_slice(&next);
            }
        }
        let entry = |r: usize, c: usize| -> f64 {
            let (kr, kc) = (r / nz, c / nz);
            if kr != kc {
                return 0.0;
            }
            let m = if kr < n { nz } else { nx };
            hessian[kr * nz * nz + (r % nz) + (c % nz) * m]
        };
        let mut reduced = vec![0.0; nf * nf];
        for a in 0..nf {
            for b in 0..nf {
                let (za, zb) = (&z[a * nw..(a + 1) * nw], &z[b * nw..(b + 1) * nw]);
                let mut s = 0.0;
                for (r, &zr) in za.iter().enumerate().filter(|(_, &v)| v != 0.0) {
                    for (c, &zc) in zb.iter().enumerate() {
                        s += zr * entry(r, c) * zc;
                    }
                }
                reduced[a + b * nf] = s;
            }
        }
        let (mut v, mut l, mut work) = (vec![0.0; nf * nf], vec![0.0; nf], vec![0.0; nf]);
        assert!(symmetric_eigen(&reduced, nf, &mut v, &mut l, &mut work));
        l.iter().copied().fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn agrees_with_the_eigenvalues_of_the_explicit_reduced_hessian() {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
        let (mut definite, mut indefinite) = (0, 0);
        for trial in 0..400 {
            let d = dims(1 + trial % 4, 1 + trial % 3, 1 + (trial / 3) % 3);
            // Shifts around zero: indefinite blocks, about half with a definite reduction.
            let shift = 0.5 + 3.0 * rng.next();
            let (hessian, jacobian) = problem(&d, &mut rng, shift);
            let fixed: Vec<usize> = if trial % 5 == 0 {
                vec![d.nx] // the first control of stage 0
            } else {
                vec![]
            };
            let lambda = smallest_reduced_eigenvalue(&d, &hessian, &jacobian, &fixed);
            let mut test = ReducedHessian::new(&d);
            let pd = test.is_positive_definite(&hessian, &jacobian, |i| fixed.contains(&i), 0.0);
            // Away from the boundary the test must agree with the oracle exactly.
            if lambda > 1e-6 {
                assert!(pd, "trial {trial}: λ_min = {lambda} but the test failed");
                definite += 1;
            } else if lambda < -1e-9 {
                assert!(!pd, "trial {trial}: λ_min = {lambda} but the test passed");
                indefinite += 1;
            }
        }
        // Both outcomes were exercised, with some blocks indefinite among the definite.
        assert!(
            definite > 50 && indefinite > 50,
            "{definite} / {indefinite}"
        );
    }

    #[test]
    fn indefinite_blocks_can_have_a_definite_reduction() {
        // x⁺ = u, ℓ_0 = −x² + 2u², terminal 1·x²: H_0 indefinite, reduced Hessian in u_0 is
        // 2 + 1 = 3 (x_0 is fixed), and with u_0 alone 3 > 0.
        let d = dims(1, 1, 1);
        let hessian = [-2.0, 0.0, 0.0, 4.0, 2.0];
        let jacobian = [0.0, 1.0];
        let mut test = ReducedHessian::new(&d);
        assert!(test.is_positive_definite(&hessian, &jacobian, |_| false, 1e-8));
        // Terminal −5x²: reduced 4 − 10 < 0.
        let hessian = [-2.0, 0.0, 0.0, 4.0, -10.0];
        assert!(!test.is_positive_definite(&hessian, &jacobian, |_| false, 1e-8));
        // With u_0 fixed nothing is free: trivially definite.
        assert!(test.is_positive_definite(&hessian, &jacobian, |i| i == 1, 1e-8));
        // NaN fails.
        let hessian = [-2.0, 0.0, 0.0, f64::NAN, 2.0];
        assert!(!test.is_positive_definite(&hessian, &jacobian, |_| false, 1e-8));
    }

    #[test]
    fn the_failing_stage_is_where_the_tail_problem_turns_indefinite() {
        // Oracle: the OCP of stages k..N alone (x_k given) has the reduced Hessian of the
        // recursion's stages k..N. The reported stage k is the last one (counting from
        // the end) whose tail problem is indefinite: tail k indefinite, tail k + 1 definite.
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        let (mut checked, mut passed) = (0, 0);
        for trial in 0..400 {
            let d = dims(2 + trial % 4, 1 + trial % 3, 1 + (trial / 3) % 3);
            let (n, nx, nz) = (d.horizon, d.nx, d.nz());
            let shift = 0.5 + 3.0 * rng.next();
            let (mut hessian, jacobian) = problem(&d, &mut rng, shift);
            let mut test = ReducedHessian::new(&d);
            let Some(k) = test.failing_stage(&hessian, &jacobian, |_| false, 0.0) else {
                passed += 1;
                continue;
            };
            assert!(k < n);
            let tail = |from: usize| {
                smallest_reduced_eigenvalue(
                    &dims(n - from, nx, d.nu),
                    &hessian[from * nz * nz..],
                    &jacobian[from * nx * nz..],
                    &[],
                )
            };
            let (at, after) = (tail(k), if k + 1 < n { tail(k + 1) } else { 1.0 });
            // Within 10⁻⁶ of zero the factorisation's rounding may decide either way.
            assert!(
                at < 1e-6,
                "trial {trial}: stage {k} reported, tail λ_min = {at}"
            );
            assert!(after > -1e-9, "trial {trial}: tail k+1 λ_min = {after}");
            if at < -1e-9 && after > 1e-6 {
                checked += 1;
            }
            // Definite blocks from k on (here the identity) make stages k..N pass.
            for j in k..=n {
                let (start, m) = if j < n {
                    (j * nz * nz, nz)
                } else {
                    (n * nz * nz, nx)
                };
                for c in 0..m {
                    for r in 0..m {
                        hessian[start + r + c * m] = if r == c { 1.0 } else { 0.0 };
                    }
                }
            }
            if let Some(j) = test.failing_stage(&hessian, &jacobian, |_| false, 0.0) {
                assert!(
                    j < k,
                    "trial {trial}: stage {j} fails after convexifying from {k}"
                );
            }
        }
        assert!(checked > 50 && passed > 50, "{checked} / {passed}");
    }
}
