//! The real-time iteration (Diehl, Bock & Schlöder 2005): one SQP iteration per sample,
//! split so that almost all of its work happens before the state is measured.
//! [`Sqp::prepare`] shifts the iterate, linearises there and loads the QP with `r_0 = 0`;
//! [`Sqp::feedback`] inserts `r_0 = x̂ − x_0`, solves that QP and takes the full step.

use super::{kkt, qp_outcome, Phase, Preparation, Report, Sqp, NAN_RESIDUALS};
use crate::clock::Instant;
use crate::model::Model;
use crate::qp::QpSolver;
use crate::solution::{Solution, SolveError, SolveStatus, Timing};

impl<M: Model, Q: QpSolver> Sqp<M, Q> {
    /// Real-time iteration, preparation phase: initialises the iterate for the coming
    /// sample (shifting the previous one), linearises there and loads the QP, all before
    /// the new state is known. Idempotent until the next feedback. [`Sqp::prepared_qp`]
    /// shows the loaded QP until then.
    ///
    /// In [`crate::SqpMode::Full`] it does the same work, and the next [`Sqp::solve`]
    /// starts from the prepared iterate (with `x_0` replaced by the state it is given).
    ///
    /// Returns `Err(status)` if the linearisation failed (`NonFiniteModel`) or the backend
    /// refused the data (`QpFailure`); the following [`Sqp::feedback`] then reports the
    /// same status without solving.
    pub fn prepare(&mut self) -> Result<(), SolveStatus> {
        if self.phase == Phase::Prepared {
            return self.preparation.status;
        }
        let start = Instant::now();
        let d = self.dims;
        self.ensure_ready();
        let mut timing = Timing::default();
        let t = Instant::now();
        let finite = self
            .lin
            .evaluate(&self.ocp, &self.it, self.settings.hessian);
        timing.model = t.elapsed();
        let mut residuals = NAN_RESIDUALS;
        let status = if finite {
            residuals = kkt::residuals(
                &d,
                &mut self.it,
                None,
                &self.lin,
                &self.bounds,
                &mut self.gradient_scratch,
            );
            let t = Instant::now();
            // Zero in a real-time iteration; in full mode the shift of a following solve's
            // first QP, which then is the prepared one (see `Sqp::prepared_qp`).
            let loaded = self.load_qp(false, self.damping(&residuals));
            timing.qp_assembly = t.elapsed();
            loaded.map_err(|_| SolveStatus::QpFailure)
        } else {
            Err(SolveStatus::NonFiniteModel)
        };
        timing.preparation = start.elapsed();
        self.preparation = Preparation {
            status,
            timing,
            residuals,
        };
        self.phase = Phase::Prepared;
        status
    }

    /// Real-time iteration, feedback phase: inserts the measured state `x0` into the
    /// prepared QP (`r_0 = x̂ − x_0`), solves it and applies the full step. Prepares first
    /// if [`Sqp::prepare`] was not called since the last feedback.
    ///
    /// The returned objective is evaluated at the new iterate; the residuals are those of
    /// the linearisation point (see [`Solution::residuals`]).
    pub fn feedback(&mut self, x0: &[f64]) -> Result<Solution<'_>, SolveError> {
        self.check_x0(x0)?;
        let start = Instant::now();
        let d = self.dims;
        self.x0.copy_from_slice(x0);
        if self.phase != Phase::Prepared {
            // Best effort: a failed preparation is reported through its status below.
            let _ = self.prepare();
        }
        let prep = self.preparation;
        let mut timing = prep.timing;
        let mut objective = f64::NAN;
        let mut iterations = 0;
        let mut qp_iterations = 0;
        let status = match prep.status {
            Err(status) => status,
            Ok(()) => 'feedback: {
                for ((r, xh), x) in self.qp_buffers.residual[..d.nx]
                    .iter_mut()
                    .zip(x0)
                    .zip(&self.it.w[d.x(0)])
                {
                    *r = xh - x;
                }
                if self
                    .qp
                    .update_initial_residual(&self.qp_buffers.residual[..d.nx])
                    .is_err()
                {
                    break 'feedback SolveStatus::QpFailure;
                }
                let deadline = self.settings.max_time.map(|t| start + t);
                let t = Instant::now();
                let qp_status = self.qp.solve(deadline, &mut self.qp_solution);
                timing.qp_solve = t.elapsed();
                qp_iterations = self.qp_solution.iterations;
                if let Err(status) = qp_outcome(qp_status, &self.qp_solution) {
                    break 'feedback status;
                }
                let t = Instant::now();
                self.it.take_step(1.0, &self.qp_solution);
                self.bounds.clamp(&mut self.it.w);
                self.it.w[d.x(0)].copy_from_slice(x0);
                timing.globalization = t.elapsed();
                iterations = 1;
                let t = Instant::now();
                let finite = self.trial.values.evaluate(&self.ocp, &self.it.w);
                timing.model += t.elapsed();
                if !finite {
                    break 'feedback SolveStatus::NonFiniteModel;
                }
                objective = kkt::objective(&d, &self.it.w, &self.trial.values, &self.bounds);
                SolveStatus::RealTimeIteration
            }
        };
        timing.total = start.elapsed();
        // After a step the trial's values are the iterate's; before one, the
        // preparation's linearisation is (when it was finite).
        let max_violation = match (iterations, prep.status) {
            (1, _) => self.record_violations(true, status != SolveStatus::NonFiniteModel),
            (_, Err(SolveStatus::NonFiniteModel)) => self.record_violations(false, false),
            _ => self.record_violations(false, true),
        };
        self.report = Report {
            status,
            objective,
            iterations,
            qp_iterations,
            residuals: prep.residuals,
            timing,
            max_violation,
        };
        self.phase = Phase::Finished;
        Ok(self.solution())
    }
}
