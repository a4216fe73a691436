//! Full SQP: from the measured state, iterate to the KKT tolerances (or `max_iter`,
//! `max_time`): evaluate and linearise the model, stop if converged, load the convexified
//! QP with `r_0 = x̂ − x_0`, solve it, globalise the step (see [`super::globalization`]),
//! take it.

use super::correction::SecondOrderCorrection;
use super::globalization::Step;
use super::line_search::LineSearch;
use super::SqpMode;
use super::{kkt, past, qp_outcome, Phase, Report, Sqp, NAN_RESIDUALS};
use crate::clock::Instant;
use crate::model::Model;
use crate::qp::QpSolver;
use crate::solution::{KktResiduals, Solution, SolveError, SolveStatus, Timing};

impl<M: Model, Q: QpSolver> Sqp<M, Q> {
    /// Solves the OCP from the initial state `x0` (in [`SqpMode::RealTimeIteration`]: one
    /// real-time iteration, see [`Sqp::feedback`]).
    ///
    /// `Err` only for invalid input; every numerical outcome is a [`SolveStatus`].
    pub fn solve(&mut self, x0: &[f64]) -> Result<Solution<'_>, SolveError> {
        if self.settings.mode == SqpMode::RealTimeIteration {
            return self.feedback(x0);
        }
        self.check_x0(x0)?;
        let start = Instant::now();
        let deadline = self.settings.max_time.map(|t| start + t);
        let d = self.dims;
        self.x0.copy_from_slice(x0);
        self.ensure_ready();
        self.it.w[d.x(0)].copy_from_slice(x0);

        let mut timing = Timing::default();
        self.globalizer.begin_solve();
        let mut iterations = 0;
        let mut qp_iterations = 0;
        let mut objective: f64;
        let mut residuals: KktResiduals;
        let status = loop {
            let t = Instant::now();
            let finite = self
                .lin
                .evaluate(&self.ocp, &self.it, self.settings.hessian);
            timing.model += t.elapsed();
            if !finite {
                objective = f64::NAN;
                residuals = NAN_RESIDUALS;
                break SolveStatus::NonFiniteModel;
            }
            objective = kkt::objective(&d, &self.it.w, &self.lin.values, &self.bounds);
            residuals = kkt::residuals(
                &d,
                &mut self.it,
                Some(&self.x0),
                &self.lin,
                &self.bounds,
                &mut self.gradient_scratch,
            );
            if self.converged(&residuals) {
                break SolveStatus::Solved;
            }
            if iterations >= self.settings.max_iter {
                break SolveStatus::MaxIterations;
            }
            if past(deadline) {
                break SolveStatus::MaxTime;
            }

            let t = Instant::now();
            let loaded = self.load_qp(true, self.damping(&residuals));
            timing.qp_assembly += t.elapsed();
            if loaded.is_err() {
                break SolveStatus::QpFailure;
            }

            let t = Instant::now();
            let qp_status = self.qp.solve(deadline, &mut self.qp_solution);
            timing.qp_solve += t.elapsed();
            qp_iterations += self.qp_solution.iterations;
            if let Err(status) = qp_outcome(qp_status, &self.qp_solution) {
                break status;
            }

            let t = Instant::now();
            let step = Step {
                ocp: &self.ocp,
                settings: &self.settings,
                it: &self.it,
                lin: &self.lin,
                qp: &self.qp_solution,
                bounds: &self.bounds,
                x0: &self.x0,
            };
            let mut corrector = SecondOrderCorrection {
                dims: &self.dims,
                qp: &mut self.qp,
                lin: &self.lin,
                w: &self.it.w,
                bounds: &self.bounds,
                at: &self.qp_buffers,
                first: &self.qp_solution,
                buffers: &mut self.correction_buffers,
                solution: &mut self.correction_solution,
                deadline,
                qp_iterations: 0,
            };
            let search = self
                .globalizer
                .search(&step, &mut self.trial, &mut corrector, deadline);
            qp_iterations += corrector.qp_iterations;
            let (alpha, taken) = match search {
                LineSearch::Accepted(alpha) => (alpha, &self.qp_solution),
                LineSearch::Corrected => (1.0, &self.correction_solution),
                LineSearch::Failed | LineSearch::TimedOut => {
                    timing.globalization += t.elapsed();
                    break if search == LineSearch::Failed {
                        SolveStatus::LineSearchFailure
                    } else {
                        SolveStatus::MaxTime
                    };
                }
            };
            self.it.take_step(alpha, taken);
            // The QP keeps the bounds and x_0 = x̂ only to its tolerance; restore them.
            self.bounds.clamp(&mut self.it.w);
            self.it.w[d.x(0)].copy_from_slice(&self.x0);
            timing.globalization += t.elapsed();
            iterations += 1;
        };
        timing.total = start.elapsed();
        // At exit the linearisation is that of the iterate (the loop breaks before a step).
        let max_violation = self.record_violations(false, status != SolveStatus::NonFiniteModel);
        self.report = Report {
            status,
            objective,
            iterations,
            qp_iterations,
            residuals,
            timing,
            max_violation,
        };
        self.phase = Phase::Finished;
        Ok(self.solution())
    }
}
