//! Closed loops of §3.5: stabilise the robot from x₀ until ‖x(n)‖ ≤ 0.05, record the
//! value function, the wheel speeds and the relaxed Lyapunov inequality (2.37).

use crate::point_stabilization::certificate::{
    MecanumRobot, PointStabilization, PointStabilizationCertificate, PositionBox,
};
use nmpc::{simulate, ClosedLoopRecord, Simulation, SqpSettings};
use nmpc_certify::exact::{parse_decimal, to_f64};
use nmpc_certify::monitor::{check_records, MonitorReport, MonitorSettings};

use super::kinematics::max_wheel_speed;
use super::setup::{tight_qp_settings, tight_settings, Setup, TightQp};
use crate::{Aim, Metric, ScenarioError, ScenarioRun, Series};

/// The stopping criterion of §3.5: ‖x(n) − x*‖ ≤ 0.05 with x* = 0 (Euclidean norm of the
/// whole state, orientation in rad included).
pub const CONVERGENCE_RADIUS: f64 = 0.05;

/// Tolerance on the wheel-speed limit when checking a closed loop (rad/s).
pub const WHEEL_SPEED_TOLERANCE: f64 = 1e-6;

/// Options of one closed-loop run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOptions {
    /// Step limit (the run stops earlier once ‖x‖ ≤ [`CONVERGENCE_RADIUS`]).
    pub max_steps: usize,
    /// SQP settings of the closed loop (default: [`SqpSettings::default`] with the warm
    /// start [`nmpc::WarmStart::ShiftRepeatPenultimate`]: the OCP has no terminal cost, so
    /// its last control is myopic and belongs at the end of the shifted horizon).
    pub settings: SqpSettings,
}

impl Default for RunOptions {
    fn default() -> Self {
        RunOptions {
            max_steps: 20_000,
            settings: SqpSettings {
                warm_start: nmpc::WarmStart::ShiftRepeatPenultimate,
                ..SqpSettings::default()
            },
        }
    }
}

/// Theorem 3.1's certificate for the set-up's λ and τ, with the maneuver constrained by
/// the wheel-speed limit on X (`PointStabilizationCertificate::compute`): ᾱ₂ of (3.18)
/// and the certified α₂ at the admissible maneuver length k_m that maximises it. λ and τ
/// are read exactly from their shortest decimal forms (λ = 0.05, τ = 0.025:
/// ᾱ₂ = 321/25921 ≈ 0.012384 at k_m = 161, which is admissible, so α₂ = ᾱ₂).
pub fn certificate(setup: &Setup) -> Result<PointStabilizationCertificate, ScenarioError> {
    let err = |e: nmpc_certify::CertificateError| ScenarioError(e.to_string());
    let l = parse_decimal(&format!("{}", setup.lambda)).map_err(err)?;
    let t = parse_decimal(&format!("{}", setup.tau)).map_err(err)?;
    let params = PointStabilization::new(l, t).map_err(err)?;
    let robot = MecanumRobot {
        max_wheel_speed: setup.wheel_limit,
        ..MecanumRobot::SUMMIT_XL_STEEL
    };
    let bounds = PositionBox {
        x1_bar: setup.position_bound,
        x2_bar: setup.position_bound,
    };
    PointStabilizationCertificate::compute(&params, Some((&robot, &bounds))).map_err(err)
}

/// V_N(x₀)/ℓ*(x₀) (Table 3.1 for N = 2) from one solve with tight tolerances
/// ([`tight_settings`], QP tolerances 1e-12), with the status of that solve.
pub fn value_ratio<Q: TightQp>(
    setup: &Setup,
    x0: [f64; 3],
) -> Result<(f64, nmpc::SolveStatus), ScenarioError> {
    let mut sqp = setup.solver::<Q>(tight_settings(), tight_qp_settings::<Q>())?;
    let sol = sqp.solve(&x0).map_err(|e| ScenarioError(e.to_string()))?;
    Ok((sol.objective / setup.weights.state_cost(&x0), sol.status))
}

/// Checks (2.37) along a record: V(x(n+1)) ≤ V(x(n)) − α ℓ(x(n), μ_N(x(n))) with the
/// monitor's default tolerances (1e-8 absolute, 1e-6 relative).
pub fn lyapunov_report(
    record: &ClosedLoopRecord,
    certified_alpha: f64,
) -> Result<MonitorReport, ScenarioError> {
    let settings = MonitorSettings {
        certified_alpha,
        ..MonitorSettings::default()
    };
    let records = record
        .value_function
        .iter()
        .copied()
        .zip(record.stage_cost.iter().copied());
    check_records(records, &settings).map_err(|e| ScenarioError(e.to_string()))
}

/// Runs the closed loop of `setup` from `x0` with QP backend `Q` and collects the series
/// and metrics of §3.5.
///
/// Series: `"max wheel speed"` (rad/s, max_i |H u(n)/r|_i), `"V_N"`, `"norm x"` (‖x(n)‖),
/// `"empirical alpha"` ((V(n) − V(n+1))/ℓ(n)). Metrics: `"steps"`, `"time"` (s),
/// `"V_N/l*"` (Table 3.1 where the thesis prints it, from a tight re-solve at x₀),
/// `"max wheel speed"`, `"V increases"` (steps with V(n+1) > V(n)), `"V decay rate"`
/// ([`decay_rate`]), `"min empirical
/// alpha"`, `"Lyapunov violations"` (steps violating (2.37) with the certified α₂ of
/// [`certificate`] for N = 2, with α = 0, i.e. plain decrease, otherwise), and for N = 2
/// the certificate's `"alpha_2_bar"` (3.18), `"k_m*"` (3.17), `"certified k_m"` and
/// `"certified alpha_2"`.
pub fn run<Q: TightQp>(
    setup: &Setup,
    x0: [f64; 3],
    scenario: &str,
    label: String,
    options: &RunOptions,
    qp_settings: Q::Settings,
    table_value: Option<f64>,
) -> Result<ScenarioRun, ScenarioError> {
    let mut sqp = setup.solver::<Q>(options.settings.clone(), qp_settings)?;
    let sim = Simulation {
        max_steps: options.max_steps,
        stop_on_failure: true,
    };
    let record = simulate(&mut sqp, &x0, &sim, |_, x| norm(x) <= CONVERGENCE_RADIUS)
        .map_err(|e| ScenarioError(e.to_string()))?;
    let converged = record.stop == nmpc::StopReason::Criterion;
    let steps = record.steps();

    let wheel: Vec<f64> = (0..steps)
        .map(|n| {
            let u = record.u(n);
            max_wheel_speed([u[0], u[1], u[2]])
        })
        .collect();
    let norms: Vec<f64> = (0..=steps).map(|n| norm(record.x(n))).collect();
    let v = &record.value_function;
    let increases = v.windows(2).filter(|w| w[1] > w[0]).count();
    let certificate = if setup.horizon == 2 {
        Some(certificate(setup)?)
    } else {
        None
    };
    let certified = certificate.as_ref().map(|c| to_f64(&c.best_alpha_2));
    let report = lyapunov_report(&record, certified.unwrap_or(0.0))?;
    let alphas: Vec<f64> = report
        .steps
        .iter()
        .map(|s| s.empirical_alpha.unwrap_or(f64::NAN))
        .collect();
    let (ratio, _) = value_ratio::<Q>(setup, x0)?;

    let metric = |name: &str, unit: &str, value: f64, thesis: Option<f64>| Metric {
        name: name.into(),
        unit: unit.into(),
        value,
        thesis,
    };
    let mut metrics = vec![
        metric("steps", "", steps as f64, None),
        metric("time", "s", steps as f64 * setup.tau, None),
        metric("V_N/l*", "", ratio, table_value),
        metric(
            "max wheel speed",
            "rad/s",
            wheel.iter().fold(0.0, |m, &w| m.max(w)),
            None,
        ),
        metric("V increases", "", increases as f64, None),
        metric("V decay rate", "1/s", decay_rate(v, setup.tau), None),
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
    ];
    if let Some(c) = &certificate {
        let thesis = setup == &Setup::thesis();
        metrics.extend([
            metric(
                "alpha_2_bar",
                "",
                to_f64(&c.alpha_2_bar),
                thesis.then_some(0.01238),
            ),
            metric("k_m*", "", c.k_m_star as f64, thesis.then_some(81.0)),
            metric("certified k_m", "", c.best_k_m as f64, None),
            metric("certified alpha_2", "", to_f64(&c.best_alpha_2), None),
        ]);
    }
    let series = |name: &str, unit: &str, values: Vec<f64>| Series {
        name: name.into(),
        unit: unit.into(),
        values,
    };
    Ok(ScenarioRun {
        scenario: scenario.into(),
        label,
        sampling_time: setup.tau,
        state_names: vec!["x1".into(), "x2".into(), "x3".into()],
        control_names: vec!["u1".into(), "u2".into(), "u3".into()],
        converged,
        series: vec![
            series("max wheel speed", "rad/s", wheel),
            series("V_N", "", v.clone()),
            series("norm x", "", norms),
            series("empirical alpha", "", alphas),
        ],
        aims: vec![Aim::Target {
            name: "target x* = 0".into(),
            at: [0.0, 0.0],
        }],
        record,
        plane: Some([0, 1]),
        metrics,
    })
}

/// The exponential decay rate of the value function over the second half of a run,
/// −d ln V/dt in 1/s from a least-squares line through (nτ, ln V(n)) (NaN for fewer than
/// four steps or a non-positive V). With it, the time to reach any level of V can be
/// extrapolated (the thesis plots V on a log scale, Figs. 3.3–3.4).
pub fn decay_rate(values: &[f64], tau: f64) -> f64 {
    let tail = &values[values.len() / 2..];
    if tail.len() < 2 || values.len() < 4 || tail.iter().any(|&v| v <= 0.0) {
        return f64::NAN;
    }
    let n = tail.len() as f64;
    let t_mean = (n - 1.0) / 2.0;
    let y: Vec<f64> = tail.iter().map(|v| v.ln()).collect();
    let y_mean = y.iter().sum::<f64>() / n;
    let (mut sxy, mut sxx) = (0.0, 0.0);
    for (i, yi) in y.iter().enumerate() {
        let dt = i as f64 - t_mean;
        sxy += dt * (yi - y_mean);
        sxx += dt * dt;
    }
    -(sxy / sxx) / tau
}

/// The Euclidean norm of a state.
pub fn norm(x: &[f64]) -> f64 {
    x.iter().map(|v| v * v).sum::<f64>().sqrt()
}
