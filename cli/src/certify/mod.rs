//! `nmpc certify`: the stability certificates of the thesis for any parameter set.
//!
//! | subcommand | thesis | what it prints |
//! |---|---|---|
//! | `point-stabilization` | ch. 3, Thm 3.1 | k_m*, ᾱ₂, t̄_m, the certified k_m and α₂, γ_k, α_N per N |
//! | `path-following` | ch. 5, Prop. 4 | k_m, k_n from (5.15) under each reading of d_max, v̄, γ_i, α_N per N, N̂ |
//! | `acceleration` | ch. 4, Prop. 2 | t_k, t_m, t_n, B(∞), T̂ under each reading of (4.16), α_{T,δ} per T |
//! | `model` | any model, §2.2.2–2.2.3 | estimated γ̂_k, α_N, the shortest N with α_N > 0, (2.38), a convergence table ([`model`]) |
//!
//! Every number comes from the library (`nmpc_certify`, and the chapters' closed forms in
//! `nmpc_models::*::certificate`); this module parses parameters, calls the certificate
//! functions and arranges their [`Figure`]s (and a few tables of sequences) in a
//! [`Report`]. With the thesis' parameters (the defaults) each report also compares with
//! the figures the thesis prints and explains where and why they differ.

mod acceleration;
pub mod model;
mod path_following;
mod point_stabilization;

use clap::{Args, Subcommand};
use nmpc_certify::exact::parse_decimal;
use nmpc_certify::{BigRational, CertificateError, Figure, FigureValue};

use crate::error::{CliError, CliResult};
use crate::report::{Report, Table};

pub use acceleration::AccelerationArgs;
pub use path_following::PathFollowingArgs;
pub use point_stabilization::PointStabilizationArgs;

/// The certificate to compute.
#[derive(Debug, Subcommand)]
pub enum CertifyCommand {
    /// Chapter 3: point stabilisation of the holonomic robot with N = 2 (Theorem 3.1):
    /// k_m* (3.17), ᾱ₂ (3.18), the maneuver time t̄_m (3.8), γ_k (3.12) and α_N (2.36).
    #[command(name = "point-stabilization", visible_alias = "point-stabilisation")]
    PointStabilization(PointStabilizationArgs),
    /// Chapter 5: path following (Proposition 4): maneuver lengths k_m, k_n (5.15), v̄
    /// (5.6), γ_i (5.12)/(5.14), α_N per N and the minimal stabilising horizon N̂.
    #[command(name = "path-following")]
    PathFollowing(PathFollowingArgs),
    /// Chapter 4: acceleration-constrained regulation (Proposition 2): maneuver times
    /// (4.15), B(t) (4.13), α_{T,δ} (2.41) and the minimal stabilising horizon T̂ (4.20).
    #[command(name = "acceleration")]
    Acceleration(AccelerationArgs),
    /// Any model: estimated growth bounds γ̂_k = sup V_k/ℓ* from sampled initial states
    /// (the configuration's state bounds), α_N (2.36), the shortest N with α_N > 0 and
    /// (2.38). An estimate from samples, not a proof.
    #[command(name = "model")]
    Model(model::ModelArgs),
}

/// Options shared by every certificate.
#[derive(Debug, Args, Clone, Copy)]
pub struct OutputArgs {
    /// Print machine-readable JSON instead of text.
    #[arg(long)]
    pub json: bool,
}

/// The report of a certificate.
pub fn report(command: &CertifyCommand) -> CliResult<Report> {
    match command {
        CertifyCommand::PointStabilization(a) => point_stabilization::report(a),
        CertifyCommand::PathFollowing(a) => path_following::report(a),
        CertifyCommand::Acceleration(a) => acceleration::report(a),
        CertifyCommand::Model(_) => Err(CliError::usage(
            "`certify model` builds and runs an estimator; use certify::run",
        )),
    }
}

/// A certificate command parsed from its arguments, e.g. `["path-following", "--path",
/// "square"]` (the thesis' parameters unless overridden).
pub fn command(args: &[&str]) -> CliResult<CertifyCommand> {
    #[derive(clap::Parser)]
    struct Wrapper {
        #[command(subcommand)]
        command: CertifyCommand,
    }
    let argv = std::iter::once("certify").chain(args.iter().copied());
    <Wrapper as clap::Parser>::try_parse_from(argv)
        .map(|w| w.command)
        .map_err(|e| CliError::usage(e.to_string()))
}

/// Runs `nmpc certify <certificate>` and returns what to print.
pub fn run(command: &CertifyCommand) -> CliResult<String> {
    if let CertifyCommand::Model(a) = command {
        return model::run(a);
    }
    let report = report(command)?;
    let output = match command {
        CertifyCommand::PointStabilization(a) => a.output,
        CertifyCommand::PathFollowing(a) => a.output,
        CertifyCommand::Acceleration(a) => a.output,
        CertifyCommand::Model(a) => a.output,
    };
    Ok(if output.json {
        let mut s = serde_json::to_string_pretty(&report.to_json())
            .map_err(|e| CliError::failure(format!("cannot encode JSON: {e}")))?;
        s.push('\n');
        s
    } else {
        report.to_text()
    })
}

/// An exact decimal given on the command line: its text (for display) and its value.
#[derive(Clone, Debug, PartialEq)]
pub struct Decimal {
    /// As typed.
    pub text: String,
    /// Its exact value.
    pub value: BigRational,
}

impl Decimal {
    /// The value as the nearest double.
    pub fn to_f64(&self) -> f64 {
        nmpc_certify::exact::to_f64(&self.value)
    }
}

/// clap value parser of [`Decimal`]s: decimals (`0.05`, `2.5e-2`) and fractions (`1/20`),
/// read exactly.
pub fn decimal(s: &str) -> Result<Decimal, String> {
    parse_decimal(s)
        .map(|value| Decimal {
            text: s.trim().to_string(),
            value,
        })
        .map_err(|e| e.to_string())
}

/// A certificate function's error as a usage error: every certificate input comes from
/// the command line, so an invalid one (τ ≤ 0, k_m < 2, ...) is the caller's to fix.
pub(crate) fn bad_parameter(e: CertificateError) -> CliError {
    CliError::usage(format!("invalid parameter: {e}"))
}

/// One row of a thesis comparison: figure, the thesis' value, ours, whether they agree,
/// and why not.
pub(crate) struct Comparison<'a> {
    pub figure: &'a str,
    pub thesis: &'a str,
    pub ours: String,
    pub agrees: bool,
    pub note: &'a str,
}

/// The comparison rows as a table.
pub(crate) fn comparison_table(rows: Vec<Comparison<'_>>) -> Table {
    let mut t = Table::new(
        "thesis_comparison",
        "Thesis vs nmpc (thesis parameters)",
        &["figure", "thesis", "nmpc", "agrees", "why they differ"],
    );
    for r in rows {
        t.push(vec![
            FigureValue::Text(r.figure.to_string()),
            FigureValue::Text(r.thesis.to_string()),
            FigureValue::Text(r.ours),
            FigureValue::Bool(r.agrees),
            FigureValue::Text(r.note.to_string()),
        ]);
    }
    t
}

/// The figure called `key` in `figures`.
pub(crate) fn figure<'a>(figures: &'a [Figure], key: &str) -> Option<&'a Figure> {
    figures.iter().find(|f| f.key == key)
}

/// The displayed value of figure `key`, or `"-"`.
pub(crate) fn shown(figures: &[Figure], key: &str) -> String {
    figure(figures, key)
        .map(|f| f.value.to_string())
        .unwrap_or_else(|| "-".to_string())
}

/// A parameter for the report's parameter list.
pub(crate) fn param(name: &str, value: FigureValue) -> (String, FigureValue) {
    (name.to_string(), value)
}

/// A number as typed (shortest round-trip form), for parameters and table keys.
pub(crate) fn number(x: f64) -> FigureValue {
    FigureValue::Text(format!("{x}"))
}

/// A text value.
pub(crate) fn text(s: impl Into<String>) -> FigureValue {
    FigureValue::Text(s.into())
}

/// Builds a report from its parts.
pub(crate) fn new_report(key: &str, title: &str) -> Report {
    Report {
        key: key.to_string(),
        title: title.to_string(),
        ..Report::default()
    }
}
