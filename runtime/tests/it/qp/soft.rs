//! Soft constraints in both QP backends: the Riccati interior point eliminates each soft
//! side's slack inside its Newton system, clarabel carries the slacks as explicit
//! variables, so the two are independent solutions of the same soft QP.
//!
//! On the linear-quadratic model every constraint is linear, so the soft OCP is itself a
//! convex QP (with the penalty `z t + ½ Z t²` of each soft side): one SQP iteration solves
//! it, and the two backends must agree to their tolerances. The initial state lies outside
//! the state set, so the hard problem has no feasible point while the soft one does.

use crate::fixtures::Lq;
use nmpc_runtime::{
    BoundKind, ClarabelQp, Ocp, QpSolver, RiccatiQp, Side, SoftWeights, SolveStatus, Sqp,
    SqpSettings,
};

const N: usize = 10;
const X0: [f64; 3] = [1.5, -0.9, 0.8];

/// The LQ problem with `|u| ≤ 1` and `|x_i| ≤ 0.5` on `x_1..x_N`, the state bounds soft
/// with `weights` (hard if `None`).
fn problem(weights: Option<&SoftWeights>) -> Ocp<Lq> {
    let ocp = Ocp::new(Lq::default(), N)
        .unwrap()
        .control_bounds(&[-1.0; 2], &[1.0; 2])
        .unwrap()
        .state_bounds(&[-0.5; 3], &[0.5; 3])
        .unwrap();
    match weights {
        Some(w) => ocp.soft(BoundKind::State, w).unwrap(),
        None => ocp,
    }
}

/// Mixed weights: ℓ1 and quadratic, ℓ1 only, quadratic only, differing per side.
fn mixed() -> SoftWeights {
    SoftWeights {
        l1_lower: vec![2.0, 0.5, 0.0],
        l1_upper: vec![0.0, 3.0, 1.0],
        l2_lower: vec![10.0, 0.0, 4.0],
        l2_upper: vec![20.0, 0.0, 1.0],
    }
}

struct Result {
    status: SolveStatus,
    iterations: usize,
    w: Vec<f64>,
    bounds: Vec<Vec<f64>>,
    objective: f64,
    max_violation: f64,
}

fn solve<Q: QpSolver>(ocp: Ocp<Lq>) -> Result {
    let mut sqp =
        Sqp::<_, Q>::with_qp_settings(ocp, SqpSettings::default(), Default::default()).unwrap();
    let sol = sqp.solve(&X0).unwrap();
    Result {
        status: sol.status,
        iterations: sol.iterations,
        w: sol.variables().to_vec(),
        bounds: (0..=N)
            .map(|k| sol.multipliers.state_bounds(k).to_vec())
            .collect(),
        objective: sol.objective,
        max_violation: sol.max_violation,
    }
}

#[test]
fn riccati_and_clarabel_agree_on_a_soft_lq_problem() {
    let w = mixed();
    let r = solve::<RiccatiQp>(problem(Some(&w)));
    let c = solve::<ClarabelQp>(problem(Some(&w)));
    for s in [&r, &c] {
        assert_eq!(s.status, SolveStatus::Solved);
        assert_eq!(s.iterations, 1, "a convex QP takes one SQP iteration");
        assert!(
            s.max_violation > 0.1,
            "the state set is left: {}",
            s.max_violation
        );
    }
    for (i, (a, b)) in r.w.iter().zip(&c.w).enumerate() {
        assert!((a - b).abs() < 1e-7, "w[{i}]: {a} vs {b}");
    }
    assert!((r.objective - c.objective).abs() < 1e-7 * (1.0 + c.objective.abs()));
    for k in 1..=N {
        for i in 0..3 {
            let (a, b) = (r.bounds[k][i], c.bounds[k][i]);
            assert!((a - b).abs() < 1e-6, "ν_{k}[{i}]: {a} vs {b}");
        }
    }
    // The multipliers are clipped: |ν| ≤ z + Z t, with equality where the side is violated.
    let d = problem(None).dims();
    for k in 1..=N {
        for i in 0..3 {
            let x = r.w[d.x(k)][i];
            let nu = r.bounds[k][i];
            let (z, zz, t) = if nu >= 0.0 {
                (w.l1_upper[i], w.l2_upper[i], (x - 0.5).max(0.0))
            } else {
                (w.l1_lower[i], w.l2_lower[i], (-0.5 - x).max(0.0))
            };
            assert!(nu.abs() <= z + zz * t + 1e-6, "ν_{k}[{i}] = {nu}");
            if t > 1e-6 {
                assert!(
                    (nu.abs() - z - zz * t).abs() < 1e-6,
                    "ν_{k}[{i}] = {nu}, t = {t}"
                );
            }
        }
    }
}

#[test]
fn soft_bounds_solve_where_hard_bounds_are_infeasible() {
    // Hard: x_1 cannot re-enter |x| ≤ 0.5 from X0 with |u| ≤ 1.
    for status in [
        solve::<ClarabelQp>(problem(None)).status,
        solve::<RiccatiQp>(problem(None)).status,
    ] {
        assert_eq!(status, SolveStatus::Infeasible);
    }
    let w = SoftWeights::uniform(3, 100.0, 0.0);
    let ocp = problem(Some(&w));
    let mut sqp = Sqp::new(ocp, SqpSettings::default()).unwrap();
    let sol = sqp.solve(&X0).unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    // The violations are reported by stage, index and side, the largest first in size.
    let v = sol.violations();
    assert!(!v.is_empty());
    let largest = v.iter().map(|v| v.amount).fold(0.0, f64::max);
    assert_eq!(largest, sol.max_violation);
    assert!(v.iter().all(|v| v.kind == BoundKind::State && v.soft));
    let first = v.iter().find(|v| v.stage == 1 && v.index == 0).unwrap();
    assert_eq!(first.side, Side::Upper);
    let x1 = sol.x(1)[0];
    assert!((first.amount - (x1 - 0.5)).abs() < 1e-12);
}

#[test]
fn bad_soft_weights_are_errors() {
    let ocp = problem(None);
    let mut w = SoftWeights::uniform(3, 1.0, 1.0);
    w.l1_lower[1] = -1.0;
    assert!(ocp.clone().soft(BoundKind::State, &w).is_err());
    w.l1_lower[1] = f64::NAN;
    assert!(ocp.clone().soft(BoundKind::State, &w).is_err());
    let w = SoftWeights::uniform(3, 0.0, 0.0);
    assert!(ocp.clone().soft(BoundKind::State, &w).is_err());
    let w = SoftWeights::uniform(2, 1.0, 0.0);
    assert!(ocp.clone().soft(BoundKind::State, &w).is_err());
    assert!(ocp.clone().soft(BoundKind::Control, &w).is_err());
    let w = SoftWeights::uniform(3, 1.0, 0.0);
    assert!(ocp.clone().soft_at(BoundKind::State, 0, &w).is_err());
    assert!(ocp.clone().soft_at(BoundKind::State, N + 1, &w).is_err());
    assert!(ocp.soft_at(BoundKind::State, N, &w).is_ok());
}

#[test]
fn soft_weights_change_between_solves_but_not_which_sides_are_soft() {
    let mut sqp = Sqp::new(
        problem(Some(&SoftWeights::uniform(3, 100.0, 0.0))),
        SqpSettings::default(),
    )
    .unwrap();
    let total =
        |sol: &nmpc_runtime::Solution<'_>| sol.violations().iter().map(|v| v.amount).sum::<f64>();
    let expensive = total(&sqp.solve(&X0).unwrap());
    // Cheaper violations: the optimal trajectory leaves the state set further.
    sqp.set_soft(BoundKind::State, &SoftWeights::uniform(3, 0.1, 0.0))
        .unwrap();
    sqp.reset();
    let sol = sqp.solve(&X0).unwrap();
    assert_eq!(sol.status, SolveStatus::Solved);
    let cheap = total(&sol);
    assert!(cheap > expensive + 0.1, "{cheap} vs {expensive}");
    // Making a soft side hard changes the QP's structure: refused, nothing changes.
    assert!(sqp
        .set_soft(BoundKind::State, &SoftWeights::hard(3))
        .is_err());
    assert!(sqp
        .set_soft(BoundKind::State, &SoftWeights::uniform(3, -1.0, 0.0))
        .is_err());
    let again = total(&sqp.solve(&X0).unwrap());
    assert!((again - cheap).abs() < 1e-6);
}
