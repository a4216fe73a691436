//! The closed loop of the arm controllers with the time-varying preference weight, and the
//! figures of Tables 6.3 and 6.4.

use nmpc::prelude::*;
use nmpc::{QpSolver, Regularization, RiccatiSettings, StopReason};

use super::{lagrangian, newton_euler, preference};
use crate::scenario::{Aim, Metric, RunLength, ScenarioError, ScenarioRun, Series};

/// Which dynamic model the controller predicts with (the plant is the same model).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Formulation {
    /// Joint velocities as controls, torques by Newton-Euler ([`newton_euler`], §6.3-§6.5).
    NewtonEuler,
    /// Joint torques as controls, Lagrangian forward dynamics ([`lagrangian`], §6.6).
    Lagrangian,
}

/// Which running cost the controller minimises.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Objective {
    /// The dual objective (6.19)/(6.29), `φ(k)` from the sigmoid (6.20).
    Dual,
    /// Regulation only, `φ ≡ 0` (Table 6.3, "Regulation").
    Regulation,
}

/// The QP backend of the SQP solver.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Backend {
    /// [`RiccatiQp`]: the structure-exploiting interior-point backend (the default).
    Riccati,
    /// [`ClarabelQp`]: the general sparse interior-point backend.
    Clarabel,
}

/// Prediction horizon `N` \[steps\]: the thesis gives none; issue 7 benchmarks the arm at
/// `N = 20`, a prediction of 2 s.
pub const HORIZON: usize = 20;
/// Target of the end effector, `x* = (0.5, 0.5)` m (§6.4.1).
pub const TARGET: [f64; 2] = [0.5, 0.5];
/// Convergence tolerance `δ = 10⁻³` m on `‖x(q) − x*‖` (§6.5).
pub const TOLERANCE: f64 = 1e-3;
/// Joint speed limit `ū = π` rad/s (180°/s, the joint speed of a typical light industrial
/// arm; the thesis gives no numbers for `U`).
pub const SPEED_LIMIT: f64 = std::f64::consts::PI;
/// Joint torque limit `Γ̄ = 40` Nm: about twice the largest gravity torque the arm ever
/// holds (22.07 Nm at joint 1 when stretched horizontally), leaving as much again for
/// accelerating (the thesis gives no numbers).
pub const TORQUE_LIMIT: f64 = 40.0;
/// Step limit of a full run (40 s); every run of the chapter converges in under 90 steps.
pub const MAX_STEPS: usize = 400;
/// Step limit of a short run (12 s), still above every convergence time of the chapter.
pub const SHORT_MAX_STEPS: usize = 120;
/// The sampling time `τ` \[s\] of both models.
pub const TAU: f64 = newton_euler::TAU;

/// One closed-loop run of the arm.
#[derive(Clone, Debug, PartialEq)]
pub struct ArmSettings {
    /// The dynamic model.
    pub formulation: Formulation,
    /// The running cost.
    pub objective: Objective,
    /// Initial joint angles `q₀` \[rad\]; the arm starts at rest.
    pub q0: [f64; 3],
    /// Target `x*` of the end effector \[m\].
    pub target: [f64; 2],
    /// Prediction horizon `N` \[steps\].
    pub horizon: usize,
    /// Stop when `‖x(q) − x*‖ ≤ tolerance` \[m\] (`δ` of §6.5).
    pub tolerance: f64,
    /// Largest number of closed-loop steps.
    pub max_steps: usize,
    /// Joint speed limit `|u_i| ≤ ū` \[rad/s\]: the control set `U` of the Newton-Euler OCP
    /// (6.16). The Lagrangian OCP (6.24) bounds the torques only.
    pub speed_limit: f64,
    /// Joint torque limit `|Γ_i| ≤ Γ̄` \[Nm\]: the control set `U` of the Lagrangian OCP
    /// (6.24), and of the Newton-Euler torques if `limit_newton_euler_torques`.
    pub torque_limit: f64,
    /// Also bound the Newton-Euler torques by `torque_limit` (path bounds on its torque
    /// output). Off by default: the thesis' Newton-Euler OCP (6.16) has no torque limit.
    pub limit_newton_euler_torques: bool,
    /// Settings of the SQP solver.
    pub sqp: SqpSettings,
    /// The QP backend.
    pub backend: Backend,
}

/// The SQP settings of the arm controllers: the defaults, except
/// - a stationarity tolerance of `10⁻⁴` (the costs are of order `10²`-`10³`, so this is
///   `10⁻⁶`-`10⁻⁷` relative; the closed-loop figures agree to four digits with `10⁻⁶`),
/// - [`Regularization::Clip`]: the Hessians of `‖Γ‖²` and of the end-effector error are
///   indefinite away from the solution; clipping their negative curvature takes about a
///   quarter fewer SQP iterations here than mirroring it, with the same closed loops.
///
/// The Hessian is the default exact one ([`nmpc::HessianApproximation::Exact`]): with the
/// Riccati backend the SQP keeps it unmodified wherever the QP's reduced Hessian is
/// positive definite (`SqpSettings::reduced_hessian_test`), which along the benchmark loop
/// takes the Lagrangian arm's mean SQP iterations from 4.57 with the cost-only Hessian
/// (the earlier choice here) to 4.02, and its callgrind instructions along the loop from
/// 138.6 M to 122.1 M. The real-time iteration, which keeps the convexified Hessian, does
/// better with the cost-only one (36.8 M instead of 58.7 M instructions, Σ V_N 24804
/// instead of 25474 along the loop); the chapter's controllers run full solves. For the
/// Newton-Euler model, whose dynamics are linear, the two are the same Hessian.
pub fn solver_settings() -> SqpSettings {
    SqpSettings {
        tol_stationarity: 1e-4,
        regularization: Regularization::Clip,
        ..SqpSettings::default()
    }
}

impl ArmSettings {
    /// The controller of `formulation` and `objective` from `q0` to [`TARGET`], with the
    /// chapter's defaults.
    pub fn new(formulation: Formulation, objective: Objective, q0: [f64; 3]) -> Self {
        ArmSettings {
            formulation,
            objective,
            q0,
            target: TARGET,
            horizon: HORIZON,
            tolerance: TOLERANCE,
            max_steps: MAX_STEPS,
            speed_limit: SPEED_LIMIT,
            torque_limit: TORQUE_LIMIT,
            limit_newton_euler_torques: false,
            sqp: solver_settings(),
            backend: Backend::Riccati,
        }
    }

    /// The settings for a run length: a short run changes nothing but the step limit
    /// (at most [`SHORT_MAX_STEPS`]), as the arm's runs are short already.
    pub fn with_length(mut self, length: RunLength) -> Self {
        if length == RunLength::Short {
            self.max_steps = self.max_steps.min(SHORT_MAX_STEPS);
        }
        self
    }

    /// The Newton-Euler OCP (6.16) of these settings: `N` stages, joint speeds within
    /// `±speed_limit`, and torque path bounds `±torque_limit` if
    /// `limit_newton_euler_torques`. The stage parameters are left at zero: set them per
    /// step with [`ArmSettings::stage_params`] (as [`run()`] does).
    pub fn newton_euler_ocp(&self) -> Result<Ocp<newton_euler::Model>, ScenarioError> {
        self.validate()?;
        let (speed, torque) = (self.speed_limit, self.torque_limit);
        let mut ocp = Ocp::new(newton_euler::Model, self.horizon)
            .and_then(|o| o.control_bounds(&[-speed; 3], &[speed; 3]))
            .map_err(ocp_error)?;
        if self.limit_newton_euler_torques {
            ocp = ocp
                .path_bounds(&[-torque; 3], &[torque; 3])
                .map_err(ocp_error)?;
        }
        Ok(ocp)
    }

    /// The Lagrangian OCP (6.24) of these settings: `N` stages, joint torques within
    /// `±torque_limit`; stage parameters as for [`ArmSettings::newton_euler_ocp`].
    pub fn lagrangian_ocp(&self) -> Result<Ocp<lagrangian::Model>, ScenarioError> {
        self.validate()?;
        let torque = self.torque_limit;
        Ocp::new(lagrangian::Model, self.horizon)
            .and_then(|o| o.control_bounds(&[-torque; 3], &[torque; 3]))
            .map_err(ocp_error)
    }

    /// The parameters `p_j = (φ(n + j), x*₁, x*₂)` of stage `j = 0..=N` of the OCP solved at
    /// closed-loop step `n`: `φ` from [`preference::weight`] with the shift `σ` of the
    /// initial end effector ([`preference::shift`] at `q₀`), `φ ≡ 0` for
    /// [`Objective::Regulation`].
    pub fn stage_params(&self, n: usize, j: usize) -> [f64; 3] {
        let mut x0 = [0.0; 6];
        x0[..3].copy_from_slice(&self.q0);
        let sigma = preference::shift(link_ends(&x0)[2], self.target);
        let phi = match self.objective {
            Objective::Dual => preference::weight((n + j) as f64, preference::RHO, sigma),
            Objective::Regulation => 0.0,
        };
        [phi, self.target[0], self.target[1]]
    }

    fn validate(&self) -> Result<(), ScenarioError> {
        let finite = self.q0.iter().chain(&self.target).all(|v| v.is_finite());
        let positive = [self.tolerance, self.speed_limit, self.torque_limit]
            .iter()
            .all(|v| v.is_finite() && *v > 0.0);
        if !finite || !positive || self.horizon == 0 {
            return Err(ScenarioError(format!(
                "arm settings need a finite q0 and target, a finite positive tolerance, speed \
                 limit and torque limit, and a horizon of at least one step; got {self:?}"
            )));
        }
        Ok(())
    }
}

/// Runs the closed loop of `settings` and collects the series and metrics of §6.5-§6.6.
///
/// At step `n` every stage `j = 0..=N` of the OCP gets `p_j = (φ(n + j), x*)` before the
/// solve, with `φ` from [`preference::weight`] and `σ` from the initial end effector
/// (`φ ≡ 0` for [`Objective::Regulation`]). The plant is the controller's own model. The
/// run stops when the end effector is within the tolerance, at the step limit, or at the
/// first solve that leaves no usable iterate (`converged` is then `false`).
pub fn run(settings: &ArmSettings) -> Result<ScenarioRun, ScenarioError> {
    settings.validate()?;
    // Both models start at rest: x = (q₀, u_prev = 0), resp. x = (q₀, q̇ = 0).
    let mut x0 = [0.0; 6];
    x0[..3].copy_from_slice(&settings.q0);
    match settings.formulation {
        Formulation::NewtonEuler => {
            let ocp = settings.newton_euler_ocp()?;
            let torques = |x: &[f64], u: &[f64]| newton_euler::stage_torques(&array(x), &array(u));
            with_backend(
                ocp,
                settings,
                &x0,
                &Hooks {
                    torques: &torques,
                    model_error: None,
                },
            )
        }
        Formulation::Lagrangian => {
            let ocp = settings.lagrangian_ocp()?;
            let torques = |_: &[f64], u: &[f64]| array(u);
            let hooks = Hooks {
                torques: &torques,
                model_error: Some(&lagrangian_step_error),
            };
            with_backend(ocp, settings, &x0, &hooks)
        }
    }
}

/// An OCP set-up error as a scenario error.
fn ocp_error(e: OcpError) -> ScenarioError {
    ScenarioError(format!("arm OCP: {e}"))
}

/// `(x, u) ↦ Γ`: the joint torques applied at a step with state `x` and control `u`.
type TorqueFn = dyn Fn(&[f64], &[f64]) -> [f64; 3];
/// `(x, u, x⁺) ↦` the one-step error of the model's discretisation.
type StepErrorFn = dyn Fn(&[f64], &[f64], &[f64]) -> f64;

/// The formulation-specific parts of the figures.
struct Hooks<'a> {
    /// The joint torques of a step.
    torques: &'a TorqueFn,
    /// The model's one-step error against a reference integration, if it has one.
    model_error: Option<&'a StepErrorFn>,
}

/// The first `N` entries of `v` as an array (callers pass slices of the model's lengths).
fn array<const N: usize>(v: &[f64]) -> [f64; N] {
    let mut a = [0.0; N];
    a.copy_from_slice(&v[..N]);
    a
}

/// The motion of the continuous arm `q̈ = M⁻¹(Γ − Cq̇ − G)` over one interval `τ` from
/// `x = (q, q̇)` with the torque `u` held constant: classical RK4 with 50 substeps (its
/// error is far below the figures it is compared with). `x` has 6 entries and `u` 3.
pub fn lagrangian_reference_step(x: &[f64], u: &[f64]) -> [f64; 6] {
    let gamma: [f64; 3] = array(u);
    let rhs = |s: &[f64; 6]| {
        let (q, qd) = lagrangian::split(s);
        let qdd = lagrangian::forward_dynamics(&q, &qd, &gamma);
        [qd[0], qd[1], qd[2], qdd[0], qdd[1], qdd[2]]
    };
    let substeps = 50;
    let h = TAU / substeps as f64;
    let mut s: [f64; 6] = array(x);
    let axpy = |s: &[f64; 6], a: f64, k: &[f64; 6]| std::array::from_fn(|i| s[i] + a * k[i]);
    for _ in 0..substeps {
        let k1 = rhs(&s);
        let k2 = rhs(&axpy(&s, 0.5 * h, &k1));
        let k3 = rhs(&axpy(&s, 0.5 * h, &k2));
        let k4 = rhs(&axpy(&s, h, &k3));
        s = std::array::from_fn(|i| s[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
    }
    s
}

/// `‖q⁺ − q_ref(τ)‖∞` \[rad\]: how far the constant-acceleration step (6.27)-(6.28) from `x`
/// under the torque `u`, which landed at `next`, is from [`lagrangian_reference_step`].
fn lagrangian_step_error(x: &[f64], u: &[f64], next: &[f64]) -> f64 {
    let reference = lagrangian_reference_step(x, u);
    (0..3).fold(0.0, |m, i| m.max((next[i] - reference[i]).abs()))
}

fn with_backend<M: Model>(
    ocp: Ocp<M>,
    settings: &ArmSettings,
    x0: &[f64],
    hooks: &Hooks<'_>,
) -> Result<ScenarioRun, ScenarioError> {
    match settings.backend {
        Backend::Riccati => {
            let sqp = Sqp::<M, RiccatiQp>::with_qp_settings(
                ocp,
                settings.sqp.clone(),
                RiccatiSettings::default(),
            )
            .map_err(|e| solver_error(&e))?;
            closed_loop(sqp, settings, x0, hooks)
        }
        Backend::Clarabel => {
            let sqp = Sqp::<M, ClarabelQp>::with_qp_settings(
                ocp,
                settings.sqp.clone(),
                Default::default(),
            )
            .map_err(|e| solver_error(&e))?;
            closed_loop(sqp, settings, x0, hooks)
        }
    }
}

fn solver_error(e: &dyn std::fmt::Display) -> ScenarioError {
    ScenarioError(format!("arm solver: {e}"))
}

/// The receding-horizon loop. The runtime's `simulate` keeps the parameters fixed during a
/// run, so the loop advances it one step at a time, setting `φ(n + j)` on every stage in
/// between, and joins the one-step records.
fn closed_loop<M: Model, Q: QpSolver>(
    mut sqp: Sqp<M, Q>,
    settings: &ArmSettings,
    x0: &[f64],
    hooks: &Hooks<'_>,
) -> Result<ScenarioRun, ScenarioError> {
    let target = settings.target;
    let within = |x: &[f64]| distance(link_ends(x)[2], target) <= settings.tolerance;
    let one_step = Simulation {
        max_steps: 1,
        stop_on_failure: true,
    };
    // A zero-step simulation gives the empty record that the steps are appended to.
    let empty = Simulation {
        max_steps: 0,
        stop_on_failure: true,
    };
    let mut record = simulate(&mut sqp, x0, &empty, |_, _| false).map_err(|e| solver_error(&e))?;
    let mut phis = Vec::new();
    let mut converged = within(x0);
    while !converged && record.steps() < settings.max_steps {
        let n = record.steps();
        for j in 0..=settings.horizon {
            sqp.set_stage_params(j, &settings.stage_params(n, j))
                .map_err(|e| solver_error(&e))?;
        }
        let step = simulate(&mut sqp, record.final_state(), &one_step, |_, _| false)
            .map_err(|e| solver_error(&e))?;
        phis.push(settings.stage_params(n, 0)[0]);
        let failed = matches!(
            step.stop,
            StopReason::SolverFailure | StopReason::NonFinitePlant
        );
        append(&mut record, step);
        converged = within(record.final_state());
        if failed {
            break;
        }
    }
    if converged {
        record.stop = StopReason::Criterion;
    }
    Ok(summarise(settings, record, converged, phis, hooks))
}

/// Appends the record of one step, which starts at `r`'s final state, to `r`.
fn append(r: &mut ClosedLoopRecord, step: ClosedLoopRecord) {
    r.states.extend_from_slice(step.final_state());
    r.controls.extend_from_slice(&step.controls);
    r.value_function.extend_from_slice(&step.value_function);
    r.stage_cost.extend_from_slice(&step.stage_cost);
    r.status.extend_from_slice(&step.status);
    r.iterations.extend_from_slice(&step.iterations);
    r.qp_iterations.extend_from_slice(&step.qp_iterations);
    r.timing.extend_from_slice(&step.timing);
    r.preparation.extend_from_slice(&step.preparation);
    r.stop = step.stop;
}

/// The positions of joint 2, joint 3 and the tip, `Σ_{i≤k} l(cos θ_i, sin θ_i)` with the
/// absolute link angles `θ_i = q_1 + … + q_i` (the first three entries of `x`).
pub fn link_ends(x: &[f64]) -> [[f64; 2]; 3] {
    let mut ends = [[0.0; 2]; 3];
    let (mut angle, mut at) = (0.0, [0.0, 0.0]);
    for (k, end) in ends.iter_mut().enumerate() {
        angle += x[k];
        at[0] += newton_euler::LENGTH * angle.cos();
        at[1] += newton_euler::LENGTH * angle.sin();
        *end = at;
    }
    ends
}

fn distance(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

fn mean(v: impl ExactSizeIterator<Item = f64>) -> f64 {
    let n = v.len();
    if n == 0 {
        0.0
    } else {
        v.sum::<f64>() / n as f64
    }
}

/// The series and metrics of a run:
/// - series `torque 1..3` \[Nm\] (per step `n < steps`), `phi` (stage 0's weight per step),
///   `end-effector error` \[m\] and the link end points `joint 2 x`, `joint 2 y`, `joint 3 x`,
///   `joint 3 y`, `tip x`, `tip y` \[m\] (per state, `n = 0..=steps`, for plots of the poses);
/// - metrics `effort` `E = Σ_n τ‖Γ_n‖²` \[Nm²s\] (6.12) with `S = I` (the integral of the
///   piecewise-constant torque record), `effort (sum)` `Σ_n ‖Γ_n‖²` \[Nm²\], `peak torque`
///   `max_{n,i} |Γ_{n,i}|` \[Nm\], `error` (final) \[m\], `steps`, `mean solve time` and
///   `max solve time` \[s\] (wall time of each OCP solve), `mean SQP iterations`,
///   `V_N increases` (steps with `V_N(x(n+1)) > V_N(x(n))`, Fig. 6.8 shows none), and for the
///   Lagrangian model `discretisation error` \[rad\], the largest angle error of a step
///   (6.27)-(6.28) against [`lagrangian_reference_step`] along the run.
fn summarise(
    settings: &ArmSettings,
    record: ClosedLoopRecord,
    converged: bool,
    phis: Vec<f64>,
    hooks: &Hooks<'_>,
) -> ScenarioRun {
    let steps = record.steps();
    let torques: Vec<[f64; 3]> = (0..steps)
        .map(|n| (hooks.torques)(record.x(n), record.u(n)))
        .collect();
    let effort_sum: f64 = torques.iter().flatten().map(|t| t * t).sum();
    let peak = torques.iter().flatten().fold(0.0f64, |m, t| m.max(t.abs()));
    let ends: Vec<[[f64; 2]; 3]> = (0..=steps).map(|n| link_ends(record.x(n))).collect();
    let errors: Vec<f64> = ends
        .iter()
        .map(|e| distance(e[2], settings.target))
        .collect();
    let times: Vec<f64> = record
        .timing
        .iter()
        .map(|t| t.total.as_secs_f64())
        .collect();
    let increases = record
        .value_function
        .windows(2)
        .filter(|v| v[1] > v[0])
        .count();

    let series_of = |name: String, unit: &str, values: Vec<f64>| Series {
        name,
        unit: unit.into(),
        values,
    };
    let mut series: Vec<Series> = (0..3)
        .map(|i| {
            let values = torques.iter().map(|g| g[i]).collect();
            series_of(format!("torque {}", i + 1), "Nm", values)
        })
        .collect();
    series.push(series_of("phi".into(), "", phis));
    series.push(series_of("end-effector error".into(), "m", errors.clone()));
    for (k, point) in ["joint 2", "joint 3", "tip"].iter().enumerate() {
        for (c, axis) in ["x", "y"].iter().enumerate() {
            let values = ends.iter().map(|e| e[k][c]).collect();
            series.push(series_of(format!("{point} {axis}"), "m", values));
        }
    }

    let metric = |name: &str, unit: &str, value: f64| Metric {
        name: name.into(),
        unit: unit.into(),
        value,
        thesis: None,
    };
    let mut metrics = vec![
        metric("effort", "Nm²s", TAU * effort_sum),
        metric("effort (sum)", "Nm²", effort_sum),
        metric("peak torque", "Nm", peak),
        metric("error", "m", errors[steps]),
        metric("steps", "", steps as f64),
        metric("mean solve time", "s", mean(times.iter().copied())),
        metric(
            "max solve time",
            "s",
            times.iter().copied().fold(0.0, f64::max),
        ),
        metric(
            "mean SQP iterations",
            "",
            mean(record.iterations.iter().map(|&i| i as f64)),
        ),
        metric("V_N increases", "", increases as f64),
    ];
    if let Some(model_error) = hooks.model_error {
        let worst = (0..steps).fold(0.0f64, |m, n| {
            m.max(model_error(record.x(n), record.u(n), record.x(n + 1)))
        });
        metrics.push(metric("discretisation error", "rad", worst));
    }

    let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect();
    let (state_names, control_names) = match settings.formulation {
        Formulation::NewtonEuler => (
            names(&["q1", "q2", "q3", "u1 prev", "u2 prev", "u3 prev"]),
            names(&["q1 rate", "q2 rate", "q3 rate"]),
        ),
        Formulation::Lagrangian => (
            names(&["q1", "q2", "q3", "q1 rate", "q2 rate", "q3 rate"]),
            names(&["torque 1", "torque 2", "torque 3"]),
        ),
    };
    let [q1, q2, q3] = settings.q0;
    ScenarioRun {
        scenario: "ch6-arm".into(),
        label: format!(
            "{:?}, {:?}, q0 = ({q1:.4}, {q2:.4}, {q3:.4})",
            settings.formulation, settings.objective
        ),
        sampling_time: TAU,
        state_names,
        control_names,
        converged,
        record,
        series,
        aims: vec![Aim::Target {
            name: "target x*".into(),
            at: settings.target,
        }],
        // The joint angles are no position; the poses plot draws the end effector's plane.
        plane: None,
        metrics,
    }
}
