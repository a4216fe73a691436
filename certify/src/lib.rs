//! Stability certificates for MPC without terminal ingredients, for any model: the
//! performance index α, the shortest stabilising horizon, growth bounds estimated from
//! samples, and a closed-loop monitor.
//!
//! MPC without terminal costs or constraints is asymptotically stable once the prediction
//! horizon is long enough (Grüne's relaxed-Lyapunov theory, thesis §2.2.2–2.2.3). Given
//! growth bounds V_k(x) ≤ γ_k ℓ*(x), ℓ*(x) = min_u ℓ(x, u), the modules below decide
//! "long enough":
//!
//! | module | what it computes | thesis |
//! |---|---|---|
//! | [`discrete`] | α_N (2.36), the general α for control horizon m (2.33), the shortest N with α_N > 0 | Thm 2.1, 2.2 |
//! | [`continuous`] | α_{T,δ} (2.41) of a piecewise-polynomial growth bound B(t), the shortest T | Thm 2.3 |
//! | [`estimate`] | γ̂_k = sup V_k/ℓ* from samples for any [`Model`](nmpc_runtime::Model), α_N and N̂ from them, closed-loop checks | (2.35)-(2.38) |
//! | [`monitor`] | the empirical α along a closed loop and violations of (2.37) | (2.37), (2.42) |
//! | [`terminal`] | a model with its terminal cost removed ([`WithoutTerminalCost`]), to estimate MPC without it | |
//! | [`exact`], [`polynomial`], [`quadrature`] | exact rationals, piecewise polynomials, Gauss–Kronrod quadrature | |
//!
//! Closed-form growth bounds of particular systems (the thesis' chapters) live with their
//! models in `nmpc-models`; they produce the [`GrowthSequence`](discrete::GrowthSequence)s
//! and [`GrowthBound`](continuous::GrowthBound)s that this crate decides. A controller
//! needs none of this crate: it depends on `nmpc-runtime` only, which has no big-number
//! arithmetic.
//!
//! # Exactness
//! A verdict "α > 0" must not depend on rounding: for growth sequences with γ_i = i up to
//! some index (straight-line maneuvers do this), α_N is *exactly* zero for every N up to
//! there, and plain `f64` arithmetic returns ±2.2e-16. Every discrete-time certificate is
//! therefore computed in exact rational arithmetic ([`BigRational`]); parameters such as
//! `λ = 0.05` are read as the exact decimal 1/20 with [`exact::parse_decimal`], never as
//! the nearest double. Ties are decided conservatively: **α = 0 is not stabilising**, since
//! Theorems 2.1–2.3 need α > 0. The `f64` values in the results are for display only.
//!
//! Continuous-time certificates involve integrals of 1/B(t) and exponentials; they are
//! computed in `f64` with a quadrature error estimate, and a sign of α is only reported as
//! certain when it exceeds the propagated error (see [`continuous`]).
//!
//! # Reporting
//! Every certificate can list its numbers as [`Figure`]s (a key, a description, the thesis
//! equation and a value), so that a command-line tool can print a table or write JSON
//! without knowing the certificate types. Figures and the estimator's summaries implement
//! `serde`'s `Serialize` and `Deserialize`.
#![warn(missing_docs)]

pub mod continuous;
pub mod discrete;
pub mod estimate;
pub mod exact;
pub mod monitor;
pub mod polynomial;
pub mod quadrature;
pub mod terminal;

mod error;
mod figure;

pub use error::CertificateError;
pub use figure::{Figure, FigureValue};
pub use num_rational::BigRational;
pub use terminal::WithoutTerminalCost;
