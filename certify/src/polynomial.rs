//! Real polynomials and piecewise polynomials in `f64`, with exact antiderivatives and
//! real-root isolation.
//!
//! A continuous-time growth rate c(t) built from an open-loop maneuver is a polynomial on
//! each phase of the maneuver (a maximum of polynomials is split where they cross), so
//! B(t) = ∫₀ᵗ c is a piecewise polynomial in closed form and the only quadrature left in
//! Theorem 2.3 is ∫ 1/B ([`continuous`](crate::continuous)).

use crate::CertificateError;
use std::ops::{Add, Mul, Neg, Sub};

/// A polynomial Σ_k a_k t^k with `f64` coefficients, lowest degree first.
#[derive(Clone, Debug, PartialEq)]
pub struct Polynomial {
    coeffs: Vec<f64>,
}

impl Polynomial {
    /// The polynomial with coefficients `coeffs[k]` of t^k (trailing zeros are dropped).
    pub fn new(coeffs: Vec<f64>) -> Self {
        let mut p = Polynomial { coeffs };
        while p.coeffs.len() > 1 && p.coeffs[p.coeffs.len() - 1] == 0.0 {
            p.coeffs.pop();
        }
        if p.coeffs.is_empty() {
            p.coeffs.push(0.0);
        }
        p
    }

    /// The constant polynomial c.
    pub fn constant(c: f64) -> Self {
        Polynomial::new(vec![c])
    }

    /// The identity t.
    pub fn t() -> Self {
        Polynomial::new(vec![0.0, 1.0])
    }

    /// The coefficients, lowest degree first.
    pub fn coeffs(&self) -> &[f64] {
        &self.coeffs
    }

    /// The degree (0 for constants, including the zero polynomial).
    pub fn degree(&self) -> usize {
        self.coeffs.len() - 1
    }

    /// Whether all coefficients are finite.
    pub fn is_finite(&self) -> bool {
        self.coeffs.iter().all(|c| c.is_finite())
    }

    /// p(t) by Horner's scheme.
    pub fn eval(&self, t: f64) -> f64 {
        self.coeffs.iter().rev().fold(0.0, |acc, &c| acc * t + c)
    }

    /// p·p.
    pub fn square(&self) -> Self {
        self * self
    }

    /// c·p.
    pub fn scale(&self, c: f64) -> Self {
        Polynomial::new(self.coeffs.iter().map(|a| a * c).collect())
    }

    /// p′.
    pub fn derivative(&self) -> Self {
        if self.coeffs.len() == 1 {
            return Polynomial::constant(0.0);
        }
        Polynomial::new(
            self.coeffs
                .iter()
                .enumerate()
                .skip(1)
                .map(|(k, a)| a * k as f64)
                .collect(),
        )
    }

    /// The antiderivative P with P(0) = 0.
    pub fn antiderivative(&self) -> Self {
        let mut c = Vec::with_capacity(self.coeffs.len() + 1);
        c.push(0.0);
        c.extend(
            self.coeffs
                .iter()
                .enumerate()
                .map(|(k, a)| a / (k + 1) as f64),
        );
        Polynomial::new(c)
    }

    /// q(s) = p(s + a), the polynomial in the local variable s = t − a.
    pub fn shift(&self, a: f64) -> Self {
        // Horner's scheme on polynomials: p(s + a) = (…(a_n (s+a) + a_{n−1})(s+a) + …).
        let x = Polynomial::new(vec![a, 1.0]);
        self.coeffs
            .iter()
            .rev()
            .fold(Polynomial::constant(0.0), |acc, &c| {
                &(&acc * &x) + &Polynomial::constant(c)
            })
    }

    /// The real roots of p in [a, b], ascending. Exact zeros of the zero polynomial are not
    /// reported. Roots are isolated recursively between the roots of p′ (on each piece p is
    /// monotone, so a sign change brackets exactly one root) and refined by bisection to
    /// full `f64` precision. A root of even multiplicity is found only where p evaluates to
    /// exactly 0 at a critical point; callers that split at roots (maxima of two
    /// polynomials) are unaffected by a missed touching point.
    pub fn real_roots_in(&self, a: f64, b: f64) -> Vec<f64> {
        if a.partial_cmp(&b)
            .is_none_or(|o| o == std::cmp::Ordering::Greater)
            || self.coeffs.iter().all(|&c| c == 0.0)
        {
            return Vec::new();
        }
        match self.degree() {
            0 => Vec::new(),
            1 => {
                let r = -self.coeffs[0] / self.coeffs[1];
                if (a..=b).contains(&r) {
                    vec![r]
                } else {
                    Vec::new()
                }
            }
            _ => {
                let mut knots = vec![a];
                knots.extend(self.derivative().real_roots_in(a, b));
                knots.push(b);
                let mut roots: Vec<f64> = Vec::new();
                for w in knots.windows(2) {
                    let (lo, hi) = (w[0], w[1]);
                    if let Some(r) = self.bisect(lo, hi) {
                        if roots.last().is_none_or(|&last| r > last) {
                            roots.push(r);
                        }
                    }
                }
                roots
            }
        }
    }

    /// The root in [lo, hi] of p, monotone there, if p changes sign or vanishes.
    fn bisect(&self, mut lo: f64, mut hi: f64) -> Option<f64> {
        let (mut flo, fhi) = (self.eval(lo), self.eval(hi));
        if flo == 0.0 {
            return Some(lo);
        }
        if fhi == 0.0 {
            return Some(hi);
        }
        if flo.signum() == fhi.signum() {
            return None;
        }
        // At most ~1100 halvings separate two doubles; stop when the midpoint repeats.
        for _ in 0..2200 {
            let mid = 0.5 * (lo + hi);
            if mid <= lo || mid >= hi {
                break;
            }
            let fm = self.eval(mid);
            if fm == 0.0 {
                return Some(mid);
            }
            if fm.signum() == flo.signum() {
                lo = mid;
                flo = fm;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// The minimum of p over [a, b], from the endpoints and the critical points inside.
    pub fn min_on(&self, a: f64, b: f64) -> f64 {
        let mut m = self.eval(a).min(self.eval(b));
        for r in self.derivative().real_roots_in(a, b) {
            m = m.min(self.eval(r));
        }
        m
    }

    /// The maximum of p over [a, b], from the endpoints and the critical points inside.
    pub fn max_on(&self, a: f64, b: f64) -> f64 {
        -(-self).min_on(a, b)
    }
}

impl Add for &Polynomial {
    type Output = Polynomial;
    fn add(self, rhs: &Polynomial) -> Polynomial {
        let n = self.coeffs.len().max(rhs.coeffs.len());
        Polynomial::new(
            (0..n)
                .map(|k| self.coeffs.get(k).unwrap_or(&0.0) + rhs.coeffs.get(k).unwrap_or(&0.0))
                .collect(),
        )
    }
}

impl Sub for &Polynomial {
    type Output = Polynomial;
    fn sub(self, rhs: &Polynomial) -> Polynomial {
        self + &(-rhs)
    }
}

impl Neg for &Polynomial {
    type Output = Polynomial;
    fn neg(self) -> Polynomial {
        self.scale(-1.0)
    }
}

impl Mul for &Polynomial {
    type Output = Polynomial;
    fn mul(self, rhs: &Polynomial) -> Polynomial {
        let mut c = vec![0.0; self.coeffs.len() + rhs.coeffs.len() - 1];
        for (i, a) in self.coeffs.iter().enumerate() {
            for (j, b) in rhs.coeffs.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Polynomial::new(c)
    }
}

macro_rules! forward_owned {
    ($($tr:ident $method:ident),*) => {$(
        impl $tr for Polynomial {
            type Output = Polynomial;
            fn $method(self, rhs: Polynomial) -> Polynomial {
                $tr::$method(&self, &rhs)
            }
        }
        impl $tr<f64> for Polynomial {
            type Output = Polynomial;
            fn $method(self, rhs: f64) -> Polynomial {
                $tr::$method(&self, &Polynomial::constant(rhs))
            }
        }
        impl $tr<Polynomial> for f64 {
            type Output = Polynomial;
            fn $method(self, rhs: Polynomial) -> Polynomial {
                $tr::$method(&Polynomial::constant(self), &rhs)
            }
        }
    )*};
}
forward_owned!(Add add, Sub sub, Mul mul);

impl Neg for Polynomial {
    type Output = Polynomial;
    fn neg(self) -> Polynomial {
        -&self
    }
}

/// A function that is a polynomial on each interval [t_i, t_{i+1}) of a partition
/// t_0 < t_1 < … < t_n and another polynomial (the tail) on [t_n, ∞).
///
/// Each piece is stored in its local variable s = t − t_i, which keeps the coefficients
/// well conditioned away from the origin.
#[derive(Clone, Debug, PartialEq)]
pub struct PiecewisePolynomial {
    knots: Vec<f64>,
    pieces: Vec<Polynomial>,
    tail: Polynomial,
}

impl PiecewisePolynomial {
    /// From knots t_0 < … < t_n, one local polynomial per interval (n of them) and the tail
    /// in the local variable s = t − t_n.
    pub fn new(
        knots: Vec<f64>,
        pieces: Vec<Polynomial>,
        tail: Polynomial,
    ) -> Result<Self, CertificateError> {
        if knots.is_empty() || pieces.len() + 1 != knots.len() {
            return Err(CertificateError::invalid(
                "pieces",
                format!(
                    "need one piece per interval: {} knots, {} pieces",
                    knots.len(),
                    pieces.len()
                ),
            ));
        }
        if knots.iter().any(|t| !t.is_finite())
            || pieces.iter().any(|p| !p.is_finite())
            || !tail.is_finite()
        {
            return Err(CertificateError::NonFinite {
                name: "piecewise polynomial",
            });
        }
        if knots.windows(2).any(|w| w[0] >= w[1]) {
            return Err(CertificateError::invalid(
                "knots",
                "must be strictly increasing",
            ));
        }
        Ok(PiecewisePolynomial {
            knots,
            pieces,
            tail,
        })
    }

    /// From polynomials in the *global* variable t on each interval (shifted internally).
    pub fn from_global(
        knots: Vec<f64>,
        pieces: Vec<Polynomial>,
        tail: Polynomial,
    ) -> Result<Self, CertificateError> {
        if knots.is_empty() || pieces.len() + 1 != knots.len() {
            return Self::new(knots, pieces, tail);
        }
        let local = pieces
            .iter()
            .zip(&knots)
            .map(|(p, &t0)| p.shift(t0))
            .collect();
        let last = knots[knots.len() - 1];
        let tail = tail.shift(last);
        Self::new(knots, local, tail)
    }

    /// The knots t_0 < … < t_n.
    pub fn knots(&self) -> &[f64] {
        &self.knots
    }

    /// The local polynomial on [t_i, t_{i+1}).
    pub fn pieces(&self) -> &[Polynomial] {
        &self.pieces
    }

    /// The tail on [t_n, ∞), in s = t − t_n.
    pub fn tail(&self) -> &Polynomial {
        &self.tail
    }

    /// Index of the piece containing t (`pieces.len()` for the tail); t < t_0 uses the
    /// first piece.
    fn locate(&self, t: f64) -> usize {
        // partition_point gives the number of knots ≤ t.
        let k = self.knots.partition_point(|&x| x <= t);
        k.saturating_sub(1).min(self.pieces.len())
    }

    /// The polynomial used at t, in its local variable, and its origin t_i.
    pub fn piece_at(&self, t: f64) -> (&Polynomial, f64) {
        let i = self.locate(t);
        let p = self.pieces.get(i).unwrap_or(&self.tail);
        (p, self.knots[i.min(self.knots.len() - 1)])
    }

    /// The value at t.
    pub fn eval(&self, t: f64) -> f64 {
        let (p, origin) = self.piece_at(t);
        p.eval(t - origin)
    }

    /// F(t) = ∫_{t_0}^t f, continuous, in closed form on every piece.
    pub fn antiderivative(&self) -> PiecewisePolynomial {
        let mut offset = 0.0;
        let mut pieces = Vec::with_capacity(self.pieces.len());
        for (p, w) in self.pieces.iter().zip(self.knots.windows(2)) {
            let integral = &p.antiderivative() + &Polynomial::constant(offset);
            offset = integral.eval(w[1] - w[0]);
            pieces.push(integral);
        }
        let tail = &self.tail.antiderivative() + &Polynomial::constant(offset);
        PiecewisePolynomial {
            knots: self.knots.clone(),
            pieces,
            tail,
        }
    }

    /// min over [t_0, ∞) if the tail is constant, else over [t_0, t_n] together with the
    /// tail's value at t_n and `f64::NEG_INFINITY` if the tail is unbounded below.
    pub fn min_value(&self) -> f64 {
        let mut m = f64::INFINITY;
        for (p, w) in self.pieces.iter().zip(self.knots.windows(2)) {
            m = m.min(p.min_on(0.0, w[1] - w[0]));
        }
        let lead = self.tail.coeffs()[self.tail.degree()];
        if self.tail.degree() > 0 && lead < 0.0 {
            return f64::NEG_INFINITY;
        }
        // A tail with positive leading coefficient is bounded below on [0, ∞) by its
        // minimum over [0, s*] for s* beyond its last critical point; use its roots.
        let crit = self.tail.derivative();
        let mut tmin = self.tail.eval(0.0);
        if self.tail.degree() > 1 {
            let bound = 1.0
                + crit
                    .coeffs()
                    .iter()
                    .map(|c| (c / crit.coeffs()[crit.degree()]).abs())
                    .fold(0.0, f64::max);
            tmin = tmin.min(self.tail.min_on(0.0, bound));
        }
        m.min(tmin)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_shift_and_calculus() {
        let t = Polynomial::t();
        // (1 − t)² = 1 − 2t + t²
        let p = (1.0 - t.clone()).square();
        assert_eq!(p.coeffs(), &[1.0, -2.0, 1.0]);
        // p(s + 2) = (−1 − s)² = 1 + 2s + s²
        assert_eq!(p.shift(2.0).coeffs(), &[1.0, 2.0, 1.0]);
        assert_eq!(p.derivative().coeffs(), &[-2.0, 2.0]);
        let big = p.antiderivative();
        assert!((big.eval(3.0) - (3.0 - 9.0 + 9.0)).abs() < 1e-15);
    }

    #[test]
    fn roots_of_a_quartic_with_close_roots() {
        // (t − 0.1)(t − 0.1001)(t − 2)(t + 1)
        let t = Polynomial::t();
        let p = (t.clone() - 0.1) * (t.clone() - 0.1001) * (t.clone() - 2.0) * (t + 1.0);
        let r = p.real_roots_in(-5.0, 5.0);
        let expect = [-1.0, 0.1, 0.1001, 2.0];
        assert_eq!(r.len(), 4, "{r:?}");
        for (a, b) in r.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{a} vs {b}");
        }
        assert_eq!(p.real_roots_in(0.0, 0.1).len(), 1);
        // Between the close roots the factors have signs (+)(−)(−)(+): p is positive there,
        // with maximum ≈ (5e-5)²·1.89995·1.10005 at the midpoint.
        let m = p.max_on(0.1, 0.1001);
        let expect = 2.5e-9 * (0.10005 - 2.0f64).abs() * 1.10005;
        assert!((m - expect).abs() < 1e-3 * expect, "{m} vs {expect}");
    }

    #[test]
    fn piecewise_antiderivative_is_continuous_and_exact() {
        // f = 1 on [0,1), t on [1,2) (global), 0 after.
        let t = Polynomial::t();
        let f = PiecewisePolynomial::from_global(
            vec![0.0, 1.0, 2.0],
            vec![Polynomial::constant(1.0), t],
            Polynomial::constant(0.0),
        )
        .unwrap();
        let big = f.antiderivative();
        assert!((big.eval(0.5) - 0.5).abs() < 1e-15);
        assert!((big.eval(1.5) - (1.0 + (1.5f64.powi(2) - 1.0) / 2.0)).abs() < 1e-15);
        assert!((big.eval(7.0) - 2.5).abs() < 1e-15);
        assert_eq!(f.min_value(), 0.0);
        assert!(PiecewisePolynomial::new(vec![0.0, 0.0], vec![t_poly()], t_poly()).is_err());
    }

    fn t_poly() -> Polynomial {
        Polynomial::t()
    }
}
