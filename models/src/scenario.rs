//! The common shape of a closed-loop scenario run, shared by the scenario tests, the
//! `nmpc demo` command (tables and plots) and the benchmarks.

use nmpc::ClosedLoopRecord;

/// What a closed loop aims at, in the plane its plot of paths shows ([`ScenarioRun::plane`]
/// for the mobile robots, the end effector's plane of the arm): a plot draws it under the
/// closed-loop paths, so that it shows where the controller should go and what it must
/// keep away from or inside.
#[derive(Clone, Debug, PartialEq)]
pub enum Aim {
    /// A point to reach (point stabilisation's origin, the arm's target `x*`).
    Target {
        /// Legend text, e.g. `"target x* = 0"`.
        name: String,
        /// The point.
        at: [f64; 2],
    },
    /// A path to follow, as a polyline.
    Path {
        /// Legend text, e.g. `"reference path"`.
        name: String,
        /// Its points, in order.
        points: Vec<[f64; 2]>,
    },
    /// A straight edge of a set to stay inside (a corridor's wall, a state bound), as a
    /// segment.
    Boundary {
        /// Legend text, e.g. `"corridor |y| ≤ 0.3"`.
        name: String,
        /// One end.
        from: [f64; 2],
        /// The other end.
        to: [f64; 2],
    },
    /// A disc to stay out of.
    Obstacle {
        /// Legend text.
        name: String,
        /// Its centre.
        centre: [f64; 2],
        /// Its radius.
        radius: f64,
    },
}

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
    /// What the controller aims at (targets, reference paths, obstacles), for plots.
    pub aims: Vec<Aim>,
    /// The two states that are a position in a plane (`[0, 1]` for the mobile robots), for
    /// a plot of the closed-loop paths in it; `None` if no two states are.
    pub plane: Option<[usize; 2]>,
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

/// How long to run a closed loop: the thesis' full length (the demo, the benchmarks) or a
/// shortened one that keeps the scenario tests within CI time.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunLength {
    /// Until the thesis' convergence criterion (or its step limit).
    Full,
    /// A shortened loop that still exercises the scenario's claims.
    Short,
}

/// Why a scenario could not run (bad set-up; a solver that does not converge is a status in
/// the record, not an error).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ScenarioError(pub String);

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ScenarioError {}

/// The closure type of a [`Case`].
pub type CaseFn = dyn Fn(RunLength) -> Result<ScenarioRun, ScenarioError> + Send + Sync;

/// One runnable case of a scenario (e.g. one initial condition), listed by a chapter's
/// `cases()` so that the demo can show progress and the tests can pick cases.
pub struct Case {
    /// Scenario identifier (as in [`ScenarioRun::scenario`]).
    pub scenario: &'static str,
    /// Case label (as in [`ScenarioRun::label`]).
    pub label: String,
    run: Box<CaseFn>,
}

impl Case {
    /// A case that runs `run`.
    pub fn new(
        scenario: &'static str,
        label: impl Into<String>,
        run: impl Fn(RunLength) -> Result<ScenarioRun, ScenarioError> + Send + Sync + 'static,
    ) -> Self {
        Case {
            scenario,
            label: label.into(),
            run: Box::new(run),
        }
    }

    /// Runs the case.
    pub fn run(&self, length: RunLength) -> Result<ScenarioRun, ScenarioError> {
        (self.run)(length)
    }
}

impl std::fmt::Debug for Case {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Case")
            .field("scenario", &self.scenario)
            .field("label", &self.label)
            .finish()
    }
}
