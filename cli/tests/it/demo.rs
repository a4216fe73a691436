//! `nmpc demo`: the tables, plots and index of runs built here (real closed loops of a small
//! model, since a `ClosedLoopRecord` only comes from a simulation), and the binary end to
//! end on shortened runs of whatever chapters the models crate has.

use std::path::{Path, PathBuf};
use std::process::Command;

use nmpc::prelude::*;
use nmpc_cli::demo::{self, Outcome};
use nmpc_models::{Aim, Metric, RunLength, ScenarioRun, Series};

/// A kinematic holonomic robot, x⁺ = x + τ R(x₃) u (forward Euler of (2.43)).
#[nmpc_model]
#[allow(dead_code)] // The runs use the generated `Model` and `TAU`, not the plain functions.
pub mod robot {
    pub const TAU: f64 = 0.1;

    #[dynamics(discrete)]
    pub fn f(x: [f64; 3], u: [f64; 3], _p: [f64; 0]) -> [f64; 3] {
        let (s, c) = (x[2].sin(), x[2].cos());
        [
            x[0] + TAU * (c * u[0] - s * u[1]),
            x[1] + TAU * (s * u[0] + c * u[1]),
            x[2] + TAU * u[2],
        ]
    }

    #[stage_cost]
    pub fn l(x: [f64; 3], u: [f64; 3], _p: [f64; 0]) -> f64 {
        x[0] * x[0]
            + x[1] * x[1]
            + 0.5 * x[2] * x[2]
            + 0.05 * (u[0] * u[0] + u[1] * u[1] + u[2] * u[2])
    }
}

/// The `width` of an SVG's root element.
fn svg_width(svg: &str) -> f64 {
    let at = svg.find("width=\"").unwrap() + 7;
    svg[at..at + svg[at..].find('"').unwrap()].parse().unwrap()
}

/// The `x` of the `<text>` element whose content is `label`.
fn text_x(svg: &str, label: &str) -> Option<f64> {
    let end = svg.find(&format!(">\n{label}\n</text>"))?;
    let start = svg[..end].rfind("<text x=\"")? + 9;
    svg[start..start + svg[start..].find('"')?].parse().ok()
}

fn run(scenario: &str, label: &str, x0: [f64; 3], steps: usize) -> ScenarioRun {
    let ocp = Ocp::new(robot::Model, 8)
        .unwrap()
        .control_bounds(&[-1.0; 3], &[1.0; 3])
        .unwrap();
    let mut sqp = Sqp::new(ocp, SqpSettings::default()).unwrap();
    let options = Simulation {
        max_steps: steps,
        stop_on_failure: true,
    };
    let record = simulate(&mut sqp, &x0, &options, |_, _| false).unwrap();
    let speed: Vec<f64> = (0..record.steps())
        .map(|n| record.u(n).iter().map(|u| u.abs()).fold(0.0, f64::max))
        .collect();
    let v0 = record.value_function[0];
    ScenarioRun {
        scenario: scenario.into(),
        label: label.into(),
        sampling_time: robot::TAU,
        state_names: vec!["x1".into(), "x2".into(), "x3".into()],
        control_names: vec!["u1".into(), "u2".into(), "u3".into()],
        converged: true,
        record,
        series: vec![Series {
            name: "max control".into(),
            unit: "m/s".into(),
            values: speed,
        }],
        aims: vec![Aim::Target {
            name: "target x* = 0".into(),
            at: [0.0, 0.0],
        }],
        plane: (!scenario.starts_with("ch6")).then_some([0, 1]),
        metrics: vec![
            Metric {
                name: "V_N(x0)".into(),
                unit: String::new(),
                value: v0,
                thesis: Some(1.9877),
            },
            Metric {
                name: "effort".into(),
                unit: "Nm²".into(),
                value: 12.5,
                thesis: None,
            },
        ],
    }
}

/// A minimal XML well-formedness check: every tag closed in order, attributes quoted.
fn well_formed(xml: &str) -> Result<(), String> {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find('<') {
        rest = &rest[start..];
        if let Some(r) = rest.strip_prefix("<!--") {
            let end = r.find("-->").ok_or("unclosed comment")?;
            rest = &r[end + 3..];
            continue;
        }
        let end = rest.find('>').ok_or("unclosed tag")?;
        let tag = &rest[1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with('!') {
            continue;
        }
        if let Some(name) = tag.strip_prefix('/') {
            let open = stack.pop().ok_or(format!("stray </{name}>"))?;
            if open != name.trim() {
                return Err(format!("<{open}> closed by </{name}>"));
            }
        } else {
            if tag.matches('"').count() % 2 != 0 {
                return Err(format!("unbalanced quotes in <{tag}>"));
            }
            let name = tag.split_whitespace().next().ok_or("empty tag")?;
            if !tag.ends_with('/') {
                stack.push(name.trim_end_matches('/').to_string());
            }
        }
    }
    match stack.pop() {
        None => Ok(()),
        Some(open) => Err(format!("<{open}> never closed")),
    }
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("demo")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

#[test]
fn tables_plots_and_index_of_constructed_runs() {
    let runs = vec![
        run(
            "ch3-point-stabilisation",
            "x0 = (2, 2, π)",
            [2.0, 2.0, std::f64::consts::PI],
            30,
        ),
        run(
            "ch3-point-stabilisation",
            "x0 = (0, -2, π)",
            [0.0, -2.0, std::f64::consts::PI],
            30,
        ),
        run(
            "ch6-poses",
            "Lagrangian, q0 = (0, 0, 0)",
            [0.3, 0.2, 0.1],
            10,
        ),
        run(
            "ch6-poses",
            "Newton-Euler, q0 = (0, 0, 0)",
            [0.3, 0.2, 0.1],
            10,
        ),
        run(
            "ch6-poses",
            "Newton-Euler, q0 = (1, 0, 0)",
            [0.1, 0.2, 0.1],
            10,
        ),
    ];
    let outcome = Outcome {
        runs,
        notes: vec!["Chapter 4: no cases yet; skipped".into()],
        failed: false,
    };
    let dir = scratch("constructed");
    let rendered = demo::render(&outcome, &dir, RunLength::Full).unwrap();

    let files: Vec<&str> = rendered.plots.iter().map(|p| p.file.as_str()).collect();
    for expected in [
        "ch3-point-stabilisation-paths.svg",
        "ch3-point-stabilisation-value-function.svg",
        "ch3-point-stabilisation-controls.svg",
        "ch3-point-stabilisation-max-control.svg",
        "ch6-poses-poses.svg",
        "ch6-poses-value-function.svg",
    ] {
        assert!(
            files.contains(&expected),
            "{expected} missing from {files:?}"
        );
    }
    assert!(
        !files.contains(&"ch6-poses-paths.svg"),
        "arms have no planar path plot"
    );
    for p in &rendered.plots {
        let svg = std::fs::read_to_string(dir.join(&p.file)).unwrap();
        assert!(svg.trim_start().starts_with("<svg"), "{}", p.file);
        well_formed(&svg).unwrap_or_else(|e| panic!("{}: {e}", p.file));
        assert!(!p.caption.is_empty());
    }
    // Orientation arrows: one short path per arrow shaft and two per head, about eight
    // arrows per run, on top of the two trajectories.
    let paths = std::fs::read_to_string(dir.join("ch3-point-stabilisation-paths.svg")).unwrap();
    assert!(
        paths.matches("<polyline").count() >= 2 * 3 * 8,
        "arrows drawn"
    );

    // What the controller aims at is drawn (the runs' target, a cross of two lines), and
    // every legend entry lies right of the chart (the SVG's last 200 pixels), off the data.
    let width = svg_width(&paths);
    for label in ["target x* = 0", "x0 = (2, 2, π)", "x0 = (0, -2, π)"] {
        let x = text_x(&paths, label).unwrap_or_else(|| panic!("no legend entry {label}"));
        assert!(x >= width - 200.0, "{label} at x = {x} of {width}");
    }
    assert!(
        paths.contains("stroke=\"#000000\" stroke-width=\"2\""),
        "the target's cross"
    );

    let html = std::fs::read_to_string(&rendered.index).unwrap();
    well_formed(html.trim_start_matches("<!DOCTYPE html>")).unwrap();
    for p in &rendered.plots {
        assert!(
            html.contains(&format!("<img src=\"{}\"", p.file)),
            "{}",
            p.file
        );
    }
    assert_eq!(html.matches("<figcaption>").count(), rendered.plots.len());
    assert!(html.contains("Chapter 4: no cases yet"));

    // Tables: the thesis' title, our value with the thesis' in parentheses, solve times,
    // and the Lyapunov check (V_N decreases along these stable loops).
    let t = &rendered.text;
    assert!(t.contains("Table 3.1"), "{t}");
    assert!(t.contains("Table 6.4"), "{t}");
    // Table 6.4's layout: a row per pose, each model's metrics side by side, "-" where a
    // model has no run for the pose.
    let side = &t[t.find("Side by side").expect("side-by-side table")..];
    let header = side.lines().nth(1).unwrap();
    assert!(
        header.find("Lagrangian: effort [Nm²]").unwrap()
            < header.find("Newton-Euler: effort [Nm²]").unwrap(),
        "{side}"
    );
    // Cells are separated by at least two spaces; the metrics are peak torque, effort and
    // mean solve time per model, and these runs only have an effort.
    let row = |pose: &str| -> Vec<String> {
        let line = side.lines().find(|l| l.starts_with(pose)).unwrap();
        line.split("  ")
            .map(str::trim)
            .filter(|c| !c.is_empty())
            .map(String::from)
            .collect()
    };
    assert_eq!(
        row("q0 = (0, 0, 0)"),
        ["q0 = (0, 0, 0)", "-", "12.5000", "-", "-", "12.5000", "-"],
        "{side}"
    );
    assert_eq!(
        row("q0 = (1, 0, 0)"),
        ["q0 = (1, 0, 0)", "-", "-", "-", "-", "12.5000", "-"],
        "{side}"
    );
    assert!(t.contains("(1.9877)"), "{t}");
    assert!(t.contains("effort [Nm²]"), "{t}");
    assert!(t.contains("solve mean [ms]"), "{t}");
    assert!(t.contains("Certificate summary"), "{t}");
    let lyapunov = t
        .lines()
        .find(|l| l.starts_with("ch3-point-stabilisation") && l.contains("2/2"));
    assert!(lyapunov.is_some(), "{t}");
}

#[test]
fn demo_end_to_end_on_short_runs() {
    let dir = scratch("end-to-end");
    let out = Command::new(env!("CARGO_BIN_EXE_nmpc"))
        .args(["demo", "--out"])
        .arg(&dir)
        .env("NMPC_DEMO_SHORT", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("Certificate summary"), "{stdout}");
    let html = std::fs::read_to_string(dir.join("index.html")).unwrap();
    well_formed(html.trim_start_matches("<!DOCTYPE html>")).unwrap();
    assert!(html.contains("Shortened closed loops"));
    // Every chapter either ran (its plots are in the index) or is named as skipped.
    for chapter in demo::chapters() {
        if chapter.cases.is_empty() {
            assert!(stdout.contains(chapter.title), "{}", chapter.title);
        } else {
            assert!(
                html.contains(&format!("src=\"{}-", chapter.key)),
                "{}",
                chapter.key
            );
        }
    }
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "svg") {
            let svg = std::fs::read_to_string(&path).unwrap();
            well_formed(&svg).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let name = path.file_name().unwrap().to_str().unwrap();
            assert!(html.contains(name), "{name} not in the index");
        }
    }
}

#[test]
fn demo_usage_errors() {
    let out = Command::new(env!("CARGO_BIN_EXE_nmpc"))
        .args(["demo", "--scenario", "no-such-scenario", "--out"])
        .arg(scratch("usage"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let out = Command::new(env!("CARGO_BIN_EXE_nmpc"))
        .args(["demo", "--help"])
        .output()
        .unwrap();
    let help = String::from_utf8(out.stdout).unwrap();
    assert!(help.contains("--scenario") && help.contains("--out"));
    assert!(!help.contains("--short"), "the test flag is hidden");
}
