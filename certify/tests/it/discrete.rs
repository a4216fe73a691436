//! Discrete-time performance index α (2.33)/(2.36) and N̂, against hand-derived closed
//! forms, brute force and structural properties.

use nmpc_certify::discrete::{alpha_f64, GrowthSequence, HorizonSearch};
use nmpc_certify::exact::{int, parse_decimal, ratio, to_f64};
use nmpc_certify::{BigRational, CertificateError};
use num_traits::{One, Signed, Zero};
use std::cmp::Ordering;

fn seq(values: &[BigRational]) -> GrowthSequence {
    GrowthSequence::from_values(values.to_vec(), true).unwrap()
}

/// A deterministic pseudo-random rational in [lo, lo + span) with denominator 97.
fn pseudo(state: &mut u64, lo: i64, span: i64) -> BigRational {
    *state = state
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let k = ((*state >> 33) % (span as u64 * 97)) as i64;
    int(lo) + ratio(k, 97)
}

/// A non-decreasing sequence γ_1 = 1 ≤ γ_2 ≤ … of length `n`.
fn random_sequence(state: &mut u64, n: usize) -> Vec<BigRational> {
    let mut v = vec![int(1)];
    for _ in 1..n {
        let step = pseudo(state, 0, 2);
        let next = v.last().unwrap() + step;
        v.push(next);
    }
    v
}

#[test]
fn identity_sequence_gives_alpha_exactly_zero() {
    // γ_i = i: ∏_{k=2}^N k = N!, ∏(k−1) = (N−1)!, so
    // α_N = 1 − (N−1)(N−1)!/(N! − (N−1)!) = 1 − (N−1)(N−1)!/((N−1)(N−1)!) = 0.
    let g: Vec<BigRational> = (1..=40).map(int).collect();
    let s = seq(&g);
    for n in 2..=40 {
        assert!(s.alpha(n).unwrap().is_zero(), "α_{n} must be exactly 0");
        assert_eq!(s.alpha_sign(n, 1).unwrap(), Ordering::Equal);
    }
    // A tie is not stabilising: the search must not stop at α = 0.
    let none = GrowthSequence::from_values(g, false)
        .unwrap()
        .minimal_horizon(1, 40)
        .unwrap();
    match none {
        HorizonSearch::NoneBelowLimit {
            limit,
            largest_alpha,
            ..
        } => {
            assert_eq!(limit, 40);
            assert!(largest_alpha.is_zero());
        }
        other => panic!("expected no horizon, got {other:?}"),
    }
}

#[test]
fn constant_sequence_matches_hand_formula() {
    // γ_1 = 1, γ_i = γ for i ≥ 2: α_N = 1 − (γ−1)^N / (γ^{N−1} − (γ−1)^{N−1}).
    for gamma in [ratio(3, 2), int(2), ratio(7, 3)] {
        let mut v = vec![int(1)];
        v.extend(std::iter::repeat_n(gamma.clone(), 30));
        let s = seq(&v);
        for n in 2..=30usize {
            let gm1 = &gamma - int(1);
            let e = (n - 1) as i32;
            let expect = int(1)
                - num_traits::pow::pow(gm1.clone(), n)
                    / (num_traits::pow::pow(gamma.clone(), e as usize)
                        - num_traits::pow::pow(gm1.clone(), e as usize));
            assert_eq!(s.alpha(n).unwrap(), expect, "γ = {gamma}, N = {n}");
        }
    }
    // γ = 2: α_2 = 0, α_3 = 2/3 by hand.
    let mut v = vec![int(1)];
    v.extend(std::iter::repeat_n(int(2), 5));
    let s = seq(&v);
    assert_eq!(s.alpha(2).unwrap(), int(0));
    assert_eq!(s.alpha(3).unwrap(), ratio(2, 3));
    assert_eq!(
        s.minimal_horizon(1, 6).unwrap().horizon(),
        Some(3),
        "N = 2 is a tie"
    );
}

#[test]
fn general_formula_reduces_to_2_36_and_is_symmetric_in_m() {
    let mut state = 7;
    for _ in 0..20 {
        let g = random_sequence(&mut state, 14);
        let s = seq(&g);
        for n in 2..=14usize {
            // (2.36) by hand from the products, independently of the library's code path.
            let mut p = BigRational::one();
            let mut q = BigRational::one();
            for gk in &g[1..n] {
                p *= gk;
                q *= gk - int(1);
            }
            let expect = if g[1] <= int(1) {
                int(1)
            } else {
                int(1) - (&g[n - 1] - int(1)) * &q / (&p - &q)
            };
            assert_eq!(s.alpha(n).unwrap(), expect);
            assert_eq!(s.alpha_m(n, 1).unwrap(), expect);
            // (2.33) is invariant under m ↦ N − m.
            for m in 1..n {
                assert_eq!(
                    s.alpha_m(n, m).unwrap(),
                    s.alpha_m(n, n - m).unwrap(),
                    "N = {n}, m = {m}"
                );
            }
        }
    }
}

#[test]
fn alpha_decreases_when_any_gamma_increases() {
    // α_N = 1 − (γ_N−1)·R/(1−R) with R = ∏(1 − 1/γ_k): every factor grows with γ_k.
    let mut state = 11;
    for _ in 0..20 {
        let g = random_sequence(&mut state, 10);
        let base = seq(&g);
        for k in 1..10 {
            let mut h = g.clone();
            // Raise γ_{k+1} and every later value by the same amount (stays monotone).
            let bump = ratio(1, 5);
            for x in h.iter_mut().skip(k) {
                *x += &bump;
            }
            let raised = seq(&h);
            for n in (k + 1).max(2)..=10 {
                assert!(
                    raised.alpha(n).unwrap() <= base.alpha(n).unwrap(),
                    "raising γ from index {} must not raise α_{n}",
                    k + 1
                );
            }
        }
    }
}

#[test]
fn alpha_is_one_when_gamma_m_plus_one_is_one() {
    // γ = (1, 1, 2, 3, 4). m = 1: γ_2 = 1 gives α = 1 by the clause of (2.33).
    let v = vec![int(1), int(1), int(2), int(3), int(4)];
    let s = seq(&v);
    assert_eq!(s.alpha_m(5, 1).unwrap(), int(1));
    // m = 2 by hand: A = γ_3γ_4γ_5 = 24, C = 1·2·3 = 6, A2 = γ_4γ_5 = 12, C2 = 2·3 = 6,
    // α = 1 − 6·6/((24 − 6)(12 − 6)) = 2/3; m = 3 equals m = 2 by symmetry.
    assert_eq!(s.alpha_m(5, 2).unwrap(), ratio(2, 3));
    assert_eq!(s.alpha_m(5, 3).unwrap(), ratio(2, 3));
    // m = 4: γ_5 = 4 > 1, A = C-range 5..5: A = 4, C = 3, A2 over 2..5 = 24, C2 = 0 → α = 1.
    assert_eq!(s.alpha_m(5, 4).unwrap(), int(1));
}

#[test]
fn table_signs_and_values_agree_with_single_evaluations() {
    let mut state = 3;
    let g = random_sequence(&mut state, 25);
    let s = seq(&g);
    for e in s.alpha_table(25).unwrap() {
        let exact = s.alpha(e.horizon).unwrap();
        assert_eq!(e.sign, exact.cmp(&BigRational::zero()));
        assert_eq!(e.approx, to_f64(&exact));
    }
}

#[test]
fn horizon_search_finds_the_first_positive_alpha() {
    let mut state = 5;
    for _ in 0..10 {
        let g = random_sequence(&mut state, 30);
        let s = seq(&g);
        // Brute force over N with the exact single-entry evaluation.
        let first = (2..=30).find(|&n| s.alpha(n).unwrap().is_positive());
        let found = s.minimal_horizon(1, 30).unwrap();
        assert_eq!(found.horizon(), first);
        if let HorizonSearch::Found {
            horizon,
            alpha,
            previous_alpha,
            positive_through,
            ..
        } = found
        {
            assert_eq!(alpha, s.alpha(horizon).unwrap());
            if horizon > 2 {
                assert!(!previous_alpha.unwrap().is_positive());
            }
            for n in horizon..=positive_through {
                assert!(s.alpha(n).unwrap().is_positive());
            }
        }
        // The same for m = 2 against the general formula.
        let first2 = (3..=30).find(|&n| s.alpha_m(n, 2).unwrap().is_positive());
        assert_eq!(s.minimal_horizon(2, 30).unwrap().horizon(), first2);
    }
}

#[test]
fn rate_sequences_sum_and_cap() {
    let rates = vec![int(2), int(1), ratio(1, 2), ratio(1, 4)];
    let s = GrowthSequence::from_rates(&rates).unwrap();
    assert_eq!(s.gamma(1).unwrap(), int(2));
    assert_eq!(s.gamma(3).unwrap(), ratio(7, 2));
    assert_eq!(s.gamma(4).unwrap(), ratio(15, 4));
    assert_eq!(
        s.gamma(100).unwrap(),
        ratio(15, 4),
        "c_j = 0 beyond the support"
    );
    assert_eq!(s.limit(), Some(ratio(15, 4)));
    let capped = GrowthSequence::from_rates_capped(&rates).unwrap();
    assert_eq!(capped.gamma(1).unwrap(), int(1));
    assert_eq!(capped.gamma(2).unwrap(), int(2));
    assert_eq!(capped.gamma(3).unwrap(), int(3));
    assert_eq!(capped.gamma(4).unwrap(), ratio(15, 4));
}

#[test]
fn float_path_is_close_away_from_ties() {
    let mut state = 13;
    let g = random_sequence(&mut state, 20);
    let s = seq(&g);
    let gf: Vec<f64> = g.iter().map(to_f64).collect();
    for n in 2..=20 {
        let exact = to_f64(&s.alpha(n).unwrap());
        let float = alpha_f64(&gf, n).unwrap();
        assert!((exact - float).abs() < 1e-9, "N = {n}: {exact} vs {float}");
    }
}

#[test]
fn invalid_sequences_are_errors() {
    let below_one = GrowthSequence::from_values(vec![ratio(1, 2)], true);
    assert!(matches!(
        below_one,
        Err(CertificateError::InvalidGrowthSequence { index: 1, .. })
    ));
    let decreasing = GrowthSequence::from_values(vec![int(1), int(3), int(2)], true);
    assert!(matches!(
        decreasing,
        Err(CertificateError::InvalidGrowthSequence { index: 3, .. })
    ));
    assert!(GrowthSequence::from_rates(&[ratio(1, 2)]).is_err());
    assert!(GrowthSequence::from_rates(&[int(1), int(-1)]).is_err());
    assert!(GrowthSequence::from_values(vec![], true).is_err());
    let short = GrowthSequence::from_values(vec![int(1), int(2)], false).unwrap();
    assert!(matches!(
        short.alpha(5),
        Err(CertificateError::SequenceTooShort {
            needed: 3,
            available: 2
        })
    ));
    assert!(short.alpha(1).is_err());
    assert!(short.alpha_m(2, 2).is_err());
    assert!(short.minimal_horizon(0, 5).is_err());
    assert!(short.minimal_horizon(3, 3).is_err());
    assert!(alpha_f64(&[1.0, f64::NAN], 2).is_err());
    assert!(parse_decimal("0.1.2").is_err());
}
