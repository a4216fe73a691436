//! Step acceptance: the one place that maps a [`Globalization`] to its rule. A new
//! strategy adds a variant to [`Globalization`], its state to [`Globalizer`] and an arm to
//! [`Globalizer::search`].

use crate::clock::Instant;

use crate::model::Model;
use crate::ocp::Ocp;
use crate::qp::QpSolution;

use super::correction::Corrector;
use super::evaluation::Linearization;
use super::filter::{Filter, Point, Verdict};
use super::iterate::{Bounds, Iterate};
use super::kkt::{objective, soft_slope, violation};
use super::line_search::{backtrack, clamped_trial, linearized_defect, LineSearch, Trial};
use super::settings::{Globalization, SqpSettings};

/// The state of the step-acceptance rule within one solve.
#[derive(Clone, Debug)]
pub struct Globalizer {
    /// The ℓ1 merit penalty `ρ` ([`Globalization::MeritLineSearch`]).
    rho: f64,
    /// The filter ([`Globalization::Filter`]).
    filter: Filter,
    /// Whether the next search is the first of the solve.
    first: bool,
}

/// The problem and the step, as the SQP holds them.
pub struct Step<'a, M: Model> {
    /// The OCP.
    pub ocp: &'a Ocp<M>,
    /// The settings.
    pub settings: &'a SqpSettings,
    /// The current iterate.
    pub it: &'a Iterate,
    /// The linearisation at it.
    pub lin: &'a Linearization,
    /// The QP's step and multipliers.
    pub qp: &'a QpSolution,
    /// The bounds.
    pub bounds: &'a Bounds,
    /// The measured state `x̂`.
    pub x0: &'a [f64],
}

impl Globalizer {
    /// Storage for solves of at most `max_iter` iterations.
    pub fn new(max_iter: usize) -> Self {
        Self {
            rho: 0.0,
            filter: Filter::new(max_iter),
            first: true,
        }
    }

    /// Forgets the previous solve (the merit penalty, the filter).
    pub fn begin_solve(&mut self) {
        self.rho = 0.0;
        self.first = true;
    }

    /// The step length to take along `step.qp.step`, by `step.settings.globalization`;
    /// `corrector` computes the second-order correction where the rule asks for one.
    pub fn search<M: Model>(
        &mut self,
        step: &Step<'_, M>,
        trial: &mut Trial,
        corrector: &mut impl Corrector,
        deadline: Option<Instant>,
    ) -> LineSearch {
        let first = core::mem::replace(&mut self.first, false);
        match step.settings.globalization {
            Globalization::FullStep => LineSearch::Accepted(1.0),
            Globalization::MeritLineSearch => backtrack(
                step.ocp,
                step.settings,
                step.it,
                step.lin,
                step.qp,
                step.bounds,
                step.x0,
                &mut self.rho,
                trial,
                deadline,
            ),
            Globalization::Filter => self.filter_search(step, trial, corrector, deadline, first),
        }
    }

    /// Backtracking with the filter's acceptance test (see [`super::filter`]); when the
    /// full step is rejected without reducing `θ` (and violates the constraints by more
    /// than `tol_primal`), the second-order correction is judged
    /// first (Wächter & Biegler 2006, §2.4, with one correction: `p_max = 1`), against the
    /// same reference point and with the first step's slope, as there.
    fn filter_search<M: Model>(
        &mut self,
        step: &Step<'_, M>,
        trial: &mut Trial,
        corrector: &mut impl Corrector,
        deadline: Option<Instant>,
        first: bool,
    ) -> LineSearch {
        let Step {
            ocp,
            settings,
            it,
            lin,
            qp,
            bounds,
            x0,
        } = *step;
        let d = ocp.dims();
        let (theta, _) = violation(&d, &it.w, Some(x0), &lin.values, bounds);
        if first {
            self.filter.reset(theta);
        }
        let phi = objective(&d, &it.w, &lin.values, bounds);
        let slope = lin
            .gradient
            .iter()
            .zip(&qp.step)
            .map(|(g, s)| g * s)
            .sum::<f64>()
            + soft_slope(&d, &it.w, &qp.step, lin, bounds);
        let at = Point { theta, phi, slope };
        let rounding = 1e3 * f64::EPSILON * (1.0 + phi.abs());
        let mut defect: Option<f64> = None;
        let mut alpha = 1.0;
        loop {
            clamped_trial(&d, it, qp, bounds, x0, alpha, &mut trial.w);
            if trial.values.evaluate(ocp, &trial.w) {
                let (theta_t, _) = violation(&d, &trial.w, Some(x0), &trial.values, bounds);
                let phi_t = objective(&d, &trial.w, &trial.values, bounds);
                let phi_slack = rounding + alpha * qp.gap;
                let mut verdict = at_verdict(
                    &self.filter,
                    &at,
                    alpha,
                    theta_t,
                    phi_t,
                    settings,
                    phi_slack,
                    0.0,
                );
                if verdict == Verdict::Reject {
                    let defect = *defect.get_or_insert_with(|| {
                        linearized_defect(ocp, it, lin, qp, bounds, x0, trial)
                    });
                    if defect > 0.0 {
                        // linearized_defect used trial.w as scratch: rebuild the trial.
                        clamped_trial(&d, it, qp, bounds, x0, alpha, &mut trial.w);
                        verdict = at_verdict(
                            &self.filter,
                            &at,
                            alpha,
                            theta_t,
                            phi_t,
                            settings,
                            phi_slack,
                            alpha * defect + 1e3 * f64::EPSILON * (1.0 + theta),
                        );
                    }
                }
                match verdict {
                    Verdict::AcceptF => return LineSearch::Accepted(alpha),
                    Verdict::AcceptH => {
                        self.filter.augment(&at);
                        return LineSearch::Accepted(alpha);
                    }
                    Verdict::Reject => {}
                }
                // A trial feasible to the SQP's tolerance leaves the correction nothing to
                // correct: its rejection is the objective's, or the QP's inexactness.
                if alpha == 1.0
                    && theta_t >= theta
                    && theta_t > settings.tol_primal
                    && settings.second_order_correction
                {
                    if let Some(verdict) = self.corrected(step, &at, trial, corrector) {
                        if verdict == Verdict::AcceptH {
                            self.filter.augment(&at);
                        }
                        return LineSearch::Corrected;
                    }
                }
            }
            alpha *= settings.backtrack;
            if alpha < settings.min_step {
                return LineSearch::Failed;
            }
            if deadline.is_some_and(|t| Instant::now() >= t) {
                return LineSearch::TimedOut;
            }
        }
    }
}

impl Globalizer {
    /// The verdict on the second-order correction of the rejected full step in `trial`
    /// (`None`: no correction, or rejected); `trial` is overwritten.
    fn corrected<M: Model>(
        &self,
        step: &Step<'_, M>,
        at: &Point,
        trial: &mut Trial,
        corrector: &mut impl Corrector,
    ) -> Option<Verdict> {
        let Step {
            ocp,
            settings,
            it,
            bounds,
            x0,
            ..
        } = *step;
        let d = ocp.dims();
        let soc = corrector.correct(&trial.w, &trial.values)?;
        clamped_trial(&d, it, soc, bounds, x0, 1.0, &mut trial.w);
        if !trial.values.evaluate(ocp, &trial.w) {
            return None;
        }
        let (theta_c, _) = violation(&d, &trial.w, Some(x0), &trial.values, bounds);
        let phi_c = objective(&d, &trial.w, &trial.values, bounds);
        let phi_slack = 1e3 * f64::EPSILON * (1.0 + at.phi.abs()) + soc.gap;
        let theta_slack = 1e3 * f64::EPSILON * (1.0 + at.theta);
        let verdict = at_verdict(
            &self.filter,
            at,
            1.0,
            theta_c,
            phi_c,
            settings,
            phi_slack,
            theta_slack,
        );
        (verdict != Verdict::Reject).then_some(verdict)
    }
}

#[allow(clippy::too_many_arguments)]
fn at_verdict(
    filter: &Filter,
    at: &Point,
    alpha: f64,
    theta_t: f64,
    phi_t: f64,
    settings: &SqpSettings,
    phi_slack: f64,
    theta_slack: f64,
) -> Verdict {
    filter.judge(
        at,
        alpha,
        theta_t,
        phi_t,
        settings.armijo,
        (phi_slack, theta_slack),
    )
}
