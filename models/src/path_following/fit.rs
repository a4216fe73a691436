//! Local polynomial approximations of a reference path, p_j(θ) ≈ Σ_i c_{j,i}(θ − θ_c)^i,
//! fitted by linear least squares (the regression (5.24), and the per-stage fits of the
//! sinusoid).

use super::augmented::{DEGREE, NC};
use crate::ScenarioError;

/// A polynomial approximation of the three path components around a centre θ_c.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LocalPolynomial {
    /// θ_c.
    pub centre: f64,
    /// `coefficients[j][i]` = c_{j,i}, the coefficient of (θ − θ_c)^i in p_{j+1}; entries
    /// above the fitted degree are zero.
    pub coefficients: [[f64; NC]; 3],
}

impl LocalPolynomial {
    /// `p(θ)`.
    pub fn point(&self, theta: f64) -> [f64; 3] {
        let s = theta - self.centre;
        self.coefficients
            .map(|c| c.iter().rev().fold(0.0, |acc, &ci| acc * s + ci))
    }

    /// `p′(θ)`.
    pub fn slope(&self, theta: f64) -> [f64; 3] {
        let s = theta - self.centre;
        self.coefficients
            .map(|c| (1..NC).rev().fold(0.0, |acc, i| acc * s + i as f64 * c[i]))
    }

    /// The least-squares polynomial of degree `degree` ≤ [`DEGREE`] through `samples`
    /// `(θ_i, p(θ_i))`, centred at `centre`:
    /// `min_c Σ_i ‖p(θ_i) − Σ_k c_k (θ_i − θ_c)^k‖²`, per component.
    ///
    /// The problem is solved in the scaled variable `s = (θ − θ_c)/ρ`,
    /// ρ = max_i |θ_i − θ_c|, by a Householder QR factorisation of the Vandermonde matrix
    /// (never the normal equations), and the coefficients are scaled back by ρ^{−k}.
    /// Errors: a degree above [`DEGREE`], fewer distinct samples than coefficients, or a
    /// non-finite sample.
    pub fn fit(
        samples: &[(f64, [f64; 3])],
        centre: f64,
        degree: usize,
    ) -> Result<Self, ScenarioError> {
        if degree > DEGREE {
            return Err(ScenarioError(format!(
                "polynomial degree {degree} exceeds the model's DEGREE = {DEGREE}"
            )));
        }
        let n = degree + 1;
        let m = samples.len();
        if m < n {
            return Err(ScenarioError(format!(
                "a degree-{degree} fit needs at least {n} samples, got {m}"
            )));
        }
        let finite = samples
            .iter()
            .all(|(t, p)| t.is_finite() && p.iter().all(|v| v.is_finite()));
        if !(finite && centre.is_finite()) {
            return Err(ScenarioError("non-finite sample in a path fit".into()));
        }
        let rho = samples
            .iter()
            .map(|(t, _)| (t - centre).abs())
            .fold(0.0, f64::max);
        if rho == 0.0 {
            return Err(ScenarioError("all fit samples are at the centre".into()));
        }
        // A (m × n, column-major) and the three right-hand sides B (m × 3).
        let mut a = vec![0.0; m * n];
        let mut b = vec![0.0; m * 3];
        for (i, (t, p)) in samples.iter().enumerate() {
            let s = (t - centre) / rho;
            let mut pow = 1.0;
            for k in 0..n {
                a[i + k * m] = pow;
                pow *= s;
            }
            for j in 0..3 {
                b[i + j * m] = p[j];
            }
        }
        let solution = least_squares(&mut a, m, n, &mut b, 3)?;
        let mut coefficients = [[0.0; NC]; 3];
        for (j, c) in coefficients.iter_mut().enumerate() {
            let mut scale = 1.0;
            for k in 0..n {
                c[k] = solution[k + j * n] / scale;
                scale *= rho;
            }
        }
        Ok(LocalPolynomial {
            centre,
            coefficients,
        })
    }
}

/// Solves `min ‖A x − b‖` for `nrhs` right-hand sides by Householder QR (A is m × n with
/// m ≥ n, column-major, overwritten; b is m × nrhs, overwritten). Returns x (n × nrhs).
/// Fails if A is numerically rank deficient (a diagonal entry of R below 1e-12 of the
/// largest).
fn least_squares(
    a: &mut [f64],
    m: usize,
    n: usize,
    b: &mut [f64],
    nrhs: usize,
) -> Result<Vec<f64>, ScenarioError> {
    for k in 0..n {
        let norm = (k..m).map(|i| a[i + k * m].powi(2)).sum::<f64>().sqrt();
        if norm == 0.0 {
            continue;
        }
        // v = a_k + sign(a_kk) ‖a_k‖ e_k makes the reflection numerically stable.
        let alpha = if a[k + k * m] >= 0.0 { -norm } else { norm };
        let v0 = a[k + k * m] - alpha;
        let mut v: Vec<f64> = (k..m).map(|i| a[i + k * m]).collect();
        v[0] = v0;
        let vv: f64 = v.iter().map(|x| x * x).sum();
        let apply = |col: &mut [f64]| {
            let dot: f64 = v.iter().zip(&col[k..]).map(|(vi, ci)| vi * ci).sum();
            let f = 2.0 * dot / vv;
            for (ci, vi) in col[k..].iter_mut().zip(&v) {
                *ci -= f * vi;
            }
        };
        for j in k..n {
            apply(&mut a[j * m..(j + 1) * m]);
        }
        for j in 0..nrhs {
            apply(&mut b[j * m..(j + 1) * m]);
        }
    }
    let largest = (0..n).map(|k| a[k + k * m].abs()).fold(0.0, f64::max);
    if (0..n).any(|k| a[k + k * m].abs() <= 1e-12 * largest) {
        return Err(ScenarioError(
            "path fit: the samples do not determine the polynomial (rank deficient)".into(),
        ));
    }
    let mut x = vec![0.0; n * nrhs];
    for j in 0..nrhs {
        for k in (0..n).rev() {
            let s: f64 = (k + 1..n).map(|i| a[k + i * m] * x[i + j * n]).sum();
            x[k + j * n] = (b[k + j * m] - s) / a[k + k * m];
        }
    }
    Ok(x)
}

/// `count` Chebyshev points of the first kind mapped to `[lo, hi]` (the nodes that keep a
/// polynomial fit close to the best uniform approximation on the interval).
pub fn chebyshev_points(lo: f64, hi: f64, count: usize) -> Vec<f64> {
    let (c, r) = (0.5 * (lo + hi), 0.5 * (hi - lo));
    (0..count)
        .map(|i| {
            let angle = std::f64::consts::PI * (2 * i + 1) as f64 / (2 * count) as f64;
            c - r * angle.cos()
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_polynomial_of_the_fitted_degree_is_recovered_exactly() {
        // p₁ = 1 − 2s + 0.5s³, p₂ = s⁵, p₃ = 3 around θ_c = −4.
        let exact = |t: f64| {
            let s = t + 4.0;
            [1.0 - 2.0 * s + 0.5 * s.powi(3), s.powi(5), 3.0]
        };
        let samples: Vec<_> = chebyshev_points(-6.0, -1.0, 9)
            .into_iter()
            .map(|t| (t, exact(t)))
            .collect();
        let fit = LocalPolynomial::fit(&samples, -4.0, 5).unwrap();
        let want = [
            [1.0, -2.0, 0.0, 0.5, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
            [3.0, 0.0, 0.0, 0.0, 0.0, 0.0],
        ];
        for (got, want) in fit.coefficients.iter().flatten().zip(want.iter().flatten()) {
            assert!((got - want).abs() < 1e-11);
        }
        // The slope against a central difference of the point.
        let (t, h) = (-2.3, 1e-6);
        let (pp, pm) = (fit.point(t + h), fit.point(t - h));
        let d = fit.slope(t);
        for j in 0..3 {
            assert!((d[j] - (pp[j] - pm[j]) / (2.0 * h)).abs() < 1e-6);
        }
    }

    #[test]
    fn a_line_fit_is_the_regression_line() {
        // Least squares of (0, 0), (1, 1), (2, 1): slope 1/2, intercept 1/6.
        let samples = [(0.0, [0.0; 3]), (1.0, [1.0; 3]), (2.0, [1.0; 3])];
        let fit = LocalPolynomial::fit(&samples, 0.0, 1).unwrap();
        assert!((fit.coefficients[0][0] - 1.0 / 6.0).abs() < 1e-14);
        assert!((fit.coefficients[0][1] - 0.5).abs() < 1e-14);
    }

    #[test]
    fn bad_fits_are_errors() {
        let samples = [(0.0, [0.0; 3]), (1.0, [1.0; 3])];
        assert!(LocalPolynomial::fit(&samples, 0.0, 2).is_err());
        assert!(LocalPolynomial::fit(&samples, 0.0, DEGREE + 1).is_err());
        let same = [(1.0, [0.0; 3]), (1.0, [1.0; 3]), (1.0, [2.0; 3])];
        assert!(LocalPolynomial::fit(&same, 0.0, 1).is_err());
        let nan = [(0.0, [f64::NAN; 3]), (1.0, [1.0; 3])];
        assert!(LocalPolynomial::fit(&nan, 0.0, 1).is_err());
    }
}
