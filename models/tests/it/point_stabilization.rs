//! Chapter 3 (point stabilisation): exact figures of Theorem 3.1 and the maneuver time,
//! against hand derivations, brute force and the exact discrete model (2.47).

use nmpc_certify::exact::{int, parse_decimal, ratio, to_f64};
use nmpc_certify::FigureValue;
use nmpc_models::point_stabilization::certificate::*;
use num_traits::Signed;
use std::f64::consts::PI;

fn thesis() -> PointStabilization {
    PointStabilization::from_decimals("0.05", "0.025").unwrap()
}

#[test]
fn theorem_3_1_figures_for_the_thesis_parameters() {
    let p = thesis();
    // λ/τ² = (1/20)/(1/1600) = 80 exactly.
    assert_eq!(p.weight_ratio(), int(80));
    assert_eq!(p.k_m_star().unwrap(), 81, "⌈80 + 1/2⌉");
    assert_eq!(p.min_stabilizing_k_m().unwrap(), 81, "k_m > 80.5");
    // ᾱ₂ = (80 + 1/4)/(80 + 1/2)² = (321/4)/(25921/4) = 321/25921.
    assert_eq!(p.alpha_2_bar(), ratio(321, 25921));
    assert!((to_f64(&p.alpha_2_bar()) - 0.012384).abs() < 5e-7);
    assert_eq!(p.alpha_2_bar_argmax(), int(161));
    assert_eq!(p.alpha_2(161).unwrap(), ratio(321, 25921));
    // By hand at k_m = 81: γ_2 = (2·81² − 2·81 + 161)/81² = 13121/6561.
    assert_eq!(p.gamma_2(81).unwrap(), ratio(13121, 6561));
    assert_eq!(p.alpha_2(81).unwrap(), ratio(13121, 43046721));
    // k_m = 80: γ_2 = (12800 − 160 + 161)/6400 = 12801/6400 > 2, α_2 < 0.
    assert_eq!(p.gamma_2(80).unwrap(), ratio(12801, 6400));
    assert!(p.alpha_2(80).unwrap().is_negative());
}

#[test]
fn closed_form_gamma_equals_the_sum() {
    for (lambda, tau) in [
        ("0.05", "0.025"),
        ("1", "0.1"),
        ("0.37", "0.3"),
        ("2.5", "1"),
    ] {
        let p = PointStabilization::from_decimals(lambda, tau).unwrap();
        for k_m in [2u64, 3, 7, 20, 81] {
            for k in 0..=k_m + 3 {
                assert_eq!(
                    p.gamma_closed_form(k_m, k).unwrap(),
                    p.gamma_sum(k_m, k).unwrap(),
                    "λ = {lambda}, τ = {tau}, k_m = {k_m}, k = {k}"
                );
            }
            // γ_2 of (3.16) is (3.12) at k = 2, and α_N of (2.36) at N = 2 is (3.14).
            assert_eq!(p.gamma_2(k_m).unwrap(), p.gamma_sum(k_m, 2).unwrap());
            let seq = p.growth_sequence(k_m).unwrap();
            assert_eq!(seq.alpha(2).unwrap(), p.alpha_2(k_m).unwrap());
        }
    }
}

#[test]
fn rates_match_3_7_by_hand() {
    let p = thesis();
    // c_0 = 1 + 80/k_m², c_j = ((k_m − j)/k_m)² + 80/k_m², c_j = 0 for j ≥ k_m.
    assert_eq!(p.rate(100, 0).unwrap(), int(1) + ratio(80, 10000));
    assert_eq!(p.rate(100, 30).unwrap(), ratio(4900 + 80, 10000));
    assert_eq!(p.rate(100, 100).unwrap(), int(0));
    assert!(p.rate(1, 0).is_err(), "Proposition 1 needs k_m ≥ 2");
}

#[test]
fn exact_threshold_by_brute_force_and_integer_ties() {
    for (lambda, tau) in [
        ("0.05", "0.025"),
        ("0.795", "0.1"),
        ("0.001", "0.1"),
        ("3", "0.7"),
    ] {
        let p = PointStabilization::from_decimals(lambda, tau).unwrap();
        // Every maximiser here is below 170 (2λ/τ² + 1 ≤ 161), so 2..400 covers it.
        let table: Vec<(u64, _)> = (2..400u64).map(|k| (k, p.alpha_2(k).unwrap())).collect();
        let brute = table.iter().find(|(_, a)| a.is_positive()).unwrap().0;
        assert_eq!(
            p.min_stabilizing_k_m().unwrap(),
            brute,
            "λ = {lambda}, τ = {tau}"
        );
        let (best, alpha) = p.best_k_m(0).unwrap();
        let brute_best = table.iter().max_by(|a, b| a.1.cmp(&b.1)).unwrap();
        assert_eq!(brute_best.1, alpha);
        assert_eq!(p.alpha_2(best).unwrap(), alpha);
        assert!(alpha <= p.alpha_2_bar(), "ᾱ₂ is the supremum over real k_m");
    }
    // λ/τ² = 0.795/0.01 = 79.5, so λ/τ² + 1/2 = 80 is an integer: k_m = 80 gives γ_2 = 2
    // and α_2 = 0 exactly, which is not stabilising.
    let tie = PointStabilization::from_decimals("0.795", "0.1").unwrap();
    assert_eq!(tie.gamma_2(80).unwrap(), int(2));
    assert_eq!(tie.alpha_2(80).unwrap(), int(0));
    assert_eq!(tie.k_m_star().unwrap(), 80);
    assert_eq!(tie.min_stabilizing_k_m().unwrap(), 81);
    // Reading 0.795 as a double would move the threshold off the integer.
    let inexact = PointStabilization::new(
        nmpc_certify::exact::from_f64(0.795).unwrap(),
        parse_decimal("0.1").unwrap(),
    )
    .unwrap();
    assert_ne!(inexact.gamma_2(80).unwrap(), int(2));
}

#[test]
fn wheel_speed_norm_is_the_mecanum_formula() {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let l = robot.half_length + robot.half_width;
    let mut s = 1u64;
    for _ in 0..200 {
        let mut next = || {
            s = s.wrapping_mul(6364136223846793005).wrapping_add(1);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
        };
        let u = [next(), next(), next()];
        let expect = u[0].abs() + u[1].abs() + l * u[2].abs();
        assert!((robot.h_norm(u) - expect).abs() < 1e-14);
    }
}

#[test]
fn maneuver_time_line_search_and_closed_forms_agree() {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let x = PositionBox {
        x1_bar: 2.0,
        x2_bar: 2.0,
    };
    // By hand: (2 + 2 + π(0.223 + 0.205)) / (0.127·12) = 5.344601/1.524 ≈ 3.5069 s.
    let hand = (4.0 + PI * 0.428) / (0.127 * 12.0);
    let ls = maneuver_time_line_search(&robot, &x, 201).unwrap();
    let eq = maneuver_time_equal_bounds(&robot, &x).unwrap();
    let general = maneuver_time_closed_form(&robot, &x).unwrap();
    assert!((eq - hand).abs() < 1e-14);
    assert!((general - hand).abs() < 1e-12);
    assert!((ls.t_bar_m - hand).abs() <= ls.error_bound + 1e-12);
    assert!((ls.t_bar_m - 3.5).abs() < 0.01, "thesis: t̄_m = 3.5 s");
    assert_eq!(maneuver_steps(ls.t_bar_m, 0.025).unwrap(), 141);
    // Unequal bounds: the printed special case does not apply, the general one does, and
    // a brute-force scan of x_3 (independent of the library's search) agrees.
    let y = PositionBox {
        x1_bar: 3.0,
        x2_bar: 0.5,
    };
    assert!(maneuver_time_equal_bounds(&robot, &y).is_err());
    let ls = maneuver_time_line_search(&robot, &y, 101).unwrap();
    let l = robot.half_length + robot.half_width;
    let brute = (0..=200_000)
        .map(|i| {
            let x3 = PI * i as f64 / 200_000.0;
            let (s, c) = x3.sin_cos();
            (c * 3.0 + s * 0.5).abs() + (-s * 3.0 + c * 0.5).abs() + l * PI
        })
        .fold(0.0, f64::max)
        / (robot.wheel_radius * robot.max_wheel_speed);
    let closed = maneuver_time_closed_form(&robot, &y).unwrap();
    assert!(
        (ls.t_bar_m - closed).abs() < 1e-12,
        "{} vs {closed}",
        ls.t_bar_m
    );
    assert!((brute - closed).abs() < 1e-9);
}

/// The exact discrete kinematics (2.47)/(2.48) as printed, for u_3 ≠ 0.
fn exact_step(x: [f64; 3], u: [f64; 3], tau: f64) -> [f64; 3] {
    let (x3, u3) = (x[2], u[2]);
    let a = ((x3 + tau * u3).sin() - x3.sin()) / u3;
    let b = ((x3 + tau * u3).cos() - x3.cos()) / u3;
    let c = (x3.cos() - (x3 + tau * u3).cos()) / u3;
    [
        x[0] + a * u[0] + b * u[1],
        x[1] + c * u[0] + a * u[1],
        x[2] + tau * u3,
    ]
}

#[test]
fn discrete_controls_drive_the_exact_model_along_the_straight_line() {
    let tau = 0.025;
    for x0 in [[2.0, 2.0, PI], [-1.5, 0.3, -2.0], [0.7, -2.0, 0.4]] {
        let k_m = 141;
        let u = discrete_maneuver_controls(x0, k_m, tau).unwrap();
        let mut x = x0;
        for (j, uj) in u.iter().enumerate() {
            x = exact_step(x, *uj, tau);
            let frac = 1.0 - (j + 1) as f64 / k_m as f64;
            for i in 0..3 {
                assert!((x[i] - frac * x0[i]).abs() < 1e-12, "step {j}, state {i}");
            }
        }
    }
    // At u_3 = 0 (x_{0,3} = 0) the controls are finite: a plain straight-line translation.
    let u = discrete_maneuver_controls([1.0, -1.0, 0.0], 10, 0.1).unwrap();
    assert!(u
        .iter()
        .all(|v| (v[0] + 1.0).abs() < 1e-15 && (v[1] - 1.0).abs() < 1e-15));
}

#[test]
fn printed_inverse_of_3_9_is_the_transpose_of_the_inverse() {
    // R_e of (2.48) has the planar block (1/u_3)[[A, B], [−B, A]] with
    // A = sin(x_3+τu_3) − sin x_3, B = cos(x_3+τu_3) − cos x_3; its inverse is
    // u_3/(A²+B²)·[[A, −B], [B, A]] and A² + B² = 4 sin²(τu_3/2). The matrix printed in (3.9)
    // is (u_3/4)/sin²(τu_3/2)·[[A, B], [−B, A]], the transpose.
    let (tau, x3, u3) = (0.1_f64, 0.9_f64, -2.0_f64);
    let a = (x3 + tau * u3).sin() - x3.sin();
    let b = (x3 + tau * u3).cos() - x3.cos();
    let m = [[a / u3, b / u3], [-b / u3, a / u3]];
    let s2 = (0.5 * tau * u3).sin().powi(2);
    let printed = [
        [u3 / 4.0 * a / s2, u3 / 4.0 * b / s2],
        [-u3 / 4.0 * b / s2, u3 / 4.0 * a / s2],
    ];
    let product = |p: [[f64; 2]; 2], q: [[f64; 2]; 2]| {
        [
            [
                p[0][0] * q[0][0] + p[0][1] * q[1][0],
                p[0][0] * q[0][1] + p[0][1] * q[1][1],
            ],
            [
                p[1][0] * q[0][0] + p[1][1] * q[1][0],
                p[1][0] * q[0][1] + p[1][1] * q[1][1],
            ],
        ]
    };
    let transposed = [
        [printed[0][0], printed[1][0]],
        [printed[0][1], printed[1][1]],
    ];
    let id = product(m, transposed);
    assert!((id[0][0] - 1.0).abs() < 1e-12 && id[0][1].abs() < 1e-12);
    assert!(id[1][0].abs() < 1e-12 && (id[1][1] - 1.0).abs() < 1e-12);
    let not_id = product(m, printed);
    assert!(
        not_id[0][1].abs() > 0.1,
        "the printed matrix is not the inverse"
    );
    // The library's controls use the true inverse: compare with the transpose at step 0.
    let x0 = [0.5, -0.25, 2.0];
    let k_m = 10;
    let u = discrete_maneuver_controls(x0, k_m, tau).unwrap()[0];
    let (x3, u3) = (x0[2], -x0[2] / (tau * k_m as f64));
    let a = (x3 + tau * u3).sin() - x3.sin();
    let b = (x3 + tau * u3).cos() - x3.cos();
    let s2 = (0.5 * tau * u3).sin().powi(2);
    let e = [-x0[0] / k_m as f64, -x0[1] / k_m as f64];
    let true_inverse = [
        u3 / 4.0 * (a * e[0] - b * e[1]) / s2,
        u3 / 4.0 * (b * e[0] + a * e[1]) / s2,
    ];
    assert!((u[0] - true_inverse[0]).abs() < 1e-12 && (u[1] - true_inverse[1]).abs() < 1e-12);
}

#[test]
fn discrete_wheel_speed_bound_covers_the_state_set() {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let x = PositionBox {
        x1_bar: 2.0,
        x2_bar: 2.0,
    };
    let tau = 0.025;
    let k = min_admissible_k_m(&robot, &x, tau, 1000).unwrap().unwrap();
    assert_eq!(k, 141);
    let bound = discrete_wheel_speed_bound(&robot, &x, k, tau).unwrap();
    assert!(bound <= robot.max_wheel_speed);
    assert!(discrete_wheel_speed_bound(&robot, &x, k - 1, tau).unwrap() > robot.max_wheel_speed);
    let mut worst: f64 = 0.0;
    for i in 0..=8 {
        for j in 0..=8 {
            for t in 0..=8 {
                let x0 = [
                    -2.0 + 0.5 * i as f64,
                    -2.0 + 0.5 * j as f64,
                    -PI + PI / 4.0 * t as f64,
                ];
                let peak = discrete_maneuver_peak_wheel_speed(&robot, x0, k, tau).unwrap();
                assert!(peak <= bound + 1e-12, "x0 = {x0:?}: {peak} > {bound}");
                worst = worst.max(peak);
            }
        }
    }
    // The worst corner of X comes within 0.1% of the bound (it is nearly tight).
    assert!(worst > 0.999 * bound, "{worst} vs {bound}");
}

#[test]
fn weight_assumption_3_6() {
    let d = |s: &str| parse_decimal(s).unwrap();
    let lambda = d("0.05");
    // r_1 = λq_1/2 exactly (5 = 0.05·200/2) and r_3 = λq_3 exactly: the boundary holds.
    let ok = check_weights(
        &[d("200"), d("200"), d("100")],
        &[d("5"), d("5"), d("5")],
        &lambda,
    )
    .unwrap();
    assert!(ok.holds, "{:?}", ok.conditions);
    assert_eq!(ok.smallest_lambda, Some(d("0.05")));
    let bad = check_weights(
        &[d("200"), d("200"), d("100")],
        &[d("5"), d("5.0001"), d("5")],
        &lambda,
    )
    .unwrap();
    assert!(!bad.holds);
    assert_eq!(bad.smallest_lambda, None);
    let too_small = check_weights(
        &[d("200"), d("200"), d("100")],
        &[d("6"), d("6"), d("1")],
        &lambda,
    )
    .unwrap();
    assert!(!too_small.holds);
    assert_eq!(too_small.smallest_lambda, Some(d("0.06")));
    assert!(check_weights(
        &[d("0"), d("1"), d("1")],
        &[d("1"), d("1"), d("1")],
        &lambda
    )
    .is_err());
}

#[test]
fn certificate_figures() {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let x = PositionBox {
        x1_bar: 2.0,
        x2_bar: 2.0,
    };
    let c = PointStabilizationCertificate::compute(&thesis(), Some((&robot, &x))).unwrap();
    assert_eq!(c.k_m_star, 81);
    assert_eq!(c.constraint_k_m, Some(141));
    assert_eq!(c.discrete_k_m, Some(141));
    // The maximiser k_m = 161 also satisfies the wheel-speed limit.
    assert_eq!(c.best_k_m, 161);
    assert_eq!(c.best_alpha_2, ratio(321, 25921));
    assert!(c.stabilizing());
    let figs = c.figures();
    let get = |k: &str| figs.iter().find(|f| f.key == k).unwrap().value.clone();
    assert_eq!(get("alpha_2_bar"), FigureValue::Exact(ratio(321, 25921)));
    assert!((get("t_bar_m").as_f64().unwrap() - 3.507).abs() < 1e-3);
    // Without a robot only α_2 > 0 constrains k_m.
    let c = PointStabilizationCertificate::compute(&thesis(), None).unwrap();
    assert_eq!(c.best_k_m, 161);
    assert!(c.maneuver_time.is_none());
    // A demanding state set pushes the admissible k_m beyond 161, where α_2 is smaller.
    let big = PositionBox {
        x1_bar: 4.0,
        x2_bar: 4.0,
    };
    let c = PointStabilizationCertificate::compute(&thesis(), Some((&robot, &big))).unwrap();
    assert!(c.best_k_m > 161);
    assert!(c.best_alpha_2 < ratio(321, 25921) && c.best_alpha_2.is_positive());
}

#[test]
fn bad_input_is_an_error() {
    assert!(PointStabilization::from_decimals("0", "0.1").is_err());
    assert!(PointStabilization::from_decimals("0.1", "-1").is_err());
    assert!(PointStabilization::from_decimals("x", "1").is_err());
    let bad_robot = MecanumRobot {
        wheel_radius: f64::NAN,
        ..MecanumRobot::SUMMIT_XL_STEEL
    };
    let x = PositionBox {
        x1_bar: 1.0,
        x2_bar: 1.0,
    };
    assert!(maneuver_time_line_search(&bad_robot, &x, 10).is_err());
    assert!(maneuver_time_line_search(&MecanumRobot::SUMMIT_XL_STEEL, &x, 1).is_err());
    assert!(discrete_maneuver_controls([f64::INFINITY, 0.0, 0.0], 10, 0.1).is_err());
    assert!(maneuver_steps(1.0, 0.0).is_err());
    // Exact-integer quotients are not rounded up: 16/(0.1·2) = 80 steps.
    assert_eq!(maneuver_steps(16.0 / 2.0, 0.1).unwrap(), 80);
    assert_eq!(maneuver_steps(8.05, 0.1).unwrap(), 81);
}
