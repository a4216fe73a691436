//! Adaptive Gauss–Kronrod quadrature (7-point Gauss, 15-point Kronrod, as QUADPACK's QK15).
//!
//! On each subinterval the 15-point Kronrod rule K₁₅ (exact for polynomials of degree ≤ 22)
//! gives the value and |K₁₅ − G₇| the error estimate, where G₇ (exact to degree 13) reuses
//! seven of the nodes. An interval whose estimate exceeds its share of the tolerance
//! (proportional to its length) is halved. For integrands analytic on the interval, such
//! as 1/B(t) with B a positive polynomial, |K₁₅ − G₇| is dominated by the error of G₇ and
//! overestimates the error of K₁₅ by orders of magnitude; the returned `error_estimate` is
//! the sum of these per-interval estimates. It is an estimate, not a rigorous bound (no
//! quadrature rule that only samples f can give one without derivative bounds); the tests
//! check it against closed forms and an independent rule.

use crate::CertificateError;

/// Kronrod nodes on [−1, 1] (non-negative half, descending); the odd indices are the
/// 7-point Gauss nodes.
const XGK: [f64; 8] = [
    0.991_455_371_120_812_6,
    0.949_107_912_342_758_5,
    0.864_864_423_359_769_1,
    0.741_531_185_599_394_4,
    0.586_087_235_467_691_1,
    0.405_845_151_377_397_2,
    0.207_784_955_007_898_5,
    0.0,
];

/// Kronrod weights for the nodes [`XGK`].
const WGK: [f64; 8] = [
    0.022_935_322_010_529_22,
    0.063_092_092_629_978_55,
    0.104_790_010_322_250_2,
    0.140_653_259_715_525_9,
    0.169_004_726_639_267_9,
    0.190_350_578_064_785_4,
    0.204_432_940_075_298_9,
    0.209_482_141_084_727_8,
];

/// Gauss weights for the nodes XGK[1], XGK[3], XGK[5], XGK[7].
const WG: [f64; 4] = [
    0.129_484_966_168_869_7,
    0.279_705_391_489_276_7,
    0.381_830_050_505_118_9,
    0.417_959_183_673_469_4,
];

/// An integral with its error estimate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Integral {
    /// The value.
    pub value: f64,
    /// Estimated absolute error (sum of |K₁₅ − G₇| over the accepted subintervals).
    pub error_estimate: f64,
    /// Number of integrand evaluations.
    pub evaluations: usize,
}

impl Integral {
    /// The zero integral (empty interval).
    pub const ZERO: Integral = Integral {
        value: 0.0,
        error_estimate: 0.0,
        evaluations: 0,
    };

    /// The sum of two integrals over adjacent intervals.
    pub fn plus(self, other: Integral) -> Integral {
        Integral {
            value: self.value + other.value,
            error_estimate: self.error_estimate + other.error_estimate,
            evaluations: self.evaluations + other.evaluations,
        }
    }
}

/// Tolerances and limits of [`integrate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QuadratureSettings {
    /// Absolute error target for the whole interval.
    pub absolute_tolerance: f64,
    /// Relative error target (relative to |value|).
    pub relative_tolerance: f64,
    /// Maximal bisection depth (an interval is never split below length (b−a)/2^depth).
    pub max_depth: u32,
    /// Maximal number of integrand evaluations.
    pub max_evaluations: usize,
}

impl Default for QuadratureSettings {
    fn default() -> Self {
        QuadratureSettings {
            absolute_tolerance: 1e-13,
            relative_tolerance: 1e-13,
            max_depth: 40,
            max_evaluations: 200_000,
        }
    }
}

impl QuadratureSettings {
    /// Checks that the tolerances are finite and positive.
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_positive("absolute_tolerance", self.absolute_tolerance)?;
        CertificateError::check_nonnegative("relative_tolerance", self.relative_tolerance)?;
        if self.max_evaluations < 15 {
            return Err(CertificateError::invalid(
                "max_evaluations",
                "need at least 15 evaluations",
            ));
        }
        Ok(())
    }
}

/// One K₁₅/G₇ pair on [a, b]: (K₁₅, |K₁₅ − G₇|).
fn kronrod15(f: &mut impl FnMut(f64) -> f64, a: f64, b: f64) -> (f64, f64) {
    let c = 0.5 * (a + b);
    let h = 0.5 * (b - a);
    let fc = f(c);
    let mut k = WGK[7] * fc;
    let mut g = WG[3] * fc;
    for i in 0..7 {
        let dx = h * XGK[i];
        let s = f(c - dx) + f(c + dx);
        k += WGK[i] * s;
        if i % 2 == 1 {
            g += WG[i / 2] * s;
        }
    }
    (k * h, ((k - g) * h).abs())
}

/// ∫_a^b f by adaptive Gauss–Kronrod (see the module docs). `a ≤ b` required; the
/// integrand must be finite on [a, b] (a non-finite sample is an error, not a NaN result).
pub fn integrate(
    mut f: impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    settings: &QuadratureSettings,
) -> Result<Integral, CertificateError> {
    settings.validate()?;
    CertificateError::check_finite("a", a)?;
    CertificateError::check_finite("b", b)?;
    if a > b {
        return Err(CertificateError::invalid(
            "b",
            format!("need a ≤ b, got [{a}, {b}]"),
        ));
    }
    if a == b {
        return Ok(Integral::ZERO);
    }
    // Each K₁₅/G₇ pair costs 15 evaluations.
    let mut evaluations = 15usize;
    // Whole-interval estimate first, to turn the relative tolerance into an absolute one.
    let (whole, whole_err) = kronrod15(&mut f, a, b);
    if !whole.is_finite() || !whole_err.is_finite() {
        return Err(CertificateError::Quadrature {
            reason: format!("integrand not finite on [{a}, {b}]"),
        });
    }
    let tol = settings
        .absolute_tolerance
        .max(settings.relative_tolerance * whole.abs());
    let length = b - a;
    let mut value = 0.0;
    let mut error = 0.0;
    // Depth-first over an explicit stack: (lo, hi, K, |K−G|, depth).
    let mut stack = vec![(a, b, whole, whole_err, 0u32)];
    while let Some((lo, hi, k, err, depth)) = stack.pop() {
        let share = tol * (hi - lo) / length;
        if err <= share || depth >= settings.max_depth {
            if err > share {
                return Err(CertificateError::Quadrature {
                    reason: format!(
                        "tolerance {tol:e} not reached on [{lo}, {hi}] at depth {depth} \
                         (estimate {err:e})"
                    ),
                });
            }
            value += k;
            error += err;
            continue;
        }
        let mid = 0.5 * (lo + hi);
        let (k1, e1) = kronrod15(&mut f, lo, mid);
        let (k2, e2) = kronrod15(&mut f, mid, hi);
        evaluations += 30;
        if ![k1, e1, k2, e2].iter().all(|v| v.is_finite()) {
            return Err(CertificateError::Quadrature {
                reason: format!("integrand not finite on [{lo}, {hi}]"),
            });
        }
        stack.push((mid, hi, k2, e2, depth + 1));
        stack.push((lo, mid, k1, e1, depth + 1));
        if evaluations > settings.max_evaluations {
            return Err(CertificateError::Quadrature {
                reason: format!(
                    "more than {} evaluations without reaching tolerance {tol:e}",
                    settings.max_evaluations
                ),
            });
        }
    }
    Ok(Integral {
        value,
        error_estimate: error,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rules_are_exact_for_their_degrees() {
        // ∫_{−1}^{1} t^k = 2/(k+1) for even k, 0 for odd k.
        for k in 0..=22u32 {
            let exact = if k % 2 == 0 {
                2.0 / (k as f64 + 1.0)
            } else {
                0.0
            };
            let (kv, diff) = kronrod15(&mut |t: f64| t.powi(k as i32), -1.0, 1.0);
            assert!(
                (kv - exact).abs() < 1e-15,
                "K15 degree {k}: {kv} vs {exact}"
            );
            if k <= 13 {
                // G7 is exact too, so the estimate vanishes (up to rounding).
                assert!(diff < 1e-15, "G7 degree {k}: diff {diff}");
            }
        }
        let (_, diff) = kronrod15(&mut |t: f64| t.powi(14), -1.0, 1.0);
        assert!(diff > 1e-6, "G7 is not exact at degree 14");
    }

    #[test]
    fn adaptive_integral_of_a_peaked_function() {
        // ∫_0^1 1/(t + 1e-3) = ln(1001), with a steep left end.
        let r = integrate(
            |t| 1.0 / (t + 1e-3),
            0.0,
            1.0,
            &QuadratureSettings::default(),
        )
        .unwrap();
        let exact = 1001f64.ln();
        assert!((r.value - exact).abs() < 1e-12, "{} vs {exact}", r.value);
        assert!(r.error_estimate < 1e-11);
        assert!(r.evaluations > 15);
    }

    #[test]
    fn errors_instead_of_nan() {
        let s = QuadratureSettings::default();
        assert!(integrate(|t| 1.0 / t, 0.0, 1.0, &s).is_err());
        assert!(integrate(|t| t, 1.0, 0.0, &s).is_err());
        assert!(integrate(|_| f64::NAN, 0.0, 1.0, &s).is_err());
        assert_eq!(integrate(|t| t, 2.0, 2.0, &s).unwrap().value, 0.0);
    }
}
