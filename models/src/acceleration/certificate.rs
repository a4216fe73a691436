//! The certificate of thesis chapter 4 (Proposition 2): the growth bound B(t) (4.13) of the
//! acceleration-limited robot from the open-loop maneuver of §4.4.1, its maneuver times
//! (4.15), and α_{T,δ} (2.41) and T̂ (4.20) from it.
//!
//! α_{T,δ}, its sign decided against the quadrature error, and the search for T̂ are the
//! general machinery of Theorem 2.3 ([`nmpc_certify::continuous`]); this module supplies
//! the chapter's growth rate c(t) of (4.16) as a piecewise polynomial, which makes
//! B(t) = ∫₀ᵗ c exact per phase.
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

use nmpc_certify::continuous::{ContinuousHorizonSearch, GrowthBound, HorizonSearchSettings};
use nmpc_certify::polynomial::{PiecewisePolynomial, Polynomial};
use nmpc_certify::{CertificateError, Figure, FigureValue};

use super::admissible::AxisLimits;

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
