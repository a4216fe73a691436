//! Chapter 4 (acceleration-constrained regulation, §4.5.2, Figs. 4.4-4.6): the models, their
//! discretisation against closed forms, the admissible set against the certificates
//! module, the intersample tightening and recursive feasibility on a grid, and the closed
//! loops (convergence, admissibility between samples, bounds, decrease of V, empirical α,
//! the certified horizon, the 6-state model, backend agreement).

use nmpc::prelude::*;
use nmpc::{ClarabelSettings, OwnedSolution, RiccatiSettings};
use nmpc_models::acceleration::admissible::{AxisLimits, PlanarAdmissibleSet};
use nmpc_models::acceleration::certificate::{growth_bound, maneuver_times, Part1Reading};
use nmpc_models::acceleration::*;
use nmpc_models::{RunLength, ScenarioRun};

const TAU: f64 = 0.1;

/// A small deterministic generator of uniform numbers in [lo, hi).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// The exact flow of one double-integrator axis under a constant control.
fn flow(x: f64, v: f64, u: f64, t: f64) -> (f64, f64) {
    (x + v * t + 0.5 * u * t * t, v + u * t)
}

/// ∫₀^τ (q_x x(t)² + q_v v(t)² + r u²) dt for one axis, in closed form.
fn axis_cost(x: f64, v: f64, u: f64, tau: f64, q_x: f64, q_v: f64, r: f64) -> f64 {
    let position = x * x * tau
        + x * v * tau.powi(2)
        + (v * v + x * u) * tau.powi(3) / 3.0
        + v * u * tau.powi(4) / 4.0
        + u * u * tau.powi(5) / 20.0;
    let speed = v * v * tau + v * u * tau.powi(2) + u * u * tau.powi(3) / 3.0;
    q_x * position + q_v * speed + r * u * u * tau
}

fn metric(run: &ScenarioRun, name: &str) -> f64 {
    run.metric(name)
        .unwrap_or_else(|| panic!("{}: no metric {name}", run.label))
        .value
}

#[test]
fn rk4_is_exact_for_the_double_integrator_dynamics_and_its_jacobian() {
    let m = double_integrator::Model;
    assert_eq!(
        double_integrator::Model::TIME_DOMAIN,
        TimeDomain::Continuous { rk4_steps: 1 }
    );
    let p = [1.0, 1.0];
    let mut rng = Lcg(7);
    let mut next = [0.0; 4];
    let mut jac = [0.0; 24];
    for _ in 0..200 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let u: Vec<f64> = (0..2).map(|_| rng.uniform(-1.0, 1.0)).collect();
        m.dynamics(&x, &u, &p, TAU, &mut next);
        for i in 0..2 {
            let (xe, ve) = flow(x[i], x[2 + i], u[i], TAU);
            assert!((next[i] - xe).abs() < 1e-15, "position {i}");
            assert!((next[2 + i] - ve).abs() < 1e-15, "speed {i}");
        }
        // [A_d | B_d] = [[I, τI, τ²/2 I], [0, I, τI]], column-major 4 × 6.
        m.dynamics_jacobian(&x, &u, &p, TAU, &mut jac);
        let mut expected = [0.0; 24];
        for i in 0..2 {
            expected[i + 4 * i] = 1.0;
            expected[(2 + i) + 4 * (2 + i)] = 1.0;
            expected[i + 4 * (2 + i)] = TAU;
            expected[i + 4 * (4 + i)] = 0.5 * TAU * TAU;
            expected[(2 + i) + 4 * (4 + i)] = TAU;
        }
        for (a, b) in jac.iter().zip(&expected) {
            assert!((a - b).abs() < 1e-15);
        }
    }
}

#[test]
fn rk4_cost_quadrature_error_is_exactly_q_u2_tau5_over_80() {
    // The running cost is quartic in t along the interval: one RK4 step is not exact for
    // it. Its error is Σ q_i u_i² τ⁵/80 (positions only), which this test checks against
    // the closed-form integral of (4.9).
    let m = double_integrator::Model;
    let (q, r) = (double_integrator::Q, double_integrator::R);
    let mut rng = Lcg(11);
    for _ in 0..200 {
        let x: Vec<f64> = (0..4).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let u: Vec<f64> = (0..2).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let generated = m.stage_cost(&x, &u, &[1.0, 1.0], TAU);
        let exact: f64 = (0..2)
            .map(|i| axis_cost(x[i], x[2 + i], u[i], TAU, q[i], q[2 + i], r[i]))
            .sum();
        let predicted: f64 = (0..2)
            .map(|i| q[i] * u[i] * u[i] * TAU.powi(5) / 80.0)
            .sum();
        assert!(
            (generated - exact - predicted).abs() < 1e-15,
            "generated {generated}, exact {exact}, error {} vs {predicted}",
            generated - exact
        );
    }
    // The weights of Proposition 2: q_{i+3} = q_i, r_i = λq_i, λ = 0.01.
    assert_eq!(double_integrator::LAMBDA, 0.01);
    for i in 0..2 {
        assert_eq!(q[2 + i], q[i]);
        assert!((r[i] - double_integrator::LAMBDA * q[i]).abs() < 1e-18);
    }
}

#[test]
fn admissible_rows_describe_the_certificates_admissible_set() {
    // The model's one-sided rows g⁺ ≤ x̄, g⁻ ≥ −x̄ with |v| ≤ v̄ are the kernel
    // −x̄ ≤ x + v|v|/(2ā) ≤ x̄, |x| ≤ x̄, |v| ≤ v̄ of the certificates module.
    let mut rng = Lcg(3);
    for &(xb, vb, a) in &[(1.0, 1.0, 1.0), (0.7, 1.3, 0.4), (2.0, 0.5, 3.0)] {
        let axis = AxisLimits::new(xb, vb, a).unwrap();
        let mut inside = 0;
        for _ in 0..4000 {
            let (x, v) = (
                rng.uniform(-1.5 * xb, 1.5 * xb),
                rng.uniform(-1.5 * vb, 1.5 * vb),
            );
            let [up, down] = double_integrator::braking_limits(x, v, a);
            let ours = up <= xb && down >= -xb && v.abs() <= vb;
            assert_eq!(ours, axis.contains(x, v), "(x, v) = ({x}, {v})");
            inside += usize::from(ours);
            // Away from the boundary the rows are the stopping position on one side and
            // the position on the other.
            let s = axis.stopping_position(x, v);
            let (expected_up, expected_down) = if v >= 0.0 { (s, x) } else { (x, s) };
            assert!((up - expected_up).abs() < 1e-14 && (down - expected_down).abs() < 1e-14);
        }
        assert!(inside > 500, "the sample must hit the set");
    }
    // The generated constraint kernels evaluate these rows, on the path and at the end.
    let x = [0.5, -0.3, 0.99, -0.2];
    let p = [1.0, 2.0];
    let mut g = [0.0; 4];
    double_integrator::Model.path_constraints(&x, &[0.0, 0.0], &p, TAU, &mut g);
    let expected = double_integrator::admissible_rows(x, p);
    assert_eq!(g, expected);
    double_integrator::Model.terminal_constraints(&x, &p, &mut g);
    assert_eq!(g, expected);
    assert!((expected[0] - (0.5 + 0.99 * 0.99 / 2.0)).abs() < 1e-15);
    assert!((expected[3] - (-0.3 - 0.04 / 4.0)).abs() < 1e-15);
}

/// The sampled braking law of the module docs (recursive feasibility) for one axis with
/// tightened limit `xb`: the control held over the next step.
fn braking_law(x: f64, v: f64, xb: f64, a: f64, tau: f64) -> f64 {
    if v < 0.0 {
        return -braking_law(-x, -v, xb, a, tau);
    }
    if v == 0.0 {
        0.0
    } else if v >= a * tau || x >= -xb + a * tau * tau {
        -a
    } else {
        -v / tau
    }
}

#[test]
fn tightened_set_is_invariant_for_the_sampled_system_and_keeps_steps_inside_a() {
    // Recursive feasibility: from every state of A_ε the braking law reaches a state of A_ε
    // one sample later, and the continuous motion in between stays in A (the intersample
    // bound). Checked on a grid including the barrier of A_ε.
    let axis = AxisLimits::new(1.0, 1.0, 1.0).unwrap();
    let eps = axis.intersample_overshoot(TAU);
    assert!((eps - 0.5 * TAU * TAU * (0.5 * (5f64.sqrt() - 1.0)).powi(5)).abs() < 1e-18);
    let tightened = AxisLimits::new(1.0 - eps, 1.0, 1.0).unwrap();
    let mut checked = 0;
    for i in 0..=200 {
        let v = -1.0 + 2.0 * i as f64 / 200.0;
        for j in 0..=200 {
            // Positions across the set and exactly on its braking boundaries.
            let span = -tightened.position + 2.0 * tightened.position * j as f64 / 200.0;
            let candidates = [
                span,
                tightened.position - v.max(0.0).powi(2) / 2.0,
                -tightened.position + v.min(0.0).powi(2) / 2.0,
            ];
            for x in candidates {
                if !tightened.contains(x, v) {
                    continue;
                }
                checked += 1;
                let u = braking_law(x, v, tightened.position, 1.0, TAU);
                assert!(u.abs() <= 1.0);
                for k in 1..=50 {
                    let (xt, vt) = flow(x, v, u, TAU * k as f64 / 50.0);
                    assert!(axis.contains(xt, vt), "({x}, {v}) under {u}: ({xt}, {vt})");
                }
                let (xn, vn) = flow(x, v, u, TAU);
                let m = tightened.margin(xn, vn);
                assert!(
                    m.position > -1e-12 && m.velocity > -1e-12 && m.braking > -1e-12,
                    "({x}, {v}) under {u} leaves A_ε: ({xn}, {vn})"
                );
            }
        }
    }
    assert!(checked > 40_000);
}

#[test]
fn settings_are_validated() {
    let thesis = RegulationSettings::thesis();
    assert_eq!(thesis.horizon, 25);
    assert!((thesis.prediction_horizon() - 2.5).abs() < 1e-12);
    assert!(thesis.validate().is_ok());
    let bad_tau = RegulationSettings {
        sampling_time: 0.0,
        ..thesis
    };
    assert!(bad_tau.double_integrator_ocp().is_err());
    assert!(thesis.with_horizon(0).double_integrator_ocp().is_err());
    let mut bad_axis = thesis;
    bad_axis.axes[1].acceleration = f64::NAN;
    assert!(bad_axis.robot_ocp(&FIXED_ORIENTATION).is_err());
    // A free orientation whose turn rate eats the whole acceleration budget.
    let greedy = Orientation::Free(FreeOrientation {
        rate: 1.0,
        ..FREE_ORIENTATION
    });
    let err = thesis.robot_ocp(&greedy).unwrap_err();
    assert!(err.0.contains("deceleration"), "{err}");
    let too_fast = Orientation::Free(FreeOrientation {
        speed_radius: 1.5,
        ..FREE_ORIENTATION
    });
    assert!(thesis.robot_ocp(&too_fast).is_err());
    // The controller's set is A with x̄ − ε.
    let set = thesis.controller_set();
    let eps = thesis.axes[0].intersample_overshoot(TAU);
    assert!((set.axes[0].position - (1.0 - eps)).abs() < 1e-15);
    assert!((eps - 4.508e-4).abs() < 1e-6);
}

#[test]
fn six_state_model_with_fixed_orientation_is_the_reduced_model() {
    // Kernels: with x₃ = x₆ = u₃ = 0 the 6-state flow, cost and body rows are those of (4.6).
    let (big, small) = (robot::Model, double_integrator::Model);
    let mut rng = Lcg(5);
    for _ in 0..100 {
        let r: Vec<f64> = (0..6).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let x4 = [r[0], r[1], r[2], r[3]];
        let u2 = [r[4], r[5]];
        let x6 = embed(x4);
        let u3 = [u2[0], u2[1], 0.0];
        let (mut n6, mut n4) = ([0.0; 6], [0.0; 4]);
        big.dynamics(&x6, &u3, &[1.0, 1.0, 1.0], TAU, &mut n6);
        small.dynamics(&x4, &u2, &[1.0, 1.0], TAU, &mut n4);
        assert_eq!(embed(n4), n6);
        let (c6, c4) = (
            big.stage_cost(&x6, &u3, &[1.0, 1.0, 1.0], TAU),
            small.stage_cost(&x4, &u2, &[1.0, 1.0], TAU),
        );
        assert!((c6 - c4).abs() < 1e-15);
        let mut g = [0.0; robot::NG];
        big.path_constraints(&x6, &u3, &[1.0, 1.0, 1.0], TAU, &mut g);
        assert_eq!(&g[..4], &double_integrator::admissible_rows(x4, [1.0, 1.0]));
        assert_eq!(&g[4..8], &g[..4], "world rows equal body rows at x₃ = 0");
    }
    // A rotated state: the generated flow is one RK4 step of the plain ODE (2.45).
    let x = [0.1, -0.2, 0.7, 0.5, -0.4, 0.3];
    let u = [0.2, -0.9, 0.6];
    let p = [1.0, 1.0, 1.0];
    let mut generated = [0.0; 6];
    big.dynamics(&x, &u, &p, TAU, &mut generated);
    let mut plain = x;
    plant::integrate(
        &mut plain,
        TAU,
        1,
        |y, out| out.copy_from_slice(&robot::f(y.try_into().unwrap(), u, p)),
        |_| {},
    );
    for (a, b) in generated.iter().zip(&plain) {
        assert!((a - b).abs() < 1e-14);
    }

    // One OCP solved to tight tolerances: the same optimum (u₃ = 0, x₃ = x₆ = 0).
    let thesis = RegulationSettings::thesis();
    let x0 = INITIAL_CONDITIONS[1];
    let tight = SqpSettings {
        tol_stationarity: 1e-10,
        tol_complementarity: 1e-10,
        ..SqpSettings::default()
    };
    // Tolerances of 1e-10 are below the Riccati backend's default QP accuracy (1e-9,
    // `RiccatiSettings::tol_gap`): clarabel solves these QPs.
    let mut small_sqp = Sqp::<_, ClarabelQp>::with_qp_settings(
        thesis.double_integrator_ocp().unwrap(),
        tight.clone(),
        Default::default(),
    )
    .unwrap();
    let mut big_sqp = Sqp::<_, ClarabelQp>::with_qp_settings(
        thesis.robot_ocp(&FIXED_ORIENTATION).unwrap(),
        tight,
        Default::default(),
    )
    .unwrap();
    let a = OwnedSolution::from(small_sqp.solve(&x0).unwrap());
    let b = OwnedSolution::from(big_sqp.solve(&embed(x0)).unwrap());
    assert!(a.status.is_solved() && b.status.is_solved());
    assert!((a.objective - b.objective).abs() < 1e-9 * a.objective);
    for (ua, ub) in a.u.iter().zip(&b.u) {
        assert!((ua[0] - ub[0]).abs() < 1e-7 && (ua[1] - ub[1]).abs() < 1e-7);
        assert!(ub[2].abs() < 1e-9);
    }

    // Closed loops: the 6-state controller with x̄₃ = x̄₆ = 0 follows the reduced one, to
    // the SQP's default tolerances (stationarity 10⁻⁶, a solve accurate to about 10⁻⁶ in
    // the states). The reduced one runs on clarabel, the 6-state one (`run_robot`) on the
    // Riccati backend. Only the predicted x₃, x₆ are bounded to 0; the applied u₃ is zero
    // to the QP's equality-row accuracy (the Riccati backend's regularised rows, tolerance
    // 10⁻⁹), so the plant's x₃, x₆ stay at 0 to well below the SQP's primal tolerance 10⁻⁸.
    let reduced =
        run_reduced_with::<ClarabelQp>(&thesis, x0, RunLength::Short, ClarabelSettings::default())
            .unwrap();
    let full = run_robot(&thesis, &FIXED_ORIENTATION, embed(x0), RunLength::Short).unwrap();
    let mut largest = 0.0f64;
    assert!(full.converged && reduced.converged);
    assert_eq!(full.record.steps(), reduced.record.steps());
    for n in 0..=reduced.record.steps() {
        let (a, b) = (
            embed(reduced.record.x(n).try_into().unwrap()),
            full.record.x(n),
        );
        for (p, q) in a.iter().zip(b) {
            largest = largest.max((p - q).abs());
            assert!((p - q).abs() < 1e-5, "step {n}: {a:?} vs {b:?}");
        }
        assert!(
            b[2].abs() < 1e-9 && b[5].abs() < 1e-9,
            "x₃, x₆ fixed at 0: {b:?}"
        );
    }
    for (v4, v6) in reduced
        .record
        .value_function
        .iter()
        .zip(&full.record.value_function)
    {
        assert!((v4 - v6).abs() <= 1e-7 * (1.0 + v4), "{v4} vs {v6}");
    }
    assert!(full.record.status.iter().all(|s| s.is_solved()));
    println!("6-state vs reduced: largest state difference {largest:e}");
}

#[test]
fn free_orientation_run_converges_and_never_leaves_x() {
    let thesis = RegulationSettings::thesis();
    let run = run_robot(
        &thesis,
        &Orientation::Free(FREE_ORIENTATION),
        FREE_ORIENTATION_START,
        RunLength::Short,
    )
    .unwrap();
    assert!(run.converged, "{}", run.label);
    assert!(run.record.status.iter().all(|s| s.is_solved()));
    // X, checked at the samples and at 100 plant instants per step.
    assert!(metric(&run, metric::MARGIN_SAMPLES) > -1e-9);
    assert!(metric(&run, metric::MARGIN_BETWEEN) > -1e-9);
    // The orientation is regulated too, within its bounds.
    assert!(metric(&run, metric::MAX_ORIENTATION[0]) <= FREE_ORIENTATION.angle + 1e-9);
    assert!(metric(&run, metric::MAX_ORIENTATION[1]) <= FREE_ORIENTATION.rate + 1e-9);
    for n in 0..run.record.steps() {
        let u = run.record.u(n);
        assert!(u[0].abs() <= 1.0 + 1e-9 && u[1].abs() <= 1.0 + 1e-9);
        assert!(u[2].abs() <= FREE_ORIENTATION.angular_acceleration + 1e-9);
        let x = run.record.x(n + 1);
        assert!(x[3].hypot(x[4]) <= FREE_ORIENTATION.speed_radius + 1e-9);
    }
    assert!(run.record.value_function.windows(2).all(|v| v[1] < v[0]));
    assert!(run.record.x(0)[2] > 0.4 && run.record.final_state()[2].abs() < 0.01);
}

/// The claims of §4.5.2 for one run of the tightened controller.
fn check_thesis_claims(run: &ScenarioRun) {
    let label = &run.label;
    assert!(run.converged, "{label}: ‖x‖ ≤ 0.01 not reached");
    assert!(
        run.record
            .final_state()
            .iter()
            .map(|v| v * v)
            .sum::<f64>()
            .sqrt()
            <= 0.01
    );
    assert!(run.record.status.iter().all(|s| s.is_solved()), "{label}");
    // Admissible at the samples and between them (100 plant instants per step).
    assert!(metric(run, metric::MARGIN_SAMPLES) >= -1e-9, "{label}");
    assert!(metric(run, metric::MARGIN_BETWEEN) >= -1e-9, "{label}");
    let set = PlanarAdmissibleSet::THESIS_SECTION_4_5;
    for n in 0..=run.record.steps() {
        let x = run.record.x(n);
        assert!(
            set.margin([x[0], x[1], x[2], x[3]]) >= -1e-9,
            "{label}: step {n}"
        );
    }
    // Bounds: |u| ≤ 1 m/s², |x₁|, |x₂| ≤ 1 m, |x₄|, |x₅| ≤ 1 m/s.
    for i in 0..2 {
        assert!(metric(run, metric::MAX_U[i]) <= 1.0 + 1e-9, "{label}");
        assert!(metric(run, metric::MAX_SPEED[i]) <= 1.0 + 1e-9, "{label}");
        assert!(
            metric(run, metric::MAX_POSITION[i]) <= 1.0 + 1e-9,
            "{label}"
        );
    }
    // Fig. 4.6: V decreases monotonically; (2.42) holds with a positive empirical α.
    assert!(
        run.record.value_function.windows(2).all(|v| v[1] < v[0]),
        "{label}: V not decreasing"
    );
    assert_eq!(metric(run, metric::V_INCREASES), 0.0, "{label}");
    assert_eq!(metric(run, metric::LYAPUNOV_VIOLATIONS), 0.0, "{label}");
    let alpha = metric(run, metric::EMPIRICAL_ALPHA);
    assert!(alpha > 0.5 && alpha <= 1.0 + 1e-6, "{label}: α̂ = {alpha}");
    // The series for the figures: velocity and acceleration profiles, boundary distance.
    let steps = run.record.steps();
    assert_eq!(run.series("velocity x4").unwrap().values.len(), steps + 1);
    assert_eq!(run.series("acceleration u1").unwrap().values.len(), steps);
    let distance = &run.series("distance to boundary of A").unwrap().values;
    assert!(distance.iter().all(|d| *d >= -1e-9), "{label}");
}

#[test]
fn closed_loops_from_four_admissible_states_converge_admissibly_with_decreasing_v() {
    let thesis = RegulationSettings::thesis();
    let set = thesis.controller_set();
    println!(
        "| x0 | steps | min margin (samples / between) | max |u| | α̂ | mean solve (model / assembly / QP) |"
    );
    for x0 in INITIAL_CONDITIONS {
        assert!(set.contains(x0), "{x0:?} must be in A_ε");
        let run = run_reduced(&thesis, x0, RunLength::Short).unwrap();
        check_thesis_claims(&run);
        println!(
            "| {x0:?} | {} | {:.2e} / {:.2e} | {:.6} | {:.4} | {:.0} µs ({:.0} / {:.0} / {:.0}) |",
            metric(&run, metric::STEPS),
            metric(&run, metric::MARGIN_SAMPLES),
            metric(&run, metric::MARGIN_BETWEEN),
            metric(&run, metric::MAX_U[0]).max(metric(&run, metric::MAX_U[1])),
            metric(&run, metric::EMPIRICAL_ALPHA),
            metric(&run, metric::SOLVE_TIME[0]),
            metric(&run, metric::TIME_SPLIT[0]),
            metric(&run, metric::TIME_SPLIT[1]),
            metric(&run, metric::TIME_SPLIT[2]),
        );
    }
    // Some start with speed, some near the barrier (braking stop within 1.2 cm of x̄).
    let near: Vec<f64> = INITIAL_CONDITIONS
        .iter()
        .map(|x| PlanarAdmissibleSet::THESIS_SECTION_4_5.margin(*x))
        .collect();
    assert!(near.iter().filter(|m| **m < 0.012).count() >= 3, "{near:?}");
    assert!(
        INITIAL_CONDITIONS
            .iter()
            .filter(|x| x[2] != 0.0 || x[3] != 0.0)
            .count()
            >= 3
    );
}

#[test]
fn the_printed_certificate_horizon_also_stabilises_and_n25_is_not_certified() {
    let thesis = RegulationSettings::thesis();
    let long = thesis.with_horizon(81);
    // α_{T,δ} (2.41): T = 2.5 s is certified by neither reading of (4.16); T = 8.1 s by the
    // printed one only (its T̂ is 8.04 s; the valid reading needs 9.86 s).
    let [printed25, derived25] = certified_alphas(&thesis).unwrap();
    let [printed81, derived81] = certified_alphas(&long).unwrap();
    assert!(printed25 < 0.0 && derived25 < 0.0);
    assert!(printed81 > 0.0 && derived81 < 0.0);
    let b = growth_bound(
        &maneuver_times(&thesis.axes).unwrap(),
        0.01,
        Part1Reading::AsPrinted,
    )
    .unwrap();
    assert!(b.alpha(8.03, 0.1, &Default::default()).unwrap().alpha < 0.0);
    assert!(b.alpha(8.04, 0.1, &Default::default()).unwrap().alpha > 0.0);

    let x0 = INITIAL_CONDITIONS[0];
    let run81 = run_reduced(&long, x0, RunLength::Short).unwrap();
    check_thesis_claims(&run81);
    // With the certified α the monitor checks (2.42) itself, not only the decrease.
    assert!(metric(&run81, metric::ALPHA_PRINTED) > 0.0);
    assert!(metric(&run81, metric::EMPIRICAL_ALPHA) > metric(&run81, metric::ALPHA_PRINTED));
    let run25 = run_reduced(&thesis, x0, RunLength::Short).unwrap();
    println!(
        "N = 25: {} steps, V₀ = {:.6}, α̂ = {:.4}; N = 81: {} steps, V₀ = {:.6}, α̂ = {:.6}",
        metric(&run25, metric::STEPS),
        run25.record.value_function[0],
        metric(&run25, metric::EMPIRICAL_ALPHA),
        metric(&run81, metric::STEPS),
        run81.record.value_function[0],
        metric(&run81, metric::EMPIRICAL_ALPHA),
    );
    // The longer horizon sees more of the (positive) cost: V grows with T.
    assert!(run81.record.value_function[0] > run25.record.value_function[0]);
    let steps = (metric(&run25, metric::STEPS), metric(&run81, metric::STEPS));
    assert!((steps.0 - steps.1).abs() <= 3.0, "{steps:?}");
}

#[test]
fn untightened_controller_accepts_the_barrier_and_tightened_one_reports_infeasible() {
    let thesis = RegulationSettings::thesis();
    let axis = thesis.axes[0];
    let x0 = BARRIER_START;
    assert!((axis.stopping_position(x0[0], x0[2]) - 1.0).abs() < 1e-15);
    assert!(PlanarAdmissibleSet::THESIS_SECTION_4_5.contains(x0));
    assert!(!thesis.controller_set().contains(x0));
    // The tightened OCP has no solution from a state outside A_ε (s cannot decrease while
    // the axis still moves toward the wall).
    let ocp = thesis.double_integrator_ocp().unwrap();
    let mut sqp = Sqp::new(ocp, SqpSettings::default()).unwrap();
    let status = sqp.solve(&x0).unwrap().status;
    assert_eq!(status, SolveStatus::Infeasible);
    // Untightened, the run from the barrier state converges; between samples it may leave
    // A by at most ε = āτ²σ⁵/2.
    let untightened = RegulationSettings {
        tightening: Tightening::None,
        ..thesis
    };
    let run = run_reduced(&untightened, x0, RunLength::Short).unwrap();
    assert!(run.converged && run.record.status.iter().all(|s| s.is_solved()));
    assert!(metric(&run, metric::MARGIN_SAMPLES) > -1e-9);
    let between = metric(&run, metric::MARGIN_BETWEEN);
    assert!(
        between >= -axis.intersample_overshoot(TAU) - 1e-9,
        "{between}"
    );
    println!("untightened from the barrier: smallest margin between samples {between:e} m");
    assert!(run.record.value_function.windows(2).all(|v| v[1] < v[0]));
}

#[test]
fn clarabel_and_riccati_backends_agree() {
    let thesis = RegulationSettings::thesis();
    let x0 = INITIAL_CONDITIONS[2];
    let a =
        run_reduced_with::<RiccatiQp>(&thesis, x0, RunLength::Short, RiccatiSettings::default())
            .unwrap();
    let b =
        run_reduced_with::<ClarabelQp>(&thesis, x0, RunLength::Short, ClarabelSettings::default())
            .unwrap();
    assert_eq!(a.record.steps(), b.record.steps());
    for n in 0..a.record.steps() {
        for (p, q) in a.record.u(n).iter().zip(b.record.u(n)) {
            assert!((p - q).abs() < 1e-6, "step {n}: {p} vs {q}");
        }
        let (va, vb) = (a.record.value_function[n], b.record.value_function[n]);
        assert!(
            (va - vb).abs() <= 1e-7 * (1.0 + va),
            "step {n}: {va} vs {vb}"
        );
    }
}

#[test]
fn cases_cover_the_chapter_and_run() {
    let cases = cases();
    assert_eq!(cases.len(), 8);
    assert_eq!(
        cases.iter().filter(|c| c.scenario == SCENARIO).count(),
        6,
        "{cases:?}"
    );
    assert!(cases.iter().any(|c| c.label.contains("N = 81")));
    assert!(cases.iter().any(|c| c.label.contains("free orientation")));
    // The cases are the runs the other tests check; run one through the case interface.
    let run = cases[3].run(RunLength::Short).unwrap();
    assert_eq!(run.scenario, SCENARIO);
    assert_eq!(run.state_names, ["x1", "x2", "x4", "x5"]);
    check_thesis_claims(&run);
}

#[test]
fn margins_of_broken_states_are_nan_not_hidden() {
    let set = PlanarAdmissibleSet::THESIS_SECTION_4_5;
    assert!(plant::planar_margin(&set, [0.0, f64::NAN, 0.0, 0.0]).is_nan());
    assert!(plant::distance_to_boundary(&set, [0.0, 0.0, f64::INFINITY, 0.0]).is_nan());
    assert!((plant::planar_margin(&set, [0.2, -0.5, 0.0, 0.0]) - 0.5).abs() < 1e-15);
}
