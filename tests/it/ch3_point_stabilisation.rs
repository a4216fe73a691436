//! Thesis chapter 3: point stabilisation of the holonomic robot with N = 2 and no terminal
//! ingredients. The generated model against the sinc form of its kinematics, Table 3.1
//! against a brute-force minimisation, the closed loops of §3.5.1 against the wheel-speed
//! limit and Theorem 3.1's certificate, and the sweeps of Figs. 3.3–3.4 against the
//! thesis' qualitative statements.

use std::f64::consts::PI;

use nmpc::{ClarabelQp, Model, RiccatiQp};
use nmpc_certify::BigRational;
use nmpc_models::point_stabilization::certificate::MecanumRobot;
use nmpc_models::point_stabilization::closed_loop::{certificate, run, RunOptions};
use nmpc_models::point_stabilization::kinematics::exact_step;
use nmpc_models::point_stabilization::table::{
    reproduces_table_3_1, rounds_to, scan, table_3_1, INITIAL_CONDITIONS, TABLE_3_1,
};
use nmpc_models::point_stabilization::{
    cases, holonomic, Setup, Weights, HORIZON_SWEEP, SAMPLING_SWEEP, SCENARIO, SHORT_STEPS,
};
use nmpc_models::{RunLength, ScenarioRun};

const P: [f64; 7] = [0.025, 1.0, 1.0, 2.0, 0.05, 0.05, 0.1];

/// The generated dynamics at and around u₃ = 0 against the sinc form, which is the
/// limit printed below (2.48) at u₃ = 0; the plain literal function is 0/0 there.
#[test]
fn generated_dynamics_are_finite_and_exact_at_zero_angular_speed() {
    let x = [0.3, -0.2, 2.9];
    assert!(holonomic::f(x, [0.8, -0.5, 0.0], P)[0].is_nan());
    for tau in [0.025, 0.2] {
        let mut p = P;
        p[0] = tau;
        for w in [0.0, 1e-12, -1e-12, 1e-8, -1e-8, 1e-4, -1e-4, 0.5] {
            let u = [0.8, -0.5, w];
            let mut f = [0.0; 3];
            holonomic::Model.dynamics(&x, &u, &p, 0.0, &mut f);
            let want = exact_step(tau, x, u);
            for i in 0..3 {
                assert!(
                    (f[i] - want[i]).abs() <= 1e-13,
                    "τ={tau} u3={w}: {f:?} vs {want:?}"
                );
            }
            if w == 0.0 {
                // The printed limit: x + τ(u₁ cos x₃ − u₂ sin x₃, u₁ sin x₃ + u₂ cos x₃, 0).
                let (s, c) = x[2].sin_cos();
                assert!((f[0] - (x[0] + tau * (u[0] * c - u[1] * s))).abs() < 1e-15);
                assert!((f[1] - (x[1] + tau * (u[0] * s + u[1] * c))).abs() < 1e-15);
            }
        }
    }
}

/// First and second derivatives at u₃ = 0 against central differences of the sinc form
/// (Jacobian) and of the generated Jacobian itself away from 0 (Hessian).
#[test]
fn generated_derivatives_are_finite_and_continuous_at_zero_angular_speed() {
    let (x, u) = ([0.3, -0.2, 2.9], [0.8, -0.5, 0.0]);
    let z: Vec<f64> = x.iter().chain(&u).copied().collect();
    let split = |z: &[f64]| -> ([f64; 3], [f64; 3]) { ([z[0], z[1], z[2]], [z[3], z[4], z[5]]) };
    let mut jac = [0.0; 18];
    holonomic::Model.dynamics_jacobian(&x, &u, &P, 0.0, &mut jac);
    let h = 1e-6;
    for j in 0..6 {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[j] += h;
        zm[j] -= h;
        let (xp, up) = split(&zp);
        let (xm, um) = split(&zm);
        let (fp, fm) = (exact_step(P[0], xp, up), exact_step(P[0], xm, um));
        for i in 0..3 {
            let fd = (fp[i] - fm[i]) / (2.0 * h);
            assert!(
                (jac[i + 3 * j] - fd).abs() < 1e-8,
                "∂f{i}/∂z{j}: {} vs {fd}",
                jac[i + 3 * j]
            );
        }
    }
    // ∇²(σℓ + μᵀf + νᵀg): ℓ is quadratic (2 diag(q, r)), g is linear, and μᵀf's Hessian is
    // the difference quotient of μᵀ∂f, evaluated by the generated Jacobian at u₃ = ±h.
    let (sigma, mu) = (0.7, [0.3, -0.7, 0.2]);
    let mut hess = [0.0; 36];
    holonomic::Model.lagrangian_hessian(&x, &u, &P, 0.0, sigma, &mu, &[1.0; 4], &mut hess);
    let weights = [P[1], P[2], P[3], P[4], P[5], P[6]];
    let h = 1e-5;
    for j in 0..6 {
        let (mut zp, mut zm) = (z.clone(), z.clone());
        zp[j] += h;
        zm[j] -= h;
        let (mut jp, mut jm) = ([0.0; 18], [0.0; 18]);
        holonomic::Model.dynamics_jacobian(&zp[..3], &zp[3..], &P, 0.0, &mut jp);
        holonomic::Model.dynamics_jacobian(&zm[..3], &zm[3..], &P, 0.0, &mut jm);
        for i in 0..6 {
            let mut fd: f64 = (0..3)
                .map(|r| mu[r] * (jp[r + 3 * i] - jm[r + 3 * i]) / (2.0 * h))
                .sum();
            if i == j {
                fd += 2.0 * sigma * weights[i];
            }
            let got = hess[i + 6 * j];
            assert!(
                got.is_finite() && (got - fd).abs() < 1e-7,
                "H[{i},{j}]: {got} vs {fd}"
            );
        }
    }
}

/// The four path-constraint rows are the wheel speeds H u / r of (2.46), H from the
/// certificates' independent implementation.
#[test]
fn path_constraints_are_the_mecanum_wheel_speeds() {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let h = robot.h_matrix();
    let u = [0.4, -0.3, 1.1];
    let mut g = [0.0; 4];
    holonomic::Model.path_constraints(&[0.0; 3], &u, &P, 0.0, &mut g);
    for (row, gi) in h.iter().zip(g) {
        let want = (row[0] * u[0] + row[1] * u[1] + row[2] * u[2]) / robot.wheel_radius;
        assert!((gi - want).abs() < 1e-13);
    }
}

/// V₂(x₀) by brute force: the last control is 0 at the optimum (x₂ is not penalised), so
/// V₂ = ‖x₀‖²_Q + min over u ∈ U with f(x₀, u) ∈ X of ‖u‖²_R + ‖f(x₀, u)‖²_Q, found by a
/// grid over the box |u₁|, |u₂| ≤ rū_w, |u₃| ≤ rū_w/(a+b), refined around the best point.
fn brute_force_v2(setup: &Setup, x0: [f64; 3]) -> f64 {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    let w = setup.weights;
    let cost = |u: [f64; 3]| -> Option<f64> {
        if robot.h_norm(u) > robot.wheel_radius * setup.wheel_limit {
            return None;
        }
        let x1 = exact_step(setup.tau, x0, u);
        let inside = x1[0].abs() <= 2.0 && x1[1].abs() <= 2.0 && x1[2].abs() <= PI;
        inside.then(|| {
            (0..3)
                .map(|i| w.r[i] * u[i] * u[i] + w.q[i] * x1[i] * x1[i])
                .sum::<f64>()
        })
    };
    let lim = robot.wheel_radius * setup.wheel_limit;
    let mut centre = [0.0; 3];
    let mut half = [lim, lim, lim / (robot.half_length + robot.half_width)];
    let mut best = f64::INFINITY;
    let n = 24;
    for _ in 0..14 {
        let mut best_u = centre;
        for i in 0..=n {
            for j in 0..=n {
                for k in 0..=n {
                    let u = [
                        centre[0] + half[0] * (-1.0 + 2.0 * i as f64 / n as f64),
                        centre[1] + half[1] * (-1.0 + 2.0 * j as f64 / n as f64),
                        centre[2] + half[2] * (-1.0 + 2.0 * k as f64 / n as f64),
                    ];
                    if let Some(c) = cost(u) {
                        if c < best {
                            best = c;
                            best_u = u;
                        }
                    }
                }
            }
        }
        centre = best_u;
        half = half.map(|h| h * 0.3);
    }
    w.state_cost(&x0) + best
}

/// Table 3.1 with Q = diag(1, 1, 2), R = 0.05 Q: every entry to four decimals, both QP
/// backends agreeing, and the solver's V₂ equal to a brute-force minimisation.
#[test]
fn table_3_1_is_reproduced_by_the_fitted_weights() {
    let setup = Setup::thesis();
    let riccati = table_3_1::<RiccatiQp>(&setup).unwrap();
    let clarabel = table_3_1::<ClarabelQp>(&setup).unwrap();
    assert!(
        reproduces_table_3_1(&riccati),
        "{riccati:?} vs {TABLE_3_1:?}"
    );
    for (a, b) in riccati.iter().zip(&clarabel) {
        assert!((a - b).abs() < 1e-9, "{a} vs {b}");
    }
    for &i in &[0, 4] {
        let x0 = INITIAL_CONDITIONS[i];
        let brute = brute_force_v2(&setup, x0) / setup.weights.state_cost(&x0);
        // The grid never beats the optimum, and finds it to better than 1e-7.
        assert!(brute >= riccati[i] - 1e-9, "{brute} < {}", riccati[i]);
        assert!(brute - riccati[i] < 1e-7, "{brute} vs {}", riccati[i]);
    }
    // With R = 0.05 Q, q₃/q₁ from about 1.98 to 2.26 reproduces the table; Q = I does not.
    for (q3, reproduces) in [(1.95, false), (1.99, true), (2.25, true), (2.28, false)] {
        let s = Setup {
            weights: Weights::proportional([1.0, 1.0, q3], 0.05),
            ..setup
        };
        let t = table_3_1::<RiccatiQp>(&s).unwrap();
        assert_eq!(reproduces_table_3_1(&t), reproduces, "q3 = {q3}: {t:?}");
    }
    let identity = Setup {
        weights: Weights::proportional([1.0; 3], 0.05),
        ..setup
    };
    let t = table_3_1::<RiccatiQp>(&identity).unwrap();
    assert!(rounds_to(t[0], 1.9877) && rounds_to(t[4], 1.9893), "{t:?}");
}

/// The fitted weights violate r₁ ≤ λq₁/2 of (3.6), and no weights that satisfy (3.6)
/// with λ = 0.05 reproduce Table 3.1: both ratios grow with R (checked), so the boundary
/// R of (3.6) bounds them, and along it no q₃/q₁ prints both 1.9877 and 1.9887.
#[test]
fn weights_satisfying_assumption_3_6_cannot_reproduce_table_3_1() {
    let fitted = Weights::table_3_1(0.05);
    let check = fitted.check_assumption_3_6(0.05).unwrap();
    let holds: Vec<(&str, bool)> = check.conditions.clone();
    assert!(!check.holds);
    assert_eq!(holds[2], ("r_1 ≤ λ q_1 / 2", false));
    assert_eq!(holds[3], ("r_3 ≤ λ q_3", true));
    assert_eq!(
        check.smallest_lambda,
        Some(BigRational::new(1.into(), 10.into()))
    );
    assert!(fitted.check_assumption_3_6(0.1).unwrap().holds);

    // Monotone in R: scaling R up never lowers V₂/ℓ*.
    let fractions = [0.25, 0.6, 1.0];
    let grid = fractions.map(|s| Weights {
        q: [1.0, 1.0, 2.0],
        r: [0.025 * s, 0.025 * s, 0.1 * s],
    });
    let pts = scan::<RiccatiQp>(grid).unwrap();
    for w in pts.windows(2) {
        assert!(w[1].axis >= w[0].axis && w[1].diagonal >= w[0].diagonal);
    }
    // The boundary family over q₃/q₁ from 0.25 to 100.
    let q3: Vec<f64> = (0..=24)
        .map(|i| 0.25 * 400f64.powf(i as f64 / 24.0))
        .collect();
    let boundary =
        scan::<RiccatiQp>(q3.iter().map(|&q| Weights::assumption_3_6(1.0, q, 0.05))).unwrap();
    for p in &boundary {
        // (3.6) holds up to the rounding of λq in floating point.
        let lambda = 0.05 * (1.0 + 1e-12);
        assert!(p.weights.check_assumption_3_6(lambda).unwrap().holds);
        assert!(!p.reproduces(), "{p:?}");
        assert!(p.axis < 1.98764, "{p:?}");
        assert!(p.diagonal < 1.98866, "{p:?}");
    }
    // The pure-rotation limit 1 + λ/(λ + τ²) that the axis ratio approaches.
    let limit = 1.0 + 0.05 / (0.05 + 0.025f64.powi(2));
    assert!(boundary.iter().all(|p| p.axis < limit));
}

/// The maximum wheel speed of a run from its controls, by the certificates' ‖Hu‖_∞.
fn max_wheel_speed(run: &ScenarioRun) -> f64 {
    let robot = MecanumRobot::SUMMIT_XL_STEEL;
    (0..run.record.steps())
        .map(|n| {
            let u = run.record.u(n);
            robot.h_norm([u[0], u[1], u[2]]) / robot.wheel_radius
        })
        .fold(0.0, f64::max)
}

/// The eight closed loops of §3.5.1: converge to ‖x‖ ≤ 0.05, V₂ strictly decreasing,
/// wheel speeds within 12 rad/s, the relaxed Lyapunov inequality with ᾱ₂ = 321/25921,
/// and the same number of steps for initial conditions related by symmetry.
#[test]
fn closed_loops_of_table_3_1_converge_within_the_wheel_limit() {
    let cert = certificate(&Setup::thesis()).unwrap();
    assert_eq!(cert.alpha_2_bar, BigRational::new(321.into(), 25921.into()));
    assert_eq!((cert.k_m_star, cert.best_k_m), (81, 161));
    assert_eq!(cert.best_alpha_2, cert.alpha_2_bar);
    let runs: Vec<ScenarioRun> = cases()
        .iter()
        .filter(|c| c.scenario == SCENARIO)
        .map(|c| c.run(RunLength::Full).unwrap())
        .collect();
    assert_eq!(runs.len(), 8);
    for (i, r) in runs.iter().enumerate() {
        let m = |name: &str| r.metric(name).unwrap().value;
        assert!(r.converged, "{}", r.label);
        assert!(r.record.status.iter().all(|s| s.is_solved()), "{}", r.label);
        let last = r.record.final_state();
        assert!(last.iter().map(|v| v * v).sum::<f64>().sqrt() <= 0.05);
        let v = &r.record.value_function;
        assert!(
            v.windows(2).all(|w| w[1] < w[0]),
            "{}: V not decreasing",
            r.label
        );
        assert_eq!(m("V increases"), 0.0);
        let wheel = max_wheel_speed(r);
        assert!(wheel <= 12.0 + 1e-6, "{}: {wheel}", r.label);
        // The limit is active at the start: the robot drives as fast as it may.
        assert!(wheel > 12.0 - 1e-6, "{}: {wheel}", r.label);
        assert!((m("max wheel speed") - wheel).abs() < 1e-12);
        assert_eq!(m("Lyapunov violations"), 0.0, "{}", r.label);
        assert!(m("min empirical alpha") > m("certified alpha_2"));
        assert!((m("certified alpha_2") - 321.0 / 25921.0).abs() < 1e-15);
        let table = r.metric("V_N/l*").unwrap();
        assert_eq!(table.thesis, Some(TABLE_3_1[i]));
        assert!(rounds_to(table.value, TABLE_3_1[i]));
        assert!((m("time") - m("steps") * 0.025).abs() < 1e-12);
        assert_eq!(
            r.series("max wheel speed").unwrap().values.len(),
            r.record.steps()
        );
    }
    // Mirror images of one another take equally many steps.
    for group in [&runs[..4], &runs[4..]] {
        assert!(group
            .iter()
            .all(|r| r.record.steps() == group[0].record.steps()));
    }
}

/// The closed loop does not depend on the QP backend.
#[test]
fn closed_loop_agrees_between_qp_backends() {
    let setup = Setup::thesis();
    let opts = RunOptions::default();
    let x0 = INITIAL_CONDITIONS[5];
    let a = run::<RiccatiQp>(
        &setup,
        x0,
        "t",
        "r".into(),
        &opts,
        nmpc::RiccatiSettings::default(),
        None,
    )
    .unwrap();
    let b =
        run::<ClarabelQp>(&setup, x0, "t", "c".into(), &opts, Default::default(), None).unwrap();
    assert_eq!(a.record.steps(), b.record.steps());
    for (va, vb) in a.record.value_function.iter().zip(&b.record.value_function) {
        // Both solve to the SQP's default tolerances, and the loops drift apart by that.
        assert!((va - vb).abs() <= 1e-5 * va.max(1e-3), "{va} vs {vb}");
    }
}

/// Figs. 3.3 (right), 3.4: longer horizons converge faster with diminishing returns
/// (N = 10 → 20 saves less than 1 s), λ = 1 is much slower for short horizons, and a
/// larger τ converges faster (N = 2, λ = 0.05).
#[test]
fn sweeps_follow_the_thesis_statements() {
    let all = cases();
    let time = |scenario: &str, label: &str| -> f64 {
        let case = all
            .iter()
            .find(|c| c.scenario == scenario && c.label == label)
            .unwrap_or_else(|| panic!("no case {label}"));
        let r = case.run(RunLength::Full).unwrap();
        assert!(r.converged, "{label}");
        assert_eq!(r.metric("V increases").unwrap().value, 0.0, "{label}");
        assert!(max_wheel_speed(&r) <= 12.0 + 1e-6);
        r.metric("time").unwrap().value
    };
    let fast: Vec<f64> = [2, 3, 5, 10, 20]
        .iter()
        .map(|n| time(HORIZON_SWEEP, &format!("N = {n}, λ = 0.05")))
        .collect();
    assert!(fast.windows(2).all(|w| w[1] < w[0]), "{fast:?}");
    assert!(fast[3] - fast[4] < 1.0, "{fast:?}");
    assert!(fast[0] - fast[1] > 5.0 * (fast[3] - fast[4]), "{fast:?}");
    let slow: Vec<f64> = [2, 10]
        .iter()
        .map(|n| time(HORIZON_SWEEP, &format!("N = {n}, λ = 1")))
        .collect();
    assert!(
        slow[0] > 10.0 * fast[0] && slow[1] < slow[0] / 5.0,
        "{slow:?}"
    );
    let by_tau: Vec<f64> = [0.0125, 0.025, 0.05, 0.1, 0.2]
        .iter()
        .map(|t| time(SAMPLING_SWEEP, &format!("τ = {t} s")))
        .collect();
    assert!(by_tau.windows(2).all(|w| w[1] < w[0]), "{by_tau:?}");
}

/// The demo's case list, and the short runs the demo's quick mode uses.
#[test]
fn cases_cover_the_chapter_and_short_runs_are_short() {
    let all = cases();
    let count = |s: &str| all.iter().filter(|c| c.scenario == s).count();
    assert_eq!(
        (count(SCENARIO), count(HORIZON_SWEEP), count(SAMPLING_SWEEP)),
        (8, 10, 5)
    );
    let r = all[0].run(RunLength::Short).unwrap();
    assert_eq!(r.record.steps(), SHORT_STEPS);
    assert!(!r.converged);
    assert_eq!(r.label, "x0 = (0, 2, π)");
}

/// Bad set-ups are errors, not panics.
#[test]
fn bad_setups_are_errors() {
    let opts = RunOptions::default();
    let try_run = |s: &Setup| {
        run::<RiccatiQp>(
            s,
            [1.0, 0.0, 0.0],
            "t",
            "bad".into(),
            &opts,
            Default::default(),
            None,
        )
    };
    for bad in [
        Setup {
            horizon: 0,
            ..Setup::thesis()
        },
        Setup {
            tau: -0.1,
            ..Setup::thesis()
        },
        Setup {
            wheel_limit: f64::NAN,
            ..Setup::thesis()
        },
        Setup {
            weights: Weights {
                q: [1.0, 0.0, 1.0],
                r: [0.1; 3],
            },
            ..Setup::thesis()
        },
    ] {
        assert!(try_run(&bad).is_err(), "{bad:?}");
    }
}

/// Every case of the chapter at full length, with its metrics printed (the figures of the
/// report):
/// `cargo test --release -p nmpc --test it ch3_point_stabilisation:: -- --ignored --nocapture`.
#[test]
#[ignore = "prints the chapter's figures; run in release"]
fn all_cases_converge_and_print_their_figures() {
    for case in cases() {
        let r = case.run(RunLength::Full).unwrap();
        let figures: Vec<String> = r
            .metrics
            .iter()
            .map(|m| match m.thesis {
                Some(t) => format!("{} = {:.6} (thesis {t})", m.name, m.value),
                None => format!("{} = {:.6}", m.name, m.value),
            })
            .collect();
        let n = r.record.steps() as f64;
        let mean_us = r
            .record
            .timing
            .iter()
            .map(|t| t.total.as_secs_f64())
            .sum::<f64>()
            / n
            * 1e6;
        println!(
            "{} | {} | mean solve {mean_us:.1} µs | {}",
            r.scenario,
            r.label,
            figures.join(", ")
        );
        assert!(r.converged, "{}", r.label);
    }
    let report = holonomic::Model.codegen_report();
    for k in report.kernels.iter().filter(|k| k.ops_emitted > 0) {
        println!(
            "{}: {} ops before simplification, {} emitted",
            k.name, k.ops_before_simplification, k.ops_emitted
        );
    }
}

/// Table 3.2 analogue: V₂/ℓ* from the experiments' measured initial states with the
/// simulation model. Condition (2.35)/(3.15) must hold there, 1 ≤ V₂/ℓ* ≤ γ₂ < 2
/// (V₂ ≥ ℓ(x₀, u₀) ≥ ℓ*; γ₂ of (3.16) at the certified maneuver length), and the
/// simulated ratios must agree with the ratios measured on the robot to within the spread
/// of the measurements themselves (1.9857 to 1.9887, i.e. 3e-3): the robot's unmodelled
/// dynamics move its figures by that much, the model cannot be held to more.
#[test]
fn table_3_2_analogue_from_the_experiments_initial_states() {
    use nmpc_certify::exact::{parse_decimal, to_f64};
    use nmpc_models::point_stabilization::certificate::PointStabilization;
    use nmpc_models::point_stabilization::closed_loop::value_ratio;
    use nmpc_models::point_stabilization::{EXPERIMENT_INITIAL_CONDITIONS, TABLE_3_2};
    let setup = Setup::thesis();
    // γ₂ of (3.16) at k_m = 161, the admissible maneuver length (≥ ⌈t̄_m/τ⌉ = 141) of ᾱ₂.
    let params = PointStabilization::new(
        parse_decimal("0.05").unwrap(),
        parse_decimal("0.025").unwrap(),
    )
    .unwrap();
    let gamma_2 = to_f64(&params.gamma_2(161).unwrap());
    assert!(gamma_2 < 2.0);
    let spread = TABLE_3_2.iter().copied().fold(f64::MIN, f64::max)
        - TABLE_3_2.iter().copied().fold(f64::MAX, f64::min);
    for (i, &x0) in EXPERIMENT_INITIAL_CONDITIONS.iter().enumerate() {
        let (ratio, status) = value_ratio::<RiccatiQp>(&setup, x0).unwrap();
        assert!(status.is_solved(), "{x0:?}: {status}");
        assert!(
            ratio >= 1.0 && ratio <= gamma_2,
            "{x0:?}: {ratio} vs γ₂ = {gamma_2}"
        );
        assert!(
            (ratio - TABLE_3_2[i]).abs() <= spread,
            "{x0:?}: simulated {ratio} vs measured {} (spread {spread})",
            TABLE_3_2[i]
        );
    }
}
