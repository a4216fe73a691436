//! Small dense linear algebra on caller-provided buffers (no allocation).

/// Maximum implicit-QL iterations per eigenvalue (it typically needs one to three).
const MAX_QL_ITERATIONS: usize = 64;

/// `√(a² + b²)` without destructive overflow or underflow.
fn hypot(a: f64, b: f64) -> f64 {
    let (a, b) = (a.abs(), b.abs());
    let (big, small) = if a > b { (a, b) } else { (b, a) };
    if big == 0.0 {
        0.0
    } else {
        let r = small / big;
        big * (1.0 + r * r).sqrt()
    }
}

/// Eigen-decomposition `A = V diag(λ) Vᵀ` of a symmetric `n × n` matrix.
///
/// `a` holds `A` column-major (only read). On success `vectors` (`n²`) holds orthonormal
/// eigenvectors as columns and `values` (`n`) the eigenvalues (unsorted), with `work` (`n`)
/// as scratch. Householder reflections reduce `A` to tridiagonal form, and the implicit QL
/// method with Wilkinson-type shifts diagonalises it, accumulating every transformation
/// in `V` (the EISPACK `tred2`/`tql2` pair, in the form of the public-domain JAMA
/// library): about `(4/3 + 6·its) n³` flops. Returns `false` for non-finite input or if
/// the QL iteration does not converge, never panics.
pub fn symmetric_eigen(
    a: &[f64],
    n: usize,
    vectors: &mut [f64],
    values: &mut [f64],
    work: &mut [f64],
) -> bool {
    if n == 0 {
        return true;
    }
    if !a[..n * n].iter().all(|x| x.is_finite()) {
        return false;
    }
    let v = &mut vectors[..n * n];
    v.copy_from_slice(&a[..n * n]);
    let (d, e) = (&mut values[..n], &mut work[..n]);
    tridiagonalize(v, d, e, n);
    diagonalize(v, d, e, n)
}

/// Householder reduction of the symmetric matrix in `v` to tridiagonal form: diagonal in
/// `d`, sub-diagonal in `e[1..]`, and `v` overwritten by the orthogonal transformation.
fn tridiagonalize(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) {
    let at = |i: usize, j: usize| i + j * n;
    for j in 0..n {
        d[j] = v[at(n - 1, j)];
    }
    for i in (1..n).rev() {
        let scale: f64 = d[..i].iter().map(|x| x.abs()).sum();
        let mut h = 0.0;
        if scale == 0.0 {
            e[i] = d[i - 1];
            for j in 0..i {
                d[j] = v[at(i - 1, j)];
                v[at(i, j)] = 0.0;
                v[at(j, i)] = 0.0;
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
            e[..i].fill(0.0);
            for j in 0..i {
                f = d[j];
                v[at(j, i)] = f;
                g = e[j] + v[at(j, j)] * f;
                for k in j + 1..i {
                    g += v[at(k, j)] * d[k];
                    e[k] += v[at(k, j)] * f;
                }
                e[j] = g;
            }
            f = 0.0;
            for j in 0..i {
                e[j] /= h;
                f += e[j] * d[j];
            }
            let hh = f / (h + h);
            for j in 0..i {
                e[j] -= hh * d[j];
            }
            for j in 0..i {
                f = d[j];
                g = e[j];
                for k in j..i {
                    v[at(k, j)] -= f * e[k] + g * d[k];
                }
                d[j] = v[at(i - 1, j)];
                v[at(i, j)] = 0.0;
            }
        }
        d[i] = h;
    }
    // Accumulate the transformations.
    for i in 0..n - 1 {
        v[at(n - 1, i)] = v[at(i, i)];
        v[at(i, i)] = 1.0;
        let h = d[i + 1];
        if h != 0.0 {
            for k in 0..=i {
                d[k] = v[at(k, i + 1)] / h;
            }
            for j in 0..=i {
                let mut g = 0.0;
                for k in 0..=i {
                    g += v[at(k, i + 1)] * v[at(k, j)];
                }
                for k in 0..=i {
                    v[at(k, j)] -= g * d[k];
                }
            }
        }
        for k in 0..=i {
            v[at(k, i + 1)] = 0.0;
        }
    }
    for j in 0..n {
        d[j] = v[at(n - 1, j)];
        v[at(n - 1, j)] = 0.0;
    }
    v[at(n - 1, n - 1)] = 1.0;
    e[0] = 0.0;
}

/// Implicit QL iteration on the tridiagonal matrix `(d, e)`, accumulating into `v`.
fn diagonalize(v: &mut [f64], d: &mut [f64], e: &mut [f64], n: usize) -> bool {
    let at = |i: usize, j: usize| i + j * n;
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
                    for k in 0..n {
                        h = v[at(k, i + 1)];
                        v[at(k, i + 1)] = s * v[at(k, i)] + c * h;
                        v[at(k, i)] = c * v[at(k, i)] - s * h;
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

/// Whether the symmetric `n × n` matrix `a` (column-major) is positive definite, by
/// attempting its Cholesky factorisation `A = L Lᵀ` in `scratch` (`n²` entries): it exists,
/// with positive pivots, exactly for positive definite matrices. `a` is not modified;
/// non-finite entries give `false`.
pub fn is_positive_definite(a: &[f64], n: usize, scratch: &mut [f64]) -> bool {
    let l = &mut scratch[..n * n];
    l.copy_from_slice(&a[..n * n]);
    for j in 0..n {
        let mut d = l[j + j * n];
        for k in 0..j {
            d -= l[j + k * n] * l[j + k * n];
        }
        // `!(d > 0)` also rejects NaN.
        if d.is_nan() || d <= 0.0 {
            return false;
        }
        let d = d.sqrt();
        l[j + j * n] = d;
        for i in j + 1..n {
            let mut s = l[i + j * n];
            for k in 0..j {
                s -= l[i + k * n] * l[j + k * n];
            }
            l[i + j * n] = s / d;
        }
    }
    true
}

/// `out = V diag(λ) Vᵀ` for an `n × n` column-major `v`; `out` is `n²`, column-major.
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

    #[test]
    fn cholesky_detects_definiteness() {
        let mut scratch = [0.0; 9];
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
