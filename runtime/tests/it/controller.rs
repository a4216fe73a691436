//! The model-independent [`Controller`]: its control against the closed-form finite-horizon
//! LQR feedback, its errors for bad set-up and input, and (in `sqp::allocations`) its
//! allocation-free step.

use nalgebra::{DMatrix, DVector};
use nmpc_runtime::{
    BoundKind, Controller, ControllerConfig, ControllerError, Ocp, OcpError, RiccatiQp, Side,
    SoftConstraints, SoftWeights, SolveError, SolveStatus, Sqp, SqpSettings,
};

use crate::fixtures::{Holonomic, Lq};

/// `u*(0) = −K₀ x` of the unconstrained problem `min Σ_{k<N} xᵀQx + uᵀRu + x_NᵀPx_N`,
/// `x⁺ = Ax + Bu`, by the backward Riccati recursion `P_N = P`,
/// `K_k = (R + BᵀP_{k+1}B)⁻¹ BᵀP_{k+1}A`, `P_k = Q + AᵀP_{k+1}(A − BK_k)`.
fn lqr_first_control(m: &Lq, horizon: usize, x: &[f64]) -> DVector<f64> {
    let a = DMatrix::from_fn(3, 3, |i, j| m.a[i][j]);
    let b = DMatrix::from_fn(3, 2, |i, j| m.b[i][j]);
    let q = DMatrix::from_fn(3, 3, |i, j| m.q[i][j]);
    let r = DMatrix::from_diagonal(&DVector::from_column_slice(&m.r));
    let mut p = DMatrix::from_fn(3, 3, |i, j| m.p[i][j]);
    let mut k = DMatrix::zeros(2, 3);
    for _ in 0..horizon {
        let s = &r + b.transpose() * &p * &b;
        k = s.lu().solve(&(b.transpose() * &p * &a)).unwrap();
        p = &q + a.transpose() * &p * (&a - &b * &k);
    }
    -k * DVector::from_column_slice(x)
}

fn config(horizon: usize) -> ControllerConfig {
    ControllerConfig {
        params: Some(vec![0.0; 3]),
        solver: SqpSettings {
            tol_stationarity: 1e-12,
            ..SqpSettings::default()
        },
        ..ControllerConfig::new(horizon, 0.1)
    }
}

#[test]
fn the_unconstrained_control_is_the_lqr_feedback() {
    let m = Lq::default();
    let mut controller = Controller::<Lq, RiccatiQp>::new(m.clone(), &config(12)).unwrap();
    let mut u = [0.0; 2];
    for x in [[1.0, -0.5, 2.0], [0.3, 0.2, -0.1], [-4.0, 1.0, 0.5]] {
        let report = controller.step(&x, &[0.0; 3], &mut u).unwrap();
        assert_eq!(report.status, SolveStatus::Solved);
        assert!(report.iterations >= 1 && report.residuals.stationarity <= 1e-12);
        let want = lqr_first_control(&m, 12, &x);
        for i in 0..2 {
            assert!(
                (u[i] - want[i]).abs() <= 1e-9 * (1.0 + want[i].abs()),
                "x = {x:?}: u = {u:?}, LQR {want}"
            );
        }
    }
}

#[test]
fn a_control_bound_clips_the_first_control_and_holds() {
    let m = Lq::default();
    let mut cfg = config(12);
    cfg.bounds.control_lower = Some(vec![-0.2; 2]);
    cfg.bounds.control_upper = Some(vec![0.2; 2]);
    let mut controller = Controller::<Lq, RiccatiQp>::new(m.clone(), &cfg).unwrap();
    let x = [-4.0, 1.0, 0.5];
    let mut u = [0.0; 2];
    let report = controller.step(&x, &[0.0; 3], &mut u).unwrap();
    assert_eq!(report.status, SolveStatus::Solved);
    // The unconstrained feedback is far outside the box; the bounded one is inside it.
    let free = lqr_first_control(&m, 12, &x);
    assert!(free.iter().any(|v| v.abs() > 0.2), "{free}");
    assert!(u.iter().all(|v| v.abs() <= 0.2 + 1e-8), "{u:?}");
    assert!(u.iter().any(|v| (v.abs() - 0.2).abs() <= 1e-8), "{u:?}");
}

#[test]
fn bad_set_up_and_input_are_errors_and_leave_the_control_alone() {
    let m = Lq::default();
    // Set-up: zero horizon, bounds of the wrong length, a bad setting.
    assert!(matches!(
        Controller::<Lq, RiccatiQp>::new(m.clone(), &config(0)),
        Err(ControllerError::Ocp(_))
    ));
    let mut cfg = config(5);
    cfg.bounds.state_lower = Some(vec![-1.0; 2]);
    assert!(matches!(
        Controller::<Lq, RiccatiQp>::new(m.clone(), &cfg),
        Err(ControllerError::Ocp(_))
    ));
    let mut cfg = config(5);
    cfg.solver.backtrack = 2.0;
    assert!(matches!(
        Controller::<Lq, RiccatiQp>::new(m.clone(), &cfg),
        Err(ControllerError::Setup(_))
    ));

    // Input: every error leaves u as it was.
    let mut controller = Controller::<Lq, RiccatiQp>::new(m, &config(5)).unwrap();
    let mut u = [7.0; 2];
    let e = controller.step(&[1.0, 2.0], &[0.0; 3], &mut u).unwrap_err();
    assert!(matches!(
        e,
        ControllerError::Solve(SolveError::InitialStateLength {
            expected: 3,
            got: 2
        })
    ));
    let e = controller
        .step(&[1.0, f64::NAN, 0.0], &[0.0; 3], &mut u)
        .unwrap_err();
    assert!(matches!(e, ControllerError::Solve(_)), "{e}");
    let e = controller.step(&[1.0; 3], &[0.0; 2], &mut u).unwrap_err();
    assert!(matches!(e, ControllerError::Ocp(_)), "{e}");
    let e = controller
        .step(&[1.0; 3], &[0.0, f64::INFINITY, 0.0], &mut u)
        .unwrap_err();
    assert!(
        matches!(e, ControllerError::Ocp(OcpError::NotFinite { .. })),
        "{e}"
    );
    let e = controller
        .step(&[1.0; 3], &[0.0; 3], &mut [0.0; 3])
        .unwrap_err();
    assert_eq!(
        e,
        ControllerError::ControlLength {
            expected: 2,
            got: 3
        }
    );
    assert!(e.to_string().contains("needs 2 entries"), "{e}");
    assert_eq!(u, [7.0; 2]);
    // And the controller still works afterwards.
    let report = controller.step(&[1.0; 3], &[0.0; 3], &mut u).unwrap();
    assert_eq!(report.status, SolveStatus::Solved);
}

#[test]
fn reset_makes_the_next_step_start_cold() {
    // A nonlinear problem, so that a warm start changes the iterates.
    let m = Holonomic::thesis();
    let lim = Holonomic::WHEEL_LIMIT;
    let mut cfg = ControllerConfig::new(10, 0.1);
    cfg.bounds.path_lower = Some(vec![-lim; 4]);
    cfg.bounds.path_upper = Some(vec![lim; 4]);
    let mut controller = Controller::<Holonomic, RiccatiQp>::new(m, &cfg).unwrap();
    let x = [1.0, -0.6, 1.5];
    let mut first = [0.0; 3];
    let cold = controller.step(&x, &[], &mut first).unwrap();
    assert_eq!(cold.status, SolveStatus::Solved);
    // Without a reset the same measurement starts from the shifted solution …
    let mut u = [0.0; 3];
    let warm = controller.step(&x, &[], &mut u).unwrap();
    assert!(
        warm.iterations != cold.iterations || u != first,
        "a warm start that changes nothing cannot show a reset"
    );
    // … with one, the step repeats the first exactly.
    controller.reset();
    let again = controller.step(&x, &[], &mut u).unwrap();
    assert_eq!(again.iterations, cold.iterations);
    assert_eq!(u, first);
}

/// The holonomic robot (N = 10, hard wheel-speed limits: at most ~0.15 m per interval) in
/// the corridor `|x₁|, |x₂| ≤ 1`, soft (ℓ1 weight 100, quadratic 10) or hard.
fn corridor_config(soft: bool) -> ControllerConfig {
    let lim = Holonomic::WHEEL_LIMIT;
    let mut cfg = ControllerConfig::new(10, 0.1);
    cfg.bounds.state_lower = Some(vec![-1.0, -1.0, f64::NEG_INFINITY]);
    cfg.bounds.state_upper = Some(vec![1.0, 1.0, f64::INFINITY]);
    cfg.bounds.path_lower = Some(vec![-lim; 4]);
    cfg.bounds.path_upper = Some(vec![lim; 4]);
    if soft {
        cfg.soft = SoftConstraints {
            state: Some(SoftWeights::uniform(3, 100.0, 10.0)),
            ..SoftConstraints::default()
        };
    }
    cfg
}

#[test]
fn a_step_reports_the_violations_of_the_solvers_solution() {
    let m = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    // The oracle: the solver on the same problem, without the controller.
    let lim = Holonomic::WHEEL_LIMIT;
    let ocp = Ocp::new(m.clone(), 10)
        .unwrap()
        .state_bounds(&[-1.0, -1.0, f64::NEG_INFINITY], &[1.0, 1.0, f64::INFINITY])
        .unwrap()
        .path_bounds(&[-lim; 4], &[lim; 4])
        .unwrap()
        .soft(BoundKind::State, &SoftWeights::uniform(3, 100.0, 10.0))
        .unwrap();
    let mut sqp: Sqp<_, RiccatiQp> =
        Sqp::with_qp_settings(ocp, SqpSettings::default(), Default::default()).unwrap();
    let mut soft = Controller::<_, RiccatiQp>::new(m.clone(), &corridor_config(true)).unwrap();
    let mut hard = Controller::<_, RiccatiQp>::new(m, &corridor_config(false)).unwrap();
    assert!(
        soft.violations().is_empty(),
        "nothing before the first step"
    );
    let mut u = [0.0; 3];
    // x₁ = 1.4 is 0.4 outside the corridor: x_1 cannot be back inside.
    let x = [1.4, -0.5, 0.3];
    let report = soft.step(&x, &[], &mut u).unwrap();
    let sol = sqp.solve(&x).unwrap();
    assert_eq!(report.status, SolveStatus::Solved);
    assert_eq!(report.status, sol.status);
    assert_eq!(report.max_violation, sol.max_violation);
    assert_eq!(soft.violations(), sol.violations());
    assert!(report.max_violation > 0.4 - 0.15, "{report:?}");
    assert_eq!(report.violations, sol.violations().len());
    assert_eq!(report.soft_violations, report.violations);
    let first = soft.violations()[0];
    assert_eq!(
        (first.kind, first.stage, first.index, first.side, first.soft),
        (BoundKind::State, 1, 0, Side::Upper, true)
    );
    let largest = soft
        .violations()
        .iter()
        .map(|v| v.amount)
        .fold(0.0, f64::max);
    assert_eq!(largest, report.max_violation);
    // With hard bounds the same state makes the QP infeasible, and no side is soft.
    let report = hard.step(&x, &[], &mut u).unwrap();
    assert_eq!(report.status, SolveStatus::Infeasible);
    assert_eq!(report.soft_violations, 0);
    assert_eq!(report.violations, hard.violations().len());
    assert!(hard.violations().iter().all(|v| !v.soft));
    // Inside the corridor nothing is violated; a reset forgets the list.
    let report = soft.step(&[0.5, -0.5, 0.3], &[], &mut u).unwrap();
    assert_eq!(report.status, SolveStatus::Solved);
    assert_eq!((report.violations, report.soft_violations), (0, 0));
    assert!(report.max_violation <= 1e-6, "{report:?}");
    soft.step(&x, &[], &mut u).unwrap();
    assert!(!soft.violations().is_empty());
    soft.reset();
    assert!(soft.violations().is_empty());
}

#[test]
fn status_codes_are_the_positions_in_the_list_of_all_statuses() {
    for (i, s) in SolveStatus::ALL.iter().enumerate() {
        assert_eq!(s.code(), i as i32, "{s}");
    }
    let mut names: Vec<String> = SolveStatus::ALL.iter().map(|s| s.to_string()).collect();
    names.sort();
    names.dedup();
    assert_eq!(names.len(), SolveStatus::ALL.len());
}

#[test]
fn bounds_change_at_run_time_within_the_structure_fixed_at_set_up() {
    let m = Lq::default();
    let mut cfg = config(12);
    cfg.bounds.control_lower = Some(vec![-1e3; 2]);
    cfg.bounds.control_upper = Some(vec![1e3; 2]);
    let mut controller = Controller::<Lq, RiccatiQp>::new(m.clone(), &cfg).unwrap();
    let x = [-4.0, 1.0, 0.5];
    let mut u = [0.0; 2];
    // Loose bounds: the LQR feedback.
    controller.step(&x, &[0.0; 3], &mut u).unwrap();
    let free = lqr_first_control(&m, 12, &x);
    assert!((u[0] - free[0]).abs() < 1e-8 && (u[1] - free[1]).abs() < 1e-8);
    // Tight bounds: the first control is clipped and some bound is active, like a
    // controller built with them from the start.
    controller
        .set_bounds(BoundKind::Control, &[-0.2; 2], &[0.2; 2])
        .unwrap();
    controller.step(&x, &[0.0; 3], &mut u).unwrap();
    let mut tight = cfg.clone();
    tight.bounds.control_lower = Some(vec![-0.2; 2]);
    tight.bounds.control_upper = Some(vec![0.2; 2]);
    let mut fresh = Controller::<Lq, RiccatiQp>::new(m, &tight).unwrap();
    let mut want = [0.0; 2];
    fresh.step(&x, &[0.0; 3], &mut want).unwrap();
    assert!(u.iter().all(|v| v.abs() <= 0.2 + 1e-8), "{u:?}");
    assert!(
        (u[0] - want[0]).abs() < 1e-7 && (u[1] - want[1]).abs() < 1e-7,
        "{u:?} vs {want:?}"
    );
    // A finite bound cannot become infinite, nor an absent one finite.
    let e = controller
        .set_bounds(BoundKind::Control, &[-0.2, f64::NEG_INFINITY], &[0.2; 2])
        .unwrap_err();
    assert_eq!(
        e,
        ControllerError::Ocp(OcpError::BoundStructure {
            what: "control bounds",
            index: 1
        })
    );
    assert!(
        e.to_string().contains("fixed when the solver is built"),
        "{e}"
    );
    let e = controller
        .set_bounds(BoundKind::State, &[-1.0; 3], &[1.0; 3])
        .unwrap_err();
    assert!(
        matches!(e, ControllerError::Ocp(OcpError::BoundStructure { .. })),
        "{e}"
    );
    // Bad values are refused as a whole: nothing changes.
    let e = controller
        .set_bounds(BoundKind::Control, &[-0.1, f64::NAN], &[0.1; 2])
        .unwrap_err();
    assert!(
        matches!(e, ControllerError::Ocp(OcpError::NotFinite { .. })),
        "{e}"
    );
    let e = controller
        .set_bounds(BoundKind::Control, &[-0.1, 0.3], &[0.1, 0.2])
        .unwrap_err();
    assert!(
        matches!(
            e,
            ControllerError::Ocp(OcpError::EmptyInterval { index: 1, .. })
        ),
        "{e}"
    );
    let (lo, hi) = controller.solver().ocp().control_bounds_of(3);
    assert_eq!((lo, hi), (&[-0.2, -0.2][..], &[0.2, 0.2][..]));
    let e = controller
        .set_bounds(BoundKind::Control, &[-0.1], &[0.1])
        .unwrap_err();
    assert!(
        matches!(e, ControllerError::Ocp(OcpError::Length { .. })),
        "{e}"
    );
}

/// `u*(0)` of the unconstrained tracking problem `min Σ_{k<N} (x_k − p_k)ᵀQ(x_k − p_k) +
/// u_kᵀRu_k + (x_N − p_N)ᵀP(x_N − p_N)`, `x⁺ = Ax + Bu`, condensed: `x_k = A^k x_0 +
/// Σ_{j<k} A^{k−1−j} B u_j = c_k + G_k U`, so the cost is a quadratic in `U` whose
/// minimiser solves `(Σ G_kᵀ W_k G_k + blkdiag R) U = −Σ G_kᵀ W_k (c_k − p_k)`.
fn condensed_tracking_first_control(m: &Lq, refs: &[[f64; 3]], x0: &[f64]) -> DVector<f64> {
    let n = refs.len() - 1;
    let a = DMatrix::from_fn(3, 3, |i, j| m.a[i][j]);
    let b = DMatrix::from_fn(3, 2, |i, j| m.b[i][j]);
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    let mut g = DVector::<f64>::zeros(2 * n);
    for k in 0..n {
        for i in 0..2 {
            h[(2 * k + i, 2 * k + i)] += 2.0 * m.r[i];
        }
    }
    let mut c = DVector::from_column_slice(x0);
    let mut gk = DMatrix::<f64>::zeros(3, 2 * n);
    for (k, p) in refs.iter().enumerate() {
        let w = if k < n {
            DMatrix::from_fn(3, 3, |i, j| m.q[i][j])
        } else {
            DMatrix::from_fn(3, 3, |i, j| m.p[i][j])
        };
        let e = &c - DVector::from_column_slice(p);
        h += 2.0 * gk.transpose() * &w * &gk;
        g += 2.0 * gk.transpose() * &w * e;
        if k < n {
            c = &a * c;
            gk = &a * gk;
            gk.view_mut((0, 2 * k), (3, 2)).copy_from(&b);
        }
    }
    let u = h.lu().solve(&(-g)).unwrap();
    u.rows(0, 2).into_owned()
}

#[test]
fn stage_parameters_set_a_reference_that_moves_along_the_horizon() {
    let m = Lq::default();
    let horizon = 8;
    let mut controller = Controller::<Lq, RiccatiQp>::new(m.clone(), &config(horizon)).unwrap();
    // A reference that moves: p_k = (0.1 k, −0.05 k, sin k).
    let refs: Vec<[f64; 3]> = (0..=horizon)
        .map(|k| {
            let k = k as f64;
            [0.1 * k, -0.05 * k, k.sin()]
        })
        .collect();
    let flat: Vec<f64> = refs.iter().flatten().copied().collect();
    let x = [0.3, -0.2, 0.1];
    let mut u = [0.0; 2];
    let report = controller
        .step_with_stage_params(&x, &flat, &mut u)
        .unwrap();
    assert_eq!(report.status, SolveStatus::Solved);
    let want = condensed_tracking_first_control(&m, &refs, &x);
    for i in 0..2 {
        assert!((u[i] - want[i]).abs() < 1e-8, "{u:?} vs {want}");
    }
    // A constant reference is not the same problem (the test can fail).
    let constant = condensed_tracking_first_control(&m, &vec![[0.0; 3]; horizon + 1], &x);
    assert!((constant[0] - want[0]).abs() > 1e-3);

    // Bad input changes nothing: the next step solves the same problem as before.
    let mut unchanged = [7.0; 2];
    assert_eq!(
        controller.step_with_stage_params(&x, &flat[1..], &mut unchanged),
        Err(ControllerError::StageParamsLength {
            expected: 3 * (horizon + 1),
            got: 3 * (horizon + 1) - 1
        })
    );
    let mut poisoned = flat.clone();
    poisoned[7] = f64::NAN;
    assert!(matches!(
        controller.step_with_stage_params(&x, &poisoned, &mut unchanged),
        Err(ControllerError::Ocp(OcpError::NotFinite { index: 7, .. }))
    ));
    assert_eq!(unchanged, [7.0; 2]);
    let mut again = [0.0; 2];
    controller
        .step_with_stage_params(&x, &flat, &mut again)
        .unwrap();
    assert!((again[0] - u[0]).abs() < 1e-10 && (again[1] - u[1]).abs() < 1e-10);
}
