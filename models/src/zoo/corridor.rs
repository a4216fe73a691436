//! A disturbed closed loop with hard and with soft state bounds: the unicycle (see
//! [`unicycle`], here without obstacles) drives from `(0, 0.2)` to the goal `(4, 0)` inside
//! the corridor `|p_y| ≤ 0.3` (a state bound on x₁ … x_N), and at step [`KICK_STEP`] a
//! disturbance adds [`KICK`] to the plant state, pushing it to `p_y ≈ 0.6`, outside the
//! corridor.
//!
//! With `|v| ≤ 1 m/s` the robot moves at most 0.1 m per interval, so no control brings x₁
//! back into the corridor: with hard bounds the QP is infeasible (status `Infeasible`) and
//! the controller has no plan. It then applies the last solved plan's next control (the
//! plan shifted by the steps since that solve, zero past its horizon) — the fallback that
//! keeps the motion the controller last planned rather than stopping dead; the robot,
//! following a plan made for the undisturbed position, stays outside and every later step
//! is infeasible too. With soft bounds (ℓ1 weight [`L1`], above the bound's multipliers,
//! so the penalty is exact, and quadratic weight [`L2`]) every step solves, the solution
//! reports the violation ([`nmpc::Solution::violations`]) and the loop returns into the
//! corridor. Before the kick both loops solve the same problem: the corridor is not active,
//! and an exact penalty does not move a feasible solution.

use nmpc::{
    simulate, BoundKind, ClosedLoopRecord, Model, Ocp, OcpError, Simulation, SoftWeights, Sqp,
    SqpSettings, WarmStart,
};

pub use super::unicycle_model::unicycle;
use crate::ScenarioError;

/// Horizon N.
pub const HORIZON: usize = 30;
/// Interval length (s).
pub const DT: f64 = 0.1;
/// The goal p* (m).
pub const GOAL: [f64; 2] = [4.0, 0.0];
/// Half-width of the corridor `|p_y| ≤ CORRIDOR` (m).
pub const CORRIDOR: f64 = 0.3;
/// The initial state `(p_x, p_y, θ)`.
pub const X0: [f64; 3] = [0.0, 0.2, 0.0];
/// The step whose measured state carries the disturbance.
pub const KICK_STEP: usize = 5;
/// The disturbance added to the plant state `x(KICK_STEP)` (m, m, rad).
pub const KICK: [f64; 3] = [0.0, 0.4, 0.0];
/// ℓ1 weight of the soft corridor: above the largest multiplier of the bound, so that the
/// penalty is exact (a feasible problem keeps its solution).
pub const L1: f64 = 1e3;
/// Quadratic weight of the soft corridor: small, it only makes the penalty strictly convex.
pub const L2: f64 = 10.0;
/// Steps of the full loop.
pub const STEPS: usize = 50;
/// Steps of the shortened loop (still past the kick and the return).
pub const SHORT_STEPS: usize = 15;

/// The OCP: `|v| ≤ 1`, `|ω| ≤ 1.5`, the corridor on `p_y` of x₁ … x_N, hard or soft.
pub fn ocp(soft: bool) -> Result<Ocp<unicycle::Model>, OcpError> {
    let inf = f64::INFINITY;
    let ocp = Ocp::new(unicycle::Model, HORIZON)?
        .dt(DT)?
        .control_bounds(&[-1.0, -1.5], &[1.0, 1.5])?
        .params(&GOAL)?
        .state_bounds(&[-inf, -CORRIDOR, -inf], &[inf, CORRIDOR, inf])?;
    if soft {
        ocp.soft(BoundKind::State, &SoftWeights::uniform(3, L1, L2))
    } else {
        Ok(ocp)
    }
}

/// How far `x` lies outside the corridor (m; `0` inside).
pub fn outside(x: &[f64]) -> f64 {
    (x[1].abs() - CORRIDOR).max(0.0)
}

/// A kicked closed loop: the record (an unsolved step records `V_N = NaN` and the fallback
/// control it applied) and, per step, the largest violation the solver reported
/// ([`nmpc::Solution::max_violation`]).
#[derive(Clone, Debug)]
pub struct KickedLoop {
    /// The closed loop; `x(KICK_STEP)` is the disturbed state.
    pub record: ClosedLoopRecord,
    /// `max_violation` of each solve (for an unsolved step, of its failed iterate).
    pub reported_violation: Vec<f64>,
}

impl KickedLoop {
    /// Steps whose solve ended [`nmpc::SolveStatus::Solved`].
    pub fn solved(&self) -> usize {
        self.record.status.iter().filter(|s| s.is_solved()).count()
    }

    /// `Σ ℓ(x(n), u(n))` over the steps `0..n`.
    pub fn cost_before(&self, n: usize) -> f64 {
        self.record.stage_cost[..n].iter().sum()
    }
}

fn setup_error(e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError(e.to_string())
}

/// Runs `steps` steps from [`X0`] with the model as plant, [`KICK`] added to the state of
/// step [`KICK_STEP`], warm-started ([`WarmStart::ShiftPropagate`]); hard or soft corridor.
pub fn kicked_loop(soft: bool, steps: usize) -> Result<KickedLoop, ScenarioError> {
    let settings = SqpSettings {
        warm_start: WarmStart::ShiftPropagate,
        ..SqpSettings::default()
    };
    let mut sqp = Sqp::new(ocp(soft).map_err(setup_error)?, settings).map_err(setup_error)?;
    let model = unicycle::Model;
    // A loop of no steps gives the empty record (x(0) only) to fill here: this loop
    // chooses its own control on unsolved steps, which `simulate` leaves to the solver.
    let mut record = simulate(
        &mut sqp,
        &X0,
        &Simulation {
            max_steps: 0,
            stop_on_failure: false,
        },
        |_, _| false,
    )
    .map_err(setup_error)?;
    let mut reported_violation = Vec::with_capacity(steps);
    let (nx, nu) = (unicycle::NX, unicycle::NU);
    let mut x = X0.to_vec();
    let mut next = vec![0.0; nx];
    // The last solved plan u_0 … u_{N−1}, and the steps since it was solved.
    let mut plan = vec![0.0; HORIZON * nu];
    let mut age = 0;
    for n in 0..steps {
        if n == KICK_STEP {
            for (xi, d) in x.iter_mut().zip(KICK) {
                *xi += d;
            }
            let last = record.states.len() - nx;
            record.states[last..].copy_from_slice(&x);
        }
        let sol = sqp.solve(&x).map_err(setup_error)?;
        let u: Vec<f64> = if sol.status.is_solved() {
            for k in 0..HORIZON {
                plan[k * nu..(k + 1) * nu].copy_from_slice(sol.u(k));
            }
            age = 0;
            sol.u(0).to_vec()
        } else {
            age += 1;
            if age < HORIZON {
                plan[age * nu..(age + 1) * nu].to_vec()
            } else {
                vec![0.0; nu]
            }
        };
        record.value_function.push(if sol.status.is_solved() {
            sol.objective
        } else {
            f64::NAN
        });
        record.status.push(sol.status);
        record.iterations.push(sol.iterations);
        record.qp_iterations.push(sol.qp_iterations);
        record.timing.push(sol.timing);
        record.preparation.push(Default::default());
        reported_violation.push(sol.max_violation);
        record.stage_cost.push(model.stage_cost(&x, &u, &GOAL, DT));
        model.dynamics(&x, &u, &GOAL, DT, &mut next);
        record.controls.extend_from_slice(&u);
        record.states.extend_from_slice(&next);
        std::mem::swap(&mut x, &mut next);
    }
    Ok(KickedLoop {
        record,
        reported_violation,
    })
}
