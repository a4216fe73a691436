//! A disturbed closed loop with soft state bounds: the holonomic robot regulated to the
//! origin inside the corridor `|x₁|, |x₂| ≤ 1` (hard wheel-speed limits, so it moves at
//! most ~0.15 m per interval) is pushed to `x₁ = 1.4` at one sample. With hard state bounds
//! no control brings `x₁` back into the corridor in one interval, the QP is infeasible and
//! the controller has nothing to apply; with soft bounds it keeps solving, reports the
//! violation, and returns into the corridor.

use crate::fixtures::Holonomic;
use nmpc_runtime::{
    BoundKind, ClarabelQp, Model, Ocp, QpSolver, RiccatiQp, Side, SoftWeights, SolveStatus, Sqp,
    SqpSettings,
};

const KICK: usize = 3;

fn corridor<Q: QpSolver>(soft: bool) -> Sqp<Holonomic, Q> {
    let lim = Holonomic::WHEEL_LIMIT;
    let model = Holonomic::new(0.1, [1.0; 3], [0.05; 3], 0.127, 0.223, 0.205);
    let mut ocp = Ocp::new(model, 10)
        .unwrap()
        .state_bounds(&[-1.0, -1.0, f64::NEG_INFINITY], &[1.0, 1.0, f64::INFINITY])
        .unwrap()
        .path_bounds(&[-lim; 4], &[lim; 4])
        .unwrap();
    if soft {
        ocp = ocp
            .soft(BoundKind::State, &SoftWeights::uniform(3, 100.0, 10.0))
            .unwrap();
    }
    Sqp::with_qp_settings(ocp, SqpSettings::default(), Default::default()).unwrap()
}

/// Runs 15 steps from `(0.8, −0.5, 0.3)` with `x₁ = 1.4` set at step `KICK`; returns the
/// statuses, the states and, per step, the violations reported as
/// `(stage, index, side, soft)`.
#[allow(clippy::type_complexity)]
fn run<Q: QpSolver>(
    sqp: &mut Sqp<Holonomic, Q>,
) -> (
    Vec<SolveStatus>,
    Vec<[f64; 3]>,
    Vec<Vec<(usize, usize, Side, bool)>>,
) {
    let model = sqp.ocp().model().clone();
    let mut x = [0.8, -0.5, 0.3];
    let (mut statuses, mut states, mut violations) = (Vec::new(), Vec::new(), Vec::new());
    for n in 0..15 {
        if n == KICK {
            x[0] = 1.4;
        }
        states.push(x);
        let sol = sqp.solve(&x).unwrap();
        statuses.push(sol.status);
        violations.push(
            sol.violations()
                .iter()
                .map(|v| {
                    assert_eq!(v.kind, BoundKind::State);
                    (v.stage, v.index, v.side, v.soft)
                })
                .collect(),
        );
        let u = sol.u(0).to_vec();
        let mut next = [0.0; 3];
        model.dynamics(&x, &u, &[], 0.0, &mut next);
        x = next;
    }
    (statuses, states, violations)
}

#[test]
fn hard_state_bounds_make_the_disturbed_qp_infeasible() {
    fn check<Q: QpSolver>() {
        let (statuses, _, _) = run(&mut corridor::<Q>(false));
        assert!(
            statuses[..KICK].iter().all(|s| s.is_solved()),
            "{statuses:?}"
        );
        assert_eq!(statuses[KICK], SolveStatus::Infeasible, "{statuses:?}");
    }
    check::<ClarabelQp>();
    check::<RiccatiQp>();
}

#[test]
fn soft_state_bounds_keep_the_disturbed_loop_solving() {
    fn check<Q: QpSolver>() -> Vec<[f64; 3]> {
        let (statuses, states, violations) = run(&mut corridor::<Q>(true));
        assert!(statuses.iter().all(|s| s.is_solved()), "{statuses:?}");
        // Before the kick nothing is violated; right after it the predicted x_1 still lies
        // outside (by up to 0.4 − 0.15), on the upper side of x₁, and is reported as soft.
        assert!(violations[..KICK].iter().all(Vec::is_empty));
        assert!(
            violations[KICK].contains(&(1, 0, Side::Upper, true)),
            "{violations:?}"
        );
        // The loop returns into the corridor and regulates towards the origin.
        let back = (KICK + 1..15)
            .find(|&n| states[n][0] <= 1.0 + 1e-9)
            .unwrap();
        assert!(back <= KICK + 4, "x₁ re-enters the corridor at step {back}");
        assert!(
            violations[back..].iter().all(Vec::is_empty),
            "{violations:?}"
        );
        let last = states[14];
        assert!(last[0].abs() < 0.5 && last[1].abs() < 0.5, "{last:?}");
        states
    }
    let (a, b) = (check::<ClarabelQp>(), check::<RiccatiQp>());
    // Both backends take the same closed loop (to the SQP's tolerances).
    for (xa, xb) in a.iter().zip(&b) {
        for i in 0..3 {
            assert!((xa[i] - xb[i]).abs() < 1e-5, "{xa:?} vs {xb:?}");
        }
    }
}
