//! Closed-loop simulation: solve, apply the first control to a plant, repeat.
//!
//! At each step `n` the controller solves the OCP from the measured state `x(n)` and the
//! plant receives the MPC feedback `μ_N(x(n)) = u*(0)` (thesis §2.1.2, control horizon
//! `m = 1`): `x(n+1) = plant(x(n), u*(0))`. The record keeps what the stability analysis of
//! the thesis needs: the value function `V_N(x(n))` and the running cost
//! `ℓ(x(n), μ_N(x(n)))` of every step (e.g. to check the relaxed Lyapunov inequality
//! `V_N(x(n+1)) ≤ V_N(x(n)) − α ℓ(x(n), μ_N(x(n)))`, eq. 2.37).
//!
//! In [`SqpMode::RealTimeIteration`] each step is a feedback on the prepared QP, and the
//! preparation of the next step runs right after the control is applied (timed
//! separately, as it would overlap with the plant's motion on a real system).

use crate::prelude::*;

use core::time::Duration;

use crate::clock::Instant;

use crate::layout::OcpDims;
use crate::model::Model;
use crate::qp::QpSolver;
use crate::solution::{SolveError, SolveStatus, Timing};
use crate::sqp::{Sqp, SqpMode};

/// Options of [`simulate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Simulation {
    /// Maximum number of closed-loop steps.
    pub max_steps: usize,
    /// Stop at the first solve whose status has no usable iterate
    /// ([`SolveStatus::has_iterate`]); otherwise its `u_0` is applied anyway.
    pub stop_on_failure: bool,
}

impl Default for Simulation {
    fn default() -> Self {
        Self {
            max_steps: 1000,
            stop_on_failure: false,
        }
    }
}

/// Why a simulation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The user's stopping criterion held.
    Criterion,
    /// `max_steps` were simulated.
    StepLimit,
    /// A solve failed and `stop_on_failure` was set.
    SolverFailure,
    /// The plant returned a non-finite state (it is recorded; no further solve).
    NonFinitePlant,
}

/// Everything recorded along a closed loop. Step `n` has state `x(n)`, control `u(n)`,
/// value `V_N(x(n))`, running cost `ℓ(x(n), u(n))`, status, iterations and timing;
/// the states include the final one, `x(steps)`.
#[derive(Clone, Debug, PartialEq)]
pub struct ClosedLoopRecord {
    nx: usize,
    nu: usize,
    /// `x(0), …, x(steps)`, flattened (`(steps+1)·NX`).
    pub states: Vec<f64>,
    /// `u(0), …, u(steps−1)`, flattened.
    pub controls: Vec<f64>,
    /// `V_N(x(n))`: the objective of each solve.
    pub value_function: Vec<f64>,
    /// `ℓ(x(n), u(n), p_0)`: the running cost of the applied control.
    pub stage_cost: Vec<f64>,
    /// Status of each solve.
    pub status: Vec<SolveStatus>,
    /// SQP iterations of each solve.
    pub iterations: Vec<usize>,
    /// QP backend iterations of each solve (summed over its QPs).
    pub qp_iterations: Vec<u32>,
    /// Timing of each solve (for real-time iterations: of the feedback phase, whose
    /// `preparation` field is the preparation that built its QP).
    pub timing: Vec<Timing>,
    /// Real-time iteration: the preparation run after each step (zero otherwise).
    pub preparation: Vec<Duration>,
    /// Why the simulation ended.
    pub stop: StopReason,
}

impl ClosedLoopRecord {
    /// Number of steps simulated (controls applied).
    pub fn steps(&self) -> usize {
        self.value_function.len()
    }

    /// The state `x(n)`, `n = 0..=steps`.
    pub fn x(&self, n: usize) -> &[f64] {
        &self.states[OcpDims::block(n, self.nx)]
    }

    /// The control `u(n)`, `n = 0..steps`.
    pub fn u(&self, n: usize) -> &[f64] {
        &self.controls[OcpDims::block(n, self.nu)]
    }

    /// The last state.
    pub fn final_state(&self) -> &[f64] {
        self.x(self.steps())
    }
}

/// Simulates the closed loop with the model itself as plant
/// (`x⁺ = f(x, u, p_0)` with the current stage-0 parameters).
///
/// `stop(n, x(n))` is asked before every solve and for the final state; the simulation
/// ends when it returns `true` or after `options.max_steps` steps.
pub fn simulate<M: Model, Q: QpSolver>(
    sqp: &mut Sqp<M, Q>,
    x0: &[f64],
    options: &Simulation,
    stop: impl FnMut(usize, &[f64]) -> bool,
) -> Result<ClosedLoopRecord, SolveError> {
    simulate_with_plant(sqp, x0, options, ModelPlant, stop)
}

/// The plant of [`simulate`]: the controller's own model.
struct ModelPlant;

/// A plant `x⁺ = plant(x, u)`, writing `x⁺` into the third argument.
pub trait Plant<M: Model> {
    /// Writes the successor of `x` under `u` into `next`; `sqp` gives access to the
    /// controller's model and parameters.
    fn step<Q: QpSolver>(&mut self, sqp: &Sqp<M, Q>, x: &[f64], u: &[f64], next: &mut [f64]);
}

impl<M: Model> Plant<M> for ModelPlant {
    fn step<Q: QpSolver>(&mut self, sqp: &Sqp<M, Q>, x: &[f64], u: &[f64], next: &mut [f64]) {
        let ocp = sqp.ocp();
        ocp.model()
            .dynamics(x, u, ocp.stage_params_of(0), ocp.interval(), next);
    }
}

impl<M: Model, F: FnMut(&[f64], &[f64], &mut [f64])> Plant<M> for F {
    fn step<Q: QpSolver>(&mut self, _: &Sqp<M, Q>, x: &[f64], u: &[f64], next: &mut [f64]) {
        self(x, u, next)
    }
}

/// Simulates the closed loop with a given plant: any `FnMut(x, u, x⁺_out)` (or
/// [`Plant`]), e.g. a model with disturbances or a finer integrator.
pub fn simulate_with_plant<M: Model, Q: QpSolver>(
    sqp: &mut Sqp<M, Q>,
    x0: &[f64],
    options: &Simulation,
    plant: impl Plant<M>,
    stop: impl FnMut(usize, &[f64]) -> bool,
) -> Result<ClosedLoopRecord, SolveError> {
    simulate_with_update(sqp, x0, options, plant, |_, _, _| {}, stop)
}

/// [`simulate_with_plant`] with a hook `update(n, x(n), sqp)` that may change the
/// solver's parameters before the QP of step `n` is built, for references that move with
/// the closed loop (e.g. a path approximated locally around the current path parameter).
///
/// In [`SqpMode::Full`] the hook runs right before solve `n`. In
/// [`SqpMode::RealTimeIteration`] it runs before the preparation of step `n` (for `n = 0`
/// before the first solve, later right after the plant step `n − 1`), so that the prepared
/// QP already uses the new parameters; it then receives the true `x(n)`, of which a real
/// controller would only know what it predicts (such as its own virtual states).
pub fn simulate_with_update<M: Model, Q: QpSolver>(
    sqp: &mut Sqp<M, Q>,
    x0: &[f64],
    options: &Simulation,
    mut plant: impl Plant<M>,
    mut update: impl FnMut(usize, &[f64], &mut Sqp<M, Q>),
    mut stop: impl FnMut(usize, &[f64]) -> bool,
) -> Result<ClosedLoopRecord, SolveError> {
    let d = sqp.ocp().dims();
    let rti = sqp.settings().mode == SqpMode::RealTimeIteration;
    let mut record = ClosedLoopRecord {
        nx: d.nx,
        nu: d.nu,
        states: x0.to_vec(),
        controls: Vec::new(),
        value_function: Vec::new(),
        stage_cost: Vec::new(),
        status: Vec::new(),
        iterations: Vec::new(),
        qp_iterations: Vec::new(),
        timing: Vec::new(),
        preparation: Vec::new(),
        stop: StopReason::StepLimit,
    };
    let mut x = x0.to_vec();
    let mut next = vec![0.0; d.nx];
    let mut u = vec![0.0; d.nu];
    for n in 0..options.max_steps {
        if stop(n, &x) {
            record.stop = StopReason::Criterion;
            return Ok(record);
        }
        if !rti || n == 0 {
            update(n, &x, sqp);
        }
        let sol = sqp.solve(&x)?;
        let (status, objective, iterations, qp_iterations, timing) = (
            sol.status,
            sol.objective,
            sol.iterations,
            sol.qp_iterations,
            sol.timing,
        );
        u.copy_from_slice(sol.u(0));
        let ocp = sqp.ocp();
        let cost = ocp
            .model()
            .stage_cost(&x, &u, ocp.stage_params_of(0), ocp.interval());
        plant.step(sqp, &x, &u, &mut next);
        record.controls.extend_from_slice(&u);
        record.value_function.push(objective);
        record.stage_cost.push(cost);
        record.status.push(status);
        record.iterations.push(iterations);
        record.qp_iterations.push(qp_iterations);
        record.timing.push(timing);
        record.states.extend_from_slice(&next);
        let prepared = if rti {
            if next.iter().all(|v| v.is_finite()) {
                update(n + 1, &next, sqp);
            }
            let t = Instant::now();
            // A failed preparation shows up as the next step's status.
            let _ = sqp.prepare();
            t.elapsed()
        } else {
            Duration::ZERO
        };
        record.preparation.push(prepared);
        if !next.iter().all(|v| v.is_finite()) {
            record.stop = StopReason::NonFinitePlant;
            return Ok(record);
        }
        if options.stop_on_failure && !status.has_iterate() {
            record.stop = StopReason::SolverFailure;
            return Ok(record);
        }
        core::mem::swap(&mut x, &mut next);
    }
    if stop(options.max_steps, &x) {
        record.stop = StopReason::Criterion;
    }
    Ok(record)
}
