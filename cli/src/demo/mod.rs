//! `nmpc demo`: every thesis scenario of the models crate and the problem zoo, run in
//! closed loop, with tables
//! in the thesis' layout, a certificate summary, SVG plots and an `index.html`.
//!
//! The machinery is generic over [`ScenarioRun`]: tables come from each run's metrics and
//! record, plots from its record (value function, controls, planar path) and its named
//! series; a few plots are specific to a scenario family, keyed on the scenario id's chapter
//! prefix (`ch3-…`: planar paths with orientation arrows, `ch6-…`: arm poses). A chapter
//! whose `cases()` is still empty is skipped with a note.

mod html;
mod plots;
mod tables;

use std::path::{Path, PathBuf};
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use nmpc_models::{Case, RunLength, ScenarioRun};

use crate::error::{CliError, CliResult};

pub use plots::Plot;

/// Options of `nmpc demo`.
#[derive(Debug, Args)]
pub struct DemoArgs {
    /// Directory for the plots and index.html.
    #[arg(long, value_name = "DIR", default_value = "nmpc-demo")]
    pub out: PathBuf,
    /// Run only the scenarios whose id contains NAME (e.g. `ch3`, `ch5-square`, `poses`);
    /// may be repeated.
    #[arg(long = "scenario", value_name = "NAME")]
    pub scenarios: Vec<String>,
    /// List the scenarios and their cases without running them.
    #[arg(long)]
    pub list: bool,
    /// Shortened closed loops (as the tests run them); also set by NMPC_DEMO_SHORT=1.
    #[arg(long, hide = true)]
    pub short: bool,
}

/// One chapter of the thesis, with its cases.
pub struct Chapter {
    /// Short name, e.g. `"ch3"`.
    pub key: &'static str,
    /// Title.
    pub title: &'static str,
    /// Its cases.
    pub cases: Vec<Case>,
}

/// The chapters of the models crate.
pub fn chapters() -> Vec<Chapter> {
    vec![
        Chapter {
            key: "ch3",
            title: "Chapter 3: point stabilisation of the holonomic robot",
            cases: nmpc_models::point_stabilization::cases(),
        },
        Chapter {
            key: "ch4",
            title: "Chapter 4: acceleration-constrained regulation",
            cases: nmpc_models::acceleration::cases(),
        },
        Chapter {
            key: "ch5",
            title: "Chapter 5: model predictive path following",
            cases: nmpc_models::path_following::cases(),
        },
        Chapter {
            key: "ch6",
            title: "Chapter 6: the torque-minimising 3R arm",
            cases: nmpc_models::arm::cases(),
        },
        Chapter {
            key: "zoo",
            title: "Beyond the thesis: the problem zoo",
            cases: nmpc_models::zoo::cases::cases(),
        },
    ]
}

/// The outcome of the runs: the runs that completed, and notes (skipped chapters, failed
/// cases).
#[derive(Default)]
pub struct Outcome {
    /// Completed runs, in order.
    pub runs: Vec<ScenarioRun>,
    /// One line per skipped chapter or failed case.
    pub notes: Vec<String>,
    /// Whether any case failed to run.
    pub failed: bool,
}

/// Whether a case is selected by the `--scenario` filters (all when there are none).
fn selected(case: &Case, filters: &[String]) -> bool {
    filters.is_empty() || filters.iter().any(|f| case.scenario.contains(f.as_str()))
}

/// Runs the selected cases of `chapters` with a progress bar.
pub fn run_cases(chapters: &[Chapter], filters: &[String], length: RunLength) -> Outcome {
    let mut outcome = Outcome::default();
    let mut todo: Vec<&Case> = Vec::new();
    for ch in chapters {
        if ch.cases.is_empty() {
            outcome.notes.push(format!(
                "{}: no cases yet (its models are not in the models crate); skipped",
                ch.title
            ));
            continue;
        }
        todo.extend(ch.cases.iter().filter(|c| selected(c, filters)));
    }
    let bar = ProgressBar::new(todo.len() as u64);
    bar.set_style(
        ProgressStyle::with_template("{elapsed:>4} [{bar:30}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    for case in todo {
        bar.set_message(format!("{}: {}", case.scenario, case.label));
        let start = Instant::now();
        match case.run(length) {
            Ok(run) => outcome.runs.push(run),
            Err(e) => {
                outcome.failed = true;
                outcome.notes.push(format!(
                    "{} / {}: could not run: {e}",
                    case.scenario, case.label
                ));
            }
        }
        bar.println(format!(
            "  {} / {} ({:.1} s)",
            case.scenario,
            case.label,
            start.elapsed().as_secs_f64()
        ));
        bar.inc(1);
    }
    bar.finish_and_clear();
    outcome
}

/// What [`render`] wrote.
pub struct Rendered {
    /// The text report (tables and certificate summary).
    pub text: String,
    /// The plots, in the order of the index.
    pub plots: Vec<Plot>,
    /// The index page.
    pub index: PathBuf,
}

/// Writes the plots and `index.html` of `outcome` into `dir` and returns the text report.
pub fn render(outcome: &Outcome, dir: &Path, length: RunLength) -> CliResult<Rendered> {
    std::fs::create_dir_all(dir)
        .map_err(|e| CliError::failure(format!("{}: {e}", dir.display())))?;
    let certificates = tables::certificate_summary(&outcome.runs)?;
    let mut text = String::new();
    text.push_str(&tables::scenario_tables(&outcome.runs));
    text.push_str(&certificates);
    if !outcome.notes.is_empty() {
        text.push_str("\nNotes\n-----\n");
        for n in &outcome.notes {
            text.push_str(&format!("- {n}\n"));
        }
    }
    let plots = plots::all(&outcome.runs, dir)?;
    let index = dir.join("index.html");
    let page = html::index(&outcome.runs, &plots, &text, &outcome.notes, length);
    std::fs::write(&index, page)
        .map_err(|e| CliError::failure(format!("{}: {e}", index.display())))?;
    Ok(Rendered { text, plots, index })
}

/// Runs `nmpc demo` and returns what to print.
pub fn run(args: &DemoArgs) -> CliResult<String> {
    let short = args.short || std::env::var("NMPC_DEMO_SHORT").is_ok_and(|v| v == "1");
    let length = if short {
        RunLength::Short
    } else {
        RunLength::Full
    };
    let chapters = chapters();
    if args.list {
        let mut s = String::new();
        for ch in &chapters {
            s.push_str(&format!("{} ({})\n", ch.title, ch.key));
            if ch.cases.is_empty() {
                s.push_str("  (no cases yet)\n");
            }
            for c in ch.cases.iter().filter(|c| selected(c, &args.scenarios)) {
                s.push_str(&format!("  {}: {}\n", c.scenario, c.label));
            }
        }
        return Ok(s);
    }
    let any = chapters
        .iter()
        .flat_map(|c| &c.cases)
        .any(|c| selected(c, &args.scenarios));
    if !args.scenarios.is_empty() && !any {
        return Err(CliError::usage(format!(
            "no scenario matches {:?} (see `nmpc demo --list`)",
            args.scenarios
        )));
    }
    let start = Instant::now();
    let outcome = run_cases(&chapters, &args.scenarios, length);
    let rendered = render(&outcome, &args.out, length)?;
    let mut s = rendered.text;
    s.push_str(&format!(
        "\n{} runs in {:.1} s; {} plots and the index in {}\n",
        outcome.runs.len(),
        start.elapsed().as_secs_f64(),
        rendered.plots.len(),
        rendered.index.display()
    ));
    if outcome.failed {
        print_now(&s);
        return Err(CliError::failure(
            "some cases could not run (see the notes)",
        ));
    }
    Ok(s)
}

fn print_now(s: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    let _ = out.write_all(s.as_bytes());
}
