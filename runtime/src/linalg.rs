//! Small dense linear algebra on caller-provided buffers (no allocation).

/// Maximum number of cyclic Jacobi sweeps. Jacobi converges quadratically once the
/// off-diagonal mass is small; for the block sizes of stage Hessians (up to a few dozen)
/// it needs well under ten sweeps to reach machine precision.
const MAX_SWEEPS: usize = 64;

/// Eigen-decomposition `A = V Λ Vᵀ` of a symmetric `n × n` matrix by the cyclic Jacobi
/// method.
///
/// `a` holds `A` column-major and is overwritten: on return its diagonal holds the
/// eigenvalues `Λ` (unsorted) and its off-diagonal is (numerically) zero. `v` (`n²`)
/// receives the orthonormal eigenvectors as columns, `v[:, i]` belonging to `a[i, i]`.
///
/// Each sweep applies one plane rotation `J(p, q, θ)` per pair `p < q`, chosen so that the
/// rotated entry `(Jᵀ A J)_pq` vanishes (Golub & Van Loan, §8.5). The iteration stops when
/// the off-diagonal Frobenius norm is below `ε · ‖A‖_F` or after [`MAX_SWEEPS`] sweeps;
/// returns whether it converged. Only the entries of `a` are read, so it must be
/// symmetric; non-finite entries give non-finite eigenvalues, never a panic.
pub fn symmetric_eigen(a: &mut [f64], v: &mut [f64], n: usize) -> bool {
    debug_assert!(a.len() >= n * n && v.len() >= n * n);
    v[..n * n].fill(0.0);
    for i in 0..n {
        v[i + i * n] = 1.0;
    }
    let total: f64 = a[..n * n].iter().map(|x| x * x).sum();
    let threshold = (f64::EPSILON * f64::EPSILON) * total;
    for _ in 0..MAX_SWEEPS {
        let mut off = 0.0;
        for q in 0..n {
            for p in 0..q {
                off += 2.0 * a[p + q * n] * a[p + q * n];
            }
        }
        // NaN input makes `off` NaN: stop, since its rotations would be meaningless.
        if off.is_nan() {
            return false;
        }
        if off <= threshold {
            return true;
        }
        for q in 1..n {
            for p in 0..q {
                rotate(a, v, n, p, q);
            }
        }
    }
    false
}

/// One Jacobi rotation annihilating `a[p, q]` (`p < q`).
fn rotate(a: &mut [f64], v: &mut [f64], n: usize, p: usize, q: usize) {
    let apq = a[p + q * n];
    if apq == 0.0 {
        return;
    }
    let app = a[p + p * n];
    let aqq = a[q + q * n];
    // θ = (a_qq − a_pp) / (2 a_pq); t = tan of the rotation angle, the root of
    // t² + 2θt − 1 = 0 of smaller magnitude (the stable choice).
    let theta = (aqq - app) / (2.0 * apq);
    let t = theta.signum() / (theta.abs() + theta.hypot(1.0));
    let c = 1.0 / t.hypot(1.0);
    let s = t * c;
    // A ← A J: columns p and q.
    for k in 0..n {
        let akp = a[k + p * n];
        let akq = a[k + q * n];
        a[k + p * n] = c * akp - s * akq;
        a[k + q * n] = s * akp + c * akq;
    }
    // A ← Jᵀ A: rows p and q.
    for k in 0..n {
        let apk = a[p + k * n];
        let aqk = a[q + k * n];
        a[p + k * n] = c * apk - s * aqk;
        a[q + k * n] = s * apk + c * aqk;
    }
    a[p + q * n] = 0.0;
    a[q + p * n] = 0.0;
    // V ← V J.
    for k in 0..n {
        let vkp = v[k + p * n];
        let vkq = v[k + q * n];
        v[k + p * n] = c * vkp - s * vkq;
        v[k + q * n] = s * vkp + c * vkq;
    }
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
            let mut a = a0.clone();
            let mut v = vec![0.0; n * n];
            assert!(symmetric_eigen(&mut a, &mut v, n));
            let mut ours: Vec<f64> = (0..n).map(|i| a[i + i * n]).collect();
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
            let lambda: Vec<f64> = (0..n).map(|i| a[i + i * n]).collect();
            let mut back = vec![0.0; n * n];
            reconstruct(&v, &lambda, n, &mut back);
            for (x, y) in back.iter().zip(&a0) {
                assert!((x - y).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn non_finite_input_does_not_panic() {
        let mut a = vec![1.0, f64::NAN, f64::NAN, 2.0];
        let mut v = vec![0.0; 4];
        assert!(!symmetric_eigen(&mut a, &mut v, 2));
    }
}
