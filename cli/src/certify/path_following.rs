//! `nmpc certify path-following`: Proposition 4 for the two paths of §5.5.

use clap::{Args, ValueEnum};
use nmpc_certify::discrete::HorizonSearch;
use nmpc_certify::FigureValue;
use nmpc_models::path_following::certificate::{
    check_weights, maneuver_lengths, DMaxReading, PathFollowing, Polyline, Rectangle,
    ReferencePath, Sinusoid,
};

use super::point_stabilization::alpha_table;
use super::{
    bad_parameter, comparison_table, decimal, new_report, param, shown, text, Comparison, Decimal,
    OutputArgs,
};
use crate::error::{CliError, CliResult};
use crate::report::{Report, Section, Table};

/// The reference paths of §5.5.2.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PathKind {
    /// p(θ) = (θ, A sin(ωθ), 0), θ ∈ [θ̄, 0] (5.22).
    Sinusoid,
    /// The square through the corners (±h, ±h), piecewise linear (5.23).
    Square,
}

/// Readings of d_max in (5.15).
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Reading {
    /// max over θ and x ∈ X of ‖x − p(θ)‖, as printed.
    Printed,
    /// The diameter of X.
    Diameter,
    /// max over x ∈ X of the distance to the nearest path point.
    Nearest,
}

impl Reading {
    fn library(self) -> DMaxReading {
        match self {
            Reading::Printed => DMaxReading::AsPrinted,
            Reading::Diameter => DMaxReading::Diameter,
            Reading::Nearest => DMaxReading::NearestPoint,
        }
    }

    fn name(self) -> &'static str {
        match self {
            Reading::Printed => "as printed",
            Reading::Diameter => "diameter of X",
            Reading::Nearest => "nearest path point",
        }
    }
}

/// Parameters of Proposition 4 (defaults: the thesis' §5.5.2 scenario of `--path`).
#[derive(Debug, Args)]
pub struct PathFollowingArgs {
    /// Which scenario of §5.5.2 (sets the defaults of the other options).
    #[arg(long, value_enum, default_value_t = PathKind::Sinusoid)]
    pub path: PathKind,
    /// λ of (5.13), read exactly.
    #[arg(long, default_value = "0.1", value_parser = decimal)]
    pub lambda: Decimal,
    /// λ̂ of (5.13), read exactly.
    #[arg(long, default_value = "0.1", value_parser = decimal)]
    pub lambda_hat: Decimal,
    /// Sampling time τ (s), read exactly [default: 0.2 sinusoid, 0.1 square].
    #[arg(long, value_parser = decimal)]
    pub tau: Option<Decimal>,
    /// Steps to the path k_m [default: the thesis' 27 sinusoid, 34 square].
    #[arg(long)]
    pub k_m: Option<u64>,
    /// Steps along the path k_n [default: the thesis' 40].
    #[arg(long)]
    pub k_n: Option<u64>,
    /// Use k_m, k_n computed from X, U and the path by (5.15) with this reading of d_max
    /// instead of the thesis' values.
    #[arg(long, value_enum, conflicts_with_all = ["k_m", "k_n"])]
    pub from_sets: Option<Reading>,
    /// Planar state set X, x₁ range `lo,hi` [default: -8,2 sinusoid; -3,3 square].
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "LO,HI",
        allow_negative_numbers = true
    )]
    pub x1: Option<Vec<f64>>,
    /// Planar state set X, x₂ range `lo,hi` [default: -2,2 sinusoid; -3,3 square].
    #[arg(
        long,
        value_delimiter = ',',
        value_name = "LO,HI",
        allow_negative_numbers = true
    )]
    pub x2: Option<Vec<f64>>,
    /// Control bounds ū₁,ū₂,ū₃ of U = [−ū, ū].
    #[arg(long, value_delimiter = ',', value_name = "U1,U2,U3", default_values_t = [2.0, 2.0, 2.0])]
    pub u_bar: Vec<f64>,
    /// Sinusoid amplitude A.
    #[arg(long, default_value_t = Sinusoid::THESIS.amplitude)]
    pub amplitude: f64,
    /// Sinusoid frequency ω.
    #[arg(long, default_value_t = Sinusoid::THESIS.frequency)]
    pub frequency: f64,
    /// Sinusoid parameter range start θ̄ < 0.
    #[arg(long, default_value_t = Sinusoid::THESIS.theta_min, allow_negative_numbers = true)]
    pub theta_min: f64,
    /// Half side h of the square (m).
    #[arg(long, default_value_t = 2.0)]
    pub half_side: f64,
    /// Diagonal weights q₁,q₂,q₃,q̂,r₁,r₂,r₃,r̂ to check (5.13) for, read exactly
    /// [default: the thesis' 200,200,200,q̂,10,10,10,0.1 with q̂ = 1 sinusoid, 1000 square].
    #[arg(long, value_delimiter = ',', value_name = "Q1,Q2,Q3,QH,R1,R2,R3,RH", value_parser = decimal)]
    pub weights: Option<Vec<Decimal>>,
    /// Largest N of the α_N table [default: N̂ + 5].
    #[arg(long, value_parser = clap::value_parser!(u64).range(2..=10_000))]
    pub n_max: Option<u64>,
    /// Largest N searched for N̂.
    #[arg(long, default_value_t = 400, value_parser = clap::value_parser!(u64).range(2..=100_000))]
    pub limit: u64,
    /// Output format.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// The thesis' figures of one scenario.
struct ThesisScenario {
    tau: &'static str,
    k_m: u64,
    k_n: u64,
    n_hat: u64,
    x1: (f64, f64),
    x2: (f64, f64),
    q_hat: &'static str,
}

fn thesis(path: PathKind) -> ThesisScenario {
    match path {
        PathKind::Sinusoid => ThesisScenario {
            tau: "0.2",
            k_m: 27,
            k_n: 40,
            n_hat: 28,
            x1: (-8.0, 2.0),
            x2: (-2.0, 2.0),
            q_hat: "1",
        },
        PathKind::Square => ThesisScenario {
            tau: "0.1",
            k_m: 34,
            k_n: 40,
            n_hat: 35,
            x1: (-3.0, 3.0),
            x2: (-3.0, 3.0),
            q_hat: "1000",
        },
    }
}

/// A `lo,hi` pair from the command line.
fn range(name: &str, v: &Option<Vec<f64>>, default: (f64, f64)) -> CliResult<(f64, f64)> {
    match v.as_deref() {
        None => Ok(default),
        Some([lo, hi]) => Ok((*lo, *hi)),
        Some(other) => Err(CliError::usage(format!(
            "--{name} needs two values lo,hi, got {}",
            other.len()
        ))),
    }
}

/// Computes the certificate and lays it out.
pub fn report(a: &PathFollowingArgs) -> CliResult<Report> {
    let th = thesis(a.path);
    let tau = match &a.tau {
        Some(t) => t.clone(),
        None => decimal(th.tau).map_err(CliError::failure)?,
    };
    let rect = Rectangle {
        x1: range("x1", &a.x1, th.x1)?,
        x2: range("x2", &a.x2, th.x2)?,
    };
    let [u1, u2, u3] = a.u_bar[..] else {
        return Err(CliError::usage(format!(
            "--u-bar needs three values u1,u2,u3, got {}",
            a.u_bar.len()
        )));
    };
    let u_bar = [u1, u2, u3];
    let sinusoid = Sinusoid {
        amplitude: a.amplitude,
        frequency: a.frequency,
        theta_min: a.theta_min,
    };
    let square;
    let path: &dyn ReferencePath = match a.path {
        PathKind::Sinusoid => &sinusoid,
        PathKind::Square => {
            square = Polyline::square(a.half_side).map_err(bad_parameter)?;
            &square
        }
    };

    let mut r = new_report(
        "path-following",
        "Path following of the holonomic robot (thesis ch. 5, Proposition 4)",
    );
    let path_text = match a.path {
        PathKind::Sinusoid => format!(
            "sinusoid p(θ) = (θ, {} sin({}θ), 0), θ ∈ [{}, 0]",
            a.amplitude, a.frequency, a.theta_min
        ),
        PathKind::Square => format!(
            "square with corners (±{0}, ±{0}), θ ∈ [{1}, 0]",
            a.half_side,
            path.theta_min()
        ),
    };
    r.parameters = vec![
        param("path", text(path_text)),
        param("λ", text(&a.lambda.text)),
        param("λ̂", text(&a.lambda_hat.text)),
        param("τ [s]", text(&tau.text)),
        param(
            "X (planar)",
            text(format!(
                "[{}, {}] × [{}, {}]",
                rect.x1.0, rect.x1.1, rect.x2.0, rect.x2.1
            )),
        ),
        param(
            "U",
            text(format!(
                "[−{}, {}] × [−{}, {}] × [−{}, {}]",
                u_bar[0], u_bar[0], u_bar[1], u_bar[1], u_bar[2], u_bar[2]
            )),
        ),
    ];

    // Maneuver lengths (5.15) under each reading of d_max.
    let mut lengths = Section::new(
        "maneuver_lengths",
        "Maneuver lengths (5.15) from X, U and τ",
    );
    let mut table = Table::new(
        "readings",
        "k_m, k_n under each reading of d_max",
        &[
            "reading",
            "d_max [m]",
            "k_m,tran",
            "k_m,rot",
            "k_m",
            "v̄",
            "k_n",
        ],
    );
    let mut chosen = None;
    for reading in [Reading::Printed, Reading::Diameter, Reading::Nearest] {
        let l = maneuver_lengths(path, &rect, u_bar, tau.to_f64(), reading.library())
            .map_err(bad_parameter)?;
        let figs = l.figures();
        table.push(vec![
            text(reading.name()),
            super::figure(&figs, "d_max")
                .map(|f| f.value.clone())
                .unwrap_or(FigureValue::Real(f64::NAN)),
            FigureValue::Integer(l.k_m_translation),
            FigureValue::Integer(l.k_m_rotation),
            FigureValue::Integer(l.k_m),
            FigureValue::Real(l.v_bar),
            FigureValue::Integer(l.k_n),
        ]);
        if a.from_sets == Some(reading) {
            lengths.figures = figs;
            chosen = Some(l);
        }
    }
    lengths.tables.push(table);
    lengths.notes.push(
        "(5.15) prints d_max as a maximum over θ and x ∈ X; the maneuver only needs the \
         distance to the nearest path point, and the diameter of X bounds the printed value \
         when the path lies in X. v̄ is (5.6); k_n = ⌈|θ̄|/(τv̄)⌉ is rounded up to whole steps."
            .to_string(),
    );
    r.sections.push(lengths);

    let (k_m, k_n) = match chosen {
        Some(l) => (l.k_m, l.k_n),
        None => (a.k_m.unwrap_or(th.k_m), a.k_n.unwrap_or(th.k_n)),
    };
    let pf = PathFollowing::new(
        a.lambda.value.clone(),
        a.lambda_hat.value.clone(),
        tau.value.clone(),
        k_m,
        k_n,
    )
    .map_err(bad_parameter)?;
    let figures = pf.figures(a.limit as usize).map_err(bad_parameter)?;
    let search = pf
        .minimal_horizon(a.limit as usize)
        .map_err(bad_parameter)?;
    let mut main = Section::new(
        "certificate",
        &format!("Minimal stabilising horizon (Proposition 4, k_m = {k_m}, k_n = {k_n})"),
    );
    main.figures = figures.clone();
    let n_hat = search.horizon();
    main.notes.push(match &search {
        HorizonSearch::Found { horizon, .. } => format!(
            "α_N > 0 first at N̂ = {horizon}; α_N = 0 exactly for every N ≤ k_m + 1 = {} \
             (γ_i = i there), and α = 0 is not stabilising.",
            k_m + 1
        ),
        HorizonSearch::NoneBelowLimit { limit, .. } => {
            format!("No N ≤ {limit} has α_N > 0 (raise --limit to search further).")
        }
    });
    r.sections.push(main);

    let n_max = a
        .n_max
        .map(|n| n as usize)
        .unwrap_or(n_hat.map_or(40, |n| n + 5));
    let seq = pf.growth_sequence().map_err(bad_parameter)?;
    let mut seqs = Section::new(
        "sequences",
        &format!("Growth bound (5.12) and performance index at k_m = {k_m}, k_n = {k_n}"),
    );
    let mut gamma = Table::new("gamma", "γ_i = min{i, Σ_{j<i} c(j)} (5.12)", &["i", "γ_i"]);
    for i in 1..=n_max {
        gamma.push(vec![
            FigureValue::Integer(i as u64),
            FigureValue::Exact(seq.gamma(i).map_err(bad_parameter)?),
        ]);
    }
    seqs.tables.push(gamma);
    seqs.tables.push(alpha_table(&seq, n_max)?);
    r.sections.push(seqs);

    // Weight assumption (5.13).
    let weights = match &a.weights {
        Some(w) if w.len() != 8 => {
            return Err(CliError::usage(format!(
                "--weights needs 8 values q1,q2,q3,q̂,r1,r2,r3,r̂, got {}",
                w.len()
            )))
        }
        Some(w) => w.clone(),
        None => ["200", "200", "200", th.q_hat, "10", "10", "10", "0.1"]
            .iter()
            .map(|s| decimal(s))
            .collect::<Result<Vec<_>, _>>()
            .map_err(CliError::failure)?,
    };
    let q = [0, 1, 2, 3].map(|i| weights[i].value.clone());
    let rw = [4, 5, 6, 7].map(|i| weights[i].value.clone());
    let check =
        check_weights(&q, &rw, &a.lambda.value, &a.lambda_hat.value).map_err(bad_parameter)?;
    let mut ws = Section::new(
        "weights",
        &format!(
            "Assumption (5.13) for q = ({}, {}, {}, {}), r = ({}, {}, {}, {})",
            weights[0].text,
            weights[1].text,
            weights[2].text,
            weights[3].text,
            weights[4].text,
            weights[5].text,
            weights[6].text,
            weights[7].text
        ),
    );
    let mut t = Table::new("conditions", "Conditions", &["condition", "holds"]);
    for (name, ok) in &check.conditions {
        t.push(vec![text(*name), FigureValue::Bool(*ok)]);
    }
    ws.tables.push(t);
    r.sections.push(ws);

    let is_thesis = a.lambda.text == "0.1"
        && a.lambda_hat.text == "0.1"
        && tau.text == th.tau
        && a.tau.as_ref().is_none_or(|t| t.text == th.tau)
        && a.from_sets.is_none()
        && k_m == th.k_m
        && k_n == th.k_n;
    if is_thesis {
        let ours_n = shown(&figures, "N_hat");
        let mut s = Section::new("thesis", "Comparison with the thesis");
        s.tables.push(comparison_table(vec![
            Comparison {
                figure: "N̂ (§5.5.1)",
                thesis: if a.path == PathKind::Sinusoid {
                    "28"
                } else {
                    "35"
                },
                ours: ours_n,
                agrees: n_hat == Some(th.n_hat as usize),
                note: "α_N is exactly 0 at N = k_m + 1; floating point gives ±2.2e-16 there",
            },
            Comparison {
                figure: "k_m (5.15)",
                thesis: if a.path == PathKind::Sinusoid {
                    "27"
                } else {
                    "34"
                },
                ours: "see the readings table".to_string(),
                agrees: false,
                note: if a.path == PathKind::Sinusoid {
                    "27 only with d_max = diameter of X; 52 as printed; 10 nearest point"
                } else {
                    "no reading gives 34 (it needs d_max ∈ (6.6, 6.8])"
                },
            },
            Comparison {
                figure: "k_n (5.15)",
                thesis: "40",
                ours: "see the readings table".to_string(),
                agrees: false,
                note: if a.path == PathKind::Sinusoid {
                    "v̄ = 2/5 from (5.6) gives 188; 40 needs v̄ ≈ 1.875"
                } else {
                    "v̄ = 2 gives 80"
                },
            },
        ]));
        s.notes.push(format!(
            "The thesis reads \"α_N > 0 for all N ≥ {}\", but with γ_i = i for i ≤ k_m + 1 \
             the index (2.36) is exactly 0 at N = {}: the least N with α_N > 0 is {}. The \
             growth bound above uses the thesis' k_m = {} and k_n = {}.",
            th.n_hat,
            th.n_hat,
            th.n_hat + 1,
            th.k_m,
            th.k_n
        ));
        r.sections.push(s);
    }
    Ok(r)
}
