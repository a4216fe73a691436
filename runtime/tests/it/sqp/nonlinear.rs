//! Nonlinear constrained problems with independently known optima.
//!
//! 1. A manufactured solution: pick a trajectory `(x*, u*)` of the holonomic robot, the
//!    constraints that shall be active (a wheel speed, the nonlinear speed disk, the
//!    non-convex obstacle distance, a control bound, a state bound, the terminal
//!    constraint) with chosen multipliers of the right signs, and arbitrary dynamics
//!    multipliers; then choose the per-stage references `p_k` of the tracking cost
//!    `½W‖z − p‖²` so that the KKT conditions hold there. The derivatives in that
//!    construction come from dual numbers on the generic implementation (not from the
//!    fixture's hand-written kernels), and the Hessian of the Lagrangian is checked to be
//!    positive definite, so `(x*, u*)` is a strict local minimiser — the solver has to find
//!    it, its multipliers and its active set.
//! 2. The thesis' own figure: `V_2(x_0)/ℓ*(x_0)` of Table 3.1 for the holonomic robot.

// Index loops mirror the formulas they check.
#![allow(clippy::needless_range_loop)]

use crate::fixtures::generic::Generic;
use crate::fixtures::{Holonomic, Tracking};
use nalgebra::DVector;
use nmpc_runtime::{
    BoundKind, ClarabelQp, Model, Ocp, QpSolver, RiccatiQp, SoftWeights, SolveStatus, Sqp,
    SqpSettings,
};
use num_dual::{hessian, jacobian, Dual2DVec64, DualDVec64};

const N: usize = 5;

struct Manufactured {
    x: Vec<[f64; 3]>,
    u: Vec<[f64; 3]>,
    lambda: Vec<[f64; 3]>,
    path: Vec<[f64; 6]>,
    bounds: Vec<[f64; 6]>,
    terminal: f64,
    refs: Vec<[f64; 6]>,
    ocp: Ocp<Tracking>,
}

/// `∂f/∂z` and `∂g/∂z` of the generic implementation at `z`.
fn jacobians(m: &Tracking, z: &[f64; 6]) -> (Vec<f64>, Vec<f64>) {
    let zv = DVector::from_column_slice(z);
    let f = |z: DVector<DualDVec64>| {
        let v: Vec<DualDVec64> = z.iter().cloned().collect();
        DVector::from_vec(m.f(&v[..3], &v[3..], &[]))
    };
    let g = |z: DVector<DualDVec64>| {
        let v: Vec<DualDVec64> = z.iter().cloned().collect();
        DVector::from_vec(m.g(&v[..3], &v[3..], &[]))
    };
    (
        jacobian(f, &zv).1.as_slice().to_vec(),
        jacobian(g, &zv).1.as_slice().to_vec(),
    )
}

fn manufacture() -> Manufactured {
    let m = Tracking::new();
    let mut x = vec![[1.0, -0.5, 0.3]];
    let u: Vec<[f64; 3]> = (0..N)
        .map(|k| {
            let k = k as f64;
            [0.8 - 0.1 * k, 0.5 + 0.05 * k, 0.6 - 0.25 * k]
        })
        .collect();
    for k in 0..N {
        let mut next = [0.0; 3];
        m.dynamics(&x[k], &u[k], &[], 0.0, &mut next);
        x.push(next);
    }
    // λ_{k+1} for the dynamics of stage k (index 0 unused: λ_0 is free).
    let lambda: Vec<[f64; 3]> = (0..=N)
        .map(|k| {
            let k = k as f64;
            [0.1 * k.sin(), 0.1 * (2.0 * k).cos(), 0.05]
        })
        .collect();
    let mut path = vec![[0.0; 6]; N];
    let mut bounds = vec![[0.0; 6]; N + 1];
    path[0][1] = 0.6; // wheel 2 at its upper limit
    path[1][4] = 0.4; // speed disk at its upper limit
    path[2][5] = -0.3; // obstacle distance at its lower limit (non-convex side)
    bounds[2][5] = -0.5; // u3 at its lower bound at stage 2
    bounds[3][0] = 0.7; // x1 at its upper bound at stage 3
    let terminal = 0.25; // x1² + x2² at its upper limit

    // Bounds: active ones exactly at the solution, the others with slack (some absent).
    let z = |k: usize| [x[k][0], x[k][1], x[k][2], u[k][0], u[k][1], u[k][2]];
    let mut ocp = Ocp::new(m.clone(), N).unwrap();
    for k in 0..N {
        let mut g = [0.0; 6];
        m.path_constraints(&x[k], &u[k], &[], 0.0, &mut g);
        let mut lo = [f64::NEG_INFINITY; 6];
        let mut hi = [f64::INFINITY; 6];
        for j in 0..6 {
            if path[k][j] > 0.0 {
                hi[j] = g[j];
                lo[j] = g[j] - 1.0;
            } else if path[k][j] < 0.0 {
                lo[j] = g[j];
            } else if (j + k) % 3 != 0 {
                lo[j] = g[j] - 2.0;
                hi[j] = g[j] + 0.5;
            }
        }
        ocp = ocp.path_bounds_at(k, &lo, &hi).unwrap();
        let (mut lo, hi) = ([-5.0; 3], [5.0; 3]);
        for i in 0..3 {
            if bounds[k][3 + i] < 0.0 {
                lo[i] = u[k][i];
            }
        }
        ocp = ocp.control_bounds_at(k, &lo, &hi).unwrap();
    }
    for k in 1..=N {
        let (mut lo, mut hi) = (
            [-10.0, -10.0, f64::NEG_INFINITY],
            [10.0, 10.0, f64::INFINITY],
        );
        for i in 0..3 {
            if bounds[k][i] > 0.0 {
                hi[i] = x[k][i];
            }
            if bounds[k][i] < 0.0 {
                lo[i] = x[k][i];
            }
        }
        ocp = ocp.state_bounds_at(k, &lo, &hi).unwrap();
    }
    let gt = x[N][0] * x[N][0] + x[N][1] * x[N][1];
    ocp = ocp.terminal_bounds(&[f64::NEG_INFINITY], &[gt]).unwrap();

    // References from stationarity: W (z_k − p_k) = J_kᵀλ_{k+1} − [λ_k; 0] − G_kᵀν_k − ν_b,k.
    let mut refs = Vec::new();
    for k in 0..N {
        let zk = z(k);
        let (jf, jg) = jacobians(&m, &zk);
        let mut p = [0.0; 6];
        for c in 0..6 {
            let mut s = -bounds[k][c];
            for r in 0..3 {
                s += jf[r + 3 * c] * lambda[k + 1][r];
                if c < 3 && k > 0 {
                    s -= lambda[k][r] * if r == c { 1.0 } else { 0.0 };
                }
            }
            for r in 0..6 {
                s -= jg[r + 6 * c] * path[k][r];
            }
            p[c] = zk[c] - s / m.weight;
        }
        refs.push(p);
    }
    // Terminal: W_T (x_N − p_N) = −λ_N − G_Tᵀν_T − ν_b,N with G_T = (2x1, 2x2, 0).
    let xn = x[N];
    let gt_grad = [2.0 * xn[0], 2.0 * xn[1], 0.0];
    let mut pn = [0.0; 6];
    for i in 0..3 {
        pn[i] = xn[i] + (lambda[N][i] + gt_grad[i] * terminal + bounds[N][i]) / m.terminal_weight;
    }
    refs.push(pn);
    for (k, p) in refs.iter().enumerate() {
        ocp.set_stage_params(k, p).unwrap();
    }
    Manufactured {
        x,
        u,
        lambda,
        path,
        bounds,
        terminal,
        refs,
        ocp,
    }
}

#[test]
fn manufactured_solution_is_a_strict_local_minimiser() {
    // Second-order sufficiency: the Hessian of the Lagrangian is positive definite on
    // every stage block, so it is on the critical cone.
    let s = manufacture();
    let m = Tracking::new();
    for k in 0..N {
        let z = DVector::from_iterator(6, s.x[k].iter().chain(&s.u[k]).copied());
        let (lam, nu, p) = (s.lambda[k + 1], s.path[k], s.refs[k]);
        let (_, _, h) = hessian(
            |z: DVector<Dual2DVec64>| {
                let v: Vec<Dual2DVec64> = z.iter().cloned().collect();
                let mut l = m.l(&v[..3], &v[3..], &p);
                for (f, l_i) in m.f(&v[..3], &v[3..], &p).into_iter().zip(lam) {
                    l -= f * l_i;
                }
                for (g, n_i) in m.g(&v[..3], &v[3..], &p).into_iter().zip(nu) {
                    l += g * n_i;
                }
                l
            },
            &z,
        );
        let min = h.symmetric_eigen().eigenvalues.min();
        assert!(min > 1.0, "stage {k}: smallest eigenvalue {min}");
    }
    let _ = (s.terminal, s.bounds);
}

#[test]
fn sqp_finds_the_manufactured_optimum_and_its_active_set() {
    manufactured_optimum::<ClarabelQp>();
    manufactured_optimum::<RiccatiQp>();
}

fn manufactured_optimum<Q: QpSolver>() {
    let s = manufacture();
    let mut sqp =
        Sqp::<_, Q>::with_qp_settings(s.ocp, SqpSettings::default(), Default::default()).unwrap();
    let sol = sqp.solve(&s.x[0]).unwrap();
    assert_eq!(sol.status, SolveStatus::Solved, "{:?}", sol.residuals);
    assert!(sol.iterations <= 15, "{} iterations", sol.iterations);
    for k in 0..=N {
        for i in 0..3 {
            assert!(
                (sol.x(k)[i] - s.x[k][i]).abs() < 1e-7,
                "x_{k}[{i}]: {} vs {}",
                sol.x(k)[i],
                s.x[k][i]
            );
        }
    }
    for k in 0..N {
        for i in 0..3 {
            assert!((sol.u(k)[i] - s.u[k][i]).abs() < 1e-7, "u_{k}[{i}]");
        }
    }
    let mu = &sol.multipliers;
    for k in 0..N {
        for i in 0..3 {
            assert!(
                (mu.dynamics(k)[i] - s.lambda[k + 1][i]).abs() < 1e-6,
                "λ_{}[{i}]",
                k + 1
            );
        }
        for j in 0..6 {
            assert!(
                (mu.path(k)[j] - s.path[k][j]).abs() < 1e-6,
                "ν_path,{k}[{j}]: {}",
                mu.path(k)[j]
            );
        }
        for i in 0..3 {
            assert!((mu.control_bounds(k)[i] - s.bounds[k][3 + i]).abs() < 1e-6);
        }
    }
    for k in 1..=N {
        for i in 0..3 {
            assert!(
                (mu.state_bounds(k)[i] - s.bounds[k][i]).abs() < 1e-6,
                "ν_x,{k}[{i}]"
            );
        }
    }
    assert!((mu.terminal()[0] - s.terminal).abs() < 1e-6);
    assert!(sol.residuals.stationarity < 1e-6 && sol.residuals.complementarity < 1e-6);
}

/// Exact penalty: with every state bound, path and terminal constraint soft, ℓ1 weights
/// above the largest multiplier of the hard problem (and any quadratic weight) leave the
/// manufactured optimum, its active set and its multipliers unchanged, in both backends.
#[test]
fn exact_soft_penalty_keeps_the_manufactured_optimum() {
    for l2 in [0.0, 10.0] {
        exact_penalty::<ClarabelQp>(l2);
        exact_penalty::<RiccatiQp>(l2);
    }
}

fn exact_penalty<Q: QpSolver>(l2: f64) {
    let mut s = manufacture();
    let largest = s
        .path
        .iter()
        .flatten()
        .chain(s.bounds.iter().flatten())
        .chain([&s.terminal])
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let z = 2.0 * largest + 1.0;
    s.ocp
        .set_soft(BoundKind::State, &SoftWeights::uniform(3, z, l2))
        .unwrap();
    s.ocp
        .set_soft(BoundKind::Path, &SoftWeights::uniform(6, z, l2))
        .unwrap();
    s.ocp
        .set_soft(BoundKind::Terminal, &SoftWeights::uniform(1, z, l2))
        .unwrap();
    let mut sqp =
        Sqp::<_, Q>::with_qp_settings(s.ocp, SqpSettings::default(), Default::default()).unwrap();
    let sol = sqp.solve(&s.x[0]).unwrap();
    assert_eq!(sol.status, SolveStatus::Solved, "{:?}", sol.residuals);
    assert!(sol.max_violation < 1e-7, "{}", sol.max_violation);
    assert!(sol.violations().is_empty());
    for k in 0..=N {
        for i in 0..3 {
            assert!((sol.x(k)[i] - s.x[k][i]).abs() < 1e-7, "x_{k}[{i}]");
        }
    }
    for k in 0..N {
        for i in 0..3 {
            assert!((sol.u(k)[i] - s.u[k][i]).abs() < 1e-7, "u_{k}[{i}]");
        }
    }
    let mu = &sol.multipliers;
    for k in 0..N {
        for j in 0..6 {
            assert!(
                (mu.path(k)[j] - s.path[k][j]).abs() < 1e-6,
                "ν_path,{k}[{j}]"
            );
        }
    }
    for k in 1..=N {
        for i in 0..3 {
            assert!(
                (mu.state_bounds(k)[i] - s.bounds[k][i]).abs() < 1e-6,
                "ν_x,{k}[{i}]"
            );
        }
    }
    assert!((mu.terminal()[0] - s.terminal).abs() < 1e-6);
    // The objective includes no penalty: nothing is violated.
    let mut hard = manufacture();
    let mut sqp = Sqp::new(
        core::mem::replace(&mut hard.ocp, Ocp::new(Tracking::new(), N).unwrap()),
        SqpSettings::default(),
    )
    .unwrap();
    let hard_objective = sqp.solve(&s.x[0]).unwrap().objective;
    assert!((sol.objective - hard_objective).abs() < 1e-8 * (1.0 + hard_objective.abs()));
}

#[test]
fn cost_only_hessian_converges_to_the_same_optimum() {
    let s = manufacture();
    let settings = SqpSettings {
        hessian: nmpc_runtime::HessianApproximation::CostOnly,
        max_iter: 200,
        ..SqpSettings::default()
    };
    let mut sqp = Sqp::new(s.ocp, settings).unwrap();
    let sol = sqp.solve(&s.x[0]).unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    for k in 0..N {
        for i in 0..3 {
            assert!((sol.u(k)[i] - s.u[k][i]).abs() < 1e-5);
        }
    }
}

/// `V_2(x_0) − ℓ*(x_0) = min_u λ‖u‖² + ‖f(x_0, u)‖²` (with `u_1 = 0` optimal, since the
/// last control only moves the uncosted `x_2`) by a derivative-free search: a grid over the
/// wheel-speed polytope `|u1| + |u2| + (a+b)|u3| ≤ r ū_w`, refined by a compass search
/// whose trial points are scaled back onto the polytope. Uses the thesis' original form of
/// the dynamics (quotients by `u3`).
fn brute_force_second_stage_cost(x0: [f64; 3]) -> f64 {
    let (tau, lam, l, rmax) = (0.025, 0.05, 0.223 + 0.205, 0.127 * 12.0);
    let phi = |u: [f64; 3]| {
        let (a, w) = (x0[2], u[2]);
        let (sd, cd) = if w.abs() < 1e-12 {
            (tau * a.cos(), -tau * a.sin())
        } else {
            (
                ((a + tau * w).sin() - a.sin()) / w,
                ((a + tau * w).cos() - a.cos()) / w,
            )
        };
        let x1 = [
            x0[0] + sd * u[0] + cd * u[1],
            x0[1] - cd * u[0] + sd * u[1],
            a + tau * w,
        ];
        lam * u.iter().map(|v| v * v).sum::<f64>() + x1.iter().map(|v| v * v).sum::<f64>()
    };
    let project = |u: [f64; 3]| {
        let norm = u[0].abs() + u[1].abs() + l * u[2].abs();
        if norm > rmax {
            u.map(|v| v * rmax / norm)
        } else {
            u
        }
    };
    let n = 20;
    let (mut best, mut arg) = (f64::INFINITY, [0.0; 3]);
    for i in -n..=n {
        for j in -n..=n {
            for k in -n..=n {
                let u = [
                    rmax * i as f64 / n as f64,
                    rmax * j as f64 / n as f64,
                    rmax / l * k as f64 / n as f64,
                ];
                if u[0].abs() + u[1].abs() + l * u[2].abs() <= rmax {
                    let v = phi(u);
                    if v < best {
                        (best, arg) = (v, u);
                    }
                }
            }
        }
    }
    let mut step = rmax / n as f64;
    while step > 1e-11 {
        let mut improved = false;
        let mut moves = Vec::new();
        for d in 0..3 {
            for s in [-1.0, 1.0] {
                let mut m = [0.0; 3];
                m[d] = s * step;
                moves.push(m);
                for e in 0..3 {
                    if e != d {
                        let mut m2 = m;
                        m2[e] = -s * step * if arg[d] * arg[e] >= 0.0 { 1.0 } else { -1.0 };
                        moves.push(m2);
                    }
                }
            }
        }
        for m in moves {
            let t = project([arg[0] + m[0], arg[1] + m[1], arg[2] + m[2] / l]);
            let v = phi(t);
            if v < best - 1e-15 {
                (best, arg, improved) = (v, t, true);
            }
        }
        if !improved {
            step *= 0.5;
        }
    }
    best
}

/// Thesis Table 3.1: `V_2(x_0)/ℓ*(x_0)` with `ℓ*(x_0) = min_u ℓ(x_0, u) = ‖x_0‖²_Q`, for
/// the holonomic robot with `N = 2`, `τ = 0.025`, `λ = 0.05`, wheel limits and
/// `X = [−2, 2]² × [−π, π]`. The axis initial states reproduce the thesis' 1.9877; for the
/// diagonal ones the exact model gives 1.98927 (confirmed by the brute-force search),
/// not the 1.9887 printed in the table, so those are checked against the search only.
#[test]
fn holonomic_value_function_matches_thesis_table_3_1() {
    table_3_1::<ClarabelQp>();
    table_3_1::<RiccatiQp>();
}

fn table_3_1<Q: QpSolver>() {
    let model = Holonomic::thesis();
    let lim = Holonomic::WHEEL_LIMIT;
    let pi = std::f64::consts::PI;
    let ocp = Ocp::new(model, 2)
        .unwrap()
        .state_bounds(&[-2.0, -2.0, -pi], &[2.0, 2.0, pi])
        .unwrap()
        .path_bounds(&[-lim; 4], &[lim; 4])
        .unwrap();
    let mut sqp =
        Sqp::<_, Q>::with_qp_settings(ocp, SqpSettings::default(), Default::default()).unwrap();
    for (x0, thesis) in [
        ([0.0, 2.0, pi], Some(1.9877)),
        ([-2.0, 0.0, pi], Some(1.9877)),
        ([2.0, 2.0, pi], None),
        ([-2.0, 2.0, pi], None),
    ] {
        sqp.reset();
        let sol = sqp.solve(&x0).unwrap();
        assert_eq!(sol.status, SolveStatus::Solved);
        let l_star: f64 = x0.iter().map(|v| v * v).sum();
        let ratio = sol.objective / l_star;
        let search = (l_star + brute_force_second_stage_cost(x0)) / l_star;
        assert!(
            (ratio - search).abs() < 1e-8,
            "x0 = {x0:?}: {ratio} vs search {search}"
        );
        if let Some(t) = thesis {
            assert!(
                (ratio - t).abs() < 5e-5,
                "x0 = {x0:?}: V_2/ℓ* = {ratio}, thesis {t}"
            );
        }
    }
}
