//! The closed loops of §4.5.2 (Figs. 4.4-4.6) and their records, series and metrics.

use crate::acceleration::admissible::PlanarAdmissibleSet;
use crate::acceleration::certificate::{growth_bound, maneuver_times, Part1Reading};
use nmpc::{
    simulate_with_plant, ClosedLoopRecord, Model, QpSolver, RiccatiQp, RiccatiSettings, Simulation,
    Sqp, SqpSettings,
};
use nmpc_certify::monitor::{check_relaxed_lyapunov, MonitorSettings};
use nmpc_certify::quadrature::QuadratureSettings;

use super::controller::{Orientation, RegulationSettings};
use super::plant::{distance_to_boundary, integrate, planar_margin};
use super::{double_integrator, robot};
use crate::{Aim, Metric, RunLength, ScenarioError, ScenarioRun, Series};

/// Scenario identifier of the reduced-model runs.
pub const SCENARIO: &str = "ch4-acceleration";
/// Scenario identifier of the 6-state runs.
pub const SCENARIO_ROBOT: &str = "ch4-acceleration-6-state";

/// The convergence criterion of §4.5.2: ‖x − x*‖ ≤ 0.01 (all states of the model).
pub const CONVERGENCE_RADIUS: f64 = 0.01;

/// Fine RK4 steps per sampling interval of the plant. The position between two fine
/// instants can exceed the larger of them by at most ā(τ/M)²/8 = 1.25·10⁻⁷ m (M = 100,
/// τ = 0.1 s, ā = 1), far below the intersample bound ετ ≈ 4.5·10⁻⁴ m being checked.
pub const PLANT_SUBSTEPS: usize = 100;

/// The four initial states (x₁, x₂, x₄, x₅) of the reduced model, all in the controller's
/// set A_ε (the thesis' Fig. 4.4 shows four states in A but prints none):
/// a far corner at rest; a state moving away from the origin at 0.99 m/s whose braking
/// stop is 1 cm inside the barrier; a state at the speed bound heading to the wall (the
/// overshooting barrier state (−0.5, −1) of the admissible-set tests moved 1 cm inward);
/// and one heading across with a braking stop 1.2 cm inside the barrier of the other axis.
pub const INITIAL_CONDITIONS: [[f64; 4]; 4] = [
    [-0.95, 0.95, 0.0, 0.0],
    [0.5, -0.3, 0.99, 0.2],
    [-0.49, 0.6, -1.0, -0.5],
    [0.2, 0.9, -0.8, 0.42],
];

/// A state on the barrier of A: (x₁, x₄) = (0.5, 1) brakes to rest exactly at x₁ = x̄ = 1.
/// It is in A but not in the tightened A_ε, so only the untightened controller accepts it.
pub const BARRIER_START: [f64; 4] = [0.5, -0.3, 1.0, 0.2];

/// The 6-state initial state of the free-orientation run (x₁, x₂, x₃, x₄, x₅, x₆).
pub const FREE_ORIENTATION_START: [f64; 6] = [-0.6, 0.5, 0.5, 0.3, -0.2, 0.1];

/// Metric names (shared by every run, so tests and tables can look them up).
pub mod metric {
    /// Closed-loop steps until ‖x‖ ≤ 0.01 (NaN if not reached).
    pub const STEPS: &str = "steps to converge";
    /// The same in seconds.
    pub const TIME: &str = "time to converge";
    /// Smallest slack of A (physical limits x̄, v̄) over the closed-loop samples.
    pub const MARGIN_SAMPLES: &str = "min admissibility margin (samples)";
    /// Smallest slack of A over the fine plant instants between the samples.
    pub const MARGIN_BETWEEN: &str = "min admissibility margin (between samples)";
    /// max |u₁| and max |u₂| (the applied accelerations).
    pub const MAX_U: [&str; 2] = ["max |u1|", "max |u2|"];
    /// max |x₄|, max |x₅| over the samples.
    pub const MAX_SPEED: [&str; 2] = ["max |x4|", "max |x5|"];
    /// max |x₁|, max |x₂| over the samples.
    pub const MAX_POSITION: [&str; 2] = ["max |x1|", "max |x2|"];
    /// min over the steps of (V_n − V_{n+1}) / ∫₀^δ ℓ, the empirical α of (2.42).
    pub const EMPIRICAL_ALPHA: &str = "empirical alpha (min)";
    /// Steps where V increased beyond the monitor's tolerance.
    pub const V_INCREASES: &str = "V increases";
    /// Steps violating (2.42) with the certified α (when the printed formulas certify one).
    pub const LYAPUNOV_VIOLATIONS: &str = "relaxed Lyapunov violations";
    /// α_{T,δ} of (2.41) from (4.16) as printed.
    pub const ALPHA_PRINTED: &str = "alpha_T (4.16 as printed)";
    /// α_{T,δ} from the derived (valid) Part I of (4.16).
    pub const ALPHA_DERIVED: &str = "alpha_T (4.16 derived)";
    /// T = Nτ.
    pub const HORIZON: &str = "prediction horizon T";
    /// Solves that did not return `Solved`.
    pub const FAILURES: &str = "solver failures";
    /// Mean SQP iterations per solve.
    pub const ITERATIONS: &str = "mean SQP iterations";
    /// Mean and largest wall time of one solve.
    pub const SOLVE_TIME: [&str; 2] = ["mean solve time", "max solve time"];
    /// Mean time per solve in the model kernels, the QP assembly and the QP backend.
    pub const TIME_SPLIT: [&str; 3] = ["mean model time", "mean QP assembly time", "mean QP time"];
    /// max |x₃| and max |x₆| (6-state runs).
    pub const MAX_ORIENTATION: [&str; 2] = ["max |x3|", "max |x6|"];
}

/// What a closed loop leaves behind besides its record: the smallest admissibility margin
/// over the fine plant instants of each step.
struct Loop {
    record: ClosedLoopRecord,
    between: Vec<f64>,
}

/// Runs the closed loop of Algorithm 1 (m = 1) from `x0` until ‖x‖ ≤ 0.01 or `max_steps`,
/// with the plant integrating `rhs(x, u, ẋ)` by [`PLANT_SUBSTEPS`] RK4 steps per interval
/// and `margin(x)` evaluated at every fine instant.
fn closed_loop<M: Model, Q: QpSolver>(
    sqp: &mut Sqp<M, Q>,
    x0: &[f64],
    max_steps: usize,
    rhs: impl Fn(&[f64], &[f64], &mut [f64]),
    margin: impl Fn(&[f64]) -> f64,
) -> Result<Loop, ScenarioError> {
    let dt = sqp.ocp().interval();
    let mut between = Vec::new();
    let plant = |x: &[f64], u: &[f64], next: &mut [f64]| {
        next.copy_from_slice(x);
        let mut smallest = f64::INFINITY;
        integrate(
            next,
            dt,
            PLANT_SUBSTEPS,
            |y, out| rhs(y, u, out),
            |y| smallest = nan_min(smallest, margin(y)),
        );
        between.push(smallest);
    };
    let options = Simulation {
        max_steps,
        stop_on_failure: true,
    };
    let record = simulate_with_plant(sqp, x0, &options, plant, |_, x| {
        norm(x) <= CONVERGENCE_RADIUS
    })
    .map_err(|e| ScenarioError(format!("closed loop: {e}")))?;
    Ok(Loop { record, between })
}

/// ‖x‖₂.
fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// min(a, b), NaN if either is (`f64::min` would hide a NaN margin of a broken run).
fn nan_min(a: f64, b: f64) -> f64 {
    if a.is_nan() || b.is_nan() {
        f64::NAN
    } else {
        a.min(b)
    }
}

/// max(a, b), NaN if either is.
fn nan_max(a: f64, b: f64) -> f64 {
    -nan_min(-a, -b)
}

/// The world-frame view (x₁, x₂, ẋ₁, ẋ₂) of a model's state (the accelerations u₁, u₂
/// are the first two controls of both models).
type View = fn(&[f64]) -> [f64; 4];

const REDUCED_VIEW: View = |x| [x[0], x[1], x[2], x[3]];

const ROBOT_VIEW: View = |x| {
    let w = robot::world_velocity([x[0], x[1], x[2], x[3], x[4], x[5]]);
    [x[0], x[1], w[0], w[1]]
};

/// How a run measures admissibility: `margin(x)` is the smallest slack of the set the run
/// certifies (positive inside), at samples and fine instants alike; `boundary` is the planar
/// set whose boundary distance is plotted.
struct Admissibility<'a> {
    margin: &'a dyn Fn(&[f64]) -> f64,
    boundary: PlanarAdmissibleSet,
}

/// Builds the run's series and metrics from the loop (see [`metric`]).
fn assemble(
    settings: &RegulationSettings,
    scenario: &str,
    label: String,
    names: (&[&str], &[&str]),
    view: View,
    admissibility: &Admissibility<'_>,
    run: Loop,
) -> Result<ScenarioRun, ScenarioError> {
    let Loop { record, between } = run;
    let set = admissibility.boundary;
    let steps = record.steps();
    let states: Vec<&[f64]> = (0..=steps).map(|n| record.x(n)).collect();
    let controls: Vec<&[f64]> = (0..steps).map(|n| record.u(n)).collect();
    let world: Vec<[f64; 4]> = states.iter().map(|x| view(x)).collect();
    let accel: Vec<[f64; 2]> = controls.iter().map(|u| [u[0], u[1]]).collect();
    let converged = norm(record.final_state()) <= CONVERGENCE_RADIUS;

    let monitor = |alpha: f64| {
        let s = MonitorSettings {
            certified_alpha: alpha,
            ..MonitorSettings::default()
        };
        check_relaxed_lyapunov(&record.value_function, &record.stage_cost, &s)
            .map_err(|e| ScenarioError(format!("Lyapunov monitor: {e}")))
    };
    let decrease = monitor(0.0)?;
    let alphas = certified_alphas(settings)?;
    // The printed formulas' α when they certify one (else 0: only the decrease is
    // checked); NaN (no index for T ≤ δ) also falls back to 0.
    let certified = if alphas[0] > 0.0 {
        alphas[0].min(1.0)
    } else {
        0.0
    };
    let relaxed = monitor(certified)?;

    let tau = settings.sampling_time;
    let mut metrics = Vec::new();
    let mut push = |name: &str, unit: &str, value: f64, thesis: Option<f64>| {
        metrics.push(Metric {
            name: name.into(),
            unit: unit.into(),
            value,
            thesis,
        })
    };
    let steps_to_converge = if converged { steps as f64 } else { f64::NAN };
    push(metric::STEPS, "", steps_to_converge, None);
    push(metric::TIME, "s", steps_to_converge * tau, None);
    let sample_margin = states
        .iter()
        .map(|x| (admissibility.margin)(x))
        .fold(f64::INFINITY, nan_min);
    push(metric::MARGIN_SAMPLES, "m", sample_margin, None);
    let between_margin = between.iter().copied().fold(f64::INFINITY, nan_min);
    push(metric::MARGIN_BETWEEN, "m", between_margin, None);
    for i in 0..2 {
        let max_u = accel.iter().map(|a| a[i].abs()).fold(0.0, nan_max);
        push(metric::MAX_U[i], "m/s²", max_u, None);
    }
    for i in 0..2 {
        let max_v = world.iter().map(|w| w[2 + i].abs()).fold(0.0, nan_max);
        push(metric::MAX_SPEED[i], "m/s", max_v, None);
    }
    for i in 0..2 {
        let max_x = world.iter().map(|w| w[i].abs()).fold(0.0, nan_max);
        push(metric::MAX_POSITION[i], "m", max_x, None);
    }
    let empirical = decrease
        .min_empirical_alpha
        .map_or(f64::NAN, |(_, alpha)| alpha);
    push(metric::EMPIRICAL_ALPHA, "", empirical, None);
    push(
        metric::V_INCREASES,
        "",
        decrease.violations.len() as f64,
        None,
    );
    push(
        metric::LYAPUNOV_VIOLATIONS,
        "",
        relaxed.violations.len() as f64,
        None,
    );
    push(metric::ALPHA_PRINTED, "", alphas[0], None);
    push(metric::ALPHA_DERIVED, "", alphas[1], None);
    push(
        metric::HORIZON,
        "s",
        settings.prediction_horizon(),
        Some(2.45),
    );
    let failures = record.status.iter().filter(|s| !s.is_solved()).count();
    push(metric::FAILURES, "", failures as f64, None);
    let mean_iterations = record.iterations.iter().sum::<usize>() as f64 / steps.max(1) as f64;
    push(metric::ITERATIONS, "", mean_iterations, None);
    let times: Vec<f64> = record
        .timing
        .iter()
        .map(|t| t.total.as_secs_f64() * 1e6)
        .collect();
    let mean_time = times.iter().sum::<f64>() / times.len().max(1) as f64;
    push(metric::SOLVE_TIME[0], "µs", mean_time, None);
    push(
        metric::SOLVE_TIME[1],
        "µs",
        times.iter().copied().fold(0.0, nan_max),
        None,
    );
    let mean = |part: fn(&nmpc::Timing) -> std::time::Duration| {
        record
            .timing
            .iter()
            .map(|t| part(t).as_secs_f64() * 1e6)
            .sum::<f64>()
            / steps.max(1) as f64
    };
    push(metric::TIME_SPLIT[0], "µs", mean(|t| t.model), None);
    push(metric::TIME_SPLIT[1], "µs", mean(|t| t.qp_assembly), None);
    push(metric::TIME_SPLIT[2], "µs", mean(|t| t.qp_solve), None);
    if names.0.len() == robot::NX {
        for (i, j) in [(0, 2), (1, 5)] {
            let m = states.iter().map(|x| x[j].abs()).fold(0.0, nan_max);
            push(
                metric::MAX_ORIENTATION[i],
                if i == 0 { "rad" } else { "rad/s" },
                m,
                None,
            );
        }
    }

    let series = |name: &str, unit: &str, values: Vec<f64>| Series {
        name: name.into(),
        unit: unit.into(),
        values,
    };
    let mut all = vec![
        series("velocity x4", "m/s", world.iter().map(|w| w[2]).collect()),
        series("velocity x5", "m/s", world.iter().map(|w| w[3]).collect()),
        series(
            "acceleration u1",
            "m/s²",
            accel.iter().map(|a| a[0]).collect(),
        ),
        series(
            "acceleration u2",
            "m/s²",
            accel.iter().map(|a| a[1]).collect(),
        ),
        series(
            "distance to boundary of A",
            "m",
            world
                .iter()
                .map(|w| distance_to_boundary(&set, *w))
                .collect(),
        ),
        series("admissibility margin between samples", "m", between),
        series(
            "empirical alpha",
            "",
            decrease
                .steps
                .iter()
                .map(|c| c.empirical_alpha.unwrap_or(f64::NAN))
                .collect(),
        ),
    ];
    if names.0.len() == robot::NX {
        all.push(series(
            "orientation x3",
            "rad",
            states.iter().map(|x| x[2]).collect(),
        ));
    }

    Ok(ScenarioRun {
        scenario: scenario.to_string(),
        label,
        sampling_time: tau,
        state_names: names.0.iter().map(|s| s.to_string()).collect(),
        control_names: names.1.iter().map(|s| s.to_string()).collect(),
        converged,
        record,
        series: all,
        aims: vec![Aim::Target {
            name: "target x* = 0".into(),
            at: [0.0, 0.0],
        }],
        metrics,
        plane: Some([0, 1]),
    })
}

/// α_{T,δ} (2.41) at the settings' T = Nτ and δ = τ, from (4.16) as printed and from its
/// derived (valid) reading, with the maneuver times (4.15) of the settings' limits and
/// λ = 0.01. Horizons with T ≤ δ have no index (NaN).
pub fn certified_alphas(settings: &RegulationSettings) -> Result<[f64; 2], ScenarioError> {
    let times =
        maneuver_times(&settings.axes).map_err(|e| ScenarioError(format!("(4.15): {e}")))?;
    let (t, delta) = (settings.prediction_horizon(), settings.sampling_time);
    if t <= delta {
        return Ok([f64::NAN; 2]);
    }
    let mut out = [0.0; 2];
    for (o, reading) in out
        .iter_mut()
        .zip([Part1Reading::AsPrinted, Part1Reading::Derived])
    {
        let b = growth_bound(&times, double_integrator::LAMBDA, reading)
            .map_err(|e| ScenarioError(format!("(4.16): {e}")))?;
        *o = b
            .alpha(t, delta, &QuadratureSettings::default())
            .map_err(|e| ScenarioError(format!("(2.41): {e}")))?
            .alpha;
    }
    Ok(out)
}

/// Step limit of a run: 30 s of closed loop for `Full`, 12 s for `Short`. Every run stops
/// at the convergence criterion, which they meet after 5-7 s, and a whole run takes a few
/// tens of milliseconds even in a debug test build (the models and the runtime are
/// optimised there), so `Short` differs only by failing sooner if a run does not converge.
fn step_limit(length: RunLength) -> usize {
    match length {
        RunLength::Full => 300,
        RunLength::Short => 120,
    }
}

/// The closed loop of the reduced model (4.6) from `x0` = (x₁, x₂, x₄, x₅) with the
/// Riccati QP backend.
pub fn run_reduced(
    settings: &RegulationSettings,
    x0: [f64; 4],
    length: RunLength,
) -> Result<ScenarioRun, ScenarioError> {
    run_reduced_with::<RiccatiQp>(settings, x0, length, RiccatiSettings::default())
}

/// [`run_reduced`] with any QP backend (e.g. clarabel, to compare).
pub fn run_reduced_with<Q: QpSolver>(
    settings: &RegulationSettings,
    x0: [f64; 4],
    length: RunLength,
    qp_settings: Q::Settings,
) -> Result<ScenarioRun, ScenarioError> {
    let ocp = settings.double_integrator_ocp()?;
    let p = [settings.axes[0].acceleration, settings.axes[1].acceleration];
    let mut sqp = Sqp::<_, Q>::with_qp_settings(ocp, SqpSettings::default(), qp_settings)
        .map_err(|e| ScenarioError(format!("solver set-up: {e}")))?;
    let set = PlanarAdmissibleSet {
        axes: settings.axes,
    };
    let margin = |x: &[f64]| planar_margin(&set, [x[0], x[1], x[2], x[3]]);
    let run = closed_loop(
        &mut sqp,
        &x0,
        step_limit(length),
        |x, u, out| {
            let dx = double_integrator::f([x[0], x[1], x[2], x[3]], [u[0], u[1]], p);
            out.copy_from_slice(&dx);
        },
        margin,
    )?;
    assemble(
        settings,
        SCENARIO,
        format!(
            "x0 = ({}, {}, {}, {}), N = {}{}",
            x0[0],
            x0[1],
            x0[2],
            x0[3],
            settings.horizon,
            match settings.tightening {
                super::Tightening::IntersampleBound => "",
                super::Tightening::None => ", untightened",
            }
        ),
        (&["x1", "x2", "x4", "x5"], &["u1", "u2"]),
        REDUCED_VIEW,
        &Admissibility {
            margin: &margin,
            boundary: set,
        },
        run,
    )
}

/// The closed loop of the 6-state model (2.45) from `x0`, on the Riccati QP backend.
///
/// The fixed orientation is the pair of equality bounds x₃ = x₆ = 0 (lower = upper) on
/// every predicted state; the Riccati backend imposes them as equality rows, and the SQP
/// leaves the fixed variables out of the Hessian's convexification, so the solves take the
/// reduced model's iterations (`runtime/tests/it/qp/fixed_bounds.rs` checks both against the
/// reduced model).
///
/// The admissibility margin: with [`Orientation::Fixed`] that of the thesis' A for
/// (x₁, x₂, ẋ₁, ẋ₂) (x₃ = x₆ = 0 are reported as metrics); with [`Orientation::Free`],
/// whose admissible set is not known in closed form, the smallest slack of the state
/// constraints X of (4.1) (|x₁|, |x₂| ≤ x̄, |x₃| ≤ x̄₃, |x₄|, |x₅| ≤ v̄, |x₆| ≤ ω̄): the run
/// checks that X is never left, between samples included.
pub fn run_robot(
    settings: &RegulationSettings,
    orientation: &Orientation,
    x0: [f64; 6],
    length: RunLength,
) -> Result<ScenarioRun, ScenarioError> {
    run_robot_with::<RiccatiQp>(settings, orientation, x0, length, Default::default())
}

/// [`run_robot`] with any QP backend.
pub fn run_robot_with<Q: QpSolver>(
    settings: &RegulationSettings,
    orientation: &Orientation,
    x0: [f64; 6],
    length: RunLength,
    qp_settings: Q::Settings,
) -> Result<ScenarioRun, ScenarioError> {
    let ocp = settings.robot_ocp(orientation)?;
    let p: [f64; 3] = ocp
        .stage_params_of(0)
        .try_into()
        .map_err(|_| ScenarioError("robot parameters: wrong length".into()))?;
    let mut sqp = Sqp::<_, Q>::with_qp_settings(ocp, SqpSettings::default(), qp_settings)
        .map_err(|e| ScenarioError(format!("solver set-up: {e}")))?;
    let axes = settings.axes;
    // The planar set whose rows the OCP imposes on the world-frame axes: A itself for the
    // fixed orientation, the world part of S (decelerations a_w = p₀, p₁) for the free one.
    let mut boundary = PlanarAdmissibleSet { axes };
    for (axis, a) in boundary.axes.iter_mut().zip(p) {
        axis.acceleration = a;
    }
    let free = match orientation {
        Orientation::Fixed { .. } => None,
        Orientation::Free(f) => Some(*f),
    };
    let margin = |x: &[f64]| match free {
        None => planar_margin(&boundary, ROBOT_VIEW(x)),
        Some(f) => (axes[0].position - x[0].abs())
            .min(axes[1].position - x[1].abs())
            .min(f.angle - x[2].abs())
            .min(axes[0].velocity - x[3].abs())
            .min(axes[1].velocity - x[4].abs())
            .min(f.rate - x[5].abs()),
    };
    let run = closed_loop(
        &mut sqp,
        &x0,
        step_limit(length),
        |x, u, out| {
            let dx = robot::f([x[0], x[1], x[2], x[3], x[4], x[5]], [u[0], u[1], u[2]], p);
            out.copy_from_slice(&dx);
        },
        margin,
    )?;
    let kind = match orientation {
        Orientation::Fixed { .. } => "fixed orientation",
        Orientation::Free(_) => "free orientation",
    };
    assemble(
        settings,
        SCENARIO_ROBOT,
        format!(
            "{kind}, x0 = ({}, {}, {}, {}, {}, {}), N = {}",
            x0[0], x0[1], x0[2], x0[3], x0[4], x0[5], settings.horizon
        ),
        (&["x1", "x2", "x3", "x4", "x5", "x6"], &["u1", "u2", "u3"]),
        ROBOT_VIEW,
        &Admissibility {
            margin: &margin,
            boundary,
        },
        run,
    )
}
