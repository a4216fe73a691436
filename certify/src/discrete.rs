//! Discrete time: the performance index α of Theorems 2.1 and 2.2 and the minimal
//! stabilising horizon N̂, in exact rational arithmetic.
//!
//! A growth sequence (γ_i)_{i≥1} bounds the value function, V_i(x) ≤ γ_i ℓ*(x) (2.35).
//! For prediction horizon N and control horizon m ∈ {1, …, N−1} the performance index is
//! (2.33)
//!
//! ```text
//!            ∏_{i=m+1}^N (γ_i−1) · ∏_{i=N−m+1}^N (γ_i−1)
//! α = 1 − ──────────────────────────────────────────────────────────────────────────────
//!         (∏_{i=m+1}^N γ_i − ∏_{i=m+1}^N (γ_i−1)) · (∏_{i=N−m+1}^N γ_i − ∏_{i=N−m+1}^N (γ_i−1))
//! ```
//!
//! (the thesis writes the first product as (γ_{m+1}−1)·∏_{i=m+2}^N(γ_i−1)), with α = 1
//! whenever γ_{m+1} ≤ 1. For m = 1 it reduces to (2.36),
//! α_N = 1 − (γ_N−1)∏_{k=2}^N(γ_k−1) / (∏_{k=2}^N γ_k − ∏_{k=2}^N(γ_k−1)).
//! If α > 0, V_N decreases along the closed loop as in (2.37) and the loop is
//! asymptotically stable; **α = 0 is not stabilising** (ties are decided against stability).
//!
//! Two facts used below, both elementary:
//! - the denominators are positive: with γ_i ≥ 1, ∏γ_i > ∏(γ_i − 1) ≥ 0;
//! - hence for m = 1, α_N > 0 ⟺ ∏_{k=2}^N γ_k > γ_N ∏_{k=2}^N (γ_k − 1).
//!
//! Validity of a sequence: V_i ≥ ℓ* forces γ_i ≥ 1, and Theorem 2.2 asks for a
//! non-decreasing sequence; [`GrowthSequence`] rejects anything else.

use crate::exact::{int, one, to_f64};
use crate::{BigRational, CertificateError};
use num_bigint::{BigInt, Sign};
use num_traits::{One, Signed, Zero};
use serde::{Deserialize, Serialize};
use std::cmp::Ordering;

/// A growth sequence γ_1, γ_2, … (2.35), stored exactly.
#[derive(Clone, Debug, PartialEq)]
pub struct GrowthSequence {
    kind: Kind,
}

#[derive(Clone, Debug, PartialEq)]
enum Kind {
    /// Explicit values γ_1..γ_M; beyond M either constant (`constant_tail`) or unknown.
    Values {
        values: Vec<BigRational>,
        constant_tail: bool,
    },
    /// γ_i = S_i (or min{i, S_i} if `capped`), S_i = Σ_{j<i} c_j, c_j = 0 for j ≥ len.
    Rates {
        partial_sums: Vec<BigRational>,
        capped: bool,
    },
}

impl GrowthSequence {
    /// A sequence from explicit values `values[i−1] = γ_i`, i = 1..=M. With
    /// `constant_tail`, γ_i = γ_M for i > M (true whenever the underlying maneuver has
    /// ended by step M); otherwise asking for γ_i beyond M is an error.
    pub fn from_values(
        values: Vec<BigRational>,
        constant_tail: bool,
    ) -> Result<Self, CertificateError> {
        if values.is_empty() {
            return Err(CertificateError::invalid("values", "empty growth sequence"));
        }
        for (k, g) in values.iter().enumerate() {
            let i = k + 1;
            if g < &one() {
                return Err(CertificateError::InvalidGrowthSequence {
                    index: i,
                    reason: format!("γ_{i} = {g} < 1, but V_i ≥ ℓ* forces γ_i ≥ 1"),
                });
            }
            if k > 0 && g < &values[k - 1] {
                return Err(CertificateError::InvalidGrowthSequence {
                    index: i,
                    reason: format!(
                        "γ_{i} = {g} < γ_{} = {}; Theorem 2.2 needs a non-decreasing sequence",
                        i - 1,
                        values[k - 1]
                    ),
                });
            }
        }
        Ok(GrowthSequence {
            kind: Kind::Values {
                values,
                constant_tail,
            },
        })
    }

    /// γ_i = Σ_{j=0}^{i−1} c_j from a finitely supported rate sequence c_0..c_{L−1}
    /// (c_j = 0 for j ≥ L): the bound of an open-loop maneuver that reaches the target in
    /// L steps with ℓ(x_j, u_j) ≤ c_j ℓ*(x_0), so V_i(x_0) ≤ Σ_{j<i} c_j ℓ*(x_0).
    ///
    /// Requires c_j ≥ 0 and c_0 ≥ 1 (c_0 bounds ℓ(x_0, u_0)/ℓ*(x_0) ≥ 1).
    pub fn from_rates(rates: &[BigRational]) -> Result<Self, CertificateError> {
        Self::rates(rates, false)
    }

    /// γ_i = min{i, Σ_{j=0}^{i−1} c_j}: the cap i holds where the zero control is
    /// admissible and its cost over i steps is at most i·ℓ*.
    pub fn from_rates_capped(rates: &[BigRational]) -> Result<Self, CertificateError> {
        Self::rates(rates, true)
    }

    fn rates(rates: &[BigRational], capped: bool) -> Result<Self, CertificateError> {
        if rates.is_empty() {
            return Err(CertificateError::invalid("rates", "empty rate sequence"));
        }
        if rates[0] < one() {
            return Err(CertificateError::InvalidGrowthSequence {
                index: 1,
                reason: format!(
                    "c_0 = {} < 1, but c_0 bounds ℓ(x_0,u_0)/ℓ*(x_0) ≥ 1",
                    rates[0]
                ),
            });
        }
        let mut partial_sums = Vec::with_capacity(rates.len() + 1);
        partial_sums.push(BigRational::zero());
        for (j, c) in rates.iter().enumerate() {
            if c.is_negative() {
                return Err(CertificateError::InvalidGrowthSequence {
                    index: j + 1,
                    reason: format!("rate c_{j} = {c} is negative"),
                });
            }
            let next = partial_sums[j].clone() + c;
            partial_sums.push(next);
        }
        Ok(GrowthSequence {
            kind: Kind::Rates {
                partial_sums,
                capped,
            },
        })
    }

    /// γ_i for i ≥ 1.
    pub fn gamma(&self, i: usize) -> Result<BigRational, CertificateError> {
        if i == 0 {
            return Err(CertificateError::invalid("i", "γ_i is defined for i ≥ 1"));
        }
        match &self.kind {
            Kind::Values {
                values,
                constant_tail,
            } => match values.get(i - 1) {
                Some(g) => Ok(g.clone()),
                None if *constant_tail => Ok(values[values.len() - 1].clone()),
                None => Err(CertificateError::SequenceTooShort {
                    needed: i,
                    available: values.len(),
                }),
            },
            Kind::Rates {
                partial_sums,
                capped,
            } => {
                let s = &partial_sums[i.min(partial_sums.len() - 1)];
                let cap = int(i as i64);
                Ok(if *capped && cap < *s { cap } else { s.clone() })
            }
        }
    }

    /// The limit γ_∞ = sup_i γ_i if the sequence is known to be eventually constant
    /// (a constant tail, or a rate sequence: γ_∞ = Σ c_j).
    pub fn limit(&self) -> Option<BigRational> {
        match &self.kind {
            Kind::Values {
                values,
                constant_tail,
            } => constant_tail.then(|| values[values.len() - 1].clone()),
            Kind::Rates { partial_sums, .. } => partial_sums.last().cloned(),
        }
    }

    /// α_N of (2.36) (control horizon m = 1), for N ≥ 2.
    pub fn alpha(&self, n: usize) -> Result<BigRational, CertificateError> {
        self.alpha_m(n, 1)
    }

    /// α of (2.33) for prediction horizon N ≥ 2 and control horizon m ∈ {1, …, N−1}.
    ///
    /// α = 1 if γ_{m+1} ≤ 1 (the clause of (2.33)); otherwise the quotient above.
    pub fn alpha_m(&self, n: usize, m: usize) -> Result<BigRational, CertificateError> {
        let (num, den) = self.alpha_parts(n, m)?;
        Ok(BigRational::new(num, den))
    }

    /// The sign of α of (2.33), without forming the (large) reduced fraction.
    pub fn alpha_sign(&self, n: usize, m: usize) -> Result<Ordering, CertificateError> {
        let (num, _) = self.alpha_parts(n, m)?;
        Ok(num.sign_ordering())
    }

    /// α = num/den with den > 0, from integer products.
    ///
    /// Writing γ_i = n_i/d_i, every product ∏γ_i and ∏(γ_i − 1) over the same index range
    /// shares the denominator ∏d_i, which cancels in C/(A − C); so with
    /// Aₙ = ∏n_i, Cₙ = ∏(n_i − d_i) over i = m+1..N and A₂, C₂ likewise over N−m+1..N,
    /// α = ((Aₙ − Cₙ)(A₂ − C₂) − CₙC₂) / ((Aₙ − Cₙ)(A₂ − C₂)). Big-integer products avoid
    /// the gcd reductions of rational arithmetic, which dominate the cost for long horizons.
    fn alpha_parts(&self, n: usize, m: usize) -> Result<(BigInt, BigInt), CertificateError> {
        if n < 2 {
            return Err(CertificateError::invalid(
                "N",
                format!("must be ≥ 2, got {n}"),
            ));
        }
        if m == 0 || m >= n {
            return Err(CertificateError::invalid(
                "m",
                format!(
                    "control horizon must be in 1..=N−1 = 1..={}, got {m}",
                    n - 1
                ),
            ));
        }
        if self.gamma(m + 1)? <= one() {
            return Ok((BigInt::one(), BigInt::one()));
        }
        let (a, c) = self.integer_products(m + 1, n)?;
        let (a2, c2) = self.integer_products(n - m + 1, n)?;
        Ok(alpha_from_integer_products(&a, &c, &a2, &c2))
    }

    /// (∏ n_i, ∏ (n_i − d_i)) over i = from..=to, with γ_i = n_i/d_i in lowest terms.
    fn integer_products(
        &self,
        from: usize,
        to: usize,
    ) -> Result<(BigInt, BigInt), CertificateError> {
        let mut p = BigInt::one();
        let mut q = BigInt::one();
        for i in from..=to {
            let g = self.gamma(i)?;
            q *= g.numer() - g.denom();
            p *= g.numer();
        }
        Ok((p, q))
    }

    /// α_N for N = 2..=n_max in one pass (running integer products): the exact sign of each
    /// α_N and its nearest double. Exact values of single entries: [`GrowthSequence::alpha`].
    pub fn alpha_table(&self, n_max: usize) -> Result<Vec<AlphaEntry>, CertificateError> {
        let mut out = Vec::with_capacity(n_max.saturating_sub(1));
        if n_max < 2 {
            return Ok(out);
        }
        let trivially_one = self.gamma(2)? <= one();
        let mut p = BigInt::one();
        let mut q = BigInt::one();
        for n in 2..=n_max {
            let g = self.gamma(n)?;
            let (num_n, den_n) = (g.numer(), g.denom());
            q *= num_n - den_n;
            p *= num_n;
            let entry = if trivially_one {
                AlphaEntry {
                    horizon: n,
                    sign: Ordering::Greater,
                    approx: 1.0,
                }
            } else {
                // (2.36): the m = 1 last factor is γ_N over the single index N.
                let (num, den) = alpha_from_integer_products(&p, &q, num_n, &(num_n - den_n));
                AlphaEntry {
                    horizon: n,
                    sign: num.sign_ordering(),
                    approx: to_f64(&BigRational::new_raw(num, den)),
                }
            };
            out.push(entry);
        }
        Ok(out)
    }

    /// N̂(m) = min{N ≥ max(2, m+1) : α > 0} for control horizon m, searching N up to
    /// `limit` (inclusive). Returns [`HorizonSearch::NoneBelowLimit`] rather than
    /// searching on when no N ≤ `limit` certifies stability.
    ///
    /// When a horizon is found, the search also checks how far beyond it α stays
    /// positive (up to `limit`), because the thesis states "α_N > 0 for all N ≥ N̂".
    pub fn minimal_horizon(
        &self,
        m: usize,
        limit: usize,
    ) -> Result<HorizonSearch, CertificateError> {
        if m == 0 {
            return Err(CertificateError::invalid(
                "m",
                "control horizon must be ≥ 1",
            ));
        }
        let start = (m + 1).max(2);
        if limit < start {
            return Err(CertificateError::invalid(
                "limit",
                format!("must be ≥ {start} for m = {m}, got {limit}"),
            ));
        }
        let signs: Vec<(usize, Ordering, f64)> = if m == 1 {
            self.alpha_table(limit)?
                .into_iter()
                .map(|e| (e.horizon, e.sign, e.approx))
                .collect()
        } else {
            (start..=limit)
                .map(|n| {
                    let (num, den) = self.alpha_parts(n, m)?;
                    let approx = to_f64(&BigRational::new_raw(num.clone(), den));
                    Ok((n, num.sign_ordering(), approx))
                })
                .collect::<Result<_, CertificateError>>()?
        };
        let first = signs.iter().position(|e| e.1 == Ordering::Greater);
        Ok(match first {
            Some(idx) => {
                let horizon = signs[idx].0;
                let previous_alpha = match idx.checked_sub(1) {
                    Some(p) => Some(self.alpha_m(signs[p].0, m)?),
                    None => None,
                };
                let positive_through = signs[idx..]
                    .iter()
                    .take_while(|e| e.1 == Ordering::Greater)
                    .last()
                    .map(|e| e.0)
                    .unwrap_or(horizon);
                HorizonSearch::Found {
                    horizon,
                    alpha: self.alpha_m(horizon, m)?,
                    previous_alpha,
                    positive_through,
                    limit,
                }
            }
            None => {
                // All α ≤ 0: report the largest (its double is enough to locate it, and
                // the exact value is recomputed).
                let best = signs
                    .iter()
                    .max_by(|x, y| x.2.total_cmp(&y.2))
                    .expect("limit ≥ start, so the table is non-empty")
                    .0;
                HorizonSearch::NoneBelowLimit {
                    limit,
                    largest_alpha: self.alpha_m(best, m)?,
                    largest_alpha_at: best,
                }
            }
        })
    }
}

/// One row of [`GrowthSequence::alpha_table`]. Serialised as `{"N", "sign", "approx"}`
/// with the sign as −1, 0 or 1 (`approx` is `null` if it is not finite).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct AlphaEntry {
    /// N.
    #[serde(rename = "N")]
    pub horizon: usize,
    /// The exact sign of α_N (`Greater`: stabilising).
    #[serde(with = "sign")]
    pub sign: Ordering,
    /// α_N rounded to the nearest double (display only).
    #[serde(with = "crate::figure::nullable")]
    pub approx: f64,
}

/// An [`Ordering`] relative to zero as the sign −1, 0 or 1.
mod sign {
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serializer};
    use std::cmp::Ordering;

    pub(super) fn serialize<S: Serializer>(s: &Ordering, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_i8(*s as i8)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(
        deserializer: D,
    ) -> Result<Ordering, D::Error> {
        match i8::deserialize(deserializer)? {
            -1 => Ok(Ordering::Less),
            0 => Ok(Ordering::Equal),
            1 => Ok(Ordering::Greater),
            other => Err(D::Error::custom(format!(
                "a sign is -1, 0 or 1, got {other}"
            ))),
        }
    }
}

/// α = 1 − C·C2/((A − C)(A2 − C2)) as (numerator, denominator > 0), for integer products.
fn alpha_from_integer_products(
    a: &BigInt,
    c: &BigInt,
    a2: &BigInt,
    c2: &BigInt,
) -> (BigInt, BigInt) {
    let denominator = (a - c) * (a2 - c2);
    // With γ_i ≥ 1 both factors are strictly positive (see the module docs).
    debug_assert!(denominator.is_positive());
    (&denominator - c * c2, denominator)
}

/// The sign of an integer as an ordering relative to zero.
trait SignOrdering {
    fn sign_ordering(&self) -> Ordering;
}

impl SignOrdering for BigInt {
    fn sign_ordering(&self) -> Ordering {
        match self.sign() {
            Sign::Minus => Ordering::Less,
            Sign::NoSign => Ordering::Equal,
            Sign::Plus => Ordering::Greater,
        }
    }
}

/// The outcome of a search for the minimal stabilising horizon N̂.
#[derive(Clone, Debug, PartialEq)]
pub enum HorizonSearch {
    /// α > 0 first at `horizon`.
    Found {
        /// N̂.
        horizon: usize,
        /// α at N̂ (exact, > 0).
        alpha: BigRational,
        /// α at N̂ − 1 (≤ 0), if N̂ − 1 was in the searched range.
        previous_alpha: Option<BigRational>,
        /// The largest M ≤ `limit` with α > 0 for every N in N̂..=M.
        positive_through: usize,
        /// The search limit.
        limit: usize,
    },
    /// α ≤ 0 for every N up to `limit`.
    NoneBelowLimit {
        /// The search limit.
        limit: usize,
        /// The largest α seen (≤ 0).
        largest_alpha: BigRational,
        /// Where it was seen.
        largest_alpha_at: usize,
    },
}

impl HorizonSearch {
    /// N̂, if one was found.
    pub fn horizon(&self) -> Option<usize> {
        match self {
            HorizonSearch::Found { horizon, .. } => Some(*horizon),
            HorizonSearch::NoneBelowLimit { .. } => None,
        }
    }
}

/// α_N of (2.36) in plain `f64` arithmetic, for plots and display only: near a tie the
/// sign of the result is rounding noise (e.g. ±2.2e-16 where the exact value is 0). Use
/// [`GrowthSequence::alpha`] for verdicts. `gammas[i−1] = γ_i`.
pub fn alpha_f64(gammas: &[f64], n: usize) -> Result<f64, CertificateError> {
    if n < 2 {
        return Err(CertificateError::invalid(
            "N",
            format!("must be ≥ 2, got {n}"),
        ));
    }
    if gammas.len() < n {
        return Err(CertificateError::SequenceTooShort {
            needed: n,
            available: gammas.len(),
        });
    }
    let mut p = 1.0;
    let mut q = 1.0;
    for (k, &g) in gammas.iter().enumerate().take(n).skip(1) {
        if !g.is_finite() || g < 1.0 {
            return Err(CertificateError::InvalidGrowthSequence {
                index: k + 1,
                reason: format!("γ_{} = {g} is not a finite number ≥ 1", k + 1),
            });
        }
        p *= g;
        q *= g - 1.0;
    }
    if gammas[1] <= 1.0 {
        return Ok(1.0);
    }
    Ok(1.0 - (gammas[n - 1] - 1.0) * q / (p - q))
}
