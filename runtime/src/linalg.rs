//! Small dense linear algebra on caller-provided buffers (no allocation): the symmetric
//! eigen-decomposition and the Cholesky test of the convexifier's blocks.
//!
//! Both run on the connected components of a Hessian block's sparsity pattern, mostly 2 to
//! 9 variables, where loop control costs as much as the arithmetic. Their bodies are
//! therefore generic over the [`Order`] of the matrix, and [`SymmetricKernels::new`]
//! instantiates them for one order, once, at set-up ([`crate::shape::for_order`]: with a
//! constant order, whose loops the compiler unrolls, for the small ones). The arithmetic
//! and its order are the same in every instantiation, so they compute the same bits.

use core::fmt;

#[allow(unused_imports)] // only `FloatMath`, unused where `std` is linked
use crate::prelude::*;

use crate::dense::{cholesky, Pivots};
use crate::shape::{for_order, Order, OrderGeneric};

/// Maximum implicit-QL iterations per eigenvalue (it typically needs one to three).
const MAX_QL_ITERATIONS: usize = 64;

/// `√(a² + b²)` without destructive overflow or underflow.
///
/// The direct formula is used where `a² + b²` is safely representable: it is the
/// innermost dependency chain of the QL sweep (each rotation needs the previous one's
/// result), and the scaled form adds a division to that chain. Both are accurate to
/// about one ulp.
#[inline(always)]
fn hypot(a: f64, b: f64) -> f64 {
    let r = (a * a + b * b).sqrt();
    if r > 1e-150 && r < 1e150 {
        r
    } else {
        scaled_hypot(a, b)
    }
}

/// `√(a² + b²)` as `big · √(1 + (small/big)²)`, for arguments near the ends of the range.
fn scaled_hypot(a: f64, b: f64) -> f64 {
    let (a, b) = (a.abs(), b.abs());
    let (big, small) = if a > b { (a, b) } else { (b, a) };
    if big == 0.0 {
        0.0
    } else {
        let r = small / big;
        big * (1.0 + r * r).sqrt()
    }
}

/// [`eigen`]'s signature: `(a, n, vectors, values, work)`.
type EigenKernel = fn(&[f64], usize, &mut [f64], &mut [f64], &mut [f64]) -> bool;

/// [`cholesky_succeeds`]'s signature: `(a, n, scratch)`.
type CholeskyKernel = fn(&[f64], usize, &mut [f64]) -> bool;

/// The eigen-decomposition and the Cholesky test of symmetric `n × n` matrices,
/// instantiated for one order `n` (see the [module documentation](self)). Built at set-up,
/// once per order, so that the calls do not dispatch on `n`.
#[derive(Clone, Copy)]
pub struct SymmetricKernels {
    n: usize,
    /// [`eigen`] for order `n`.
    eigen: EigenKernel,
    /// [`cholesky_succeeds`] for order `n`.
    positive_definite: CholeskyKernel,
}

impl fmt::Debug for SymmetricKernels {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("SymmetricKernels")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl OrderGeneric for SymmetricKernels {
    type Kernel = Self;

    fn instantiate<O: Order>(order: O) -> Self {
        Self {
            n: order.n(),
            eigen: eigen::<O>,
            // The Cholesky test of the larger orders (the run-time instantiation) runs its
            // AVX2 build where the CPU has it, as the Riccati recursion does; the constant
            // small orders run the portable one, as they did when the AVX2 build was added
            // for the large blocks (`benches/RESULTS.md`, dense kernels).
            positive_definite: if O::CONSTANT {
                cholesky_succeeds::<O>
            } else {
                wide::cholesky_succeeds::<O>()
            },
        }
    }
}

impl SymmetricKernels {
    /// The kernels for `n × n` matrices.
    pub fn new(n: usize) -> Self {
        for_order::<Self>(n)
    }

    /// Eigen-decomposition `A = V diag(λ) Vᵀ` of a symmetric `n × n` matrix.
    ///
    /// `a` holds `A` column-major (only read). On success `vectors` (`n²`) holds
    /// orthonormal eigenvectors as columns and `values` (`n`) the eigenvalues (unsorted),
    /// with `work` (`n`) as scratch. Householder reflections reduce `A` to tridiagonal
    /// form, and the implicit QL method with Wilkinson-type shifts diagonalises it,
    /// accumulating every transformation in `V` (the EISPACK `tred2`/`tql2` pair, in the
    /// form of the public-domain JAMA library): about `(4/3 + 6·its) n³` flops. Returns
    /// `false` for non-finite input or if the QL iteration does not converge, never
    /// panics.
    ///
    /// The algorithm squares entries and multiplies sub-diagonal entries together, which
    /// overflows for entries beyond about `1e154` and silently underflows (wrong results)
    /// below about `1e-154`. It is therefore applied to `2⁻ᵏ A` with `2ᵏ ≤ max |A_ij| <
    /// 2ᵏ⁺¹`, and the eigenvalues are scaled back by `2ᵏ`. Every operation of the
    /// algorithm is homogeneous in the scale of `A` (its shifts and rotations are ratios)
    /// and scaling by a power of two is exact, so for matrices in the normal range the
    /// result is bit for bit that of the unscaled computation.
    pub fn symmetric_eigen(
        &self,
        a: &[f64],
        vectors: &mut [f64],
        values: &mut [f64],
        work: &mut [f64],
    ) -> bool {
        (self.eigen)(a, self.n, vectors, values, work)
    }

    /// Whether the symmetric `n × n` matrix `a` (column-major) is positive definite, by
    /// attempting its Cholesky factorisation `A = L Lᵀ` ([`crate::dense::cholesky`] with
    /// positive pivots) in `scratch` (`n² + n` entries): it exists, with positive pivots,
    /// exactly for positive definite matrices. `a` is not modified; non-finite entries give
    /// `false` (they make a pivot infinite or NaN).
    pub fn is_positive_definite(&self, a: &[f64], scratch: &mut [f64]) -> bool {
        (self.positive_definite)(a, self.n, scratch)
    }
}

/// [`SymmetricKernels::symmetric_eigen`] for one matrix of order `n` (the kernels are
/// instantiated on every call; a solver keeps a [`SymmetricKernels`] instead).
#[cfg(test)]
pub fn symmetric_eigen(
    a: &[f64],
    n: usize,
    vectors: &mut [f64],
    values: &mut [f64],
    work: &mut [f64],
) -> bool {
    SymmetricKernels::new(n).symmetric_eigen(a, vectors, values, work)
}

/// [`SymmetricKernels::is_positive_definite`] for one matrix of order `n` (as
/// [`symmetric_eigen`]).
#[cfg(test)]
pub fn is_positive_definite(a: &[f64], n: usize, scratch: &mut [f64]) -> bool {
    SymmetricKernels::new(n).is_positive_definite(a, scratch)
}

/// `(2⁻ᵏ, 2ᵏ)` with `2ᵏ ≤ x < 2ᵏ⁺¹` for finite `x > 0` (`k` clamped to `±1020`, so that
/// both factors are normal numbers), and `(1, 1)` for `x = 0`.
fn power_of_two_scale(x: f64) -> (f64, f64) {
    if x == 0.0 {
        return (1.0, 1.0);
    }
    // A subnormal `x` has the biased exponent 0; the clamp covers it.
    let biased = ((x.to_bits() >> 52) & 0x7ff) as i64;
    let k = (biased - 1023).clamp(-1020, 1020);
    let power = |k: i64| f64::from_bits(((k + 1023) as u64) << 52);
    (power(-k), power(k))
}

/// [`SymmetricKernels::symmetric_eigen`] of order `n` (see [`Order`]): the scaling, then
/// [`tridiagonalize`] and [`diagonalize`], all in one function, so that a constant order
/// propagates into every loop bound. Instantiated whole, rather than only the two phases
/// behind the scaling, it takes about 12 % fewer instructions at orders 3 to 8 and 0.5 %
/// fewer at orders 10 to 42 (callgrind, 2026-12-22): the compiler also sees the slices'
/// lengths `n²` and `n`.
fn eigen<O: Order>(
    a: &[f64],
    n: usize,
    vectors: &mut [f64],
    values: &mut [f64],
    work: &mut [f64],
) -> bool {
    let n = O::of(n).n();
    if n == 0 {
        return true;
    }
    if !a[..n * n].iter().all(|x| x.is_finite()) {
        return false;
    }
    let largest = a[..n * n].iter().fold(0.0f64, |m, x| m.max(x.abs()));
    let (down, up) = power_of_two_scale(largest);
    let v = &mut vectors[..n * n];
    for (x, &y) in v.iter_mut().zip(&a[..n * n]) {
        *x = y * down;
    }
    let (d, e) = (&mut values[..n], &mut work[..n]);
    let converged = decompose(v, d, e, n);
    for x in d.iter_mut() {
        *x *= up;
    }
    converged
}

/// [`tridiagonalize`] then [`diagonalize`].
#[inline(always)]
fn decompose(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) -> bool {
    tridiagonalize(v, d, e, n);
    diagonalize(v, d, e, n)
}

/// Householder reduction of the symmetric matrix in `v` to tridiagonal form: diagonal in
/// `d`, sub-diagonal in `e[1..]`, and `v` overwritten by the orthogonal transformation.
///
/// `v` is column-major, so every inner loop runs down a column (a contiguous slice) and is
/// written as a zip over exact-length slices: the compiler then drops the bounds checks,
/// which otherwise cost several times the arithmetic at these sizes. The operations and
/// their order are those of `tred2`, so the results are the same to the last bit.
#[inline(always)]
fn tridiagonalize(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) {
    let (d, e) = (&mut d[..n], &mut e[..n]);
    for (dj, col) in d.iter_mut().zip(v.chunks_exact(n)) {
        *dj = col[n - 1];
    }
    for i in (1..n).rev() {
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        // Columns `0..i` (the part still to be reduced) and column `i`.
        let (left, right) = v.split_at_mut(i * n);
        let col_i = &mut right[..n];
        if scale == 0.0 {
            e[i] = d[i - 1];
            for ((col_j, dj), vji) in left.chunks_exact_mut(n).zip(&mut d[..i]).zip(&mut *col_i) {
                *dj = col_j[i - 1];
                col_j[i] = 0.0;
                *vji = 0.0;
            }
        } else {
            for x in &mut d[..i] {
                *x /= scale;
                h += *x * *x;
            }
            let mut f = d[i - 1];
            let mut g = h.sqrt();
            if f > 0.0 {
                g = -g;
            }
            e[i] = scale * g;
            h -= f * g;
            d[i - 1] = f - g;
            let (d, e) = (&mut d[..i], &mut e[..i]);
            e.fill(0.0);
            // e = A d (the lower triangle of A, by columns), and column i = d.
            for (j, col_j) in left.chunks_exact(n).enumerate() {
                f = d[j];
                col_i[j] = f;
                let col_j = &col_j[j..i];
                g = e[j] + col_j[0] * f;
                for ((&vkj, &dk), ek) in col_j[1..].iter().zip(&d[j + 1..]).zip(&mut e[j + 1..]) {
                    g += vkj * dk;
                    *ek += vkj * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for (ej, &dj) in e.iter_mut().zip(d.iter()) {
                *ej /= h;
                f += *ej * dj;
            }
            let hh = f / (h + h);
            for (ej, &dj) in e.iter_mut().zip(d.iter()) {
                *ej -= hh * dj;
            }
            // The rank-2 update A −= d eᵀ + e dᵀ of the lower triangle, by columns.
            for (j, col_j) in left.chunks_exact_mut(n).enumerate() {
                f = d[j];
                g = e[j];
                for ((vkj, &ek), &dk) in col_j[j..i].iter_mut().zip(&e[j..]).zip(&d[j..]) {
                    *vkj -= f * ek + g * dk;
                }
                d[j] = col_j[i - 1];
                col_j[i] = 0.0;
            }
        }
        d[i] = h;
    }
    // Accumulate the transformations.
    for i in 0..n - 1 {
        // Columns `0..=i` and column `i + 1`.
        let (left, right) = v.split_at_mut((i + 1) * n);
        let col_i = &mut left[i * n..];
        col_i[n - 1] = col_i[i];
        col_i[i] = 1.0;
        let col_next = &mut right[..=i];
        let h = d[i + 1];
        if h != 0.0 {
            let d = &mut d[..=i];
            for (dk, &vk) in d.iter_mut().zip(col_next.iter()) {
                *dk = vk / h;
            }
            for col_j in left.chunks_exact_mut(n) {
                let col_j = &mut col_j[..=i];
                let mut g = 0.0;
                for (&a, &b) in col_next.iter().zip(col_j.iter()) {
                    g += a * b;
                }
                for (vkj, &dk) in col_j.iter_mut().zip(d.iter()) {
                    *vkj -= g * dk;
                }
            }
        }
        col_next.fill(0.0);
    }
    for (dj, col) in d.iter_mut().zip(v.chunks_exact_mut(n)) {
        *dj = col[n - 1];
        col[n - 1] = 0.0;
    }
    v[n * n - 1] = 1.0;
    e[0] = 0.0;
}

/// Implicit QL iteration on the tridiagonal matrix `(d, e)`, accumulating into `v`.
#[inline(always)]
fn diagonalize(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) -> bool {
    for i in 1..n {
        e[i - 1] = e[i];
    }
    e[n - 1] = 0.0;
    let mut f = 0.0;
    let mut tst1 = 0.0f64;
    let eps = f64::EPSILON;
    for l in 0..n {
        tst1 = tst1.max(d[l].abs() + e[l].abs());
        // The last sub-diagonal entry is zero, so the search stops at n − 1.
        let mut m = l;
        while m < n - 1 && e[m].abs() > eps * tst1 {
            m += 1;
        }
        if m > l {
            let mut iterations = 0;
            loop {
                iterations += 1;
                if iterations > MAX_QL_ITERATIONS {
                    return false;
                }
                let mut g = d[l];
                let mut p = (d[l + 1] - g) / (2.0 * e[l]);
                let mut r = hypot(p, 1.0);
                if p < 0.0 {
                    r = -r;
                }
                d[l] = e[l] / (p + r);
                d[l + 1] = e[l] * (p + r);
                let dl1 = d[l + 1];
                let mut h = g - d[l];
                for x in &mut d[l + 2..n] {
                    *x -= h;
                }
                f += h;
                p = d[m];
                let (mut c, mut c2, mut c3) = (1.0, 1.0, 1.0);
                let el1 = e[l + 1];
                let (mut s, mut s2) = (0.0, 0.0);
                for i in (l..m).rev() {
                    c3 = c2;
                    c2 = c;
                    s2 = s;
                    g = c * e[i];
                    h = c * p;
                    r = hypot(p, e[i]);
                    e[i + 1] = s * r;
                    s = e[i] / r;
                    c = p / r;
                    p = c * d[i] - s * g;
                    d[i + 1] = h + s * (c * g + s * d[i]);
                    // The rotation of columns i and i + 1 of V.
                    let (left, right) = v.split_at_mut((i + 1) * n);
                    for (vi, vn) in left[i * n..].iter_mut().zip(&mut right[..n]) {
                        let t = *vn;
                        *vn = s * *vi + c * t;
                        *vi = c * *vi - s * t;
                    }
                }
                p = -s * s2 * c3 * el1 * e[l] / dl1;
                e[l] = s * p;
                d[l] = c * p;
                if e[l].abs() <= eps * tst1 {
                    break;
                }
            }
        }
        d[l] += f;
        e[l] = 0.0;
    }
    d.iter().all(|x| x.is_finite())
}

/// The Cholesky test of order `n` (see [`SymmetricKernels::is_positive_definite`] and
/// [`Order`]): a copy of `a` factorised in `scratch`, inlined into each instruction-set
/// version (see [`wide`]).
#[inline(always)]
fn cholesky_succeeds<O: Order>(a: &[f64], n: usize, scratch: &mut [f64]) -> bool {
    let n = O::of(n).n();
    let (l, inverse_diagonal) = scratch[..n * n + n].split_at_mut(n * n);
    l.copy_from_slice(&a[..n * n]);
    cholesky(l, n, 0, n, Pivots::Positive, inverse_diagonal)
}

/// The Cholesky test compiled for 256-bit vectors (AVX2) where the CPU running the solver
/// has them, chosen once by [`SymmetricKernels::new`]; the same bits either way (the
/// summation order is fixed by the code, see `crate::dense`).
mod wide {
    use super::{CholeskyKernel, Order};

    /// [`super::cholesky_succeeds`] for order `O`, with AVX2 where the CPU has it.
    pub fn cholesky_succeeds<O: Order>() -> CholeskyKernel {
        #[cfg(all(feature = "std", target_arch = "x86_64"))]
        if std::arch::is_x86_feature_detected!("avx2") {
            return avx2::<O>;
        }
        super::cholesky_succeeds::<O>
    }

    /// [`super::cholesky_succeeds`] with AVX2.
    #[cfg(all(feature = "std", target_arch = "x86_64"))]
    fn avx2<O: Order>(a: &[f64], n: usize, scratch: &mut [f64]) -> bool {
        #[target_feature(enable = "avx2")]
        fn compiled<O: Order>(a: &[f64], n: usize, scratch: &mut [f64]) -> bool {
            super::cholesky_succeeds::<O>(a, n, scratch)
        }
        // SAFETY: `cholesky_succeeds` selects this function only on CPUs with AVX2.
        unsafe { compiled::<O>(a, n, scratch) }
    }
}

/// `out = V diag(λ) Vᵀ` for an `n × n` column-major `v`; `out` is `n²`, column-major.
#[cfg(test)]
pub fn reconstruct(v: &[f64], lambda: &[f64], n: usize, out: &mut [f64]) {
    for j in 0..n {
        for i in 0..=j {
            let mut s = 0.0;
            for (k, &l) in lambda.iter().enumerate().take(n) {
                s += v[i + k * n] * l * v[j + k * n];
            }
            out[i + j * n] = s;
            out[j + i * n] = s;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DMatrix;

    fn pseudo_random_symmetric(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        let mut next = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        let mut a = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..=j {
                let x = next() * 3.0;
                a[i + j * n] = x;
                a[j + i * n] = x;
            }
        }
        a
    }

    #[test]
    fn eigenvalues_match_nalgebra_and_reconstruct_the_matrix() {
        for (n, seed) in [(1, 1), (2, 2), (5, 3), (8, 4), (12, 5)] {
            let a0 = pseudo_random_symmetric(n, seed);
            let mut v = vec![0.0; n * n];
            let (mut lambda, mut work) = (vec![0.0; n], vec![0.0; n]);
            assert!(symmetric_eigen(&a0, n, &mut v, &mut lambda, &mut work));
            let mut ours = lambda.clone();
            let mut theirs: Vec<f64> = DMatrix::from_column_slice(n, n, &a0)
                .symmetric_eigen()
                .eigenvalues
                .iter()
                .copied()
                .collect();
            ours.sort_by(f64::total_cmp);
            theirs.sort_by(f64::total_cmp);
            for (x, y) in ours.iter().zip(&theirs) {
                assert!((x - y).abs() < 1e-12, "{x} vs {y}");
            }
            let mut back = vec![0.0; n * n];
            reconstruct(&v, &lambda, n, &mut back);
            for (x, y) in back.iter().zip(&a0) {
                assert!((x - y).abs() < 1e-12);
            }
        }
    }

    /// `max |x − y|` over two equally long slices.
    fn max_difference(x: &[f64], y: &[f64]) -> f64 {
        x.iter()
            .zip(y)
            .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()))
    }

    /// Checks `V Λ Vᵀ = A` and `Vᵀ V = I` to `1e-12` relative to `max |A_ij|`, and the
    /// positive-definiteness test against the signs of the eigenvalues.
    fn assert_decomposes(a: &[f64], n: usize) {
        let mut v = vec![0.0; n * n];
        let (mut lambda, mut work) = (vec![0.0; n], vec![0.0; n]);
        assert!(symmetric_eigen(a, n, &mut v, &mut lambda, &mut work));
        let scale = a.iter().fold(1e-300f64, |m, x| m.max(x.abs()));
        let mut back = vec![0.0; n * n];
        reconstruct(&v, &lambda, n, &mut back);
        let error = max_difference(&back, a) / scale;
        assert!(error < 1e-12, "n = {n}: reconstruction error {error}");
        let ones = vec![1.0; n];
        let mut gram = vec![0.0; n * n];
        let mut identity = vec![0.0; n * n];
        for i in 0..n {
            identity[i + i * n] = 1.0;
        }
        // Vᵀ V is the reconstruction of Vᵀ with unit weights.
        let mut vt = vec![0.0; n * n];
        for j in 0..n {
            for i in 0..n {
                vt[i + j * n] = v[j + i * n];
            }
        }
        reconstruct(&vt, &ones, n, &mut gram);
        let error = max_difference(&gram, &identity);
        assert!(error < 1e-12, "n = {n}: orthogonality error {error}");
        // Away from singular matrices, the Cholesky test agrees with the spectrum.
        let smallest = lambda.iter().copied().fold(f64::INFINITY, f64::min);
        if smallest.abs() > 1e-8 * scale {
            let mut scratch = vec![0.0; n * n + n];
            assert_eq!(
                is_positive_definite(a, n, &mut scratch),
                smallest > 0.0,
                "n = {n}"
            );
        }
    }

    #[test]
    fn random_matrices_of_every_small_size_decompose() {
        for n in 1..=12 {
            for seed in 0..4 {
                // Indefinite.
                let a = pseudo_random_symmetric(n, 100 * n as u64 + seed);
                assert_decomposes(&a, n);
                // Positive definite: B Bᵀ + I.
                let mut spd = vec![0.0; n * n];
                for j in 0..n {
                    for i in 0..n {
                        spd[i + j * n] = (0..n).map(|k| a[i + k * n] * a[j + k * n]).sum::<f64>()
                            + if i == j { 1.0 } else { 0.0 };
                    }
                }
                assert_decomposes(&spd, n);
                // Repeated eigenvalues: Q diag(2, 2, −1, −1, 2, …) Qᵀ with Q the
                // eigenvectors of `a`.
                let mut q = vec![0.0; n * n];
                let (mut l, mut w) = (vec![0.0; n], vec![0.0; n]);
                assert!(symmetric_eigen(&a, n, &mut q, &mut l, &mut w));
                let repeated: Vec<f64> =
                    (0..n).map(|k| if k % 4 < 2 { 2.0 } else { -1.0 }).collect();
                let mut b = vec![0.0; n * n];
                reconstruct(&q, &repeated, n, &mut b);
                assert_decomposes(&b, n);
                // Sparse, with zero rows: every other row and column of `a` cleared.
                let mut sparse = a.clone();
                for j in 0..n {
                    for i in 0..n {
                        if i % 2 == 1 || j % 2 == 1 {
                            sparse[i + j * n] = 0.0;
                        }
                    }
                }
                assert_decomposes(&sparse, n);
            }
        }
    }

    #[test]
    fn every_constant_order_computes_the_bits_of_the_run_time_one() {
        use crate::shape::LARGEST_CONST_ORDER;
        for n in 1..=LARGEST_CONST_ORDER {
            let constant = SymmetricKernels::new(n);
            let run_time = <SymmetricKernels as OrderGeneric>::instantiate(n);
            let a = pseudo_random_symmetric(n, 300 + n as u64);
            let mut spd = a.clone();
            for i in 0..n {
                // Diagonally dominant (Gershgorin), so positive definite.
                spd[i + i * n] += 4.0 * n as f64;
            }
            for m in [&a, &spd] {
                let mut out = [(); 2].map(|_| (vec![0.0; n * n], vec![0.0; n], vec![0.0; n]));
                for (kernels, (v, l, w)) in [constant, run_time].iter().zip(&mut out) {
                    assert!(kernels.symmetric_eigen(m, v, l, w));
                }
                let bits = |(v, l, _): &(Vec<f64>, Vec<f64>, Vec<f64>)| -> Vec<u64> {
                    v.iter().chain(l).map(|x| x.to_bits()).collect()
                };
                assert_eq!(bits(&out[0]), bits(&out[1]), "n = {n}");
                let mut scratch = [(); 2].map(|_| vec![0.0; n * n + n]);
                let pd = [
                    constant.is_positive_definite(m, &mut scratch[0]),
                    run_time.is_positive_definite(m, &mut scratch[1]),
                ];
                assert_eq!(pd[0], pd[1], "n = {n}");
                if pd[0] {
                    let bits = |s: &[f64]| s.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&scratch[0]), bits(&scratch[1]), "n = {n}");
                }
            }
            assert!(constant.is_positive_definite(&spd, &mut vec![0.0; n * n + n]));
        }
    }

    #[test]
    fn hypot_is_accurate_across_the_range() {
        for (a, b) in [
            (3.0, 4.0),
            (0.0, 0.0),
            (-5.0, 12.0),
            (1e-300, 0.0),
            (1e300, 1e300),
        ] {
            // Exact for these arguments up to a rounding of the result.
            let want = if a == 1e300 {
                1e300 * core::f64::consts::SQRT_2
            } else {
                f64::sqrt(a * a + b * b).max(a.abs())
            };
            let got = hypot(a, b);
            assert!(
                (got - want).abs() <= 2.0 * f64::EPSILON * want,
                "{a}, {b}: {got}"
            );
        }
    }

    #[test]
    fn matrices_near_the_ends_of_the_range_decompose() {
        // Unscaled, the Householder step overflows for the first and the QL sweep
        // underflows for the second; hypot's direct form is out of range for both.
        for factor in [1e200, 1e-200, 1e150] {
            for n in [2, 5, 8] {
                let a: Vec<f64> = pseudo_random_symmetric(n, 7 + n as u64)
                    .iter()
                    .map(|x| x * factor)
                    .collect();
                assert_decomposes(&a, n);
            }
        }
    }

    #[test]
    fn cholesky_detects_definiteness() {
        let mut scratch = [0.0; 12];
        let spd = [4.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 2.0];
        assert!(is_positive_definite(&spd, 3, &mut scratch));
        let indefinite = [1.0, 2.0, 2.0, 1.0];
        assert!(!is_positive_definite(&indefinite, 2, &mut scratch));
        let singular = [1.0, 1.0, 1.0, 1.0];
        assert!(!is_positive_definite(&singular, 2, &mut scratch));
        assert!(!is_positive_definite(&[f64::NAN], 1, &mut scratch));
    }

    #[test]
    fn degenerate_matrices_decompose() {
        // Zero, diagonal, repeated eigenvalues and a rank-one matrix.
        let n = 4;
        let mut rank_one = vec![0.0; 16];
        for j in 0..4 {
            for i in 0..4 {
                rank_one[i + j * 4] = (i + 1) as f64 * (j + 1) as f64;
            }
        }
        let mut diag = vec![0.0; 16];
        for (i, d) in [3.0, -1.0, 3.0, 0.0].iter().enumerate() {
            diag[i + i * 4] = *d;
        }
        for a in [vec![0.0; 16], diag, rank_one] {
            let mut v = vec![0.0; 16];
            let (mut l, mut w) = (vec![0.0; 4], vec![0.0; 4]);
            assert!(symmetric_eigen(&a, n, &mut v, &mut l, &mut w));
            let mut back = vec![0.0; 16];
            reconstruct(&v, &l, n, &mut back);
            for (x, y) in back.iter().zip(&a) {
                assert!((x - y).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn non_finite_input_does_not_panic() {
        let a = vec![1.0, f64::NAN, f64::NAN, 2.0];
        let mut v = vec![0.0; 4];
        let (mut l, mut w) = (vec![0.0; 2], vec![0.0; 2]);
        assert!(!symmetric_eigen(&a, 2, &mut v, &mut l, &mut w));
    }
}
