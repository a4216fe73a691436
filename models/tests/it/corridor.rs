//! The unicycle kicked out of its corridor (`zoo::corridor`): hard state bounds make the
//! disturbed QP infeasible, soft ones keep the loop solving, report the violation and bring
//! the state back; before the kick the two loops are the same (the ℓ1 penalty is exact).

use nmpc::SolveStatus;
use nmpc_models::zoo::cases::{cases, CORRIDOR_SCENARIO};
use nmpc_models::zoo::corridor::{self, kicked_loop, outside, KICK_STEP, SHORT_STEPS};
use nmpc_models::RunLength;

/// Violations below this count as none (the SQP's `tol_primal` is 1e-8).
const TOL: f64 = 1e-6;

#[test]
fn hard_corridor_is_infeasible_after_the_kick() {
    let run = kicked_loop(false, SHORT_STEPS).unwrap();
    let status = &run.record.status;
    assert!(
        status[..KICK_STEP]
            .iter()
            .all(|s| *s == SolveStatus::Solved),
        "{status:?}"
    );
    assert!(
        status[KICK_STEP..].contains(&SolveStatus::Infeasible),
        "{status:?}"
    );
    assert!(outside(run.record.x(KICK_STEP)) > 0.1);
}

#[test]
fn soft_corridor_solves_every_step_and_returns_inside() {
    let run = kicked_loop(true, SHORT_STEPS).unwrap();
    let status = &run.record.status;
    assert!(
        status.iter().all(|s| *s == SolveStatus::Solved),
        "{status:?}"
    );
    let v = &run.reported_violation;
    assert!(v[..KICK_STEP].iter().all(|&v| v <= TOL), "{v:?}");
    assert!(v[KICK_STEP] > 0.1, "{v:?}");
    // Back inside the corridor (closed-loop state and reported violation) within a few steps.
    let back = (KICK_STEP..SHORT_STEPS)
        .find(|&n| outside(run.record.x(n)) <= TOL && v[n] <= TOL)
        .unwrap();
    // The robot must first turn (|ω| ≤ 1.5 rad/s) and moves at most 0.1 m per step.
    assert!(back <= KICK_STEP + 8, "back inside at step {back}: {v:?}");
    assert!(
        (back..SHORT_STEPS).all(|n| outside(run.record.x(n)) <= TOL && v[n] <= TOL),
        "{v:?}"
    );
}

#[test]
fn soft_and_hard_corridor_loops_agree_before_the_kick() {
    let hard = kicked_loop(false, KICK_STEP).unwrap();
    let soft = kicked_loop(true, KICK_STEP).unwrap();
    let (h, s) = (hard.cost_before(KICK_STEP), soft.cost_before(KICK_STEP));
    assert!((h - s).abs() <= 1e-9 * h.abs(), "hard {h}, soft {s}");
}

#[test]
fn corridor_cases_show_both_loops() {
    let runs: Vec<_> = cases()
        .iter()
        .filter(|c| c.scenario == CORRIDOR_SCENARIO)
        .map(|c| c.run(RunLength::Short).unwrap())
        .collect();
    assert_eq!(runs.len(), 2);
    let metric = |i: usize, name: &str| runs[i].metric(name).unwrap().value;
    assert!(!runs[0].converged && runs[1].converged);
    assert!(metric(0, "infeasible steps") >= 1.0);
    assert_eq!(metric(1, "steps solved"), SHORT_STEPS as f64);
    assert!(metric(1, "largest reported violation") > 0.1);
    assert!(metric(1, "steps outside the corridor") < metric(0, "steps outside the corridor"));
    let walls = runs[1]
        .aims
        .iter()
        .filter(|a| matches!(a, nmpc_models::Aim::Boundary { .. }))
        .count();
    assert_eq!(walls, 2);
    assert_eq!(runs[1].record.steps(), corridor::SHORT_STEPS);
}
