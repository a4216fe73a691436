//! The certificate of chapter 4 (`acceleration::certificate`): c(t) of (4.16), B(t)
//! (4.13), α_{T,δ} (2.41) and T̂ (4.20) from it, and the maneuver times (4.15), against
//! closed forms, an independent quadrature and a simulation of the open-loop maneuver.
//! (α_{T,δ} and T̂ of bounds with closed forms are tested in `nmpc-certify`.)

use nmpc_certify::continuous::*;
use nmpc_certify::quadrature::QuadratureSettings;
use nmpc_models::acceleration::admissible::AxisLimits;
use nmpc_models::acceleration::certificate::*;

const THESIS: ManeuverTimes = ManeuverTimes {
    t_k: 2.0,
    t_m: 0.5,
    t_n: 1.0,
};
const LAMBDA: f64 = 0.01;
const DELTA: f64 = 0.1;

/// (4.16) written out as plain closures, independently of the library's polynomials.
fn c_formula(t: f64, times: &ManeuverTimes, lambda: f64, reading: Part1Reading) -> f64 {
    let (tk, tm, tn) = (times.t_k, times.t_m, times.t_n);
    let psi = 1.0 / (tk / 2.0 + tm + tn / 2.0);
    let kappa = f64::max(2.0, tk * tk / 2.0);
    if t < tk {
        let first = match reading {
            Part1Reading::AsPrinted => {
                (1.0 - psi * t * t / tk).powi(2) + (-psi * t / tk).powi(2) + (-psi / tk) * lambda
            }
            Part1Reading::ProofInequality => {
                (1.0 - psi * t * t / tk).powi(2)
                    + (-psi * t / tk).powi(2)
                    + (-psi / tk).powi(2) * lambda
            }
            Part1Reading::Derived => {
                (1.0 - psi * t * t / (2.0 * tk)).powi(2)
                    + (-psi * t / tk).powi(2)
                    + (-psi / tk).powi(2) * lambda
            }
        };
        let second = t * t * (1.0 - psi * t / 4.0 - t / (2.0 * tk)).powi(2)
            + (1.0 - t / tk - psi * t / 2.0).powi(2)
            + 0.25 * (psi + 2.0 / tk).powi(2) * lambda;
        2.0 * first.max(second)
    } else if t < tk + tm {
        kappa * ((1.0 - psi * (tk / 2.0 + (t - tk))).powi(2) + psi * psi)
    } else if t < tk + tm + tn {
        let s = t - tk - tm;
        kappa
            * ((1.0 - psi * (t - tk / 2.0 - s * s / (2.0 * tn))).powi(2)
                + psi * psi * (s / tn - 1.0).powi(2)
                + psi * psi / (tn * tn) * lambda)
    } else {
        0.0
    }
}

/// Composite 3-point Gauss–Legendre with `n` panels. It never samples the end points, so
/// the jumps of c(t) at the phase boundaries do not leak into the neighbouring piece.
fn gauss3(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let x = (0.6f64).sqrt() / 2.0;
    (0..n)
        .map(|i| {
            let m = a + (i as f64 + 0.5) * h;
            h * (5.0 * f(m - x * h) + 8.0 * f(m) + 5.0 * f(m + x * h)) / 18.0
        })
        .sum()
}

#[test]
fn rate_matches_4_16_pointwise() {
    for times in [
        THESIS,
        ManeuverTimes {
            t_k: 1.3,
            t_m: 0.0,
            t_n: 0.7,
        },
        ManeuverTimes {
            t_k: 3.0,
            t_m: 2.0,
            t_n: 1.5,
        },
    ] {
        for reading in Part1Reading::ALL {
            let c = growth_rate(&times, 0.3, reading).unwrap();
            for i in 0..=1000 {
                let t = (times.total() + 1.0) * (i as f64 + 0.37) / 1000.0;
                let expect = c_formula(t, &times, 0.3, reading);
                assert!(
                    (c.eval(t) - expect).abs() < 1e-12 * expect.abs().max(1.0),
                    "{reading:?} {times:?} t = {t}: {} vs {expect}",
                    c.eval(t)
                );
            }
        }
    }
}

#[test]
fn bound_is_the_integral_of_the_rate() {
    for reading in Part1Reading::ALL {
        let b = growth_bound(&THESIS, LAMBDA, reading).unwrap();
        let cuts = b.rate().knots().to_vec();
        // Integrate the independent closure piece by piece (it is smooth on each piece).
        let mut acc = 0.0;
        let mut at = vec![(0.0, 0.0)];
        for w in cuts.windows(2) {
            acc += gauss3(|t| c_formula(t, &THESIS, LAMBDA, reading), w[0], w[1], 500);
            at.push((w[1], acc));
        }
        for (t, expect) in at {
            assert!((b.b(t) - expect).abs() < 1e-12, "{reading:?} B({t})");
        }
        assert_eq!(b.b_infinity().unwrap(), b.b(100.0));
        assert!((b.b(1e6) - acc).abs() < 1e-12);
    }
}

/// ℓ/ℓ* along the open-loop maneuver of §4.4.1 for one axis (q = 1, r = λ), by direct
/// evaluation of the phases (not via the proof's algebra).
fn cost_ratio(x0: f64, v0: f64, t: f64, times: &ManeuverTimes, lambda: f64) -> f64 {
    let (tk, tm, tn) = (times.t_k, times.t_m, times.t_n);
    let psi = 1.0 / (tk / 2.0 + tm + tn / 2.0);
    let vk = -psi * (x0 + v0 * tk / 2.0);
    let u1 = (vk - v0) / tk;
    let xk = x0 + v0 * tk + 0.5 * u1 * tk * tk;
    let xm = xk + vk * tm;
    let u3 = -vk / tn;
    let (x, v, u) = if t < tk {
        (x0 + v0 * t + 0.5 * u1 * t * t, v0 + u1 * t, u1)
    } else if t < tk + tm {
        (xk + vk * (t - tk), vk, 0.0)
    } else if t < tk + tm + tn {
        let s = t - tk - tm;
        (xm + vk * s + 0.5 * u3 * s * s, vk + u3 * s, u3)
    } else {
        (xm + vk * tn + 0.5 * u3 * tn * tn, 0.0, 0.0)
    };
    (x * x + v * v + lambda * u * u) / (x0 * x0 + v0 * v0)
}

#[test]
fn derived_reading_bounds_the_maneuver_cost_and_the_printed_one_does_not() {
    for (times, lambda) in [
        (THESIS, LAMBDA),
        (THESIS, 1.0),
        (
            ManeuverTimes {
                t_k: 1.0,
                t_m: 0.3,
                t_n: 2.0,
            },
            0.2,
        ),
    ] {
        let derived = growth_rate(&times, lambda, Part1Reading::Derived).unwrap();
        let printed = growth_rate(&times, lambda, Part1Reading::AsPrinted).unwrap();
        let proof = growth_rate(&times, lambda, Part1Reading::ProofInequality).unwrap();
        let mut printed_violation: f64 = 0.0;
        let mut proof_violation: f64 = 0.0;
        for k in 0..72 {
            let a = std::f64::consts::TAU * k as f64 / 72.0;
            let (x0, v0) = (a.cos(), a.sin());
            for i in 0..=400 {
                let t = times.total() * i as f64 / 400.0;
                let r = cost_ratio(x0, v0, t, &times, lambda);
                assert!(
                    r <= derived.eval(t) + 1e-12,
                    "derived bound fails at t = {t}, x0 = ({x0}, {v0}): {r} > {}",
                    derived.eval(t)
                );
                printed_violation = printed_violation.max(r - printed.eval(t));
                proof_violation = proof_violation.max(r - proof.eval(t));
            }
        }
        // The end of the maneuver is the origin: the cost ratio is 0 there.
        assert!(cost_ratio(0.3, 0.2, times.total() + 1.0, &times, lambda) < 1e-28);
        if lambda == LAMBDA {
            // e.g. t ≈ 1.28 s, x0 in direction 35°: 1.13 > 0.90.
            assert!(
                printed_violation > 0.2,
                "printed (4.16) violated by {printed_violation}"
            );
            // The proof's inequality has the same first bracket and fails the same way.
            assert!(
                proof_violation > 0.2,
                "proof inequality violated by {proof_violation}"
            );
        }
    }
}

#[test]
fn inverse_integral_against_a_second_quadrature() {
    let b = growth_bound(&THESIS, LAMBDA, Part1Reading::Derived).unwrap();
    let q = QuadratureSettings::default();
    for (lo, hi) in [(0.1, 9.0), (0.1, 2.2), (1.9, 2.6), (3.4, 3.6), (8.9, 9.0)] {
        let lib = b.inverse_integral(lo, hi, &q).unwrap();
        // Gauss–Legendre on each smooth piece, at high resolution.
        let mut cuts = vec![lo];
        cuts.extend(
            b.bound()
                .knots()
                .iter()
                .copied()
                .filter(|&t| t > lo && t < hi),
        );
        cuts.push(hi);
        let second: f64 = cuts
            .windows(2)
            .map(|w| gauss3(|t| 1.0 / b.b(t), w[0], w[1], 5_000))
            .sum();
        assert!(
            (lib.value - second).abs() < 1e-10,
            "[{lo}, {hi}]: {} vs {second}",
            lib.value
        );
        assert!(lib.error_estimate < 1e-11);
    }
}

/// T̂ by a plain bisection on the margin with composite Gauss–Legendre integrals (independent of the
/// library's search and quadrature), on a bracket known to contain the sign change.
fn t_hat_independent(b: &GrowthBound, lo: f64, hi: f64) -> f64 {
    let integral = |a: f64, z: f64| {
        let mut cuts = vec![a];
        cuts.extend(
            b.bound()
                .knots()
                .iter()
                .copied()
                .filter(|&t| t > a && t < z),
        );
        cuts.push(z);
        cuts.windows(2)
            .map(|w| gauss3(|t| 1.0 / b.b(t), w[0], w[1], 1000))
            .sum::<f64>()
    };
    let margin = |t: f64| 1.0 - (-integral(DELTA, t)).exp() - (-integral(t - DELTA, t)).exp();
    let (mut lo, mut hi) = (lo, hi);
    assert!(margin(lo) < 0.0 && margin(hi) > 0.0);
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if margin(mid) > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

#[test]
fn t_hat_of_section_4_5_under_each_reading() {
    // The thesis states T̂ = 2.45 s; the printed formulas give about 8 s (see the report).
    for (reading, approx) in [
        (Part1Reading::AsPrinted, 8.0359),
        (Part1Reading::ProofInequality, 8.0766),
        (Part1Reading::Derived, 9.8613),
    ] {
        let c = AccelerationCertificate::compute(
            &THESIS,
            LAMBDA,
            DELTA,
            reading,
            &HorizonSearchSettings::default(),
        )
        .unwrap();
        let t_hat = c.search.t_hat().unwrap();
        let b = growth_bound(&THESIS, LAMBDA, reading).unwrap();
        let independent = t_hat_independent(&b, approx - 0.05, approx + 0.05);
        assert!(
            (t_hat - independent).abs() < 1e-6,
            "{reading:?}: {t_hat} vs {independent}"
        );
        assert!((t_hat - approx).abs() < 1e-4);
        // Just below T̂ the index is not positive, just above it is.
        let q = QuadratureSettings::default();
        assert!(b.alpha(t_hat - 1e-6, DELTA, &q).unwrap().alpha < 0.0);
        assert!(b.alpha(t_hat + 1e-6, DELTA, &q).unwrap().verdict == Verdict::Stabilizing);
        assert!(!c.figures().is_empty());
    }
}

#[test]
fn maneuver_times_4_15() {
    let unit = AxisLimits::new(1.0, 1.0, 1.0).unwrap();
    let t = maneuver_times(&[unit, unit]).unwrap();
    assert_eq!((t.t_k, t.t_m, t.t_n), (2.0, 0.5, 1.0), "thesis §4.5.2");
    assert_eq!(t.psi(), 0.5);
    assert_eq!(t.kappa(), 2.0);
    // Per-state values by hand: from (−0.5, −1) the peak is √(0.5 + 0.5) = 1, reached after
    // 2 s; from (−1, 1) the robot coasts (1 + 0.5 − 1)/1 = 0.5 s.
    let (p, a, c, n) = per_state_maneuver_times(&unit, -0.5, -1.0).unwrap();
    assert_eq!((p, a, c, n), (1.0, 2.0, 0.0, 1.0));
    let (_, _, c, _) = per_state_maneuver_times(&unit, -1.0, 1.0).unwrap();
    assert_eq!(c, 0.5);
    // The closed-form maxima against brute force over a grid of A, for several limits.
    for axis in [
        unit,
        AxisLimits::new(2.0, 0.7, 0.4).unwrap(),
        AxisLimits::new(0.3, 1.5, 2.0).unwrap(),
        AxisLimits::new(5.0, 1.0, 3.0).unwrap(),
    ] {
        let closed = maneuver_times(&[axis]).unwrap();
        let mut brute = [0f64; 3];
        let n = 300;
        for i in 0..=n {
            for j in 0..=n {
                let x = axis.position * (2.0 * i as f64 / n as f64 - 1.0);
                let v = axis.velocity * (2.0 * j as f64 / n as f64 - 1.0);
                if !axis.contains(x, v) {
                    continue;
                }
                let (_, a, c, b) = per_state_maneuver_times(&axis, x, v).unwrap();
                brute = [brute[0].max(a), brute[1].max(c), brute[2].max(b)];
            }
        }
        let closed = [closed.t_k, closed.t_m, closed.t_n];
        for k in 0..3 {
            assert!(
                brute[k] <= closed[k] + 1e-12,
                "{axis:?} time {k}: {brute:?} vs {closed:?}"
            );
            assert!(
                closed[k] - brute[k] < 0.03 * closed[k].max(0.1),
                "{axis:?} time {k}"
            );
        }
    }
}

#[test]
fn common_time_maneuver_is_not_admissible_from_every_state() {
    let unit = AxisLimits::new(1.0, 1.0, 1.0).unwrap();
    // On the barrier (−0.5, −1) only full braking keeps x ≥ −1; the common-time maneuver
    // brakes with u_I = (0.75 + 1)/2 = 0.875 and overshoots to x ≈ −1.07.
    let e = simulate_maneuver(&unit, &THESIS, -0.5, -1.0).unwrap();
    assert!(!e.admissible);
    let expect = -0.5 - 1.0 / 0.875 + 0.5 * 0.875 * (1.0 / 0.875f64).powi(2);
    assert!((e.max_position - expect.abs()).abs() < 1e-12, "{e:?}");
    assert!((e.max_control - 0.875).abs() < 1e-12);
    // From rest at the far wall it is admissible.
    assert!(
        simulate_maneuver(&unit, &THESIS, -1.0, 0.0)
            .unwrap()
            .admissible
    );
    // The exact extremes agree with a fine simulation.
    for (x0, v0) in [(-0.5, -1.0), (0.3, 0.8), (-1.0, 0.0)] {
        let e = simulate_maneuver(&unit, &THESIS, x0, v0).unwrap();
        let sim = (0..=35_000)
            .map(|i| cost_position(x0, v0, THESIS.total() * i as f64 / 35_000.0))
            .fold(0.0, f64::max);
        assert!((e.max_position - sim).abs() < 1e-6, "{e:?} vs {sim}");
    }
}

/// |x(t)| along the maneuver for the thesis' times (from the same phase formulas as
/// `cost_ratio`).
fn cost_position(x0: f64, v0: f64, t: f64) -> f64 {
    let (tk, tm, tn) = (THESIS.t_k, THESIS.t_m, THESIS.t_n);
    let psi = THESIS.psi();
    let vk = -psi * (x0 + v0 * tk / 2.0);
    let u1 = (vk - v0) / tk;
    let xk = x0 + v0 * tk + 0.5 * u1 * tk * tk;
    let xm = xk + vk * tm;
    let u3 = -vk / tn;
    let x = if t < tk {
        x0 + v0 * t + 0.5 * u1 * t * t
    } else if t < tk + tm {
        xk + vk * (t - tk)
    } else {
        let s = (t - tk - tm).min(tn);
        xm + vk * s + 0.5 * u3 * s * s
    };
    x.abs()
}

#[test]
fn bad_input_is_an_error() {
    let q = QuadratureSettings::default();
    assert!(growth_rate(
        &ManeuverTimes {
            t_k: 0.0,
            t_m: 0.5,
            t_n: 1.0
        },
        0.1,
        Part1Reading::Derived
    )
    .is_err());
    assert!(growth_rate(&THESIS, -1.0, Part1Reading::Derived).is_err());
    assert!(growth_rate(&THESIS, f64::NAN, Part1Reading::Derived).is_err());
    let b = growth_bound(&THESIS, LAMBDA, Part1Reading::Derived).unwrap();
    assert!(b.alpha(0.1, 0.1, &q).is_err(), "T must exceed δ");
    assert!(b.alpha(1.0, 0.0, &q).is_err());
    assert!(
        b.inverse_integral(0.0, 1.0, &q).is_err(),
        "1/B diverges at 0"
    );
    let search = HorizonSearchSettings {
        limit: 0.1,
        ..Default::default()
    };
    assert!(b.minimal_horizon(0.1, &search).is_err());
    // A limit below T̂ reports that no horizon was found instead of searching on.
    let short = HorizonSearchSettings {
        limit: 3.0,
        ..Default::default()
    };
    match b.minimal_horizon(DELTA, &short).unwrap() {
        ContinuousHorizonSearch::NoneBelowLimit { limit, largest } => {
            assert_eq!(limit, 3.0);
            assert!(largest.alpha < 0.0);
        }
        other => panic!("{other:?}"),
    }
}
