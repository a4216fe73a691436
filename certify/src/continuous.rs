//! Continuous time (Theorem 2.3): the performance index α_{T,δ} (2.41) of a growth bound
//! B(t) = ∫₀ᵗ c(s) ds (V_T(x) ≤ B(T)·ℓ*(x)) and the minimal stabilising horizon T̂.
//!
//! # α_{T,δ} and its sign
//! With I₁ = ∫_δ^T B(t)⁻¹ dt and I₂ = ∫_{T−δ}^T B(t)⁻¹ dt, (2.41) reads
//! α = 1 − e^{−I₁}e^{−I₂} / ((1 − e^{−I₁})(1 − e^{−I₂})). Expanding
//! (1 − a)(1 − b) − ab = 1 − a − b gives
//!
//! ```text
//! α_{T,δ} = (1 − e^{−I₁} − e^{−I₂}) / ((1 − e^{−I₁})(1 − e^{−I₂})),
//! ```
//!
//! whose denominator is positive, so α > 0 ⟺ the *margin* φ = 1 − e^{−I₁} − e^{−I₂} > 0.
//! The integrals come from [`quadrature`](crate::quadrature) with error estimates ε₁, ε₂;
//! to first order φ is off by at most e^{−I₁}ε₁ + e^{−I₂}ε₂ (plus rounding), and a
//! [`Verdict`] is only definite when |φ| exceeds that. As for the discrete index, φ = 0
//! is not stabilising.
//!
//! B is a [`PiecewisePolynomial`] here: a growth rate c(t) built from an open-loop
//! maneuver is typically polynomial on each phase of the maneuver, so
//! B(t) = ∫₀ᵗ c(s) ds is exact per piece and the only quadrature is ∫ 1/B, taken piece by
//! piece (1/B is analytic on each piece where B > 0, so Gauss–Kronrod converges fast).

use crate::polynomial::PiecewisePolynomial;
use crate::quadrature::{integrate, Integral, QuadratureSettings};
use crate::CertificateError;

/// A continuous-time growth bound B(t) = ∫₀ᵗ c(s) ds with c ≥ 0 piecewise polynomial:
/// V_T(x) ≤ B(T)·ℓ*(x) for every horizon T (the hypothesis of Theorem 2.3).
#[derive(Clone, Debug, PartialEq)]
pub struct GrowthBound {
    rate: PiecewisePolynomial,
    bound: PiecewisePolynomial,
}

/// Whether a computed sign is certain given the error estimates.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The margin exceeds its error estimate: α > 0.
    Stabilizing,
    /// The margin is below minus its error estimate: α < 0.
    NotStabilizing,
    /// |margin| is within its error estimate (or exactly 0).
    Undecided,
}

/// α_{T,δ} with the pieces it is made of.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContinuousAlpha {
    /// Prediction horizon T.
    pub horizon: f64,
    /// Control horizon δ.
    pub delta: f64,
    /// α_{T,δ} of (2.41).
    pub alpha: f64,
    /// φ = 1 − e^{−I₁} − e^{−I₂}, which has the sign of α.
    pub margin: f64,
    /// Estimated error of φ (first-order propagation of the quadrature estimates).
    pub margin_error: f64,
    /// I₁ = ∫_δ^T 1/B.
    pub i1: Integral,
    /// I₂ = ∫_{T−δ}^T 1/B.
    pub i2: Integral,
    /// The sign of α, decided against the error estimate.
    pub verdict: Verdict,
}

/// Settings of [`GrowthBound::minimal_horizon`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HorizonSearchSettings {
    /// Scan step for T (the first sign change on this grid is refined by bisection;
    /// a positive interval shorter than the step could be missed).
    pub step: f64,
    /// Largest T examined.
    pub limit: f64,
    /// Width of the final bracket around T̂.
    pub tolerance: f64,
    /// Quadrature tolerances for I₁ and I₂.
    pub quadrature: QuadratureSettings,
}

impl Default for HorizonSearchSettings {
    fn default() -> Self {
        HorizonSearchSettings {
            step: 0.01,
            limit: 100.0,
            tolerance: 1e-9,
            quadrature: QuadratureSettings::default(),
        }
    }
}

/// The outcome of the search for T̂ = min{T > δ : α_{T,δ} > 0}.
#[derive(Clone, Debug, PartialEq)]
pub enum ContinuousHorizonSearch {
    /// α_{T,δ} changes sign in [`bracket`](ContinuousHorizonSearch::Found::bracket).
    Found {
        /// T̂: the upper end of the bracket, where α > 0 is certain.
        t_hat: f64,
        /// (T_lo, T_hi) with α(T_lo) ≤ 0 (or undecided) and α(T_hi) > 0 certain.
        bracket: (f64, f64),
        /// α at T̂.
        alpha: ContinuousAlpha,
    },
    /// No T ≤ `limit` on the scan grid certifies α > 0.
    NoneBelowLimit {
        /// The search limit.
        limit: f64,
        /// The largest α on the grid and where it was.
        largest: ContinuousAlpha,
    },
}

impl ContinuousHorizonSearch {
    /// T̂, if found.
    pub fn t_hat(&self) -> Option<f64> {
        match self {
            ContinuousHorizonSearch::Found { t_hat, .. } => Some(*t_hat),
            ContinuousHorizonSearch::NoneBelowLimit { .. } => None,
        }
    }
}

impl GrowthBound {
    /// B = ∫₀ᵗ c for a rate c that starts at t = 0, is ≥ 0 everywhere and has a tail
    /// that is ≥ 0 (typically 0: the open-loop maneuver behind the bound has ended).
    pub fn from_rate(rate: PiecewisePolynomial) -> Result<Self, CertificateError> {
        if rate.knots()[0] != 0.0 {
            return Err(CertificateError::invalid(
                "rate",
                format!("must start at t = 0, starts at {}", rate.knots()[0]),
            ));
        }
        let min = rate.min_value();
        // Tolerate rounding-level negatives of a rate that touches zero.
        if min < -1e-12 {
            return Err(CertificateError::invalid(
                "rate",
                format!("c(t) must be ≥ 0 (B monotone), but its minimum is {min}"),
            ));
        }
        let bound = rate.antiderivative();
        Ok(GrowthBound { rate, bound })
    }

    /// The rate c(t).
    pub fn rate(&self) -> &PiecewisePolynomial {
        &self.rate
    }

    /// B(t) as a piecewise polynomial.
    pub fn bound(&self) -> &PiecewisePolynomial {
        &self.bound
    }

    /// B(t).
    pub fn b(&self, t: f64) -> f64 {
        self.bound.eval(t)
    }

    /// B(∞) = ∫₀^∞ c if c vanishes after its last knot (a maneuver that has ended).
    pub fn b_infinity(&self) -> Option<f64> {
        let tail = self.rate.tail();
        (tail.degree() == 0 && tail.coeffs()[0] == 0.0)
            .then(|| self.b(*self.rate.knots().last().expect("non-empty knots")))
    }

    /// ∫_a^b 1/B(t) dt for 0 < a ≤ b, split at the knots of B; on a constant tail the
    /// integral is exact. `Err` if B vanishes at a (the integral diverges there).
    pub fn inverse_integral(
        &self,
        a: f64,
        b: f64,
        settings: &QuadratureSettings,
    ) -> Result<Integral, CertificateError> {
        CertificateError::check_finite("a", a)?;
        CertificateError::check_finite("b", b)?;
        if !(a > 0.0 && a <= b) {
            return Err(CertificateError::invalid(
                "a",
                format!("need 0 < a ≤ b, got [{a}, {b}]"),
            ));
        }
        if self.b(a) <= 0.0 {
            return Err(CertificateError::Quadrature {
                reason: format!("B({a}) = {} ≤ 0: 1/B is not integrable", self.b(a)),
            });
        }
        let knots = self.bound.knots();
        let last = *knots.last().expect("non-empty knots");
        let mut cuts = vec![a];
        cuts.extend(knots.iter().copied().filter(|&t| t > a && t < b));
        cuts.push(b);
        let mut total = Integral::ZERO;
        for w in cuts.windows(2) {
            let (lo, hi) = (w[0], w[1]);
            let tail_constant = self.bound.tail().degree() == 0;
            let piece = if lo >= last && tail_constant {
                Integral {
                    value: (hi - lo) / self.b(lo),
                    error_estimate: 0.0,
                    evaluations: 1,
                }
            } else {
                // Evaluate with the polynomial of this piece, also at its right end, so a
                // jump of B at a knot cannot leak into the neighbouring piece.
                let (p, origin) = self.bound.piece_at(0.5 * (lo + hi));
                let share = QuadratureSettings {
                    absolute_tolerance: settings.absolute_tolerance / (cuts.len() - 1) as f64,
                    ..*settings
                };
                integrate(|t| 1.0 / p.eval(t - origin), lo, hi, &share)?
            };
            total = total.plus(piece);
        }
        Ok(total)
    }

    /// α_{T,δ} of (2.41) for 0 < δ < T.
    pub fn alpha(
        &self,
        horizon: f64,
        delta: f64,
        settings: &QuadratureSettings,
    ) -> Result<ContinuousAlpha, CertificateError> {
        CertificateError::check_positive("delta", delta)?;
        CertificateError::check_finite("horizon", horizon)?;
        if horizon <= delta {
            return Err(CertificateError::invalid(
                "horizon",
                format!("Theorem 2.3 needs T > δ = {delta}, got {horizon}"),
            ));
        }
        let i1 = self.inverse_integral(delta, horizon, settings)?;
        let i2 = self.inverse_integral(horizon - delta, horizon, settings)?;
        let (e1, e2) = ((-i1.value).exp(), (-i2.value).exp());
        let margin = 1.0 - e1 - e2;
        // 1 − e^{−I} = −expm1(−I), accurate for small I.
        let denominator = (-i1.value).exp_m1() * (-i2.value).exp_m1();
        let alpha = margin / denominator;
        let margin_error = e1 * i1.error_estimate + e2 * i2.error_estimate + 4.0 * f64::EPSILON;
        let verdict = if margin > margin_error {
            Verdict::Stabilizing
        } else if margin < -margin_error {
            Verdict::NotStabilizing
        } else {
            Verdict::Undecided
        };
        Ok(ContinuousAlpha {
            horizon,
            delta,
            alpha,
            margin,
            margin_error,
            i1,
            i2,
            verdict,
        })
    }

    /// T̂ = min{T > δ : α_{T,δ} > 0}: scan T = δ + step, δ + 2·step, … up to the
    /// limit, and bisect the first grid interval where α becomes certainly positive.
    pub fn minimal_horizon(
        &self,
        delta: f64,
        search: &HorizonSearchSettings,
    ) -> Result<ContinuousHorizonSearch, CertificateError> {
        CertificateError::check_positive("delta", delta)?;
        CertificateError::check_positive("step", search.step)?;
        CertificateError::check_positive("tolerance", search.tolerance)?;
        CertificateError::check_finite("limit", search.limit)?;
        if search.limit <= delta + search.step {
            return Err(CertificateError::invalid(
                "limit",
                format!("must exceed δ + step = {}", delta + search.step),
            ));
        }
        let steps = ((search.limit - delta) / search.step).floor() as usize;
        if steps > 10_000_000 {
            return Err(CertificateError::invalid("step", "too many scan points"));
        }
        let q = &search.quadrature;
        let mut previous = delta;
        let mut largest: Option<ContinuousAlpha> = None;
        for i in 1..=steps {
            let t = delta + i as f64 * search.step;
            let a = self.alpha(t, delta, q)?;
            if a.verdict == Verdict::Stabilizing {
                let (mut lo, mut hi, mut at_hi) = (previous, t, a);
                while hi - lo > search.tolerance {
                    let mid = 0.5 * (lo + hi);
                    if mid <= lo || mid >= hi {
                        break;
                    }
                    let am = self.alpha(mid, delta, q)?;
                    if am.verdict == Verdict::Stabilizing {
                        hi = mid;
                        at_hi = am;
                    } else {
                        lo = mid;
                    }
                }
                return Ok(ContinuousHorizonSearch::Found {
                    t_hat: hi,
                    bracket: (lo, hi),
                    alpha: at_hi,
                });
            }
            if largest.as_ref().is_none_or(|l| a.alpha > l.alpha) {
                largest = Some(a);
            }
            previous = t;
        }
        Ok(ContinuousHorizonSearch::NoneBelowLimit {
            limit: search.limit,
            largest: largest.expect("at least one scan point"),
        })
    }
}
