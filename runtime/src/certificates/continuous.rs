//! Continuous time (Theorem 2.3 and thesis chapter 4): the growth bound B(t) (4.13), the
//! performance index α_{T,δ} (2.41) and the minimal stabilising horizon T̂ (4.20).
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
//! The integrals come from [`quadrature`](super::quadrature) with error estimates ε₁, ε₂;
//! to first order φ is off by at most e^{−I₁}ε₁ + e^{−I₂}ε₂ (plus rounding), and a
//! [`Verdict`] is only definite when |φ| exceeds that. As for the discrete index, φ = 0
//! is not stabilising.
//!
//! B is a [`PiecewisePolynomial`] here: c(t) is polynomial on each maneuver phase, so
//! B(t) = ∫₀ᵗ c(s) ds is exact per piece and the only quadrature is ∫ 1/B, taken piece by
//! piece (1/B is analytic on each piece where B > 0, so Gauss–Kronrod converges fast).
//!
//! # The growth rate c(t) of (4.16) and its readings
//! Part I of (4.16) as printed, t ∈ [0, t_k), is
//! 2·max{(1 − ψt²/t_k)² + (ψt/t_k)² + (−ψ/t_k)λ, t²(1 − ψt/4 − t/(2t_k))² +
//! (1 − t/t_k − ψt/2)² + ¼(ψ + 2/t_k)²λ}. The proof's inequality just below it has
//! (−ψ/t_k)²λ instead of (−ψ/t_k)λ (a negative term cannot come from the cost r·u²), and
//! the trajectory the proof derives, x_i(t) = x_{0,i}(1 − ψt²/(2t_k)) + …, gives
//! (1 − ψt²/(2t_k))² rather than (1 − ψt²/t_k)² in the first bracket. [`Part1Reading`]
//! selects one of the three:
//! - [`Part1Reading::AsPrinted`]: (4.16) verbatim;
//! - [`Part1Reading::ProofInequality`]: the inequality of the proof of Proposition 2;
//! - [`Part1Reading::Derived`]: the bound that follows from the proof's own trajectory:
//!   with u_{I,i} = −x_{0,i}ψ/t_k − x_{0,i+3}(ψ + 2/t_k)/2, the running cost is
//!   q_i[(x_{0,i}A + x_{0,i+3}B)² + (x_{0,i}C + x_{0,i+3}D)² + λ(x_{0,i}E + x_{0,i+3}F)²]
//!   with A = 1 − ψt²/(2t_k), C = −ψt/t_k, E = −ψ/t_k, B = t(1 − ψt/4 − t/(2t_k)),
//!   D = 1 − t/t_k − ψt/2, F = −(ψ + 2/t_k)/2, and (a+b)² ≤ 2(a²+b²) gives
//!   2·max{A² + C² + λE², B² + D² + λF²} times ℓ* = q_i(x_{0,i}² + x_{0,i+3}²).
//!
//! Only the derived reading is a valid bound: the printed Part I (and the proof's
//! inequality, which shares its first bracket) is below the maneuver's actual cost ratio
//! ℓ/ℓ* at some states, e.g. 0.90 against 1.13 at t = 1.28 s for t_k = 2, t_m = 0.5,
//! t_n = 1, λ = 0.01 (see the tests, which simulate the maneuver). Parts II and III agree
//! with their proofs as printed.
//!
//! # Maneuver times (4.15)
//! As printed, (4.15) mixes signs (t_k = max (x_max − x_{0,i+3})/ū is negative for some
//! states, t_n = max(−x_max/ū) for x_max < 0 only). [`maneuver_times`] reads each time as the
//! worst case over A of the per-state magnitude, for one axis with limits (x̄, v̄, ā):
//! peak speed p(x₀, v₀) = min{√(ā|x₀| + v₀²/2), v̄} toward the origin, acceleration time
//! |p − v₀|/ā, coasting time (|x₀| + v₀²/(2ā) − v̄²/ā)/v̄ when p = v̄ (0 otherwise), braking
//! time p/ā. Maximising over A (with w_away = min{v̄, √(2āx̄)} the largest speed away from
//! the origin and w_toward = min{v̄, 2√(āx̄)} the largest speed toward it at the far wall):
//!
//! ```text
//! t_k = (min{√(āx̄), v̄} + w_away) / ā
//! t_m = max{0, x̄ + w_toward²/(2ā) − v̄²/ā} / v̄
//! t_n = min{v̄, √(āx̄ + w_toward²/2)} / ā
//! ```
//!
//! For x̄ = v̄ = ā = 1 (§4.5.2) these are t_k = 2 s, t_m = 0.5 s, t_n = 1 s, the thesis'
//! values. The three maxima are attained at different states, and the common-time
//! maneuver of §4.4.1 (the same t_k, t_m, t_n for every x₀) is not admissible from every
//! state of A: see [`simulate_maneuver`].

use super::admissible::AxisLimits;
use super::polynomial::{PiecewisePolynomial, Polynomial};
use super::quadrature::{integrate, Integral, QuadratureSettings};
use super::{CertificateError, Figure, FigureValue};

/// A continuous-time growth bound B(t) = ∫₀ᵗ c(s) ds (4.13) with c ≥ 0 piecewise
/// polynomial.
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

/// The outcome of the search for T̂ (4.20).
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
    /// that is ≥ 0 (typically 0: the maneuver has ended).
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

    /// B(∞) = ∫₀^∞ c if c vanishes after its last knot (the maneuver has ended).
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

    /// T̂ = min{T > δ : α_{T,δ} > 0} (4.20): scan T = δ + step, δ + 2·step, … up to the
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

/// The three phases of the open-loop maneuver of §4.4.1: acceleration for t_k, coasting
/// for t_m, braking for t_n.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManeuverTimes {
    /// t_k > 0 (s).
    pub t_k: f64,
    /// t_m ≥ 0 (s).
    pub t_m: f64,
    /// t_n > 0 (s).
    pub t_n: f64,
}

impl ManeuverTimes {
    /// Checks t_k > 0, t_m ≥ 0, t_n > 0, all finite.
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_positive("t_k", self.t_k)?;
        CertificateError::check_nonnegative("t_m", self.t_m)?;
        CertificateError::check_positive("t_n", self.t_n)?;
        Ok(())
    }

    /// ψ = (t_k/2 + t_m + t_n/2)⁻¹ of Proposition 2.
    pub fn psi(&self) -> f64 {
        1.0 / (0.5 * self.t_k + self.t_m + 0.5 * self.t_n)
    }

    /// κ = max{2, t_k²/2} of Proposition 2.
    pub fn kappa(&self) -> f64 {
        2f64.max(0.5 * self.t_k * self.t_k)
    }

    /// t_k + t_m + t_n, when the maneuver reaches the origin.
    pub fn total(&self) -> f64 {
        self.t_k + self.t_m + self.t_n
    }
}

/// Which Part I of (4.16) to use (see the module docs).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Part1Reading {
    /// (4.16) verbatim, with the term (−ψ/t_k)λ.
    AsPrinted,
    /// The proof's inequality, with (−ψ/t_k)²λ.
    ProofInequality,
    /// The bound that follows from the proof's trajectory (valid).
    Derived,
}

impl Part1Reading {
    /// All readings, for tables.
    pub const ALL: [Part1Reading; 3] = [
        Part1Reading::AsPrinted,
        Part1Reading::ProofInequality,
        Part1Reading::Derived,
    ];

    /// A short name.
    pub fn name(&self) -> &'static str {
        match self {
            Part1Reading::AsPrinted => "as printed",
            Part1Reading::ProofInequality => "proof inequality",
            Part1Reading::Derived => "derived (valid bound)",
        }
    }
}

/// c(t) of (4.16) for maneuver times `times`, weight ratio λ = r_i/q_i ≥ 0 and the chosen
/// reading of Part I, as a piecewise polynomial (Part I is split where the two brackets
/// cross, so that each piece is one polynomial).
pub fn growth_rate(
    times: &ManeuverTimes,
    lambda: f64,
    reading: Part1Reading,
) -> Result<PiecewisePolynomial, CertificateError> {
    times.validate()?;
    CertificateError::check_nonnegative("lambda", lambda)?;
    let (tk, tm, tn) = (times.t_k, times.t_m, times.t_n);
    let (psi, kappa) = (times.psi(), times.kappa());
    let t = Polynomial::t();
    let one = || Polynomial::constant(1.0);

    // Part I, t ∈ [0, t_k).
    let position_bracket = match reading {
        Part1Reading::AsPrinted => {
            (one() - t.square().scale(psi / tk)).square()
                + t.scale(psi / tk).square()
                + Polynomial::constant(-psi / tk * lambda)
        }
        Part1Reading::ProofInequality => {
            (one() - t.square().scale(psi / tk)).square()
                + t.scale(psi / tk).square()
                + Polynomial::constant((psi / tk).powi(2) * lambda)
        }
        Part1Reading::Derived => {
            (one() - t.square().scale(psi / (2.0 * tk))).square()
                + t.scale(psi / tk).square()
                + Polynomial::constant((psi / tk).powi(2) * lambda)
        }
    };
    let velocity_bracket = (t.clone() * (one() - t.scale(psi / 4.0 + 1.0 / (2.0 * tk)))).square()
        + (one() - t.scale(1.0 / tk + psi / 2.0)).square()
        + Polynomial::constant(0.25 * (psi + 2.0 / tk).powi(2) * lambda);
    let mut knots = vec![0.0];
    let mut pieces = Vec::new();
    let difference = &position_bracket - &velocity_bracket;
    let mut cuts = vec![0.0];
    cuts.extend(
        difference
            .real_roots_in(0.0, tk)
            .into_iter()
            .filter(|&r| r > 0.0 && r < tk),
    );
    cuts.push(tk);
    for w in cuts.windows(2) {
        let mid = 0.5 * (w[0] + w[1]);
        let larger = if position_bracket.eval(mid) >= velocity_bracket.eval(mid) {
            &position_bracket
        } else {
            &velocity_bracket
        };
        pieces.push(larger.scale(2.0));
        knots.push(w[1]);
    }

    // Part II, t ∈ [t_k, t_k + t_m) (absent when t_m = 0).
    if tm > 0.0 {
        let x = one() - (t.clone() - tk * 0.5).scale(psi);
        pieces.push((x.square() + Polynomial::constant(psi * psi)).scale(kappa));
        knots.push(tk + tm);
    }

    // Part III, t ∈ [t_k + t_m, t_k + t_m + t_n), with s = t − t_k − t_m.
    let s = t.clone() - (tk + tm);
    let x = one() - (t.clone() - tk * 0.5 - s.square().scale(0.5 / tn)).scale(psi);
    let v = (s.scale(1.0 / tn) - 1.0).scale(psi);
    pieces.push(
        (x.square() + v.square() + Polynomial::constant(psi * psi / (tn * tn) * lambda))
            .scale(kappa),
    );
    knots.push(tk + tm + tn);
    PiecewisePolynomial::from_global(knots, pieces, Polynomial::constant(0.0))
}

/// The growth bound B of Proposition 2 for the given maneuver, λ and reading.
pub fn growth_bound(
    times: &ManeuverTimes,
    lambda: f64,
    reading: Part1Reading,
) -> Result<GrowthBound, CertificateError> {
    GrowthBound::from_rate(growth_rate(times, lambda, reading)?)
}

/// The per-state quantities behind (4.15) for one axis, magnitudes as in the module docs:
/// (peak speed, acceleration time, coasting time, braking time).
pub fn per_state_maneuver_times(
    axis: &AxisLimits,
    x0: f64,
    v0: f64,
) -> Result<(f64, f64, f64, f64), CertificateError> {
    axis.validate()?;
    CertificateError::check_finite("x0", x0)?;
    CertificateError::check_finite("v0", v0)?;
    let (vb, a) = (axis.velocity, axis.acceleration);
    // Orient the axis so that the origin lies in the positive direction: v0 > 0 moves
    // toward it (the thesis' −sgn(x_{0,i}) factor).
    let toward = if x0 > 0.0 { -v0 } else { v0 };
    let d = x0.abs();
    let peak = (a * d + 0.5 * toward * toward).sqrt().min(vb);
    let accel = (peak - toward).abs() / a;
    let coast = if peak >= vb {
        ((d + toward * toward / (2.0 * a) - vb * vb / a) / vb).max(0.0)
    } else {
        0.0
    };
    Ok((peak, accel, coast, peak / a))
}

/// The maneuver times (4.15) as worst cases over the admissible set of every axis, in
/// closed form (module docs); for several axes the maximum over the axes (i ∈ {1, 2}).
pub fn maneuver_times(axes: &[AxisLimits]) -> Result<ManeuverTimes, CertificateError> {
    if axes.is_empty() {
        return Err(CertificateError::invalid("axes", "need at least one axis"));
    }
    let mut out = ManeuverTimes {
        t_k: 0.0,
        t_m: 0.0,
        t_n: 0.0,
    };
    for axis in axes {
        axis.validate()?;
        let (xb, vb, a) = (axis.position, axis.velocity, axis.acceleration);
        let w_away = vb.min((2.0 * a * xb).sqrt());
        let w_toward = vb.min(2.0 * (a * xb).sqrt());
        let t_k = ((a * xb).sqrt().min(vb) + w_away) / a;
        let t_m = ((xb + w_toward * w_toward / (2.0 * a) - vb * vb / a) / vb).max(0.0);
        let t_n = vb.min((a * xb + 0.5 * w_toward * w_toward).sqrt()) / a;
        out.t_k = out.t_k.max(t_k);
        out.t_m = out.t_m.max(t_m);
        out.t_n = out.t_n.max(t_n);
    }
    Ok(out)
}

/// The extremes of one axis along the common-time maneuver of §4.4.1 from (x₀, v₀).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManeuverExtremes {
    /// max |x(t)| over the maneuver.
    pub max_position: f64,
    /// max |v(t)|.
    pub max_velocity: f64,
    /// max |u(t)| (the larger of |u_I| and |u_III|).
    pub max_control: f64,
    /// Whether all three are within the axis limits.
    pub admissible: bool,
}

/// Evaluates the open-loop maneuver of §4.4.1 for one axis: u_I = (v(t_k) − v₀)/t_k with
/// v(t_k) = −ψ(x₀ + v₀t_k/2), coasting at v(t_k), then u_III = −v(t_k)/t_n to rest at the
/// origin. Extremes are exact (each phase is a quadratic in t).
pub fn simulate_maneuver(
    axis: &AxisLimits,
    times: &ManeuverTimes,
    x0: f64,
    v0: f64,
) -> Result<ManeuverExtremes, CertificateError> {
    axis.validate()?;
    times.validate()?;
    CertificateError::check_finite("x0", x0)?;
    CertificateError::check_finite("v0", v0)?;
    let (tk, tm, tn) = (times.t_k, times.t_m, times.t_n);
    let vk = -times.psi() * (x0 + v0 * tk / 2.0);
    let u1 = (vk - v0) / tk;
    let u3 = -vk / tn;
    // Phase extremes of x(t) = x_s + v_s t + u t²/2 on [0, d].
    let phase_max = |xs: f64, vs: f64, u: f64, d: f64| {
        let mut m = xs.abs().max((xs + vs * d + 0.5 * u * d * d).abs());
        if u != 0.0 {
            let tc = -vs / u;
            if tc > 0.0 && tc < d {
                m = m.max((xs + vs * tc + 0.5 * u * tc * tc).abs());
            }
        }
        m
    };
    let xk = x0 + v0 * tk + 0.5 * u1 * tk * tk;
    let xm = xk + vk * tm;
    let max_position = phase_max(x0, v0, u1, tk)
        .max(phase_max(xk, vk, 0.0, tm))
        .max(phase_max(xm, vk, u3, tn));
    let max_velocity = v0.abs().max(vk.abs());
    let max_control = u1.abs().max(u3.abs());
    let tol = 1e-12;
    let admissible = max_position <= axis.position * (1.0 + tol)
        && max_velocity <= axis.velocity * (1.0 + tol)
        && max_control <= axis.acceleration * (1.0 + tol);
    Ok(ManeuverExtremes {
        max_position,
        max_velocity,
        max_control,
        admissible,
    })
}

/// The chapter-4 certificate for one parameter set: maneuver times, B(∞) and T̂ for a
/// reading of (4.16).
#[derive(Clone, Debug, PartialEq)]
pub struct AccelerationCertificate {
    /// The maneuver times used.
    pub times: ManeuverTimes,
    /// λ.
    pub lambda: f64,
    /// δ.
    pub delta: f64,
    /// The reading of Part I of (4.16).
    pub reading: Part1Reading,
    /// B(∞) = ∫₀^∞ c.
    pub b_infinity: f64,
    /// The search for T̂.
    pub search: ContinuousHorizonSearch,
}

impl AccelerationCertificate {
    /// Computes B and searches T̂.
    pub fn compute(
        times: &ManeuverTimes,
        lambda: f64,
        delta: f64,
        reading: Part1Reading,
        search: &HorizonSearchSettings,
    ) -> Result<Self, CertificateError> {
        let b = growth_bound(times, lambda, reading)?;
        let b_infinity = b
            .b_infinity()
            .expect("c(t) of (4.16) vanishes after the maneuver");
        let search = b.minimal_horizon(delta, search)?;
        Ok(AccelerationCertificate {
            times: *times,
            lambda,
            delta,
            reading,
            b_infinity,
            search,
        })
    }

    /// The certificate's numbers as figures.
    pub fn figures(&self) -> Vec<Figure> {
        let mut f = vec![
            Figure::new(
                "t_k",
                "acceleration time",
                "(4.15)",
                FigureValue::Real(self.times.t_k),
            ),
            Figure::new(
                "t_m",
                "coasting time",
                "(4.15)",
                FigureValue::Real(self.times.t_m),
            ),
            Figure::new(
                "t_n",
                "braking time",
                "(4.15)",
                FigureValue::Real(self.times.t_n),
            ),
            Figure::new("psi", "ψ", "Prop. 2", FigureValue::Real(self.times.psi())),
            Figure::new(
                "kappa",
                "κ",
                "Prop. 2",
                FigureValue::Real(self.times.kappa()),
            ),
            Figure::new(
                "reading",
                "reading of Part I of (4.16)",
                "(4.16)",
                FigureValue::Text(self.reading.name().to_string()),
            ),
            Figure::new(
                "b_infinity",
                "B(∞) = ∫ c (exact per piece)",
                "(4.13)",
                FigureValue::Real(self.b_infinity),
            ),
        ];
        match &self.search {
            ContinuousHorizonSearch::Found {
                t_hat,
                bracket,
                alpha,
            } => {
                f.push(Figure::new(
                    "t_hat",
                    "least T with α_{T,δ} > 0 (± half the bisection bracket)",
                    "(4.20)",
                    FigureValue::RealWithError {
                        value: *t_hat,
                        error: bracket.1 - bracket.0,
                    },
                ));
                f.push(Figure::new(
                    "alpha_at_t_hat",
                    "α_{T̂,δ} (margin error estimate from quadrature)",
                    "(2.41)",
                    FigureValue::RealWithError {
                        value: alpha.alpha,
                        error: alpha.margin_error,
                    },
                ));
            }
            ContinuousHorizonSearch::NoneBelowLimit { limit, largest } => {
                f.push(Figure::new(
                    "t_hat",
                    "least T with α_{T,δ} > 0",
                    "(4.20)",
                    FigureValue::Text(format!("none below the limit {limit} s")),
                ));
                f.push(Figure::new(
                    "largest_alpha",
                    "largest α_{T,δ} seen",
                    "(2.41)",
                    FigureValue::Real(largest.alpha),
                ));
            }
        }
        f
    }
}
