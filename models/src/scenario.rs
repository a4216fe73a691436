//! The common shape of a closed-loop scenario run, shared by the scenario tests, the
//! `nmpc demo` command (tables and plots) and the benchmarks.

use nmpc::ClosedLoopRecord;

/// A named per-step signal of a run, for plots (e.g. the largest wheel speed, the path
/// tracking error, a joint torque). `values[n]` belongs to closed-loop step `n`.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Short name, e.g. `"max wheel speed"`.
    pub name: String,
    /// Unit, e.g. `"rad/s"` (empty if dimensionless).
    pub unit: String,
    /// One value per step.
    pub values: Vec<f64>,
}

/// A named scalar result of a run, for tables, with the thesis' figure when it prints one.
#[derive(Clone, Debug, PartialEq)]
pub struct Metric {
    /// Short name, e.g. `"V2/l*"`, `"steps to converge"`, `"effort"`.
    pub name: String,
    /// Unit (empty if dimensionless).
    pub unit: String,
    /// Our value.
    pub value: f64,
    /// The thesis' value, if it gives one for this run.
    pub thesis: Option<f64>,
}

/// One closed-loop run of a thesis scenario.
#[derive(Clone, Debug)]
pub struct ScenarioRun {
    /// Scenario identifier, e.g. `"ch3-point-stabilisation"`.
    pub scenario: String,
    /// What distinguishes this run within the scenario, e.g. `"x0 = (2, 2, π)"`.
    pub label: String,
    /// Sampling time τ of the closed loop, in seconds.
    pub sampling_time: f64,
    /// Names of the state components (for plots and tables), `NX` entries.
    pub state_names: Vec<String>,
    /// Names of the control components, `NU` entries.
    pub control_names: Vec<String>,
    /// Whether the run met the scenario's convergence criterion.
    pub converged: bool,
    /// Everything the solver recorded along the loop.
    pub record: ClosedLoopRecord,
    /// Extra per-step signals.
    pub series: Vec<Series>,
    /// Scalar results.
    pub metrics: Vec<Metric>,
}

impl ScenarioRun {
    /// The metric called `name`, if the run has one.
    pub fn metric(&self, name: &str) -> Option<&Metric> {
        self.metrics.iter().find(|m| m.name == name)
    }

    /// The series called `name`, if the run has one.
    pub fn series(&self, name: &str) -> Option<&Series> {
        self.series.iter().find(|s| s.name == name)
    }
}
