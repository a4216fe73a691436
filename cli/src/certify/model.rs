//! `nmpc certify model --model FILE.rs --config controller.toml`: estimated growth bounds
//! γ̂_k, α_N and the shortest stabilising horizon for any model
//! (`nmpc_certify::estimate`).
//!
//! The command cannot evaluate a model given as a file in-process (its kernels are
//! generated Rust), so it exports the model with `nmpc export` into a work directory, adds
//! the example `examples/certify.rs` (generated with `quote!`; it calls `nmpc_certify`'s
//! `estimate_config` on the exported model and configuration and prints an
//! [`EstimateReport`] as JSON), builds and runs it with `cargo run --release`, and reads
//! the report back with its `serde` implementation. The state set sampled is the
//! configuration's state bounds, which must therefore be finite.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::Args;
use nmpc_certify::estimate::{ClosedLoopCheck, EstimateReport, EstimateSummary};
use nmpc_certify::exact::to_f64;
use nmpc_certify::FigureValue;
use plotters::prelude::*;
use quote::{format_ident, quote};
use serde::Serialize;
use serde_json::Value;

use super::{new_report, param, text, OutputArgs};
use crate::error::{CliError, CliResult};
use crate::export::{self, ExportArgs};
use crate::report::{Section, Table};

/// Options of `nmpc certify model`.
#[derive(Debug, Args)]
pub struct ModelArgs {
    /// The Rust file holding the `#[nmpc_model]` module.
    #[arg(long, value_name = "FILE.rs")]
    pub model: PathBuf,
    /// The module, if the file has several.
    #[arg(long, value_name = "NAME")]
    pub module: Option<String>,
    /// Controller configuration (as for `nmpc export`); its state bounds are the sampled
    /// set and must be finite; its horizon is ignored (every k = 1..K is solved).
    #[arg(long, value_name = "controller.toml")]
    pub config: PathBuf,
    /// Number of Halton samples.
    #[arg(long, default_value_t = 1000)]
    pub samples: usize,
    /// Sample a full grid with this many points per state instead.
    #[arg(long, value_name = "POINTS")]
    pub grid: Option<usize>,
    /// Largest horizon K of the value functions V_k (and of the α_N decided).
    #[arg(long = "max-horizon", default_value_t = 10)]
    pub max_horizon: usize,
    /// Worst samples per horizon from which local ascent starts.
    #[arg(long = "ascent-starts", default_value_t = 3)]
    pub ascent_starts: usize,
    /// Estimate the MPC without the model's terminal cost (the growth bounds are for MPC
    /// without terminal ingredients, so a model with a terminal cost is refused otherwise).
    #[arg(long = "drop-terminal-cost")]
    pub drop_terminal_cost: bool,
    /// Directory of the generated crate [default: nmpc-certify-MODULE in the temporary
    /// directory]; reused between runs, so later runs build incrementally.
    #[arg(long = "work-dir", value_name = "DIR")]
    pub work_dir: Option<PathBuf>,
    /// Write gamma.svg (γ̂_k against k) into this directory.
    #[arg(long, value_name = "DIR")]
    pub svg: Option<PathBuf>,
    /// Output format.
    #[command(flatten)]
    pub output: OutputArgs,
}

/// Closed loops the generated program runs at the estimated shortest horizon (from the
/// first samples), and their largest number of steps.
pub const LOOPS: usize = 8;
/// See [`LOOPS`].
pub const LOOP_STEPS: usize = 200;

/// What every report says first.
pub const DISCLAIMER: &str = "These figures are an estimate from samples, not a proof: \
     sampling can miss the supremum of V_k/ℓ*, and the SQP finds local minima. Where a \
     closed-form growth bound exists (the thesis' chapters: `nmpc certify \
     point-stabilization`, `path-following`), that bound is the certificate.";

/// `examples/certify.rs` of the work crate: reads `samples grid max_horizon
/// ascent_starts` from its arguments (grid 0: Halton) and prints the estimate and its
/// closed-loop check as an [`EstimateReport`] in JSON. With `drop_terminal_cost` the
/// model is estimated as `WithoutTerminalCost(Model)`.
pub fn certify_example(package: &str, drop_terminal_cost: bool) -> String {
    let krate = format_ident!("{}", package.replace('-', "_"));
    let model = if drop_terminal_cost {
        quote!(nmpc_certify::WithoutTerminalCost(Model))
    } else {
        quote!(Model)
    };
    let (loops, loop_steps) = (LOOPS, LOOP_STEPS);
    let tokens = quote! {
        //! Written by `nmpc certify model`: the growth-bound estimate of the exported model
        //! on the state bounds of its configuration, printed as JSON.

        use #krate::{config, Backend, Model, NX};
        use nmpc_certify::estimate::{
            check_closed_loops, estimate_config, EstimateReport, EstimatorSettings, Sampling,
            StateBox,
        };
        use nmpc_runtime::ControllerConfig;

        /// Closed loops checked at the estimated horizon, and their length.
        const LOOPS: usize = #loops;
        const LOOP_STEPS: usize = #loop_steps;

        fn arg(args: &[String], i: usize, name: &str) -> usize {
            match args.get(i).map(|a| a.parse::<usize>()) {
                Some(Ok(v)) => v,
                _ => {
                    eprintln!("certify: argument {} ({name}) must be a non-negative integer", i + 1);
                    std::process::exit(2);
                }
            }
        }

        fn main() {
            let args: Vec<String> = std::env::args().skip(1).collect();
            let (samples, grid) = (arg(&args, 0, "samples"), arg(&args, 1, "grid"));
            let (max_horizon, ascent_starts) =
                (arg(&args, 2, "max_horizon"), arg(&args, 3, "ascent_starts"));
            let config = config();
            let settings = EstimatorSettings {
                max_horizon,
                sampling: if grid > 0 {
                    Sampling::Grid { per_dimension: grid }
                } else {
                    Sampling::Halton { samples }
                },
                ascent_starts,
                sqp: config.solver.clone(),
                ..EstimatorSettings::default()
            };
            let result = StateBox::from_config::<Model>(&config).and_then(|set| {
                estimate_config::<_, Backend>(#model, &config, &set, &settings, Default::default())
            });
            let estimate = match result {
                Ok(estimate) => estimate,
                Err(e) => {
                    eprintln!("certify: {e}");
                    std::process::exit(2);
                }
            };
            // Closed loops at the estimated shortest horizon from the first samples,
            // checked against (2.37) with the estimated α_N.
            let loops = estimate.horizon().and_then(|n| {
                let alpha = estimate.alpha[n - 2].approx;
                let starts = estimate.sample_count().min(LOOPS) * NX;
                let problem = |k: usize| {
                    ControllerConfig {
                        horizon: k,
                        ..config.clone()
                    }
                    .ocp(#model)
                };
                check_closed_loops::<_, Backend>(
                    problem,
                    n,
                    &estimate.samples[..starts],
                    LOOP_STEPS,
                    1e-9,
                    alpha,
                    config.solver.clone(),
                    Default::default(),
                )
                .ok()
            });
            let report = EstimateReport {
                estimate: estimate.summary(),
                closed_loops: loops,
            };
            println!("{}", report.to_json());
        }
    };
    let file: syn::File = match syn::parse2(tokens.clone()) {
        Ok(f) => f,
        Err(_) => return tokens.to_string(),
    };
    prettyplease::unparse(&file)
}

/// Runs `nmpc certify model`.
pub fn run(args: &ModelArgs) -> CliResult<String> {
    if args.max_horizon == 0 {
        return Err(CliError::usage("--max-horizon must be at least 1"));
    }
    if args.samples == 0 && args.grid.is_none() {
        return Err(CliError::usage("--samples must be at least 1"));
    }
    if args.grid.is_some_and(|g| g < 2) {
        return Err(CliError::usage("--grid needs at least 2 points per state"));
    }
    check_state_bounds(&args.config)?;
    let stem = args
        .module
        .clone()
        .or_else(|| {
            args.model
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "model".into());
    let dir = args
        .work_dir
        .clone()
        .unwrap_or_else(|| std::env::temp_dir().join(format!("nmpc-certify-{stem}")));
    let exported = export::export(&ExportArgs {
        model: args.model.clone(),
        module: args.module.clone(),
        out: dir,
        config: Some(args.config.clone()),
        crate_name: None,
        runtime_path: None,
        runtime_version: None,
    })?;
    add_certify_example(&exported.dir, &exported.package, args.drop_terminal_cost)?;
    let report = run_example(&exported.dir, args)?;
    if let Some(svg_dir) = &args.svg {
        gamma_svg(svg_dir, &report.estimate)?;
        if let Some(loops) = &report.closed_loops {
            loops_svg(svg_dir, loops)?;
        }
    }
    if args.output.json {
        // The estimate's own fields, then its closed loops and the disclaimer.
        let encode = |e: serde_json::Error| CliError::failure(format!("cannot encode JSON: {e}"));
        let mut value = serde_json::to_value(&report.estimate).map_err(encode)?;
        if let Value::Object(map) = &mut value {
            let loops = serde_json::to_value(&report.closed_loops).map_err(encode)?;
            map.insert("closed_loops".into(), loops);
            map.insert("note".into(), Value::String(DISCLAIMER.into()));
        }
        let mut s = serde_json::to_string_pretty(&value).map_err(encode)?;
        s.push('\n');
        return Ok(s);
    }
    Ok(text_report(args, &exported.package, &report).to_text())
}

/// The sampled set is the configuration's state box: refuse a configuration without
/// finite state bounds before exporting and building anything.
fn check_state_bounds(path: &Path) -> CliResult {
    let text = std::fs::read_to_string(path)
        .map_err(|e| CliError::failure(format!("cannot read {}: {e}", path.display())))?;
    let config = export::config::parse(&text)
        .map_err(|e| CliError::usage(format!("{}: {}", path.display(), e.message)))?;
    let b = &config.bounds;
    for (name, side) in [
        ("state_lower", &b.state_lower),
        ("state_upper", &b.state_upper),
    ] {
        let finite = side
            .as_ref()
            .is_some_and(|v| !v.is_empty() && v.iter().all(|x| x.is_finite()));
        if !finite {
            return Err(CliError::usage(format!(
                "{}: [bounds] {name} must be given with finite entries: the state bounds are                  the set X the initial states are sampled from",
                path.display()
            )));
        }
    }
    Ok(())
}

/// Adds the estimator to the exported crate: `nmpc-certify` (this repository's, beside the
/// runtime the crate depends on) as a dev-dependency, so that only the example builds it
/// and the controller library stays free of it, and `examples/certify.rs`.
fn add_certify_example(dir: &Path, package: &str, drop_terminal_cost: bool) -> CliResult {
    let io = |p: &Path, e: std::io::Error| CliError::failure(format!("{}: {e}", p.display()));
    let certify = export::repository_root().join("certify");
    if !certify.join("Cargo.toml").is_file() {
        return Err(CliError::failure(format!(
            "this repository's nmpc-certify is not at {} any more",
            certify.display()
        )));
    }
    let manifest = dir.join("Cargo.toml");
    let text = std::fs::read_to_string(&manifest).map_err(|e| io(&manifest, e))?;
    let dev = format!(
        "nmpc-certify = {{ path = {} }}",
        export::files::toml_string(&certify.display().to_string())
    );
    let text = format!("{text}\n# Added by `nmpc certify model`.\n[dev-dependencies]\n{dev}\n");
    std::fs::write(&manifest, text).map_err(|e| io(&manifest, e))?;
    let example = dir.join("examples/certify.rs");
    std::fs::write(&example, certify_example(package, drop_terminal_cost))
        .map_err(|e| io(&example, e))?;
    Ok(())
}

/// Builds and runs the example; its stdout is the [`EstimateReport`] as JSON.
fn run_example(dir: &Path, args: &ModelArgs) -> CliResult<EstimateReport> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let grid = args.grid.unwrap_or(0);
    let output = Command::new(cargo)
        .current_dir(dir)
        .args(["run", "--release", "--quiet", "--example", "certify", "--"])
        .args([
            args.samples.to_string(),
            grid.to_string(),
            args.max_horizon.to_string(),
            args.ascent_starts.to_string(),
        ])
        .output()
        .map_err(|e| CliError::failure(format!("cannot run cargo: {e}")))?;
    if !output.status.success() {
        let stderr = String::from_utf8_lossy(&output.stderr);
        let tail: Vec<&str> = stderr.lines().rev().take(20).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        let hint = if stderr.contains("has a terminal cost") {
            "\n(pass --drop-terminal-cost to estimate the MPC without it)"
        } else {
            ""
        };
        return Err(CliError::failure(format!(
            "the estimate in {} failed:\n{}{hint}",
            dir.display(),
            tail.join("\n")
        )));
    }
    serde_json::from_slice(&output.stdout)
        .map_err(|e| CliError::failure(format!("cannot read the estimate's JSON: {e}")))
}

/// A real for a table cell, `-` where there is none (NaN: a `null` in the report).
fn number(x: f64) -> FigureValue {
    if x.is_finite() {
        FigureValue::Real(x)
    } else {
        FigureValue::Text("-".into())
    }
}

/// A count for a table cell, `-` where there is none.
fn count(n: Option<usize>) -> FigureValue {
    n.map_or(FigureValue::Text("-".into()), |n| {
        FigureValue::Integer(n as u64)
    })
}

/// A value as the report's JSON writes it (`null` for a missing or non-finite number), for
/// the notes.
fn shown<T: Serialize>(value: &T) -> String {
    serde_json::to_string(value).unwrap_or_else(|_| "null".into())
}

/// The estimate as a text report.
fn text_report(args: &ModelArgs, package: &str, report: &EstimateReport) -> crate::report::Report {
    let e: &EstimateSummary = &report.estimate;
    let mut out = new_report(
        "model_estimate",
        &format!("Estimated growth bounds of `{package}` (an estimate, not a proof)"),
    );
    out.parameters = vec![
        param("model", text(args.model.display().to_string())),
        param("config", text(args.config.display().to_string())),
        param("samples", count(Some(e.samples))),
        param("K", count(Some(e.max_horizon))),
        param(
            "ascent starts per horizon",
            FigureValue::Integer(args.ascent_starts as u64),
        ),
    ];
    let mut section = Section::new("estimate", "Growth bounds γ̂_k = sup V_k/ℓ* (2.35)");
    let mut gamma = Table::new(
        "gamma",
        "γ̂_k per horizon (failed solves are left out and counted)",
        &[
            "k",
            "γ̂_k",
            "sampled sup",
            "ascent sup",
            "solved",
            "failed",
            "cold better",
        ],
    );
    for (h, g) in e.horizons.iter().zip(&e.gamma) {
        gamma.push(vec![
            count(Some(h.k)),
            number(*g),
            number(h.sampled_sup),
            number(h.ascent_sup),
            count(Some(h.solved)),
            count(Some(h.failed_samples())),
            count(Some(h.cold_better)),
        ]);
    }
    section.tables.push(gamma);
    let mut alpha = Table::new(
        "alpha",
        "α_N of (2.36) from γ̂ (exact sign)",
        &["N", "α_N", "α_N > 0"],
    );
    for a in &e.alpha {
        alpha.push(vec![
            count(Some(a.horizon)),
            number(a.approx),
            FigureValue::Bool(a.sign == std::cmp::Ordering::Greater),
        ]);
    }
    section.tables.push(alpha);
    let mut convergence = Table::new(
        "convergence",
        "Convergence with the number of samples (without ascent)",
        &["samples", "γ̂_2", "γ̂_K", "shortest N", "α_N"],
    );
    for r in &e.convergence {
        let cell = |g: Option<&f64>| g.map_or(FigureValue::Text("-".into()), |g| number(*g));
        convergence.push(vec![
            count(Some(r.samples)),
            cell(r.gamma.get(1)),
            cell(r.gamma.last()),
            count(r.shortest_horizon),
            r.alpha.map_or(FigureValue::Text("-".into()), number),
        ]);
    }
    section.tables.push(convergence);
    section.notes.push(match e.shortest_horizon {
        Some(n) => format!(
            "Shortest horizon with estimated α_N > 0: N = {n} (α_N ≈ {}, so V_∞^μ_N ≤ {} · V_∞ \
             by (2.38)).",
            shown(&e.alpha_shortest.as_ref().map(to_f64)),
            shown(&e.performance_bound)
        ),
        None => format!(
            "No horizon up to K = {} has an estimated α_N > 0; try a larger --max-horizon.",
            e.max_horizon
        ),
    });
    if let Some(loops) = &report.closed_loops {
        section.notes.push(format!(
            "Closed loops at N = {} from the first {} samples ({} steps each at most): V_N \
             decreased along {} of them, (2.37) with the estimated α_N = {} held along {} \
             ({} violating steps, {} failed solves); the smallest observed decrease ratio \
             (V_N(x_n) − V_N(x_n+1))/ℓ is {}.",
            loops.horizon,
            loops.loops,
            LOOP_STEPS,
            loops.decreasing,
            shown(&loops.alpha),
            loops.satisfied,
            loops.violations,
            loops.failed_solves,
            shown(&loops.min_empirical_alpha)
        ));
    }
    section.notes.push(DISCLAIMER.into());
    out.sections.push(section);
    out
}

/// value_functions.svg: V_N along the closed loops at the estimated horizon.
fn loops_svg(dir: &Path, loops: &ClosedLoopCheck) -> CliResult {
    let path = dir.join("value_functions.svg");
    let series: Vec<Vec<(f64, f64)>> = loops
        .value_functions
        .iter()
        .map(|v| {
            v.iter()
                .enumerate()
                .filter(|(_, x)| x.is_finite())
                .map(|(n, x)| (n as f64, *x))
                .collect()
        })
        .collect();
    let nmax = series.iter().map(Vec::len).max().unwrap_or(1).max(2) as f64;
    let vmax = series
        .iter()
        .flatten()
        .map(|p| p.1)
        .fold(0.0, f64::max)
        .max(f64::MIN_POSITIVE)
        * 1.05;
    let err = |e: String| CliError::failure(format!("cannot draw value_functions.svg: {e}"));
    let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let title = format!(
        "V_N along closed loops, N = {} (relaxed Lyapunov inequality (2.37), α = {:.4})",
        loops.horizon, loops.alpha
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 14))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(50)
        .build_cartesian_2d(0.0..nmax - 1.0, 0.0..vmax)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("closed-loop step n")
        .y_desc("V_N(x(n))")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    for (i, s) in series.iter().enumerate() {
        let colour = Palette99::pick(i);
        chart
            .draw_series(LineSeries::new(s.iter().copied(), &colour))
            .map_err(|e| err(e.to_string()))?;
    }
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}

/// gamma.svg: γ̂_k (final and sampled) against k.
fn gamma_svg(dir: &Path, estimate: &EstimateSummary) -> CliResult {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::failure(format!("{}: {e}", dir.display())))?;
    let path = dir.join("gamma.svg");
    let final_gamma: Vec<(f64, f64)> = estimate
        .gamma
        .iter()
        .enumerate()
        .filter(|(_, g)| g.is_finite())
        .map(|(k, g)| ((k + 1) as f64, *g))
        .collect();
    let sampled: Vec<(f64, f64)> = estimate
        .horizons
        .iter()
        .filter(|h| h.sampled_sup.is_finite())
        .map(|h| (h.k as f64, h.sampled_sup))
        .collect();
    let kmax = final_gamma.len().max(1) as f64;
    let gmax = final_gamma.iter().map(|p| p.1).fold(1.0, f64::max) * 1.05;
    let err = |e: String| CliError::failure(format!("cannot draw gamma.svg: {e}"));
    let root = SVGBackend::new(&path, (640, 420)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
    let mut chart = ChartBuilder::on(&root)
        .caption("estimated growth bounds γ̂_k", ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(30)
        .y_label_area_size(40)
        .build_cartesian_2d(0.5..kmax + 0.5, 0.0..gmax)
        .map_err(|e| err(e.to_string()))?;
    chart
        .configure_mesh()
        .x_desc("k")
        .y_desc("γ̂_k")
        .draw()
        .map_err(|e| err(e.to_string()))?;
    chart
        .draw_series(LineSeries::new(final_gamma.iter().copied(), &BLUE))
        .map_err(|e| err(e.to_string()))?
        .label("γ̂_k (ascent, monotone)");
    chart
        .draw_series(sampled.iter().map(|&p| Circle::new(p, 3, RED.filled())))
        .map_err(|e| err(e.to_string()))?
        .label("sup over samples");
    chart
        .configure_series_labels()
        .border_style(BLACK)
        .draw()
        .map_err(|e| err(e.to_string()))?;
    root.present().map_err(|e| err(e.to_string()))?;
    Ok(())
}
