//! A zoo of standard NMPC problems from the literature, beyond the thesis: each written
//! here from its published definition (the model's documentation cites it), each with a
//! cold start and a closed loop ([`Problem`]), and all of them as scenario cases for
//! `nmpc demo` ([`cases::cases`]).
//!
//! | module | source | nx / nu | what makes it hard |
//! |---|---|---|---|
//! | [`cart_pole`] | Barto, Sutton & Anderson 1983; Tedrake, *Underactuated Robotics* | 4 / 1 | swing-up: nonconvex, far from the optimum |
//! | [`chain`] | Wirsching, Bock & Diehl 2006; Kouzoupis, Frison, Zanelli & Diehl 2018 | 9…39 / 3 | size; stiff springs; a wall (state bound) |
//! | [`quadrotor`] | Luukkonen 2011 | 12 / 4 | coupled rotations, thrust bounds |
//! | [`unicycle`] | the kinematic unicycle among circular obstacles | 3 / 2 | nonconvex path constraints |
//! | [`cstr`] | Chen & Allgöwer 1998 (the CSTR of Seborg et al.) | 2 / 1 | Arrhenius exponential, scaling |
//! | [`corridor`] | the unicycle in a corridor, kicked out of it | 3 / 2 | a disturbance outside the state set: hard bounds infeasible, soft bounds solve |

mod cart_pole_model;
mod chain_model;
mod cstr_model;
mod quadrotor_model;
mod unicycle_model;

pub mod cart_pole;
pub mod cases;
pub mod chain;
pub mod corridor;
pub mod cstr;
pub mod quadrotor;
pub mod unicycle;

use nmpc::{
    simulate, ClosedLoopRecord, KktResiduals, Model, Ocp, Simulation, SolveStatus, Sqp,
    SqpSettings, WarmStart,
};

use crate::ScenarioError;

/// A zoo problem: its OCP, the state of its cold start and closed loop, and the loop's
/// length.
#[derive(Clone, Debug)]
pub struct Problem<M: Model> {
    /// Identifier, e.g. `"cart_pole_n40"`.
    pub name: &'static str,
    /// The OCP (horizon, bounds, parameters).
    pub ocp: Ocp<M>,
    /// The initial state of the cold start and of the closed loop.
    pub x0: Vec<f64>,
    /// Steps of the full closed loop.
    pub loop_steps: usize,
}

/// The outcome of a cold solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ColdStart {
    /// Status of the solve.
    pub status: SolveStatus,
    /// SQP iterations.
    pub iterations: usize,
    /// QP backend iterations, summed over the SQP iterations.
    pub qp_iterations: u32,
    /// The objective `V_N(x₀)`.
    pub objective: f64,
    /// The KKT residuals at the returned iterate.
    pub residuals: KktResiduals,
}

fn setup_error(e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError(e.to_string())
}

impl<M: Model + Clone> Problem<M> {
    /// A solver for the problem with `settings` and the default QP backend.
    pub fn solver(&self, settings: SqpSettings) -> Result<Sqp<M>, ScenarioError> {
        Sqp::new(self.ocp.clone(), settings).map_err(setup_error)
    }

    /// Solves once from [`Problem::x0`] without any initial guess (every state `x₀`,
    /// controls zero, projected onto the bounds).
    pub fn cold_start(&self, settings: SqpSettings) -> Result<ColdStart, ScenarioError> {
        let mut sqp = self.solver(settings)?;
        let sol = sqp.solve(&self.x0).map_err(setup_error)?;
        Ok(ColdStart {
            status: sol.status,
            iterations: sol.iterations,
            qp_iterations: sol.qp_iterations,
            objective: sol.objective,
            residuals: sol.residuals,
        })
    }

    /// The closed loop of `steps` steps from [`Problem::x0`] with the model as plant, the
    /// first solve cold and the others warm-started by `settings.warm_start` (the
    /// default, [`WarmStart::ShiftPropagate`], if it is [`WarmStart::Cold`]).
    pub fn closed_loop(
        &self,
        settings: SqpSettings,
        steps: usize,
    ) -> Result<ClosedLoopRecord, ScenarioError> {
        let settings = if settings.warm_start == WarmStart::Cold {
            SqpSettings {
                warm_start: WarmStart::ShiftPropagate,
                ..settings
            }
        } else {
            settings
        };
        let mut sqp = self.solver(settings)?;
        let options = Simulation {
            max_steps: steps,
            stop_on_failure: false,
        };
        simulate(&mut sqp, &self.x0, &options, |_, _| false).map_err(setup_error)
    }
}
