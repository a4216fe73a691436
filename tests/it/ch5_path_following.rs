//! Thesis chapter 5: model predictive path following of the holonomic robot. The
//! generated augmented model against plain-Rust oracles and finite differences, the
//! reference control against the exact kinematics, the path fits against the true paths,
//! the certificate figures, and the closed loops of §5.5.2 (sinusoid and via points).

use nmpc::{ClarabelQp, ClarabelSettings, Model, RiccatiQp, SqpMode, SqpSettings};
use nmpc_models::path_following::certificate::{Polyline, ReferencePath, Sinusoid};
use nmpc_models::path_following::closed_loop::{certificate, settings, THETA_TOLERANCE};
use nmpc_models::path_following::{
    augmented, cases, run, LocalPolynomial, Path, RunOptions, Setup, SHORT_STEPS, SINUSOID,
    SINUSOID_INITIAL_STATES, SINUSOID_THESIS, SQUARE, SQUARE_THESIS,
};
use nmpc_models::point_stabilization::kinematics::{exact_step, inverse_displacement};
use nmpc_models::{RunLength, ScenarioRun};

/// A polynomial path p(θ) = (θ + 0.3s², −0.5 + 0.2s − 0.1s³ + 0.01s⁵, 0.4 + 0.05s) in
/// s = θ + 2, exactly representable by the model's parameters.
fn polynomial_path() -> LocalPolynomial {
    LocalPolynomial {
        centre: -2.0,
        coefficients: [
            [-2.0, 1.0, 0.3, 0.0, 0.0, 0.0],
            [-0.5, 0.2, 0.0, -0.1, 0.0, 0.01],
            [0.4, 0.05, 0.0, 0.0, 0.0, 0.0],
        ],
    }
}

fn params(setup: &Setup, poly: &LocalPolynomial) -> [f64; augmented::NP] {
    setup.stage_params(poly)
}

/// (5.4) computed independently: the path from the polynomial's own evaluation, u_ref
/// from R_e⁻¹ of the point-stabilisation kinematics (checked there against the literal
/// R_e) applied to p′(θ)vτ, at u₃ = p₃′(θ)v.
fn cost_oracle(setup: &Setup, poly: &LocalPolynomial, z: [f64; 4], w: [f64; 4]) -> f64 {
    let (p, dp) = (poly.point(z[3]), poly.slope(z[3]));
    let tau = setup.tau;
    let u3 = dp[2] * w[3];
    let [u1, u2] = inverse_displacement(tau, z[2], u3, [dp[0] * w[3] * tau, dp[1] * w[3] * tau]);
    let u_ref = [u1, u2, u3];
    let (q, r) = (setup.weights.q, setup.weights.r);
    (0..3)
        .map(|i| q[i] * (z[i] - p[i]).powi(2) + r[i] * (w[i] - u_ref[i]).powi(2))
        .sum::<f64>()
        + q[3] * z[3] * z[3]
        + r[3] * w[3] * w[3]
}

#[test]
fn generated_model_matches_its_oracles() {
    let setup = Setup::sinusoid().unwrap();
    let poly = polynomial_path();
    let p = params(&setup, &poly);
    let z = [0.3, -0.8, 0.6, -1.4];
    for u3 in [0.0, 1e-9, 0.7] {
        let w = [0.5, -0.3, u3, 0.25];
        // Dynamics: the exact step of the robot plus θ⁺ = θ + τv.
        let mut f = [0.0; 4];
        augmented::Model.dynamics(&z, &w, &p, 0.0, &mut f);
        let x = exact_step(setup.tau, [z[0], z[1], z[2]], [w[0], w[1], w[2]]);
        for i in 0..3 {
            assert!((f[i] - x[i]).abs() < 1e-14, "u3 = {u3}");
        }
        assert!((f[3] - (z[3] + setup.tau * w[3])).abs() < 1e-15);
        // Cost against the independent computation.
        let l = augmented::Model.stage_cost(&z, &w, &p, 0.0);
        let want = cost_oracle(&setup, &poly, z, w);
        assert!((l - want).abs() < 1e-10 * want, "{l} vs {want}");

        // Gradient and Hessian of the cost against central differences of the cost and
        // of the generated gradient; the dynamics Jacobian against differences of f.
        let y: Vec<f64> = z.iter().chain(&w).copied().collect();
        let eval = |y: &[f64]| augmented::Model.stage_cost(&y[..4], &y[4..], &p, 0.0);
        let grad_at = |y: &[f64]| {
            let mut g = [0.0; 8];
            augmented::Model.stage_cost_gradient(&y[..4], &y[4..], &p, 0.0, &mut g);
            g
        };
        let dyn_at = |y: &[f64]| {
            let mut f = [0.0; 4];
            augmented::Model.dynamics(&y[..4], &y[4..], &p, 0.0, &mut f);
            f
        };
        let g = grad_at(&y);
        let mut jac = [0.0; 32];
        augmented::Model.dynamics_jacobian(&z, &w, &p, 0.0, &mut jac);
        let mut hess = [0.0; 64];
        augmented::Model.lagrangian_hessian(&z, &w, &p, 0.0, 1.0, &[0.0; 4], &[], &mut hess);
        for j in 0..8 {
            let h = 1e-6;
            let (mut yp, mut ym) = (y.clone(), y.clone());
            yp[j] += h;
            ym[j] -= h;
            let fd = (eval(&yp) - eval(&ym)) / (2.0 * h);
            assert!(
                (g[j] - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                "∂ℓ/∂y{j}: {} vs {fd}",
                g[j]
            );
            let (fp, fm) = (dyn_at(&yp), dyn_at(&ym));
            for i in 0..4 {
                let fd = (fp[i] - fm[i]) / (2.0 * h);
                assert!((jac[i + 4 * j] - fd).abs() < 1e-7, "∂f{i}/∂y{j}");
            }
            let h = 1e-5;
            let (mut yp, mut ym) = (y.clone(), y.clone());
            yp[j] += h;
            ym[j] -= h;
            let (gp, gm) = (grad_at(&yp), grad_at(&ym));
            for i in 0..8 {
                let fd = (gp[i] - gm[i]) / (2.0 * h);
                let got = hess[i + 8 * j];
                assert!(got.is_finite());
                assert!(
                    (got - fd).abs() < 1e-5 * (1.0 + fd.abs()),
                    "H[{i},{j}]: {got} vs {fd}"
                );
            }
        }
    }
}

/// On the path with u = u_ref(θ, v), the tracking terms of (5.4) vanish and the exact
/// model moves the robot to p(θ + τv) up to the linearisation error ½|p″|(τv)²; the
/// printed (transposed) inverse of R_e would move a rotated robot off the path.
#[test]
fn reference_control_follows_the_path_and_the_printed_inverse_does_not() {
    let setup = Setup::sinusoid().unwrap();
    // The sinusoid with a constant orientation of 0.8 rad: p₃′ = 0, R_e a pure rotation.
    let orientation = 0.8;
    let path = |t: f64| [t, 10.0 * (0.5 * t).sin(), orientation];
    let (theta, v, tau) = (-7.0, setup.v_bar, setup.tau);
    let samples: Vec<(f64, [f64; 3])> = (0..12)
        .map(|i| {
            let t = theta - 0.5 + i as f64 / 11.0;
            (t, path(t))
        })
        .collect();
    let poly = LocalPolynomial::fit(&samples, theta, augmented::DEGREE).unwrap();
    let p = params(&setup, &poly);
    let on = path(theta);
    let z = [on[0], on[1], on[2], theta];
    let u_ref = augmented::reference_control(z[2], poly.slope(theta), v, tau);
    let w = [u_ref[0], u_ref[1], u_ref[2], v];
    let l = augmented::Model.stage_cost(&z, &w, &p, 0.0);
    let q_hat_r_hat = setup.weights.q[3] * theta * theta + setup.weights.r[3] * v * v;
    assert!((l - q_hat_r_hat).abs() < 1e-6, "{l} vs {q_hat_r_hat}");

    let mut next = [0.0; 4];
    augmented::Model.dynamics(&z, &w, &p, 0.0, &mut next);
    let target = path(next[3]);
    let miss = (next[0] - target[0]).hypot(next[1] - target[1]);
    // |p₂″| ≤ 10·0.5² = 2.5.
    let bound = 0.5 * 2.5 * (tau * v).powi(2);
    assert!(miss <= bound, "{miss} > {bound}");

    // The matrix printed below (3.9) is R_e⁻¹ transposed: at x₃ = 0.8 it rotates the
    // displacement the wrong way.
    let d = poly.slope(theta);
    let (s, c) = orientation.sin_cos();
    let printed = [v * (c * d[0] - s * d[1]), v * (s * d[0] + c * d[1]), 0.0];
    let x = exact_step(tau, [z[0], z[1], z[2]], printed);
    let miss_printed = (x[0] - target[0]).hypot(x[1] - target[1]);
    assert!(miss_printed > 20.0 * bound, "{miss_printed}");
}

/// The per-stage fits of the sinusoid stay within 1.2e-5 m of the true path (and their
/// slopes, up to 5 in size, within 5e-4) over every window a prediction can reach; the regression of the
/// square cuts its corners by less than 0.3 m and reproduces a straight path exactly.
#[test]
fn path_approximations_against_the_true_paths() {
    let setup = Setup::sinusoid().unwrap();
    let ap = setup.approximator();
    let mut polys = Vec::new();
    let mut worst_slope = 0f64;
    for i in 0..=60 {
        let theta = -15.0 + 0.25 * i as f64;
        ap.fit(theta, &mut polys).unwrap();
        assert_eq!(polys.len(), setup.horizon + 1);
        assert!(ap.error(theta, &polys) <= 1.2e-5, "θ = {theta}");
        for (k, poly) in polys.iter().enumerate().skip(1) {
            let (lo, hi) = ap.stage_window(theta, k);
            for j in 0..8 {
                let t = lo + (hi - lo) * j as f64 / 7.0;
                let (a, b) = (poly.slope(t), setup.path.tangent(t));
                worst_slope = worst_slope
                    .max((a[1] - b[1]).abs())
                    .max((a[0] - b[0]).abs());
            }
        }
    }
    assert!(worst_slope < 5e-4, "{worst_slope}");

    let square = Setup::square().unwrap();
    let ap = square.approximator();
    for i in 0..=80 {
        let theta = -16.0 + 0.2 * i as f64;
        ap.fit(theta, &mut polys).unwrap();
        assert!(
            polys.windows(2).all(|p| p[0] == p[1]),
            "one polynomial for all stages"
        );
        assert!(ap.error(theta, &polys) < 0.3, "θ = {theta}");
    }
    let line = Polyline::new(vec![[-1.0, 2.0, 0.0], [3.0, -1.0, 0.5]]).unwrap();
    let straight = nmpc_models::path_following::Approximator {
        path: Path::Polyline(line),
        ..ap
    };
    straight.fit(-4.0, &mut polys).unwrap();
    assert!(straight.error(-4.0, &polys) < 1e-12);
}

/// v̄ (5.6), assumption (5.13) and Proposition 4's figures for our sets.
#[test]
fn path_speed_bounds_weights_and_certificate() {
    let sin = Setup::sinusoid().unwrap();
    let sq = Setup::square().unwrap();
    // u_ref = (v, 5 cos(θ/2) v, 0) on the sinusoid, (±v, 0, 0) or (0, ±v, 0) on the square.
    assert!((sin.v_bar - 0.4).abs() < 1e-12);
    assert!((sq.v_bar - 2.0).abs() < 1e-12);
    for s in [&sin, &sq] {
        let check = s.weights.check_assumption_5_13(0.1, 0.1).unwrap();
        assert!(check.holds, "{:?}", check.conditions);
    }
    let (k_m, k_n, n_hat) = certificate(&sin).unwrap();
    // k_n = ⌈|θ̄|/(τ v̄)⌉ = ⌈15/0.08⌉ and ⌈16/0.2⌉; α_N = 0 exactly up to N = k_m + 1.
    assert_eq!((k_m, k_n), (27, 188));
    let n_hat = n_hat.unwrap();
    assert!(n_hat as u64 >= k_m + 2);
    assert_eq!(n_hat, 29);
    let (k_m, k_n, n_hat) = certificate(&sq).unwrap();
    assert_eq!((k_m, k_n), (16, 80));
    assert!(n_hat.unwrap() as u64 >= k_m + 2 && n_hat.unwrap() <= sq.horizon);
}

/// Checks shared by every closed loop: converged to the end of the path with θ → 0, V
/// never increasing (the monitor with α = 0 agrees), all solves converged, and every
/// control and state within W and Z.
fn check_common(r: &ScenarioRun, setup: &Setup) {
    let m = |name: &str| r.metric(name).unwrap().value;
    assert!(r.converged, "{}", r.label);
    assert!(r.record.status.iter().all(|s| s.is_solved()), "{}", r.label);
    let last = r.record.final_state();
    assert!(last[3].abs() <= THETA_TOLERANCE && last[3] <= 0.0);
    let end = setup.path.point(0.0);
    assert!((last[0] - end[0]).hypot(last[1] - end[1]) <= 1e-2);
    let v = &r.record.value_function;
    assert!(
        v.windows(2).all(|w| w[1] <= w[0]),
        "{}: V increases",
        r.label
    );
    assert_eq!(m("Lyapunov violations"), 0.0);
    assert!(m("min empirical alpha") > 0.0);
    let (b1, b2) = setup.position_bounds;
    for n in 0..r.record.steps() {
        let (z, w) = (r.record.x(n + 1), r.record.u(n));
        assert!(w[..3].iter().all(|u| u.abs() <= 2.0 + 1e-9));
        assert!(w[3] >= -1e-9 && w[3] <= setup.v_bar + 1e-9);
        assert!(z[0] >= b1[0] - 1e-9 && z[0] <= b1[1] + 1e-9);
        assert!(z[1] >= b2[0] - 1e-9 && z[1] <= b2[1] + 1e-9);
        assert!(z[3] >= setup.path.theta_min() - 1e-9 && z[3] <= 1e-9);
    }
    // θ never decreases (v ≥ 0).
    let theta = &r.series("theta").unwrap().values;
    assert!(theta.windows(2).all(|t| t[1] >= t[0] - 1e-12));
}

/// Fig. 5.3–5.4: from four initial states the robot reaches the sinusoid within a few
/// steps and then stays within 1e-2 m of its reference point p(θ) until θ = 0.
#[test]
fn sinusoid_closed_loops_track_within_a_centimetre() {
    let setup = Setup::sinusoid().unwrap();
    let runs: Vec<ScenarioRun> = cases()
        .iter()
        .filter(|c| c.scenario == SINUSOID)
        .map(|c| c.run(RunLength::Full).unwrap())
        .collect();
    assert_eq!(runs.len(), 4);
    for r in &runs {
        check_common(r, &setup);
        let m = |name: &str| r.metric(name).unwrap().value;
        let track = r.metric("max tracking error on the path").unwrap();
        assert_eq!(track.thesis, Some(1e-2));
        assert!(track.value <= 1e-2, "{}: {}", r.label, track.value);
        // Recomputed from the record against the true path.
        let n0 = m("steps to the path") as usize;
        assert!(n0 <= 12, "{}: {n0}", r.label);
        for n in n0..=r.record.steps() {
            let z = r.record.x(n);
            let p = Sinusoid::THESIS.point(z[3]);
            assert!(
                (z[0] - p[0]).hypot(z[1] - p[1]) <= 1e-2,
                "{} step {n}",
                r.label
            );
        }
        assert!(m("max path approximation error") < 1.2e-5);
    }
}

/// Fig. 5.5: from four initial states the robot follows the square's via points to the
/// end, within the regression's corner cutting.
#[test]
fn square_closed_loops_follow_the_via_points() {
    let setup = Setup::square().unwrap();
    for c in cases().iter().filter(|c| c.scenario == SQUARE) {
        let r = c.run(RunLength::Full).unwrap();
        check_common(&r, &setup);
        let m = |name: &str| r.metric(name).unwrap().value;
        assert!(m("max contour error on the path") < 0.3, "{}", r.label);
        assert!(m("steps to the path") <= 10.0, "{}", r.label);
        assert_eq!(r.metric("k_m").unwrap().thesis, Some(34.0));
    }
}

/// One real-time iteration per sample also follows the sinusoid within 1e-2 m (the
/// update hook refits the path before each preparation).
#[test]
fn real_time_iteration_follows_the_sinusoid() {
    let setup = Setup::sinusoid().unwrap();
    let options = RunOptions {
        settings: SqpSettings {
            mode: SqpMode::RealTimeIteration,
            ..settings()
        },
        ..RunOptions::default()
    };
    let x0 = SINUSOID_INITIAL_STATES[0];
    let r = run::<RiccatiQp>(
        &setup,
        x0,
        SINUSOID,
        "rti".into(),
        &options,
        Default::default(),
        &SINUSOID_THESIS,
    )
    .unwrap();
    assert!(r.converged);
    assert!(r.metric("max tracking error on the path").unwrap().value <= 1e-2);
}

/// Both QP backends give the same closed loop (clarabel without its one-off
/// equilibration, which fails on the first warm-started QP of this problem).
#[test]
fn closed_loop_agrees_between_qp_backends() {
    let setup = Setup::sinusoid().unwrap();
    let options = RunOptions {
        max_steps: 8,
        ..RunOptions::default()
    };
    let x0 = SINUSOID_INITIAL_STATES[2];
    let a = run::<RiccatiQp>(
        &setup,
        x0,
        SINUSOID,
        "r".into(),
        &options,
        Default::default(),
        &SINUSOID_THESIS,
    )
    .unwrap();
    let clarabel = ClarabelSettings {
        equilibrate: false,
        ..ClarabelSettings::default()
    };
    let b = run::<ClarabelQp>(
        &setup,
        x0,
        SINUSOID,
        "c".into(),
        &options,
        clarabel,
        &SINUSOID_THESIS,
    )
    .unwrap();
    assert_eq!(a.record.steps(), 8);
    for (va, vb) in a.record.value_function.iter().zip(&b.record.value_function) {
        assert!((va - vb).abs() <= 1e-8 * va, "{va} vs {vb}");
    }
}

#[test]
fn cases_and_short_runs() {
    let all = cases();
    assert_eq!(all.iter().filter(|c| c.scenario == SINUSOID).count(), 4);
    assert_eq!(all.iter().filter(|c| c.scenario == SQUARE).count(), 4);
    let r = all[0].run(RunLength::Short).unwrap();
    assert_eq!(r.record.steps(), SHORT_STEPS);
    assert!(!r.converged);
    assert_eq!(r.metric("N").unwrap().thesis, Some(SINUSOID_THESIS.n_hat));
    assert_eq!(SQUARE_THESIS.n_hat, 35.0);
}

/// Bad set-ups are errors, not panics.
#[test]
fn bad_setups_are_errors() {
    let good = Setup::sinusoid().unwrap();
    let x0 = SINUSOID_INITIAL_STATES[0];
    let options = RunOptions::default();
    let try_run = |s: &Setup| {
        run::<RiccatiQp>(
            s,
            x0,
            SINUSOID,
            "bad".into(),
            &options,
            Default::default(),
            &SINUSOID_THESIS,
        )
    };
    let too_high = Setup {
        approximation: nmpc_models::path_following::Approximation::PerStage {
            degree: augmented::DEGREE + 1,
            samples: 20,
        },
        ..good.clone()
    };
    assert!(try_run(&too_high).unwrap_err().0.contains("degree"));
    let no_range = Setup {
        path: Path::Sinusoid(Sinusoid {
            theta_min: 1.0,
            ..Sinusoid::THESIS
        }),
        ..good.clone()
    };
    assert!(try_run(&no_range).unwrap_err().0.contains("θ̄"));
    let zero_tau = Setup { tau: 0.0, ..good };
    assert!(try_run(&zero_tau).is_err());
}

/// Every case of the chapter at full length, with its metrics printed (the figures of the
/// report):
/// `cargo test --release -p nmpc --test it ch5_path_following:: -- --ignored --nocapture`.
#[test]
#[ignore = "prints the chapter's figures; run in release"]
fn all_cases_converge_and_print_their_figures() {
    for case in cases() {
        let r = case.run(RunLength::Full).unwrap();
        let figures: Vec<String> = r
            .metrics
            .iter()
            .map(|m| match m.thesis {
                Some(t) => format!("{} = {:.4e} (thesis {t})", m.name, m.value),
                None => format!("{} = {:.4e}", m.name, m.value),
            })
            .collect();
        println!("{} | {} | {}", r.scenario, r.label, figures.join(", "));
        assert!(r.converged, "{}", r.label);
    }
    let setup = Setup::sinusoid().unwrap();
    let rti = RunOptions {
        settings: SqpSettings {
            mode: SqpMode::RealTimeIteration,
            ..settings()
        },
        ..RunOptions::default()
    };
    let x0 = SINUSOID_INITIAL_STATES[0];
    let r = run::<RiccatiQp>(
        &setup,
        x0,
        SINUSOID,
        "rti".into(),
        &rti,
        Default::default(),
        &SINUSOID_THESIS,
    )
    .unwrap();
    let n = r.record.steps() as f64;
    let mean = |d: &mut dyn Iterator<Item = std::time::Duration>| {
        d.map(|t| t.as_secs_f64()).sum::<f64>() / n * 1e6
    };
    println!(
        "RTI from {x0:?}: {} steps, feedback {:.0} µs, preparation {:.0} µs, max tracking error on the path {:.3e} m",
        r.record.steps(),
        mean(&mut r.record.timing.iter().map(|t| t.total)),
        mean(&mut r.record.preparation.iter().copied()),
        r.metric("max tracking error on the path").unwrap().value
    );
    let report = augmented::Model.codegen_report();
    for k in report.kernels.iter().filter(|k| k.ops_emitted > 0) {
        println!(
            "{}: {} ops before simplification, {} emitted",
            k.name, k.ops_before_simplification, k.ops_emitted
        );
    }
}
