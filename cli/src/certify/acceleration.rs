//! `nmpc certify acceleration`: Proposition 2 and T̂ (4.20) for the acceleration-limited
//! robot.

use clap::{Args, ValueEnum};
use nmpc_certify::continuous::{ContinuousHorizonSearch, HorizonSearchSettings, Verdict};
use nmpc_certify::FigureValue;
use nmpc_models::acceleration::admissible::AxisLimits;
use nmpc_models::acceleration::certificate::{
    growth_bound, maneuver_times, AccelerationCertificate, ManeuverTimes, Part1Reading,
};

use super::{
    bad_parameter, comparison_table, new_report, number, param, shown, text, Comparison, OutputArgs,
};
use crate::error::CliResult;
use crate::report::{Report, Section, Table};

/// Readings of Part I of (4.16).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Reading {
    /// The bound that follows from the proof's own trajectory (the only valid one).
    Derived,
    /// (4.16) verbatim.
    AsPrinted,
    /// The inequality in the proof of Proposition 2.
    ProofInequality,
}

impl Reading {
    fn library(self) -> Part1Reading {
        match self {
            Reading::Derived => Part1Reading::Derived,
            Reading::AsPrinted => Part1Reading::AsPrinted,
            Reading::ProofInequality => Part1Reading::ProofInequality,
        }
    }
}

/// Parameters of Proposition 2 (defaults: the thesis' §4.5.2 set-up).
#[derive(Debug, Args)]
pub struct AccelerationArgs {
    /// Weight ratio λ = r_i/q_i of the running cost (4.8).
    #[arg(long, default_value_t = 0.01)]
    pub lambda: f64,
    /// Control horizon δ (s), the sampling time.
    #[arg(long, default_value_t = 0.1)]
    pub delta: f64,
    /// Position limit x̄ (m) of both axes.
    #[arg(long, default_value_t = 1.0)]
    pub position: f64,
    /// Speed limit v̄ (m/s) of both axes.
    #[arg(long, default_value_t = 1.0)]
    pub velocity: f64,
    /// Acceleration limit ā (m/s²) of both axes.
    #[arg(long, default_value_t = 1.0)]
    pub acceleration: f64,
    /// Acceleration time t_k (s) [default: (4.15) from the limits].
    #[arg(long)]
    pub t_k: Option<f64>,
    /// Coasting time t_m (s) [default: (4.15) from the limits].
    #[arg(long)]
    pub t_m: Option<f64>,
    /// Braking time t_n (s) [default: (4.15) from the limits].
    #[arg(long)]
    pub t_n: Option<f64>,
    /// Reading of Part I of (4.16) for the main certificate (all three are compared).
    #[arg(long, value_enum, default_value_t = Reading::Derived)]
    pub reading: Reading,
    /// Horizons T (s) at which to print α_{T,δ}.
    #[arg(long, value_delimiter = ',', default_values_t = [2.45, 5.0, 10.0, 20.0])]
    pub horizons: Vec<f64>,
    /// Scan step (s) of the search for T̂.
    #[arg(long, default_value_t = 0.01)]
    pub step: f64,
    /// Largest T (s) searched.
    #[arg(long, default_value_t = 100.0)]
    pub limit: f64,
    /// Output format.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Computes the certificate and lays it out.
pub fn report(a: &AccelerationArgs) -> CliResult<Report> {
    let axis = AxisLimits::new(a.position, a.velocity, a.acceleration).map_err(bad_parameter)?;
    let from_limits = maneuver_times(&[axis, axis]).map_err(bad_parameter)?;
    let times = ManeuverTimes {
        t_k: a.t_k.unwrap_or(from_limits.t_k),
        t_m: a.t_m.unwrap_or(from_limits.t_m),
        t_n: a.t_n.unwrap_or(from_limits.t_n),
    };
    let search = HorizonSearchSettings {
        step: a.step,
        limit: a.limit,
        ..HorizonSearchSettings::default()
    };
    let compute = |reading: Part1Reading| {
        AccelerationCertificate::compute(&times, a.lambda, a.delta, reading, &search)
            .map_err(bad_parameter)
    };
    let primary = compute(a.reading.library())?;
    let figures = primary.figures();

    let mut r = new_report(
        "acceleration",
        "Acceleration-constrained regulation (thesis ch. 4, Proposition 2)",
    );
    r.parameters = vec![
        param("λ", number(a.lambda)),
        param("δ [s]", number(a.delta)),
        param(
            "limits per axis",
            text(format!(
                "|x| ≤ {} m, |v| ≤ {} m/s, |u| ≤ {} m/s²",
                a.position, a.velocity, a.acceleration
            )),
        ),
        param(
            "maneuver times",
            text(if a.t_k.is_some() || a.t_m.is_some() || a.t_n.is_some() {
                "given on the command line (others from (4.15))"
            } else {
                "from (4.15), worst case over the admissible set"
            }),
        ),
    ];

    let mut main = Section::new(
        "certificate",
        &format!("Certificate ({} reading of (4.16))", primary.reading.name()),
    );
    main.figures = figures.clone();
    r.sections.push(main);

    // T̂ under each reading.
    let mut readings = Section::new("readings", "T̂ under each reading of Part I of (4.16)");
    let mut t = Table::new(
        "t_hat",
        "Minimal stabilising horizon per reading",
        &["reading", "B(∞)", "T̂ [s]", "valid bound"],
    );
    for reading in Part1Reading::ALL {
        let c = if reading == primary.reading {
            primary.clone()
        } else {
            compute(reading)?
        };
        let t_hat = match c.search {
            ContinuousHorizonSearch::Found { t_hat, bracket, .. } => FigureValue::RealWithError {
                value: t_hat,
                error: bracket.1 - bracket.0,
            },
            ContinuousHorizonSearch::NoneBelowLimit { limit, .. } => {
                text(format!("none below {limit} s"))
            }
        };
        t.push(vec![
            text(reading.name()),
            FigureValue::Real(c.b_infinity),
            t_hat,
            FigureValue::Bool(reading == Part1Reading::Derived),
        ]);
    }
    readings.tables.push(t);
    readings.notes.push(
        "Only the derived reading is a valid bound: the printed Part I of (4.16), and the \
         proof's inequality which shares its first bracket, fall below the maneuver's actual \
         cost ratio at some states (0.90 against 1.13 at t = 1.28 s for the thesis' times)."
            .to_string(),
    );
    r.sections.push(readings);

    // α_{T,δ} at the requested horizons.
    let b = growth_bound(&times, a.lambda, primary.reading).map_err(bad_parameter)?;
    let mut alphas = Section::new("alpha", "Performance index α_{T,δ} (2.41)");
    let mut t = Table::new(
        "alpha",
        &format!(
            "α_{{T,δ}} at δ = {} s ({} reading)",
            a.delta,
            primary.reading.name()
        ),
        &["T [s]", "α_{T,δ}", "margin error", "verdict"],
    );
    for &horizon in &a.horizons {
        let c = b
            .alpha(horizon, a.delta, &search.quadrature)
            .map_err(bad_parameter)?;
        let verdict = match c.verdict {
            Verdict::Stabilizing => "stabilising",
            Verdict::NotStabilizing => "not stabilising",
            Verdict::Undecided => "undecided (within error)",
        };
        t.push(vec![
            number(horizon),
            FigureValue::Real(c.alpha),
            FigureValue::Real(c.margin_error),
            text(verdict),
        ]);
    }
    alphas.tables.push(t);
    r.sections.push(alphas);

    let is_thesis = a.lambda == 0.01
        && a.delta == 0.1
        && a.position == 1.0
        && a.velocity == 1.0
        && a.acceleration == 1.0
        && a.t_k.is_none()
        && a.t_m.is_none()
        && a.t_n.is_none();
    if is_thesis {
        let close = |x: f64, y: f64| (x - y).abs() < 1e-9;
        let t_hat = primary.search.t_hat();
        let mut s = Section::new("thesis", "Comparison with the thesis");
        s.tables.push(comparison_table(vec![
            Comparison {
                figure: "t_k, t_m, t_n (4.15)",
                thesis: "2, 0.5, 1 s",
                ours: format!("{}, {}, {} s", times.t_k, times.t_m, times.t_n),
                agrees: close(times.t_k, 2.0) && close(times.t_m, 0.5) && close(times.t_n, 1.0),
                note: "signs in (4.15) garbled; read as worst-case magnitudes over A",
            },
            Comparison {
                figure: "T̂ (4.20)",
                thesis: "2.45 s",
                ours: shown(&figures, "t_hat"),
                agrees: t_hat.is_some_and(|t| (t - 2.45).abs() < 0.01),
                note: "not reproduced by any reading of (4.16) (see the readings table)",
            },
        ]));
        r.sections.push(s);
    }
    Ok(r)
}
