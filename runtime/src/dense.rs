//! Small dense kernels on column-major slices: the Riccati recursion's products and
//! factorisations, and the Cholesky test of the convexifier ([`crate::linalg`]).
//!
//! The stage blocks are a handful to a few dozen rows wide (`NX + NU` is 4 to 12 in the
//! thesis' models, 42 for the zoo's chain of eight masses), so these are plain loops over
//! exact-length slices, written so that the compiler can drop the bounds checks and
//! vectorise; a BLAS would spend more on its call overhead than on the arithmetic at the
//! small end. Two things keep the larger blocks fast:
//!
//! - **Independent partial sums.** A dot product summed in one accumulator is a chain of
//!   dependent additions (one addition's latency per entry, and IEEE semantics forbid the
//!   compiler to reassociate it); [`dot`] keeps [`LANES`] partial sums, which the compiler
//!   maps onto vector registers.
//! - **Register blocking.** [`add_matrix_vector`] adds four columns at a time, so each
//!   entry of the result is loaded and stored once per four columns instead of once per
//!   column; the matrix products of the recursion are built from it.
//!
//! The summation order is fixed by the code, not by the instruction set, so every target
//! computes the same bits.

#[allow(unused_imports)] // only `FloatMath`, unused where `std` is linked
use crate::prelude::*;

/// The order from which the register-blocked forms pay: with fewer rows a product runs a
/// column at a time, and the recursion forms `Jᵀ(PJ)` by dot products. The bookkeeping of
/// the four-column blocks and of the transposed Jacobian costs instructions that only the
/// shorter dependency chains of larger blocks repay: measured by callgrind and thread CPU
/// time on the zoo (2026-12-22), the blocked forms took 3× the factorisation's
/// instructions on the cart-pole (`NX = 4`), 1.4× and a 0.75× slower cold solve on the
/// 3-mass chain (`NX = 9`), 1.1× but a 1.13× faster real-time iteration on the quadrotor
/// (`NX = 12`), and ran the chains of 5 to 8 masses (`NX = 21…39`) 1.2–1.35× faster.
pub const BLOCKED_FROM: usize = 12;

/// Number of partial sums of [`dot`] (two 128-bit or one 256-bit vector of `f64`).
pub const LANES: usize = 4;

/// `Σ a_i b_i` over the length of `a` (`b` may be longer).
///
/// Below `2·LANES` entries the sum runs in order from the first product: the addition
/// `0.0 + x` only turns `−0.0` into `+0.0`, but as an IEEE operation the compiler must keep
/// it, one instruction per dot product in the recursion's innermost loops. From `2·LANES`
/// entries on, [`LANES`] partial sums `s_l = Σ_{i ≡ l mod LANES} a_i b_i` over the leading
/// multiple of `LANES` entries are combined as `(s_0 + s_2) + (s_1 + s_3)` and the
/// remaining entries added in order.
#[inline(always)]
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len();
    let b = &b[..n];
    if n < 2 * LANES {
        let Some((&a0, a)) = a.split_first() else {
            return 0.0;
        };
        let mut s = a0 * b[0];
        for (x, y) in a.iter().zip(&b[1..]) {
            s += x * y;
        }
        return s;
    }
    let body = n - n % LANES;
    let (a_body, a_tail) = a.split_at(body);
    let (b_body, b_tail) = b.split_at(body);
    let mut lanes = [0.0; LANES];
    for l in 0..LANES {
        lanes[l] = a_body[l] * b_body[l];
    }
    for (x, y) in a_body[LANES..]
        .chunks_exact(LANES)
        .zip(b_body[LANES..].chunks_exact(LANES))
    {
        for l in 0..LANES {
            lanes[l] += x[l] * y[l];
        }
    }
    let mut s = (lanes[0] + lanes[2]) + (lanes[1] + lanes[3]);
    for (x, y) in a_tail.iter().zip(b_tail) {
        s += x * y;
    }
    s
}

/// `y += α x` over the length of `x` (`y` may be longer).
#[inline(always)]
pub fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    let n = x.len();
    let y = &mut y[..n];
    for i in 0..n {
        y[i] += alpha * x[i];
    }
}

/// `y += (x_0 c_0 + x_1 c_1) + (x_2 c_2 + x_3 c_3)` over the length of `y` (the columns
/// `c_l` may be longer): four columns of a matrix–vector product at once, the register
/// block of [`add_matrix_vector`] and of [`cholesky`].
#[inline(always)]
pub fn add_four_columns(x: [f64; 4], c: [&[f64]; 4], y: &mut [f64]) {
    let n = y.len();
    let (c0, c1, c2, c3) = (&c[0][..n], &c[1][..n], &c[2][..n], &c[3][..n]);
    for i in 0..n {
        y[i] += (x[0] * c0[i] + x[1] * c1[i]) + (x[2] * c2[i] + x[3] * c3[i]);
    }
}

/// `y += A x` for the column-major `rows × x.len()` matrix `A` whose column `j` is
/// `a[j·ld .. j·ld + rows]`; zero entries of `x` (structural zeros of a dynamics
/// Jacobian) are skipped. From [`BLOCKED_FROM`] rows on, the columns are added four at a
/// time ([`add_four_columns`]; a group whose four `x_j` are zero is skipped), the last
/// `x.len() mod 4` one at a time.
#[inline(always)]
pub fn add_matrix_vector(a: &[f64], ld: usize, rows: usize, x: &[f64], y: &mut [f64]) {
    let y = &mut y[..rows];
    let column = |j: usize| &a[j * ld..j * ld + rows];
    if rows < BLOCKED_FROM {
        for (j, &xj) in x.iter().enumerate() {
            if xj != 0.0 {
                axpy(xj, column(j), y);
            }
        }
        return;
    }
    let mut groups = x.chunks_exact(4);
    for (g, xs) in (&mut groups).enumerate() {
        // A group of four structural zeros is skipped; zeros inside a group cost a
        // multiplication each, less than sorting them out.
        if xs.iter().all(|&v| v == 0.0) {
            continue;
        }
        let j = 4 * g;
        add_four_columns(
            [xs[0], xs[1], xs[2], xs[3]],
            [column(j), column(j + 1), column(j + 2), column(j + 3)],
            y,
        );
    }
    let tail = x.len() - groups.remainder().len();
    for (j, &xj) in groups.remainder().iter().enumerate() {
        if xj != 0.0 {
            axpy(xj, column(tail + j), y);
        }
    }
}

/// `out = a b` for column-major `a` (`m × k`) and `b` (`k × n`), `out` `m × n`; zero
/// entries of `b` (structural zeros of a dynamics Jacobian) are skipped.
#[inline(always)]
pub fn mul(a: &[f64], b: &[f64], out: &mut [f64], m: usize, k: usize) {
    let a = &a[..m * k];
    for (bj, oj) in b.chunks_exact(k).zip(out.chunks_exact_mut(m)) {
        oj.fill(0.0);
        add_matrix_vector(a, m, m, bj, oj);
    }
}

/// `out = aᵀ` for the column-major `m × n` matrix `a` (`out` is `n × m`, column-major).
#[inline(always)]
pub fn transpose(a: &[f64], m: usize, n: usize, out: &mut [f64]) {
    let out = &mut out[..m * n];
    for (j, aj) in a[..m * n].chunks_exact(m).enumerate() {
        for (i, &v) in aj.iter().enumerate() {
            out[j + i * n] = v;
        }
    }
}

/// `out[i] += Σ_r a[r, i] v[r]` (`out += aᵀ v`) for column-major `a` with `m` rows.
#[inline(always)]
pub fn add_transpose_times(a: &[f64], v: &[f64], out: &mut [f64], m: usize) {
    for (ai, o) in a.chunks_exact(m).zip(out.iter_mut()) {
        *o += dot(ai, v);
    }
}

/// `out += a v` for column-major `a` with `m` rows (`out` has `m` entries); zero entries
/// of `v` are skipped.
#[inline(always)]
pub fn add_times(a: &[f64], v: &[f64], out: &mut [f64], m: usize) {
    add_matrix_vector(a, m, m, v, out);
}

/// Copies the strictly lower triangle of the column-major `n × n` matrix `a` into its
/// upper triangle.
#[inline(always)]
pub fn mirror_lower(a: &mut [f64], n: usize) {
    for j in 0..n {
        for i in j + 1..n {
            a[j + i * n] = a[i + j * n];
        }
    }
}

/// A lower-triangular `n × n` matrix `L` stored inside a larger column-major matrix with
/// leading dimension `ld`: `L[i, j] = a[start + i + j·ld]` for `i ≥ j`, with the
/// reciprocals of its diagonal in `inverse_diagonal` (as [`cholesky`] writes them).
///
/// The substitutions multiply by the reciprocals instead of dividing by the diagonal: in
/// the recursion's sweeps every stage's solve waits for the previous stage's, so the
/// latency of a division (several times that of a multiplication) is paid in series.
#[derive(Clone, Copy)]
pub struct Lower<'a> {
    /// The storage of the enclosing matrix.
    pub a: &'a [f64],
    /// Leading dimension of the enclosing matrix.
    pub ld: usize,
    /// Index of `L[0, 0]` in `a`.
    pub start: usize,
    /// Order of `L`.
    pub n: usize,
    /// `1 / L[j, j]`, `n` entries.
    pub inverse_diagonal: &'a [f64],
}

impl Lower<'_> {
    /// Column `j` of `L` from the diagonal down (`n − j` entries).
    #[inline(always)]
    fn column(&self, j: usize) -> &[f64] {
        let start = self.start + j + j * self.ld;
        &self.a[start..start + self.n - j]
    }

    /// Solves `L x = b` in place.
    #[inline(always)]
    pub fn solve(&self, x: &mut [f64]) {
        let x = &mut x[..self.n];
        let inverse = &self.inverse_diagonal[..self.n];
        for j in 0..self.n {
            let col = self.column(j);
            let xj = x[j] * inverse[j];
            x[j] = xj;
            axpy(-xj, &col[1..], &mut x[j + 1..]);
        }
    }

    /// Solves `Lᵀ x = b` in place.
    #[inline(always)]
    pub fn solve_transpose(&self, x: &mut [f64]) {
        let x = &mut x[..self.n];
        let inverse = &self.inverse_diagonal[..self.n];
        for j in (0..self.n).rev() {
            let col = self.column(j);
            let s = x[j] - dot(&col[1..], &x[j + 1..]);
            x[j] = s * inverse[j];
        }
    }
}

/// How negative, relative to its diagonal entry, a pivot may come out and still count as
/// rounding (the cancellation error of a Schur complement is about `n·ε` of the diagonal;
/// a block that is indefinite by more than this fraction is rejected).
const NEGATIVE_PIVOT: f64 = 1e-8;

/// The smallest pivot [`Pivots::Require`] accepts, relative to its diagonal entry: the
/// Schur complement must keep more than rounding of it.
const REQUIRED_MARGIN: f64 = 1e-8;

/// What [`cholesky`] does with a small pivot.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Pivots {
    /// Raise a pivot below `floor · (1 + A_jj)` to that floor (rounding in the Schur
    /// complements of a block with very large entries, as the interior-point weights
    /// produce near a solution): the factor is then that of a slightly perturbed matrix,
    /// which is harmless because the interior-point method evaluates its residuals
    /// exactly. Fails for a non-positive diagonal entry (an unpenalised and unconstrained
    /// control) and for a pivot more negative than rounding explains (an indefinite block).
    Regularize(f64),
    /// Fail unless every pivot exceeds `max(floor, 10⁻⁸ · A_jj)`: a test of positive
    /// definiteness with a margin (see `sqp::reduced_hessian`).
    Require(f64),
    /// Fail unless every pivot is positive: the plain test of positive definiteness (the
    /// convexifier's, see [`crate::linalg::SymmetricKernels::is_positive_definite`]).
    Positive,
}

/// In-place Cholesky factorisation `A = L Lᵀ` of the `n × n` block at (`offset`,
/// `offset`) of a column-major matrix with leading dimension `ld`, reading and writing
/// the lower triangle only, and `1 / L[j, j]` into `inverse_diagonal` (`n` entries; the
/// columns are scaled by it too, one division per column). The one Cholesky kernel of
/// the runtime: the Riccati recursion's control blocks and the convexifier's test
/// ([`crate::linalg::SymmetricKernels::is_positive_definite`]).
///
/// Left-looking by columns: column `j` from the diagonal down receives
/// `A_·j −= Σ_{k<j} L_·k L_jk`, four columns `k` at a time ([`add_four_columns`]; the
/// remaining `j mod 4` one at a time, in order), then its pivot is tested, so a matrix that
/// fails costs only the columns up to its first failing pivot. Every inner loop runs down
/// a contiguous column. Small pivots are treated as `pivots` says. Returns `false`,
/// leaving the factor unusable, for a pivot that is not finite and for one that `pivots`
/// rejects.
#[inline(always)]
pub fn cholesky(
    a: &mut [f64],
    ld: usize,
    offset: usize,
    n: usize,
    pivots: Pivots,
    inverse_diagonal: &mut [f64],
) -> bool {
    let inverse_diagonal = &mut inverse_diagonal[..n];
    for j in 0..n {
        let (left, right) = a.split_at_mut((offset + j) * ld);
        let col_j = &mut right[offset + j..offset + n];
        // Column k of L from row j down, and L[j, k].
        let column =
            |k: usize| &left[(offset + k) * ld + offset + j..(offset + k) * ld + offset + n];
        let coefficient = |k: usize| left[(offset + k) * ld + offset + j];
        let diagonal = col_j[0];
        let mut k = 0;
        while k + 4 <= j {
            add_four_columns(
                [
                    -coefficient(k),
                    -coefficient(k + 1),
                    -coefficient(k + 2),
                    -coefficient(k + 3),
                ],
                [column(k), column(k + 1), column(k + 2), column(k + 3)],
                col_j,
            );
            k += 4;
        }
        for k in k..j {
            let f = coefficient(k);
            for (x, &l) in col_j.iter_mut().zip(column(k)) {
                *x -= l * f;
            }
        }
        let mut d = col_j[0];
        if !d.is_finite() {
            return false;
        }
        match pivots {
            Pivots::Regularize(floor) => {
                let minimum = floor * (1.0 + diagonal.abs());
                if d < minimum {
                    if diagonal.is_nan() || diagonal <= 0.0 || d < -NEGATIVE_PIVOT * diagonal {
                        return false;
                    }
                    d = minimum;
                }
            }
            Pivots::Require(floor) => {
                if d <= floor.max(REQUIRED_MARGIN * diagonal) {
                    return false;
                }
            }
            Pivots::Positive => {
                if d <= 0.0 {
                    return false;
                }
            }
        }
        let d = d.sqrt();
        let inverse = 1.0 / d;
        col_j[0] = d;
        inverse_diagonal[j] = inverse;
        for x in &mut col_j[1..] {
            *x *= inverse;
        }
    }
    true
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn cholesky_of_an_embedded_block_solves_both_triangles() {
        // A 2 × 2 block at offset 1 of a 3 × 3 matrix: [[4, 2], [2, 5]] = L Lᵀ with
        // L = [[2, 0], [1, 2]].
        let mut a = [9.0, 9.0, 9.0, 9.0, 4.0, 2.0, 9.0, 2.0, 5.0];
        let mut inverse = [0.0; 2];
        assert!(cholesky(
            &mut a,
            3,
            1,
            2,
            Pivots::Regularize(1e-14),
            &mut inverse
        ));
        assert_eq!((a[4], a[5], a[8]), (2.0, 1.0, 2.0));
        assert_eq!(inverse, [0.5, 0.5]);
        let l = Lower {
            a: &a,
            ld: 3,
            start: 4,
            n: 2,
            inverse_diagonal: &inverse,
        };
        // L x = (2, 5) → x = (1, 2); Lᵀ x = (4, 4) → x = (1, 2).
        let mut x = [2.0, 5.0];
        l.solve(&mut x);
        assert_eq!(x, [1.0, 2.0]);
        let mut x = [4.0, 4.0];
        l.solve_transpose(&mut x);
        assert_eq!(x, [1.0, 2.0]);
    }

    #[test]
    fn cholesky_rejects_singular_blocks_and_floors_rounding() {
        // [[1, 1], [1, 1]]: the second pivot is 0 but the diagonal is positive, so it is
        // raised to the floor; [[0]] is singular outright.
        let mut inverse = [0.0; 2];
        let mut a = [1.0, 1.0, 1.0, 1.0];
        assert!(cholesky(
            &mut a,
            2,
            0,
            2,
            Pivots::Regularize(1e-10),
            &mut inverse
        ));
        assert!((a[3] - (2e-10f64).sqrt()).abs() < 1e-15);
        let mut z = [0.0];
        assert!(!cholesky(
            &mut z,
            1,
            0,
            1,
            Pivots::Regularize(1e-10),
            &mut inverse
        ));
        let mut indefinite = [1.0, 2.0, 2.0, 1.0];
        assert!(!cholesky(
            &mut indefinite,
            2,
            0,
            2,
            Pivots::Regularize(1e-10),
            &mut inverse
        ));
        let mut nan = [f64::NAN];
        assert!(!cholesky(
            &mut nan,
            1,
            0,
            1,
            Pivots::Regularize(1e-10),
            &mut inverse
        ));
    }

    /// Deterministic values in `[-1, 1)`, a tenth of them zero (structural zeros).
    pub(crate) fn values(n: usize, seed: u64) -> Vec<f64> {
        let mut state = seed;
        (0..n)
            .map(|_| {
                state = state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let v = ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
                if (state >> 7) % 10 == 0 {
                    0.0
                } else {
                    v
                }
            })
            .collect()
    }

    #[test]
    fn blocked_kernels_agree_with_the_plain_sums() {
        // Every length around the block sizes (4 columns, LANES partial sums).
        for n in 0..=19 {
            let (a, b) = (values(n, 1 + n as u64), values(n, 100 + n as u64));
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            assert!(
                (dot(&a, &b) - plain).abs() <= 1e-14 * n as f64,
                "dot, n = {n}"
            );
            for rows in [1, 3, 8, 13] {
                let ld = rows + 2;
                let m = values(ld * n, 7 + n as u64);
                let mut y = values(rows, 9);
                let mut want = y.clone();
                for (j, &xj) in a.iter().enumerate() {
                    for i in 0..rows {
                        want[i] += m[i + j * ld] * xj;
                    }
                }
                add_matrix_vector(&m, ld, rows, &a, &mut y);
                for i in 0..rows {
                    assert!((y[i] - want[i]).abs() <= 1e-14 * (n + 1) as f64);
                }
            }
        }
        let a = values(12, 3);
        let mut t = vec![0.0; 12];
        transpose(&a, 3, 4, &mut t);
        for i in 0..3 {
            for j in 0..4 {
                assert_eq!(t[j + i * 4], a[i + j * 3]);
            }
        }
    }

    #[test]
    fn products_match_the_definitions() {
        // a = [[1, 3], [2, 4]] (column-major [1, 2, 3, 4]), b = [[0, 1], [1, 2]].
        let a = [1.0, 2.0, 3.0, 4.0];
        let b = [0.0, 1.0, 1.0, 2.0];
        let mut out = [0.0; 4];
        mul(&a, &b, &mut out, 2, 2);
        assert_eq!(out, [3.0, 4.0, 7.0, 10.0]);
        let mut t = [1.0, 1.0];
        add_transpose_times(&a, &[1.0, 1.0], &mut t, 2);
        assert_eq!(t, [4.0, 8.0]);
        let mut s = [0.0, 0.0];
        add_times(&a, &[1.0, 1.0], &mut s, 2);
        assert_eq!(s, [4.0, 6.0]);
    }
}
