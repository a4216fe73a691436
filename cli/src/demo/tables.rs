//! The demo's tables: one per scenario in the thesis' layout (a row per run, the run's
//! metrics with the thesis' figure beside ours, and our solve times), and the certificate
//! summary (the thesis' certified figures against ours, and the relaxed Lyapunov
//! inequality (2.37) checked along every closed loop).

use nmpc_certify::monitor::{LyapunovMonitor, MonitorSettings};
use nmpc_certify::FigureValue;
use nmpc_models::ScenarioRun;

use crate::certify;
use crate::error::CliResult;
use crate::report::{aligned, Report};

/// The thesis table a scenario reproduces, if any.
pub fn thesis_table(scenario: &str) -> Option<&'static str> {
    match scenario {
        "ch3-point-stabilisation" => Some("Table 3.1: V₂(x₀)/ℓ*(x₀) per initial condition"),
        "ch3-experiments" => Some("Table 3.2 analogue: the experiments' initial conditions"),
        "ch6-dual-vs-regulation" => Some("Table 6.3: dual-objective vs regulation MPC"),
        "ch6-poses" => Some("Table 6.4: Lagrangian vs Newton-Euler model, with our solve times"),
        _ => None,
    }
}

/// The metrics a scenario's thesis table compares side by side, if it has such a table: its
/// runs are labelled `"<group>, <row>"` (e.g. `"Lagrangian, dual, q0 = (0, 0, 0)"`), and the
/// table has one row per `<row>` and these metrics once per `<group>`.
pub fn side_by_side(scenario: &str) -> Option<&'static [&'static str]> {
    match scenario {
        "ch6-poses" => Some(&["peak torque", "effort", "mean solve time"]),
        _ => None,
    }
}

/// A metric's cell: ours, and the thesis' in parentheses when it prints one.
fn metric_cell(run: &ScenarioRun, name: &str) -> String {
    match run.metric(name) {
        Some(m) => match m.thesis {
            Some(t) => format!("{} ({})", short(m.value), short(t)),
            None => short(m.value),
        },
        None => "-".into(),
    }
}

/// The side-by-side layout of [`side_by_side`]: rows are the labels' `<row>` parts, column
/// groups their `<group>` parts (both in first-seen order); `None` unless every label has a
/// group and there are at least two groups.
fn side_by_side_table(runs: &[&ScenarioRun], metrics: &[&str]) -> Option<String> {
    let mut groups: Vec<&str> = Vec::new();
    let mut keys: Vec<&str> = Vec::new();
    for r in runs {
        let (group, key) = r.label.split_once(", ")?;
        if !groups.contains(&group) {
            groups.push(group);
        }
        if !keys.contains(&key) {
            keys.push(key);
        }
    }
    if groups.len() < 2 {
        return None;
    }
    let mut header = vec!["run".to_string()];
    for g in &groups {
        for m in metrics {
            let unit = runs
                .iter()
                .find_map(|r| r.metric(m))
                .map_or(String::new(), |m| format!(" [{}]", m.unit));
            header.push(format!("{g}: {m}{unit}"));
        }
    }
    let rows: Vec<Vec<String>> = keys
        .iter()
        .map(|key| {
            let mut row = vec![key.to_string()];
            for g in &groups {
                let run = runs
                    .iter()
                    .find(|r| r.label.split_once(", ") == Some((g, key)));
                for m in metrics {
                    row.push(run.map_or("-".into(), |r| metric_cell(r, m)));
                }
            }
            row
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let rows: Vec<Vec<&str>> = rows
        .iter()
        .map(|r| r.iter().map(String::as_str).collect())
        .collect();
    Some(aligned(&header, &rows))
}

/// The scenarios of `runs` in first-seen order, each with its runs.
pub fn by_scenario(runs: &[ScenarioRun]) -> Vec<(&str, Vec<&ScenarioRun>)> {
    let mut groups: Vec<(&str, Vec<&ScenarioRun>)> = Vec::new();
    for r in runs {
        match groups.iter_mut().find(|(s, _)| *s == r.scenario) {
            Some((_, v)) => v.push(r),
            None => groups.push((&r.scenario, vec![r])),
        }
    }
    groups
}

/// A number with four decimals (the thesis prints 4), integers as integers, and
/// scientific notation when four decimals would hide the value.
pub fn short(x: f64) -> String {
    if x == 0.0 || !x.is_finite() || (x.fract() == 0.0 && x.abs() < 1e9) {
        format!("{x}")
    } else if x.abs() >= 1e5 || x.abs() < 1e-3 {
        format!("{x:.3e}")
    } else {
        format!("{x:.4}")
    }
}

/// Mean and maximum solve time of a run, in milliseconds.
pub fn solve_times_ms(run: &ScenarioRun) -> (f64, f64) {
    let t: Vec<f64> = run
        .record
        .timing
        .iter()
        .map(|t| t.total.as_secs_f64() * 1e3)
        .collect();
    if t.is_empty() {
        return (0.0, 0.0);
    }
    let mean = t.iter().sum::<f64>() / t.len() as f64;
    (mean, t.iter().copied().fold(0.0, f64::max))
}

/// The metric columns of a scenario: every metric name of its runs, in first-seen order,
/// with its unit.
fn metric_columns(runs: &[&ScenarioRun]) -> Vec<(String, String)> {
    let mut cols: Vec<(String, String)> = Vec::new();
    for r in runs {
        for m in &r.metrics {
            if !cols.iter().any(|(n, _)| *n == m.name) {
                cols.push((m.name.clone(), m.unit.clone()));
            }
        }
    }
    cols
}

/// One table per scenario.
pub fn scenario_tables(runs: &[ScenarioRun]) -> String {
    let mut out = String::new();
    for (scenario, runs) in by_scenario(runs) {
        let title = match thesis_table(scenario) {
            Some(t) => format!("{t} [{scenario}]"),
            None => format!("Scenario {scenario}"),
        };
        out.push_str(&format!(
            "\n{title}\n{}\n",
            "=".repeat(title.chars().count())
        ));
        let cols = metric_columns(&runs);
        let mut header: Vec<String> = vec!["run".into()];
        for (name, unit) in &cols {
            header.push(if unit.is_empty() {
                name.clone()
            } else {
                format!("{name} [{unit}]")
            });
        }
        // The record's step count, unless a metric already reports it.
        let steps_column = !cols.iter().any(|(n, _)| n == "steps");
        if steps_column {
            header.push("steps".into());
        }
        header.extend(
            ["converged", "solve mean [ms]", "solve max [ms]"]
                .iter()
                .map(|s| s.to_string()),
        );
        let any_thesis = runs
            .iter()
            .any(|r| r.metrics.iter().any(|m| m.thesis.is_some()));
        let rows: Vec<Vec<String>> = runs
            .iter()
            .map(|r| {
                let mut row = vec![r.label.clone()];
                for (name, _) in &cols {
                    row.push(metric_cell(r, name));
                }
                let (mean, max) = solve_times_ms(r);
                if steps_column {
                    row.push(r.record.steps().to_string());
                }
                row.push(if r.converged { "yes" } else { "no" }.into());
                row.push(format!("{mean:.3}"));
                row.push(format!("{max:.3}"));
                row
            })
            .collect();
        let header: Vec<&str> = header.iter().map(String::as_str).collect();
        let rows: Vec<Vec<&str>> = rows
            .iter()
            .map(|r| r.iter().map(String::as_str).collect())
            .collect();
        out.push_str(&aligned(&header, &rows));
        if let Some(table) = side_by_side(scenario).and_then(|m| side_by_side_table(&runs, m)) {
            out.push_str("\nSide by side, as in the thesis:\n");
            out.push_str(&table);
        }
        if any_thesis {
            out.push_str("(values in parentheses: the thesis')\n");
        }
    }
    out
}

/// The relaxed Lyapunov inequality along one run: whether V_N never increased (beyond the
/// monitor's solver tolerance) and the smallest empirical α̂ = (V_k − V_{k+1})/ℓ_k.
pub fn lyapunov(run: &ScenarioRun) -> CliResult<(bool, Option<f64>)> {
    let mut monitor = LyapunovMonitor::new(MonitorSettings::default())
        .map_err(|e| crate::error::CliError::failure(e.to_string()))?;
    for (v, l) in run.record.value_function.iter().zip(&run.record.stage_cost) {
        if !(v.is_finite() && *v >= 0.0 && l.is_finite() && *l >= 0.0) {
            return Ok((false, None));
        }
        monitor
            .observe(*v, *l)
            .map_err(|e| crate::error::CliError::failure(e.to_string()))?;
    }
    let report = monitor.into_report();
    Ok((report.holds(), report.min_empirical_alpha.map(|(_, a)| a)))
}

/// The value of figure `key` in `section` of a certificate report.
fn figure(report: &Report, section: &str, key: &str) -> String {
    report
        .sections
        .iter()
        .find(|s| s.key == section)
        .and_then(|s| s.figures.iter().find(|f| f.key == key))
        .map(|f| match &f.value {
            FigureValue::Exact(q) => FigureValue::Real(nmpc_certify::exact::to_f64(q)).to_string(),
            v => v.to_string(),
        })
        .unwrap_or_else(|| "-".into())
}

/// The certificate summary: the thesis' certified figures against ours, and the Lyapunov
/// check of every scenario run.
pub fn certificate_summary(runs: &[ScenarioRun]) -> CliResult<String> {
    let ps = certify::report(&certify::command(&["point-stabilization"])?)?;
    let sin = certify::report(&certify::command(&[
        "path-following",
        "--path",
        "sinusoid",
    ])?)?;
    let sq = certify::report(&certify::command(&["path-following", "--path", "square"])?)?;
    let acc = certify::report(&certify::command(&["acceleration"])?)?;
    let rows: [Vec<String>; 5] = [
        vec![
            "ch3".into(),
            "k_m* (3.17)".into(),
            "81".into(),
            figure(&ps, "certificate", "k_m_star"),
        ],
        vec![
            "ch3".into(),
            "ᾱ₂ (3.18)".into(),
            "0.012384".into(),
            figure(&ps, "certificate", "alpha_2_bar"),
        ],
        vec![
            "ch4".into(),
            "T̂ (4.20), valid reading".into(),
            "2.45 s".into(),
            figure(&acc, "certificate", "t_hat"),
        ],
        vec![
            "ch5".into(),
            "N̂ sinusoid".into(),
            "28".into(),
            figure(&sin, "certificate", "N_hat"),
        ],
        vec![
            "ch5".into(),
            "N̂ square".into(),
            "35".into(),
            figure(&sq, "certificate", "N_hat"),
        ],
    ];
    let mut out = String::from("\nCertificate summary\n===================\n");
    let rows_ref: Vec<Vec<&str>> = rows
        .iter()
        .map(|r| r.iter().map(String::as_str).collect())
        .collect();
    out.push_str(&aligned(
        &["chapter", "figure", "thesis", "nmpc"],
        &rows_ref,
    ));
    out.push_str(
        "N̂ differs by one because α_N is exactly 0 at the thesis' N̂ (γ_i = i up to k_m + 1); \
         T̂ differs because the printed Part I of (4.16) is not a valid bound \
         (`nmpc certify path-following` / `acceleration` explain both).\n",
    );

    let mut lyap: Vec<Vec<String>> = Vec::new();
    for (scenario, group) in by_scenario(runs) {
        let mut monotone = 0;
        let mut min_alpha: Option<f64> = None;
        for r in &group {
            let (holds, alpha) = lyapunov(r)?;
            monotone += usize::from(holds);
            if let Some(a) = alpha {
                min_alpha = Some(min_alpha.map_or(a, |m: f64| m.min(a)));
            }
        }
        lyap.push(vec![
            scenario.to_string(),
            format!("{monotone}/{}", group.len()),
            min_alpha.map_or("-".into(), short),
        ]);
    }
    if !lyap.is_empty() {
        out.push_str("\nRelaxed Lyapunov inequality (2.37) along the closed loops\n");
        let rows_ref: Vec<Vec<&str>> = lyap
            .iter()
            .map(|r| r.iter().map(String::as_str).collect())
            .collect();
        out.push_str(&aligned(
            &["scenario", "runs with V_N decreasing", "min empirical α"],
            &rows_ref,
        ));
    }
    Ok(out)
}
