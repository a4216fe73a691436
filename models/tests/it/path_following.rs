//! Chapter 5 (path following): growth bound (5.12)/(5.14), N̂, and the maneuver lengths
//! (5.15) under the readings of d_max, against hand derivations and brute force.

use nmpc_certify::discrete::HorizonSearch;
use nmpc_certify::exact::{int, parse_decimal, ratio};
use nmpc_models::path_following::certificate::*;
use num_traits::{Signed, Zero};

fn sinusoid_params() -> PathFollowing {
    PathFollowing::from_decimals("0.1", "0.1", "0.2", 27, 40).unwrap()
}

fn square_params() -> PathFollowing {
    PathFollowing::from_decimals("0.1", "0.1", "0.1", 34, 40).unwrap()
}

#[test]
fn rates_match_5_14_by_hand() {
    let p = sinusoid_params();
    // λ/τ² = 0.1/0.04 = 5/2. j < k_m: max{1, ((27−j)/27)² + (5/2)/729}.
    assert_eq!(p.rate(0), int(1) + ratio(5, 2 * 729));
    assert_eq!(p.rate(1), int(1), "(26/27)² + 5/1458 < 1, so the max is 1");
    // j = k_m: (40/40)² + (5/2)/1600 = 1 + 1/640.
    assert_eq!(p.rate(27), int(1) + ratio(1, 640));
    assert_eq!(p.rate(28), ratio(39 * 39, 1600) + ratio(1, 640));
    assert_eq!(p.rate(66), ratio(1, 1600) + ratio(1, 640));
    assert!(p.rate(67).is_zero());
}

#[test]
fn gamma_equals_i_up_to_k_m_plus_one_so_alpha_is_exactly_zero() {
    for p in [sinusoid_params(), square_params()] {
        let km = p.k_m() as usize;
        let g = p.growth_sequence().unwrap();
        for i in 1..=km + 1 {
            assert_eq!(g.gamma(i).unwrap(), int(i as i64), "γ_{i}");
        }
        assert!(g.gamma(km + 2).unwrap() < int(km as i64 + 2));
        for n in 2..=km + 1 {
            assert!(g.alpha(n).unwrap().is_zero(), "α_{n} = 0 exactly");
        }
        assert!(g.alpha(km + 2).unwrap().is_positive());
    }
}

#[test]
fn minimal_horizons_of_section_5_5() {
    // Thesis: N̂ = 28 (sinusoid) and 35 (square), i.e. k_m + 1, where α is exactly 0.
    // Exactly, the least N with α_N > 0 is k_m + 2.
    for (p, expect) in [(sinusoid_params(), 29), (square_params(), 36)] {
        match p.minimal_horizon(400).unwrap() {
            HorizonSearch::Found {
                horizon,
                previous_alpha,
                positive_through,
                ..
            } => {
                assert_eq!(horizon, expect);
                assert!(previous_alpha.unwrap().is_zero());
                assert_eq!(positive_through, 400, "α stays positive");
            }
            other => panic!("{other:?}"),
        }
    }
}

/// (5.14), (5.12), (2.36) in plain `f64`, written independently of the library.
fn float_alphas(
    km: usize,
    kn: usize,
    lambda: f64,
    lambda_hat: f64,
    tau: f64,
    n_max: usize,
) -> Vec<f64> {
    let c = |j: usize| -> f64 {
        if j < km {
            (((km - j) as f64 / km as f64).powi(2) + lambda / (tau * tau * (km * km) as f64))
                .max(1.0)
        } else if j < km + kn {
            ((km + kn - j) as f64 / kn as f64).powi(2) + lambda_hat / (tau * tau * (kn * kn) as f64)
        } else {
            0.0
        }
    };
    let mut gamma = vec![0.0; n_max + 1];
    let mut sum = 0.0;
    for (i, g) in gamma.iter_mut().enumerate().skip(1) {
        sum += c(i - 1);
        *g = sum.min(i as f64);
    }
    (0..=n_max)
        .map(|n| {
            if n < 2 {
                return f64::NAN;
            }
            let (mut p, mut q) = (1.0, 1.0);
            for g in &gamma[2..=n] {
                p *= g;
                q *= g - 1.0;
            }
            1.0 - (gamma[n] - 1.0) * q / (p - q)
        })
        .collect()
}

#[test]
fn exact_values_agree_with_an_independent_float_computation_away_from_ties() {
    let p = sinusoid_params();
    let g = p.growth_sequence().unwrap();
    let float = float_alphas(27, 40, 0.1, 0.1, 0.2, 80);
    for (n, f) in float.iter().enumerate().take(81).skip(29) {
        let exact = nmpc_certify::exact::to_f64(&g.alpha(n).unwrap());
        assert!((exact - f).abs() < 1e-12, "N = {n}: {exact} vs {f}");
    }
    // At the ties the float computation returns rounding noise of either sign, which would
    // put N̂ at the first spurious positive value: the reason for exact arithmetic.
    let noisy: Vec<usize> = (2..=28).filter(|&n| float[n] != 0.0).collect();
    assert!(
        !noisy.is_empty(),
        "float α at the ties: {:?}",
        &float[2..=28]
    );
    let spurious = (2..=28).find(|&n| float[n] > 0.0);
    assert!(spurious.is_some_and(|n| n < 28));
}

#[test]
fn weight_assumption_5_13_for_the_thesis_weights() {
    let d = |s: &str| parse_decimal(s).unwrap();
    // §5.5.2: q_i = 200, r_i = 10, q̂ = 1, r̂ = 0.1 with λ = λ̂ = 0.1: r_1 = λq_1/2 = 10 and
    // r̂ = λ̂q̂ = 0.1 hold with equality.
    let w = check_weights(
        &[d("200"), d("200"), d("200"), d("1")],
        &[d("10"), d("10"), d("10"), d("0.1")],
        &d("0.1"),
        &d("0.1"),
    )
    .unwrap();
    assert!(w.holds, "{:?}", w.conditions);
    // q_3 ≠ q_1 separates the printed condition r_3 ≤ λq_1 from the proof's r_3 ≤ λq_3.
    let w = check_weights(
        &[d("200"), d("200"), d("50"), d("1")],
        &[d("10"), d("10"), d("10"), d("0.1")],
        &d("0.1"),
        &d("0.1"),
    )
    .unwrap();
    assert!(!w.holds);
    let failed: Vec<_> = w.conditions.iter().filter(|c| !c.1).map(|c| c.0).collect();
    assert_eq!(failed, vec!["r_3 ≤ λ q_3 (used by the proof)"]);
}

#[test]
fn paths_are_parametrised_as_in_chapter_5() {
    let s = Sinusoid::THESIS;
    assert_eq!(s.point(0.0), [0.0, 0.0, 0.0]);
    let p = s.point(-3.0);
    assert!((p[1] - 10.0 * (-1.5f64).sin()).abs() < 1e-15);
    let sq = Polyline::square(2.0).unwrap();
    assert_eq!(sq.theta_min(), -16.0);
    assert_eq!(sq.point(0.0), [-2.0, -2.0, 0.0]);
    assert_eq!(sq.point(-16.0), [-2.0, -2.0, 0.0]);
    assert_eq!(sq.point(-14.0), [0.0, -2.0, 0.0]);
    assert_eq!(sq.point(-8.0), [2.0, 2.0, 0.0]);
    assert_eq!(sq.tangent(-13.0), [1.0, 0.0, 0.0]);
    assert_eq!(sq.tangent(-1.0), [0.0, -1.0, 0.0]);
    assert!(Polyline::new(vec![[0.0; 3], [0.0; 3]]).is_err());
}

#[test]
fn sinusoid_maneuver_lengths_under_each_reading() {
    let path = Sinusoid::THESIS;
    let printed_x = Rectangle {
        x1: (-8.0, 2.0),
        x2: (-2.0, 2.0),
    };
    let u = [2.0, 2.0, 2.0];
    // By hand: k_rot = ⌈π/0.4⌉ = 8; u_ref = v(1, 5cos(θ/2), 0) so v̄ = 2/5 and
    // k_n = ⌈15/(0.2·0.4)⌉ = ⌈187.5⌉ = 188.
    let diameter = maneuver_lengths(&path, &printed_x, u, 0.2, DMaxReading::Diameter).unwrap();
    // The diameter of the printed X is √(10² + 4²) = 10.770; ⌈10.770/0.4⌉ = 27: this is the
    // reading that reproduces the thesis' k_m = 27.
    assert!((diameter.d_max.upper - 116f64.sqrt()).abs() < 1e-12);
    assert_eq!(diameter.k_m, 27);
    assert_eq!(diameter.k_m_rotation, 8);
    assert!((diameter.v_bar - 0.4).abs() < 1e-12);
    assert_eq!(diameter.k_n, 188);
    let figs = diameter.figures();
    let k_m = figs.iter().find(|f| f.key == "k_m").unwrap();
    assert_eq!(k_m.value.as_f64(), Some(27.0));
    // As printed, max over θ and x ∈ X: the corner (2, 2) and p(−15) = (−15, 10 sin(−7.5)),
    // √(17² + (2 − 10 sin(−7.5))²) = 20.457, so k_m = ⌈51.14⌉ = 52.
    let printed = maneuver_lengths(&path, &printed_x, u, 0.2, DMaxReading::AsPrinted).unwrap();
    let corner = (17f64.powi(2) + (2.0 - 10.0 * (-7.5f64).sin()).powi(2)).sqrt();
    assert!(printed.d_max.lower <= corner + 1e-12 && corner <= printed.d_max.upper);
    assert_eq!(printed.k_m, 52);
    // The nearest-point reading (what the maneuver needs) gives a much shorter k_m.
    let nearest = maneuver_lengths(&path, &printed_x, u, 0.2, DMaxReading::NearestPoint).unwrap();
    assert_eq!(nearest.k_m, 10);
    // A state set that contains the path: the hull of X and P is [−15, 2] × [−10, 10].
    let hull = printed_x.hull_with_path(&path, 30_001);
    assert!((hull.x1.0 + 15.0).abs() < 1e-12 && (hull.x2.1 - 10.0).abs() < 1e-6);
    let exact_hull = Rectangle {
        x1: (-15.0, 2.0),
        x2: (-10.0, 10.0),
    };
    let k = |r: DMaxReading| maneuver_lengths(&path, &exact_hull, u, 0.2, r).unwrap().k_m;
    assert_eq!(k(DMaxReading::AsPrinted), 65);
    assert_eq!(k(DMaxReading::Diameter), 66, "⌈√(17² + 20²)/0.4⌉ = ⌈65.6⌉");
    assert_eq!(k(DMaxReading::NearestPoint), 26);
}

#[test]
fn square_maneuver_lengths_under_each_reading() {
    let path = Polyline::square(2.0).unwrap();
    let x = Rectangle {
        x1: (-3.0, 3.0),
        x2: (-3.0, 3.0),
    };
    let u = [2.0, 2.0, 2.0];
    let l = |r: DMaxReading| maneuver_lengths(&path, &x, u, 0.1, r).unwrap();
    // By hand: v̄ = 2 (unit tangents along the axes), k_n = 16/(0.1·2) = 80 exactly,
    // k_rot = ⌈π/0.2⌉ = 16.
    let printed = l(DMaxReading::AsPrinted);
    assert_eq!(printed.v_bar, 2.0);
    assert_eq!(printed.k_n, 80);
    assert_eq!(printed.k_m_rotation, 16);
    // Printed: corner (3, 3) to path corner (−2, −2), √50 = 7.071 → ⌈35.4⌉ = 36.
    assert_eq!(printed.k_m, 36);
    // Diameter √72 = 8.485 → 43; nearest point: the centre is 2 from the square → 10, so
    // the rotation bound 16 decides.
    assert_eq!(l(DMaxReading::Diameter).k_m, 43);
    let nearest = l(DMaxReading::NearestPoint);
    assert!(nearest.d_max.lower <= 2.0 && 2.0 <= nearest.d_max.upper);
    assert_eq!(nearest.k_m, 16);
    // None reproduces the thesis' k_m = 34, which needs d_max ∈ (6.6, 6.8].
}

#[test]
fn d_max_searches_against_brute_force() {
    let path = Sinusoid {
        amplitude: 2.0,
        frequency: 1.3,
        theta_min: -6.0,
    };
    let x = Rectangle {
        x1: (-5.0, 1.0),
        x2: (-1.0, 3.0),
    };
    // Brute force on grids (x on a 121² mesh, θ on 1201 points; spacings 0.05 and 0.014).
    let thetas: Vec<[f64; 3]> = (0..=1200)
        .map(|i| path.point(-6.0 + 6.0 * i as f64 / 1200.0))
        .collect();
    let mut far: f64 = 0.0;
    let mut nearest_max: f64 = 0.0;
    for i in 0..=120 {
        for j in 0..=120 {
            let p = [-5.0 + 6.0 * i as f64 / 120.0, -1.0 + 4.0 * j as f64 / 120.0];
            let mut near = f64::INFINITY;
            for q in &thetas {
                let d = (p[0] - q[0]).hypot(p[1] - q[1]);
                far = far.max(d);
                near = near.min(d);
            }
            nearest_max = nearest_max.max(near);
        }
    }
    let printed = d_max_printed(&path, &x, 2001).unwrap();
    // Both are maxima over θ grids of a function with Lipschitz constant
    // L = √(1 + 2.6²) < 2.8; the brute-force grid is spaced 0.005.
    assert!(far <= printed.upper + 1e-9);
    assert!(printed.lower <= far + 2.8 * 0.005 / 2.0);
    assert!(printed.upper - printed.lower < 0.01);
    let nearest = d_max_nearest(&path, &x, 1e-3, 6001).unwrap();
    // The brute-force value is a sampled lower bound of the true maximum.
    assert!(
        nearest_max <= nearest.upper + 1e-9,
        "{nearest_max} vs {nearest:?}"
    );
    assert!(
        nearest.upper - nearest_max < 0.05,
        "{nearest_max} vs {nearest:?}"
    );
}

#[test]
fn v_bar_with_rotation_sits_on_the_control_boundary() {
    // A straight path along x_1 that turns the robot: p = (θ, 0, θ/2). u_ref is nonlinear
    // in v (rotation by τu_3/2 and the sinc factor).
    struct Turning;
    impl ReferencePath for Turning {
        fn theta_min(&self) -> f64 {
            -4.0
        }
        fn point(&self, t: f64) -> [f64; 3] {
            [t, 0.0, 0.5 * t]
        }
        fn tangent(&self, _t: f64) -> [f64; 3] {
            [1.0, 0.0, 0.5]
        }
        fn planar_speed_bound(&self) -> f64 {
            1.0
        }
    }
    let u_bar = [1.0, 0.8, 2.0];
    let tau = 0.3;
    let v = v_bar(&Turning, u_bar, tau, 2001).unwrap();
    let max_ratio = |v: f64| {
        (0..=2000)
            .map(|i| {
                let th = -4.0 * (1.0 - i as f64 / 2000.0);
                let u = reference_control(&Turning, th, v, tau);
                (0..3).map(|k| u[k].abs() / u_bar[k]).fold(0.0, f64::max)
            })
            .fold(0.0, f64::max)
    };
    assert!(max_ratio(v) <= 1.0);
    assert!(max_ratio(v) > 1.0 - 1e-9, "v̄ is on the boundary");
    assert!(max_ratio(v * 1.01) > 1.0);
    // u_ref reproduces the path exactly when applied to the exact model over one step:
    // the planar displacement R_e(τ, x_3, u_3)·u equals p′vτ (the linearised increment).
    let (th, vv) = (-2.0, 0.7 * v);
    let u = reference_control(&Turning, th, vv, tau);
    let x3 = Turning.point(th)[2];
    let (a, b) = (
        ((x3 + tau * u[2]).sin() - x3.sin()) / u[2],
        ((x3 + tau * u[2]).cos() - x3.cos()) / u[2],
    );
    let dx = [a * u[0] + b * u[1], -b * u[0] + a * u[1]];
    assert!((dx[0] - vv * tau).abs() < 1e-12 && dx[1].abs() < 1e-12);
}

#[test]
fn bad_input_is_an_error() {
    assert!(PathFollowing::from_decimals("0.1", "0.1", "0.2", 1, 40).is_err());
    assert!(PathFollowing::from_decimals("0", "0.1", "0.2", 27, 40).is_err());
    assert!(k_n(-15.0, 0.2, 0.0).is_err());
    assert!(k_m_rotation(0.0, 2.0).is_err());
    let bad = Sinusoid {
        amplitude: 1.0,
        frequency: 1.0,
        theta_min: 1.0,
    };
    let x = Rectangle {
        x1: (0.0, 1.0),
        x2: (0.0, 1.0),
    };
    assert!(d_max_printed(&bad, &x, 10).is_err());
    let inverted = Rectangle {
        x1: (1.0, 0.0),
        x2: (0.0, 1.0),
    };
    assert!(d_max_nearest(&Sinusoid::THESIS, &inverted, 1e-3, 10).is_err());
    assert!(v_bar(&Sinusoid::THESIS, [2.0, -1.0, 2.0], 0.2, 10).is_err());
}
