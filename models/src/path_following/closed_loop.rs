//! Closed loops of §5.5.2: follow the path from x₀ with θ₀ the nearest path parameter,
//! refitting the path polynomials at every sample, until the end of the path is reached.

use std::cell::RefCell;

use crate::path_following::certificate::{
    maneuver_lengths, DMaxReading, PathFollowing, Rectangle, ReferencePath,
};
use nmpc::closed_loop::simulate_with_update;
use nmpc::{QpSolver, Simulation, SqpSettings, StopReason};
use nmpc_certify::discrete::HorizonSearch;

use super::augmented;
use super::reference::nearest_parameter;
use super::setup::Setup;
use crate::point_stabilization::closed_loop::lyapunov_report;
use crate::{Aim, Metric, ScenarioError, ScenarioRun, Series};

/// A run ends once |θ| ≤ this (the end of the path, θ = 0, is reached).
pub const THETA_TOLERANCE: f64 = 1e-3;
/// ... and the robot's position is within this distance (m) of p(0).
pub const END_TOLERANCE: f64 = 1e-2;

/// Options of one closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Step limit.
    pub max_steps: usize,
    /// SQP settings.
    pub settings: SqpSettings,
}

impl Default for RunOptions {
    /// 2000 steps, and [`settings`].
    fn default() -> Self {
        RunOptions {
            max_steps: 2_000,
            settings: settings(),
        }
    }
}

/// The SQP settings of the chapter's closed loops: full steps (no line search), up to 100
/// iterations, and the warm start [`nmpc::WarmStart::ShiftRepeatPenultimate`].
///
/// With the merit line search and Riccati QP tolerances of 1e-10 (measured before the
/// default became 1e-9), 7–10 solves of every sinusoid run stall at a stationarity of
/// 1e-4 to 2e-3 until `max_iter` (near the end of the path, where the bounds v ≥ 0 and
/// θ ≤ 0 are nearly active along the tail of the horizon); QP tolerances of 1e-12 or full
/// steps remove the stalls. Full steps, as in a real-time iteration, converge in 2.3–2.8
/// iterations per warm-started solve on the sinusoid (1.9 with the warm start that keeps
/// the myopic last control, v = 0, at the end of the horizon) and in 53–65 from the cold
/// start; the exact Hessian is regularised by eigenvalue mirroring, which makes the cold
/// start converge only linearly.
pub fn settings() -> SqpSettings {
    SqpSettings {
        max_iter: 100,
        globalization: nmpc::Globalization::FullStep,
        warm_start: nmpc::WarmStart::ShiftRepeatPenultimate,
        ..SqpSettings::default()
    }
}

/// The initial augmented state z₀ = (x₀, θ₀) with θ₀ = argmin_θ ‖x₀ − p(θ)‖ (§5.2.1).
pub fn initial_state(setup: &Setup, x0: [f64; 3]) -> [f64; 4] {
    let (theta0, _) = nearest_parameter(&setup.path, &x0, 3);
    [x0[0], x0[1], x0[2], theta0]
}

/// ‖(x₁, x₂) − (p₁(θ), p₂(θ))‖ for the true path: the distance to the virtual reference
/// point, the tracking error of Fig. 5.4 (right).
pub fn tracking_error(path: &dyn ReferencePath, z: &[f64]) -> f64 {
    let p = path.point(z[3]);
    (z[0] - p[0]).hypot(z[1] - p[1])
}

/// The certificate numbers of Proposition 4 for the set-up: k_m, k_n of (5.15) with d_max
/// the largest distance from X to the nearest path point (what the maneuver covers), and
/// N̂ = min{N : α_N > 0} (exact arithmetic).
pub fn certificate(setup: &Setup) -> Result<(u64, u64, Option<usize>), ScenarioError> {
    let err = |e: nmpc_certify::CertificateError| ScenarioError(e.to_string());
    let (b1, b2) = setup.position_bounds;
    let rect = Rectangle {
        x1: (b1[0], b1[1]),
        x2: (b2[0], b2[1]),
    };
    let lengths = maneuver_lengths(
        &setup.path,
        &rect,
        setup.u_bar,
        setup.tau,
        DMaxReading::NearestPoint,
    )
    .map_err(err)?;
    let cert = PathFollowing::from_decimals(
        &format!("{}", setup.lambda.0),
        &format!("{}", setup.lambda.1),
        &format!("{}", setup.tau),
        lengths.k_m,
        lengths.k_n,
    )
    .map_err(err)?;
    let n_hat = match cert.minimal_horizon(400).map_err(err)? {
        HorizonSearch::Found { horizon, .. } => Some(horizon),
        HorizonSearch::NoneBelowLimit { .. } => None,
    };
    Ok((lengths.k_m, lengths.k_n, n_hat))
}

/// The thesis' figures for a scenario, and when the robot counts as on the path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThesisFigures {
    /// k_m of (5.15) as printed.
    pub k_m: f64,
    /// k_n of (5.15) as printed.
    pub k_n: f64,
    /// The printed stabilising horizon.
    pub n_hat: f64,
    /// The printed tracking bound (Fig. 5.4), if any.
    pub tracking: Option<f64>,
    /// The robot is on the path from the first step with ‖x − p(θ)‖ ≤ this (m): the
    /// printed bound where there is one.
    pub on_path_tolerance: f64,
}

/// Runs the closed loop of `setup` from robot state `x0` with QP backend `Q`.
///
/// At every sample the hook of `simulate_with_update` refits the stage polynomials at the
/// current θ(n) (a virtual state, known exactly to the controller) and records the
/// approximation error. The plant is the model itself (the exact discretisation).
///
/// Series (one value per state x(0..=steps) unless noted): `"tracking error"` (m),
/// `"contour error"` (planar distance to the true path, m), `"theta"`, and per step
/// `"V_N"`, `"path approximation error"` (m, [`super::Approximator::error`]) and
/// `"empirical alpha"`. Metrics: `"steps"`, `"time"`, `"steps to the path"` (first n with
/// tracking error ≤ `thesis.on_path_tolerance`), `"max tracking error on the path"` (from
/// then on),
/// `"max contour error on the path"`, `"final theta"`, `"final distance to end"`,
/// `"max path approximation error"`, `"V increases"`, `"min empirical alpha"`,
/// `"Lyapunov violations"` (against α = 0, i.e. V non-increasing beyond the monitor's
/// tolerances), `"mean SQP iterations"`, `"mean solve time"` (µs), `"v_bar"`, and the
/// certificate's `"k_m"`, `"k_n"`, `"N_hat"` and the horizon `"N"` used.
#[allow(clippy::too_many_arguments)]
pub fn run<Q: QpSolver>(
    setup: &Setup,
    x0: [f64; 3],
    scenario: &str,
    label: String,
    options: &RunOptions,
    qp_settings: Q::Settings,
    thesis: &ThesisFigures,
) -> Result<ScenarioRun, ScenarioError> {
    let z0 = initial_state(setup, x0);
    let mut sqp = setup.solver::<Q>(z0[3], options.settings.clone(), qp_settings)?;
    let approximator = setup.approximator();
    let mut polys = Vec::with_capacity(setup.horizon + 1);
    let mut approximation_error = Vec::new();
    // A failed refit ends the run (through the stopping criterion) and is returned.
    let failure: RefCell<Option<ScenarioError>> = RefCell::new(None);
    let update = |_: usize, z: &[f64], sqp: &mut nmpc::Sqp<augmented::Model, Q>| {
        if failure.borrow().is_some() {
            return;
        }
        let fitted = approximator.fit(z[3], &mut polys).and_then(|()| {
            for (k, poly) in polys.iter().enumerate() {
                sqp.set_stage_params(k, &setup.stage_params(poly))
                    .map_err(|e| ScenarioError(e.to_string()))?;
            }
            Ok(())
        });
        match fitted {
            Ok(()) => approximation_error.push(approximator.error(z[3], &polys)),
            Err(e) => *failure.borrow_mut() = Some(e),
        }
    };
    let path = &setup.path;
    let end = path.point(0.0);
    let arrived = |_: usize, z: &[f64]| {
        failure.borrow().is_some()
            || (z[3].abs() <= THETA_TOLERANCE
                && (z[0] - end[0]).hypot(z[1] - end[1]) <= END_TOLERANCE)
    };
    let sim = Simulation {
        max_steps: options.max_steps,
        stop_on_failure: true,
    };
    let plant = |z: &[f64], w: &[f64], next: &mut [f64]| {
        // The exact discretisation; τ is the only parameter the dynamics read.
        let mut p = [0.0; augmented::NP];
        p[augmented::TAU] = setup.tau;
        nmpc::Model::dynamics(&augmented::Model, z, w, &p, 0.0, next);
    };
    let record = simulate_with_update(&mut sqp, &z0, &sim, plant, update, arrived)
        .map_err(|e| ScenarioError(e.to_string()))?;
    if let Some(e) = failure.into_inner() {
        return Err(e);
    }
    let converged = record.stop == StopReason::Criterion;
    let steps = record.steps();

    let tracking: Vec<f64> = (0..=steps)
        .map(|n| tracking_error(path, record.x(n)))
        .collect();
    let contour: Vec<f64> = (0..=steps)
        .map(|n| nearest_parameter(path, record.x(n), 2).1)
        .collect();
    let theta: Vec<f64> = (0..=steps).map(|n| record.x(n)[3]).collect();
    let on_path = tracking.iter().position(|&e| e <= thesis.on_path_tolerance);
    let max_after = |series: &[f64]| {
        on_path.map_or(f64::NAN, |n0| {
            series[n0..].iter().fold(0.0, |m: f64, &e| m.max(e))
        })
    };
    let v = &record.value_function;
    let report = lyapunov_report(&record, 0.0)?;
    let alphas: Vec<f64> = report
        .steps
        .iter()
        .map(|s| s.empirical_alpha.unwrap_or(f64::NAN))
        .collect();
    let last = record.final_state();
    let mean = |values: &mut dyn Iterator<Item = f64>| {
        let (s, n) = values.fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
        s / n.max(1) as f64
    };
    let (k_m, k_n, n_hat) = certificate(setup)?;

    let metric = |name: &str, unit: &str, value: f64, thesis: Option<f64>| Metric {
        name: name.into(),
        unit: unit.into(),
        value,
        thesis,
    };
    let metrics = vec![
        metric("steps", "", steps as f64, None),
        metric("time", "s", steps as f64 * setup.tau, None),
        metric(
            "steps to the path",
            "",
            on_path.map_or(f64::NAN, |n| n as f64),
            None,
        ),
        metric(
            "max tracking error on the path",
            "m",
            max_after(&tracking),
            thesis.tracking,
        ),
        metric(
            "max contour error on the path",
            "m",
            max_after(&contour),
            None,
        ),
        metric("final theta", "", last[3], Some(0.0)),
        metric(
            "final distance to end",
            "m",
            (last[0] - end[0]).hypot(last[1] - end[1]),
            None,
        ),
        metric(
            "max path approximation error",
            "m",
            approximation_error.iter().fold(0.0, |m: f64, &e| m.max(e)),
            None,
        ),
        metric(
            "V increases",
            "",
            v.windows(2).filter(|w| w[1] > w[0]).count() as f64,
            None,
        ),
        metric(
            "min empirical alpha",
            "",
            report.min_empirical_alpha.map_or(f64::NAN, |(_, a)| a),
            None,
        ),
        metric(
            "Lyapunov violations",
            "",
            report.violations.len() as f64,
            None,
        ),
        metric(
            "mean SQP iterations",
            "",
            mean(&mut record.iterations.iter().map(|&i| i as f64)),
            None,
        ),
        metric(
            "mean solve time",
            "µs",
            mean(&mut record.timing.iter().map(|t| t.total.as_secs_f64() * 1e6)),
            None,
        ),
        metric("v_bar", "", setup.v_bar, None),
        metric("k_m", "", k_m as f64, Some(thesis.k_m)),
        metric("k_n", "", k_n as f64, Some(thesis.k_n)),
        metric(
            "N_hat",
            "",
            n_hat.map_or(f64::NAN, |n| n as f64),
            Some(thesis.n_hat),
        ),
        metric("N", "", setup.horizon as f64, Some(thesis.n_hat)),
    ];
    let series = |name: &str, unit: &str, values: Vec<f64>| Series {
        name: name.into(),
        unit: unit.into(),
        values,
    };
    Ok(ScenarioRun {
        scenario: scenario.into(),
        label,
        sampling_time: setup.tau,
        state_names: ["x1", "x2", "x3", "theta"].map(String::from).to_vec(),
        control_names: ["u1", "u2", "u3", "v"].map(String::from).to_vec(),
        converged,
        series: vec![
            series("tracking error", "m", tracking),
            series("contour error", "m", contour),
            series("theta", "", theta),
            series("V_N", "", v.clone()),
            series("path approximation error", "m", approximation_error),
            series("empirical alpha", "", alphas),
        ],
        aims: vec![Aim::Path {
            name: "reference path".into(),
            points: setup.path.polyline(400),
        }],
        plane: Some([0, 1]),
        record,
        metrics,
    })
}
