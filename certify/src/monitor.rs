//! A closed-loop monitor of the relaxed Lyapunov inequality (2.37)
//! V_N(x⁺) ≤ V_N(x) − α·ℓ(x, μ_N(x)).
//!
//! The monitor takes plain numbers per closed-loop step k: the optimal value V_k = V_N(x_k)
//! and the decrease measure ℓ_k, so it works without the solver's types and for every
//! variant of the inequality:
//! - (2.37), m = 1: ℓ_k = ℓ(x_k, μ_N(x_k)), the first stage cost of the optimal solution;
//! - (2.34), m-step: ℓ_k = V_m(x_k), the first m stage costs (steps k are then m samples
//!   apart);
//! - (2.42), continuous time: ℓ_k = ∫₀^δ ℓ(x_μ(t), μ(t)) dt.
//!
//! For each step it reports the empirical index α̂_k = (V_k − V_{k+1})/ℓ_k (undefined when
//! ℓ_k = 0) and flags a violation of a certified α when
//! V_{k+1} > V_k − α·ℓ_k + tol_k, tol_k = `absolute_tolerance` + `relative_tolerance`·|V_k|,
//! which absorbs the solver's optimality tolerance (a suboptimal V_k or V_{k+1} shifts the
//! inequality by that much).

use crate::CertificateError;

/// Settings of the monitor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MonitorSettings {
    /// The certified performance index α ∈ (0, 1] (e.g. α_N from a certificate).
    pub certified_alpha: f64,
    /// Absolute slack for solver inaccuracy (same units as V).
    pub absolute_tolerance: f64,
    /// Slack relative to |V_k|.
    pub relative_tolerance: f64,
}

impl Default for MonitorSettings {
    fn default() -> Self {
        MonitorSettings {
            certified_alpha: 0.0,
            absolute_tolerance: 1e-8,
            relative_tolerance: 1e-6,
        }
    }
}

impl MonitorSettings {
    /// Checks α ∈ [0, 1] and finite, non-negative tolerances. (α = 0 only checks that V
    /// does not increase.)
    pub fn validate(&self) -> Result<(), CertificateError> {
        CertificateError::check_nonnegative("certified_alpha", self.certified_alpha)?;
        if self.certified_alpha > 1.0 {
            return Err(CertificateError::invalid(
                "certified_alpha",
                format!("α ≤ 1 by construction, got {}", self.certified_alpha),
            ));
        }
        CertificateError::check_nonnegative("absolute_tolerance", self.absolute_tolerance)?;
        CertificateError::check_nonnegative("relative_tolerance", self.relative_tolerance)?;
        Ok(())
    }
}

/// One closed-loop step k → k + 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepCheck {
    /// k.
    pub step: usize,
    /// V_k.
    pub value: f64,
    /// V_{k+1}.
    pub next_value: f64,
    /// ℓ_k.
    pub decrease_measure: f64,
    /// (V_k − V_{k+1})/ℓ_k, `None` when ℓ_k = 0.
    pub empirical_alpha: Option<f64>,
    /// V_k − α·ℓ_k − V_{k+1}: non-negative when (2.37) holds with the certified α.
    pub slack: f64,
    /// Whether the slack is below −tol_k.
    pub violated: bool,
}

/// The monitor's summary.
#[derive(Clone, Debug, PartialEq)]
pub struct MonitorReport {
    /// Every step checked so far.
    pub steps: Vec<StepCheck>,
    /// The smallest empirical α and the step where it occurred.
    pub min_empirical_alpha: Option<(usize, f64)>,
    /// Steps that violate the certified α beyond the tolerance.
    pub violations: Vec<usize>,
}

impl MonitorReport {
    /// Whether no step violates the certified α.
    pub fn holds(&self) -> bool {
        self.violations.is_empty()
    }
}

/// The streaming form: feed (V_k, ℓ_k) one closed-loop step at a time.
#[derive(Clone, Debug)]
pub struct LyapunovMonitor {
    settings: MonitorSettings,
    previous: Option<(f64, f64)>,
    report: MonitorReport,
}

impl LyapunovMonitor {
    /// A monitor with validated settings.
    pub fn new(settings: MonitorSettings) -> Result<Self, CertificateError> {
        settings.validate()?;
        Ok(LyapunovMonitor {
            settings,
            previous: None,
            report: MonitorReport {
                steps: Vec::new(),
                min_empirical_alpha: None,
                violations: Vec::new(),
            },
        })
    }

    /// Records V_k and ℓ_k of the next closed-loop step; returns the check of the step
    /// that this value completes (none for the first record). V must be ≥ 0 and finite,
    /// ℓ ≥ 0 and finite.
    pub fn observe(
        &mut self,
        value: f64,
        decrease_measure: f64,
    ) -> Result<Option<StepCheck>, CertificateError> {
        CertificateError::check_nonnegative("value", value)?;
        CertificateError::check_nonnegative("decrease_measure", decrease_measure)?;
        let check = self.previous.map(|(v, l)| {
            let step = self.report.steps.len();
            let s = &self.settings;
            let slack = v - s.certified_alpha * l - value;
            let tol = s.absolute_tolerance + s.relative_tolerance * v.abs();
            let empirical_alpha = (l > 0.0).then(|| (v - value) / l);
            StepCheck {
                step,
                value: v,
                next_value: value,
                decrease_measure: l,
                empirical_alpha,
                slack,
                violated: slack < -tol,
            }
        });
        if let Some(c) = check {
            if let Some(a) = c.empirical_alpha {
                if self.report.min_empirical_alpha.is_none_or(|(_, m)| a < m) {
                    self.report.min_empirical_alpha = Some((c.step, a));
                }
            }
            if c.violated {
                self.report.violations.push(c.step);
            }
            self.report.steps.push(c);
        }
        self.previous = Some((value, decrease_measure));
        Ok(check)
    }

    /// The report so far.
    pub fn report(&self) -> &MonitorReport {
        &self.report
    }

    /// The report, consuming the monitor.
    pub fn into_report(self) -> MonitorReport {
        self.report
    }
}

/// Checks (2.37) along a closed loop given V_0..V_K (`values`) and ℓ_0..ℓ_{K−1}
/// (`decrease_measures`, which may carry one extra trailing entry for the last state).
pub fn check_relaxed_lyapunov(
    values: &[f64],
    decrease_measures: &[f64],
    settings: &MonitorSettings,
) -> Result<MonitorReport, CertificateError> {
    let k = values.len().saturating_sub(1);
    if decrease_measures.len() != k && decrease_measures.len() != k + 1 {
        return Err(CertificateError::invalid(
            "decrease_measures",
            format!(
                "need {k} or {} entries for {} values, got {}",
                k + 1,
                values.len(),
                decrease_measures.len()
            ),
        ));
    }
    check_records(
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| (v, decrease_measures.get(i).copied().unwrap_or(0.0))),
        settings,
    )
}

/// Checks (2.37) along records (V_k, ℓ_k) from any iterator (e.g. mapped from a solver's
/// closed-loop log).
pub fn check_records(
    records: impl IntoIterator<Item = (f64, f64)>,
    settings: &MonitorSettings,
) -> Result<MonitorReport, CertificateError> {
    let mut m = LyapunovMonitor::new(*settings)?;
    for (v, l) in records {
        m.observe(v, l)?;
    }
    Ok(m.into_report())
}
