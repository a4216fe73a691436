//! The zoo's problems as scenario cases (for `nmpc demo` and the scenario tests): a cold
//! start, then the closed loop with the model as plant at nmpc's default settings, and the
//! figures a real-time controller is sized by — cold-start SQP iterations, the median and
//! the worst solve time along the loop, the mean QP iterations — with what each controller
//! aims at for its plots.

use nmpc::{Model, SolveStatus, SqpSettings};

use super::{cart_pole, chain, corridor, cstr, quadrotor, unicycle, Problem};
use crate::{Aim, Case, Metric, RunLength, ScenarioError, ScenarioRun, Series};

/// Steps of a shortened loop ([`RunLength::Short`]).
pub const SHORT_STEPS: usize = 8;

fn setup_error(e: impl std::fmt::Display) -> ScenarioError {
    ScenarioError(e.to_string())
}

/// How a zoo problem is shown: its names, and what it aims at.
struct Presentation {
    scenario: &'static str,
    label: &'static str,
    state_names: Vec<String>,
    control_names: Vec<String>,
    aims: Vec<Aim>,
    plane: Option<[usize; 2]>,
}

fn names(n: &[&str]) -> Vec<String> {
    n.iter().map(|s| s.to_string()).collect()
}

/// `v`'s median (upper median for an even count); NaN when empty.
fn median(mut v: Vec<f64>) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn metric(name: &str, unit: &str, value: f64) -> Metric {
    Metric {
        name: name.into(),
        unit: unit.into(),
        value,
        thesis: None,
    }
}

/// Runs `problem` (cold start, then the loop) and summarises it as a [`ScenarioRun`]. A
/// run converged if every solve of the loop did (status `Solved`).
fn run<M: Model + Clone>(
    problem: Problem<M>,
    sampling_time: f64,
    show: Presentation,
    length: RunLength,
) -> Result<ScenarioRun, ScenarioError> {
    let settings = SqpSettings::default();
    let cold = problem.cold_start(settings.clone())?;
    let steps = match length {
        RunLength::Full => problem.loop_steps,
        RunLength::Short => problem.loop_steps.min(SHORT_STEPS),
    };
    let record = problem.closed_loop(settings, steps)?;
    let n = record.steps();
    let micros: Vec<f64> = record
        .timing
        .iter()
        .map(|t| t.total.as_secs_f64() * 1e6)
        .collect();
    let converged = record.status.iter().all(|s| *s == SolveStatus::Solved);
    let failed = record.status.iter().filter(|s| !s.is_solved()).count();
    let qp_mean = if n == 0 {
        f64::NAN
    } else {
        record
            .qp_iterations
            .iter()
            .map(|&q| f64::from(q))
            .sum::<f64>()
            / record.iterations.iter().sum::<usize>().max(1) as f64
    };
    let metrics = vec![
        metric("cold-start SQP iterations", "", cold.iterations as f64),
        metric(
            "cold start solved",
            "",
            if cold.status == SolveStatus::Solved {
                1.0
            } else {
                0.0
            },
        ),
        metric("V_N(x0)", "", cold.objective),
        metric("median solve time", "µs", median(micros.clone())),
        metric(
            "worst solve time",
            "µs",
            micros.iter().copied().fold(f64::NAN, f64::max),
        ),
        metric("mean QP iterations per SQP iteration", "", qp_mean),
        metric("unsolved steps", "", failed as f64),
    ];
    let series = vec![
        Series {
            name: "SQP iterations".into(),
            unit: String::new(),
            values: record.iterations.iter().map(|&i| i as f64).collect(),
        },
        Series {
            name: "solve time".into(),
            unit: "µs".into(),
            values: micros,
        },
    ];
    Ok(ScenarioRun {
        scenario: show.scenario.into(),
        label: show.label.into(),
        sampling_time,
        state_names: show.state_names,
        control_names: show.control_names,
        converged,
        record,
        series,
        aims: show.aims,
        plane: show.plane,
        metrics,
    })
}

/// The zoo's cases: the cart-pole swing-up, the chain of three and of five masses (with the
/// wall), the quadrotor, the unicycle among obstacles, the CSTR, and the unicycle kicked out
/// of its corridor with hard and with soft state bounds ([`corridor`]).
pub fn cases() -> Vec<Case> {
    vec![
        Case::new("zoo-cart-pole", "swing-up from hanging", |length| {
            let show = Presentation {
                scenario: "zoo-cart-pole",
                label: "swing-up from hanging",
                state_names: names(&["cart position", "angle", "cart velocity", "angular rate"]),
                control_names: names(&["force"]),
                aims: Vec::new(),
                plane: None,
            };
            run(
                cart_pole::problem().map_err(setup_error)?,
                cart_pole::DT,
                show,
                length,
            )
        }),
        Case::new("zoo-chain", "3 masses, wall", |length| {
            chain_case(chain::chain3::Model, 3, "3 masses, wall", length)
        }),
        Case::new("zoo-chain", "5 masses, wall", |length| {
            chain_case(chain::chain5::Model, 5, "5 masses, wall", length)
        }),
        Case::new("zoo-quadrotor", "to a hover point", |length| {
            let mut state_names = names(&["x", "y", "z", "roll", "pitch", "yaw"]);
            state_names.extend(names(&["vx", "vy", "vz", "p", "q", "r"]));
            let show = Presentation {
                scenario: "zoo-quadrotor",
                label: "to a hover point",
                state_names,
                control_names: names(&["f1", "f2", "f3", "f4"]),
                aims: vec![Aim::Target {
                    name: "hover point (x, y)".into(),
                    at: [quadrotor::TARGET[0], quadrotor::TARGET[1]],
                }],
                plane: Some([0, 1]),
            };
            run(
                quadrotor::problem().map_err(setup_error)?,
                quadrotor::DT,
                show,
                length,
            )
        }),
        Case::new("zoo-unicycle", "among obstacles", |length| {
            let mut aims = vec![Aim::Target {
                name: "goal".into(),
                at: unicycle::GOAL,
            }];
            aims.extend(unicycle::unicycle::OBSTACLES.iter().map(|o| Aim::Obstacle {
                name: "obstacles".into(),
                centre: [o[0], o[1]],
                radius: o[2],
            }));
            let show = Presentation {
                scenario: "zoo-unicycle",
                label: "among obstacles",
                state_names: names(&["x", "y", "theta"]),
                control_names: names(&["speed", "turn rate"]),
                aims,
                plane: Some([0, 1]),
            };
            run(
                unicycle::problem().map_err(setup_error)?,
                unicycle::DT,
                show,
                length,
            )
        }),
        Case::new("zoo-cstr", "to the unstable steady state", |length| {
            let show = Presentation {
                scenario: "zoo-cstr",
                label: "to the unstable steady state",
                state_names: names(&["concentration", "temperature"]),
                control_names: names(&["coolant temperature"]),
                aims: Vec::new(),
                plane: None,
            };
            run(
                cstr::problem().map_err(setup_error)?,
                cstr::DT,
                show,
                length,
            )
        }),
        Case::new(CORRIDOR_SCENARIO, "hard corridor", |length| {
            corridor_case(false, length)
        }),
        Case::new(CORRIDOR_SCENARIO, "soft corridor", |length| {
            corridor_case(true, length)
        }),
    ]
}

/// Scenario id of the kicked unicycle ([`corridor`]).
pub const CORRIDOR_SCENARIO: &str = "zoo-soft-corridor";

/// The unicycle kicked out of its corridor ([`corridor::kicked_loop`]), with hard or soft
/// bounds. A run converged if every step solved. Its metrics: the steps solved and
/// infeasible, the largest violation the solver reported, the largest distance of the
/// closed-loop state outside the corridor and the steps it spent there; its series, the
/// reported violation and that distance per step.
fn corridor_case(soft: bool, length: RunLength) -> Result<ScenarioRun, ScenarioError> {
    let steps = match length {
        RunLength::Full => corridor::STEPS,
        RunLength::Short => corridor::SHORT_STEPS,
    };
    let run = corridor::kicked_loop(soft, steps)?;
    let record = run.record.clone();
    let n = record.steps();
    let outside: Vec<f64> = (0..n).map(|k| corridor::outside(record.x(k))).collect();
    let infeasible = record
        .status
        .iter()
        .filter(|s| **s == SolveStatus::Infeasible)
        .count();
    let max = |v: &[f64]| v.iter().copied().fold(0.0, f64::max);
    let metrics = vec![
        metric("steps solved", "", run.solved() as f64),
        metric("infeasible steps", "", infeasible as f64),
        metric(
            "largest reported violation",
            "m",
            max(&run.reported_violation),
        ),
        metric("largest distance outside", "m", max(&outside)),
        metric(
            "steps outside the corridor",
            "",
            outside.iter().filter(|d| **d > 0.0).count() as f64,
        ),
        metric("closed-loop cost", "", run.cost_before(n)),
        metric("unsolved steps", "", (n - run.solved()) as f64),
    ];
    let series = vec![
        Series {
            name: "reported violation".into(),
            unit: "m".into(),
            values: run.reported_violation.clone(),
        },
        Series {
            name: "distance outside the corridor".into(),
            unit: "m".into(),
            values: outside,
        },
    ];
    let x_max = corridor::GOAL[0] + 0.5;
    let wall = |y: f64| Aim::Boundary {
        name: format!("corridor |y| ≤ {}", corridor::CORRIDOR),
        from: [-0.5, y],
        to: [x_max, y],
    };
    Ok(ScenarioRun {
        scenario: CORRIDOR_SCENARIO.into(),
        label: if soft {
            "soft corridor"
        } else {
            "hard corridor"
        }
        .into(),
        sampling_time: corridor::DT,
        state_names: names(&["x", "y", "theta"]),
        control_names: names(&["speed", "turn rate"]),
        converged: record.status.iter().all(|s| *s == SolveStatus::Solved),
        record,
        series,
        aims: vec![
            Aim::Target {
                name: "goal".into(),
                at: corridor::GOAL,
            },
            wall(corridor::CORRIDOR),
            wall(-corridor::CORRIDOR),
        ],
        plane: Some([0, 1]),
        metrics,
    })
}

fn chain_case<M: Model + Clone>(
    model: M,
    masses: usize,
    label: &'static str,
    length: RunLength,
) -> Result<ScenarioRun, ScenarioError> {
    let mut state_names = Vec::new();
    for i in 1..masses - 1 {
        state_names.extend(["x", "y", "z"].map(|c| format!("mass {i} {c}")));
    }
    state_names.extend(["x", "y", "z"].map(|c| format!("end {c}")));
    for i in 1..masses - 1 {
        state_names.extend(["x", "y", "z"].map(|c| format!("mass {i} v{c}")));
    }
    let show = Presentation {
        scenario: "zoo-chain",
        label,
        state_names,
        control_names: names(&["end vx", "end vy", "end vz"]),
        aims: Vec::new(),
        plane: None,
    };
    run(
        chain::problem(model, masses, chain::WALL)?,
        chain::DT,
        show,
        length,
    )
}
