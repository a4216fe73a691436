//! α_{T,δ} (2.41) and T̂ = min{T > δ : α_{T,δ} > 0} of Theorem 2.3 for growth bounds
//! whose integrals ∫ 1/B have closed forms, and the errors of bad input.

use nmpc_certify::continuous::*;
use nmpc_certify::polynomial::{PiecewisePolynomial, Polynomial};
use nmpc_certify::quadrature::QuadratureSettings;

const DELTA: f64 = 0.1;

#[test]
fn alpha_closed_form_for_a_linear_then_flat_bound() {
    // c = c₀ on [0, t_e), 0 after: B(t) = c₀t, then c₀t_e. With F(t) = ∫_δ^t 1/B,
    // F(t) = ln(t/δ)/c₀ for t ≤ t_e and ln(t_e/δ)/c₀ + (t − t_e)/(c₀t_e) beyond.
    let (c0, te) = (1.7, 1.0);
    let rate = PiecewisePolynomial::new(
        vec![0.0, te],
        vec![Polynomial::constant(c0)],
        Polynomial::constant(0.0),
    )
    .unwrap();
    let b = GrowthBound::from_rate(rate).unwrap();
    let f = |t: f64| {
        if t <= te {
            (t / DELTA).ln() / c0
        } else {
            (te / DELTA).ln() / c0 + (t - te) / (c0 * te)
        }
    };
    let q = QuadratureSettings::default();
    for t in [0.15, 0.5, 1.05, 1.3, 3.0, 12.0] {
        let (i1, i2) = (f(t), f(t) - f(t - DELTA));
        let expect = 1.0 - (-i1).exp() * (-i2).exp() / ((1.0 - (-i1).exp()) * (1.0 - (-i2).exp()));
        let a = b.alpha(t, DELTA, &q).unwrap();
        assert!((a.i1.value - i1).abs() < 1e-12, "I1 at T = {t}");
        assert!((a.i2.value - i2).abs() < 1e-12, "I2 at T = {t}");
        assert!(
            (a.alpha - expect).abs() < 1e-10,
            "α at T = {t}: {} vs {expect}",
            a.alpha
        );
        assert_eq!(
            a.margin > 0.0,
            a.alpha > 0.0,
            "the margin has the sign of α"
        );
    }
}

#[test]
fn t_hat_closed_form() {
    // c₀ = 2 (B = 2t, then 2t_e): α < 0 while T ≤ t_e, and for T − δ ≥ t_e the margin
    // 1 − (δ/t_e)^{1/c₀} e^{−(T−t_e)/(c₀t_e)} − e^{−δ/(c₀t_e)} vanishes at
    // T̂ = t_e + c₀t_e·ln[(δ/t_e)^{1/c₀} / (1 − e^{−δ/(c₀t_e)})].
    let (c0, te) = (2.0, 1.0);
    let rate = PiecewisePolynomial::new(
        vec![0.0, te],
        vec![Polynomial::constant(c0)],
        Polynomial::constant(0.0),
    )
    .unwrap();
    let b = GrowthBound::from_rate(rate).unwrap();
    let hand =
        te + c0 * te * ((DELTA / te).powf(1.0 / c0) / (1.0 - (-DELTA / (c0 * te)).exp())).ln();
    assert!((hand - 4.7386).abs() < 1e-3);
    let found = b
        .minimal_horizon(DELTA, &HorizonSearchSettings::default())
        .unwrap();
    assert!(
        (found.t_hat().unwrap() - hand).abs() < 1e-8,
        "{found:?} vs {hand}"
    );
    // c₀ = 1 (B(t) = t): the margin is 1 − δ/T − (T−δ)/T = 0 for all T ≤ t_e: a tie.
    let rate = PiecewisePolynomial::new(
        vec![0.0, 5.0],
        vec![Polynomial::constant(1.0)],
        Polynomial::constant(0.0),
    )
    .unwrap();
    let b = GrowthBound::from_rate(rate).unwrap();
    let a = b.alpha(2.0, DELTA, &QuadratureSettings::default()).unwrap();
    assert!(a.margin.abs() < 1e-12);
    assert_eq!(a.verdict, Verdict::Undecided);
}

#[test]
fn bad_input_is_an_error() {
    let q = QuadratureSettings::default();
    let rate = PiecewisePolynomial::new(
        vec![0.0, 1.0],
        vec![Polynomial::constant(1.5)],
        Polynomial::constant(0.0),
    )
    .unwrap();
    let b = GrowthBound::from_rate(rate).unwrap();
    assert!(b.alpha(0.1, 0.1, &q).is_err(), "T must exceed δ");
    assert!(b.alpha(1.0, 0.0, &q).is_err());
    assert!(
        b.inverse_integral(0.0, 1.0, &q).is_err(),
        "1/B diverges at 0"
    );
    let negative = PiecewisePolynomial::new(
        vec![0.0, 1.0],
        vec![Polynomial::new(vec![1.0, -3.0])],
        Polynomial::constant(0.0),
    )
    .unwrap();
    assert!(GrowthBound::from_rate(negative).is_err(), "c < 0 somewhere");
    let late = PiecewisePolynomial::new(
        vec![1.0, 2.0],
        vec![Polynomial::constant(1.0)],
        Polynomial::constant(0.0),
    )
    .unwrap();
    assert!(
        GrowthBound::from_rate(late).is_err(),
        "c must start at t = 0"
    );
}
