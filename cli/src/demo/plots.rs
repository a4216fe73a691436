//! SVG plots of scenario runs (plotters' SVG backend: text is left to the viewer, so no
//! fonts or C libraries are needed).
//!
//! Every scenario gets its value-function evolution V_N on a log scale, its controls over
//! time (velocity or acceleration profiles, torques), and one plot per named series (maximum
//! wheel speed, tracking error, velocities, ...), each with every run of the scenario
//! overlaid. Runs whose states include a position in a plane ([`ScenarioRun::plane`]: the
//! mobile robots, the unicycle, the quadrotor) get their closed-loop paths in it, over what
//! they aim at (targets, reference paths, obstacles), with orientation arrows when the third
//! state is the orientation; the arm (`ch6`) gets its poses along the loop. Legends stand
//! in a column beside the chart, never on the data.

use std::path::Path;

use nmpc_models::{Aim, ScenarioRun};
use plotters::coord::Shift;
use plotters::prelude::*;

use super::tables::by_scenario;
use crate::error::{CliError, CliResult};

/// One plot written to the output directory.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Plot {
    /// File name (in the output directory).
    pub file: String,
    /// The scenario it shows.
    pub scenario: String,
    /// Title.
    pub title: String,
    /// One-line caption for the index.
    pub caption: String,
}

/// Link length of the thesis' planar 3R arm (m), §6.4.1: thin rods of 0.5 m.
const ARM_LINK: f64 = 0.5;

/// How an aim is drawn: a path dashed-grey, a target as a black cross, a boundary as a
/// red line, an obstacle as a light red disc.
fn aim_style(aim: &Aim) -> ShapeStyle {
    match aim {
        Aim::Path { .. } => RGBColor(120, 120, 120).stroke_width(2),
        Aim::Target { .. } => BLACK.stroke_width(2),
        Aim::Boundary { .. } => RGBColor(200, 60, 60).stroke_width(2),
        Aim::Obstacle { .. } => RGBColor(230, 150, 150).filled(),
    }
}

fn aim_name(aim: &Aim) -> &str {
    match aim {
        Aim::Path { name, .. }
        | Aim::Target { name, .. }
        | Aim::Boundary { name, .. }
        | Aim::Obstacle { name, .. } => name,
    }
}

/// The aims of `runs`, each once (runs of one scenario usually share them).
fn distinct_aims<'r>(runs: &[&'r ScenarioRun]) -> Vec<&'r Aim> {
    let mut aims: Vec<&Aim> = Vec::new();
    for a in runs.iter().flat_map(|r| &r.aims) {
        if !aims.contains(&a) {
            aims.push(a);
        }
    }
    aims
}

/// The points an aim covers (for the axis ranges).
fn aim_extent(aim: &Aim) -> Vec<(f64, f64)> {
    match aim {
        Aim::Path { points, .. } => points.iter().map(|p| (p[0], p[1])).collect(),
        Aim::Target { at, .. } => vec![(at[0], at[1])],
        Aim::Boundary { from, to, .. } => vec![(from[0], from[1]), (to[0], to[1])],
        Aim::Obstacle { centre, radius, .. } => vec![
            (centre[0] - radius, centre[1] - radius),
            (centre[0] + radius, centre[1] + radius),
        ],
    }
}

/// Draws `aim` on a chart in plane coordinates; a target is a cross of `size` pixels.
fn draw_aim<DB: DrawingBackend>(
    chart: &mut ChartContext<
        '_,
        DB,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    aim: &Aim,
    size: i32,
) -> Result<(), String> {
    let style = aim_style(aim);
    match aim {
        Aim::Path { points, .. } => {
            let pts: Vec<(f64, f64)> = points.iter().map(|p| (p[0], p[1])).collect();
            chart
                .draw_series(DashedLineSeries::new(pts, 8, 5, style))
                .map_err(|e| e.to_string())?;
        }
        Aim::Target { at, .. } => {
            chart
                .draw_series(std::iter::once(Cross::new((at[0], at[1]), size, style)))
                .map_err(|e| e.to_string())?;
        }
        Aim::Boundary { from, to, .. } => {
            chart
                .draw_series(std::iter::once(PathElement::new(
                    vec![(from[0], from[1]), (to[0], to[1])],
                    style,
                )))
                .map_err(|e| e.to_string())?;
        }
        Aim::Obstacle { centre, radius, .. } => {
            // A polygon: plotters' circles have a radius in pixels, obstacles in metres.
            let ring: Vec<(f64, f64)> = (0..64)
                .map(|k| {
                    let a = std::f64::consts::TAU * k as f64 / 64.0;
                    (centre[0] + radius * a.cos(), centre[1] + radius * a.sin())
                })
                .collect();
            chart
                .draw_series(std::iter::once(Polygon::new(ring, style)))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

fn plot_error(file: &str, e: impl std::fmt::Display) -> CliError {
    CliError::failure(format!("cannot draw {file}: {e}"))
}

/// A file-name-safe form of `s`.
fn slug(s: &str) -> String {
    let mut out = String::new();
    for c in s.chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c.to_ascii_lowercase());
        } else if !out.ends_with('-') {
            out.push('-');
        }
    }
    out.trim_matches('-').to_string()
}

/// The closed-loop time of step `n`.
fn time(run: &ScenarioRun, n: usize) -> f64 {
    n as f64 * run.sampling_time
}

/// The smallest and largest finite values (a small interval around a constant).
fn range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    if hi - lo < 1e-12 * (1.0 + lo.abs()) {
        let pad = 0.5 * (1.0 + lo.abs()) * 1e-3;
        return Some((lo - pad, hi + pad));
    }
    let pad = 0.05 * (hi - lo);
    Some((lo - pad, hi + pad))
}

/// The colour of run `i`.
fn colour(i: usize) -> RGBColor {
    let c = Palette99::pick(i).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

/// Width of the legend column beside a chart (pixels).
const LEGEND_WIDTH: u32 = 200;

/// At most this many entries get a legend (more would not be readable).
const LEGEND_MAX: usize = 12;

/// Splits `area` into the chart's area and, for a non-empty `entries`, a legend column of
/// [`LEGEND_WIDTH`] on its right, so that a legend never covers data; draws the legend there
/// (a short line in each entry's colour and style, and its label) and returns the chart's
/// area.
fn legend_beside<'a>(
    area: &DrawingArea<SVGBackend<'a>, Shift>,
    entries: &[(String, ShapeStyle)],
) -> Result<DrawingArea<SVGBackend<'a>, Shift>, String> {
    if entries.is_empty() {
        return Ok(area.clone());
    }
    let (width, _) = area.dim_in_pixel();
    let (chart, legend) = area.split_horizontally(width.saturating_sub(LEGEND_WIDTH));
    for (i, (label, style)) in entries.iter().enumerate() {
        let y = 44 + 22 * i as i32;
        if style.filled {
            legend
                .draw(&Rectangle::new([(6, y - 6), (30, y + 6)], *style))
                .map_err(|e| e.to_string())?;
        } else {
            legend
                .draw(&PathElement::new(vec![(6, y), (30, y)], *style))
                .map_err(|e| e.to_string())?;
        }
        let text: String = label.chars().take(24).collect();
        legend
            .draw(&Text::new(text, (36, y - 7), ("sans-serif", 13)))
            .map_err(|e| e.to_string())?;
    }
    Ok(chart)
}

/// The legend entries of runs or series drawn in [`colour`]`(i)`, or none if there is
/// only one or more than [`LEGEND_MAX`].
fn run_legend<'s>(labels: impl ExactSizeIterator<Item = &'s String>) -> Vec<(String, ShapeStyle)> {
    if labels.len() < 2 || labels.len() > LEGEND_MAX {
        return Vec::new();
    }
    labels
        .enumerate()
        .map(|(i, l)| (l.clone(), colour(i).stroke_width(2)))
        .collect()
}

/// Time series `(t, y)` of several runs in one chart (log-scale y if `log`), with a legend
/// beside it.
fn lines(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    y_label: &str,
    series: &[(String, Vec<(f64, f64)>)],
    log: bool,
) -> Result<(), String> {
    let t_max = series
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .fold(0.0, f64::max)
        .max(1e-9);
    let values = series.iter().flat_map(|(_, p)| p.iter().map(|q| q.1));
    let area = legend_beside(area, &run_legend(series.iter().map(|(l, _)| l)))?;
    let mut b = ChartBuilder::on(&area);
    b.caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(70);
    if log {
        let positive: Vec<f64> = values.filter(|v| *v > 0.0 && v.is_finite()).collect();
        let lo = positive.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = positive.iter().copied().fold(0.0, f64::max);
        if positive.is_empty() {
            return Ok(());
        }
        let (lo, hi) = if hi / lo < 10.0 {
            (lo / 2.0, hi * 2.0)
        } else {
            (lo, hi * 1.5)
        };
        let mut chart = b
            .build_cartesian_2d(0.0..t_max, (lo..hi).log_scale())
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(y_label)
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (_, points)) in series.iter().enumerate() {
            let pts = points
                .iter()
                .copied()
                .filter(|p| p.1 > 0.0 && p.1.is_finite());
            chart
                .draw_series(LineSeries::new(pts, colour(i).stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
    } else {
        let Some((lo, hi)) = range(values) else {
            return Ok(());
        };
        let mut chart = b
            .build_cartesian_2d(0.0..t_max, lo..hi)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(y_label)
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (_, points)) in series.iter().enumerate() {
            let pts = points.iter().copied().filter(|p| p.1.is_finite());
            chart
                .draw_series(LineSeries::new(pts, colour(i).stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Writes one SVG of `size` drawn by `draw`.
fn svg(
    dir: &Path,
    file: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend<'_>, Shift>) -> Result<(), String>,
) -> CliResult {
    let path = dir.join(file);
    let root = SVGBackend::new(&path, size).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_error(file, e))?;
    draw(&root).map_err(|e| plot_error(file, e))?;
    root.present().map_err(|e| plot_error(file, e))?;
    Ok(())
}

/// Whether state 2 of a run is an orientation (by its name).
fn has_orientation(run: &ScenarioRun) -> bool {
    run.state_names.get(2).is_some_and(|n| {
        let n = n.to_lowercase();
        n.contains("x3") || n.contains("theta") || n.contains('θ') || n.contains("orient")
    })
}

/// Closed-loop paths in the runs' plane ([`ScenarioRun::plane`]), equal axes, with orientation arrows, over what
/// the runs aim at (reference paths, targets, obstacles); the legend beside the chart.
fn planar_paths(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    title: &str,
    runs: &[&ScenarioRun],
) -> Result<(), String> {
    let aims = distinct_aims(runs);
    // One entry per name (several obstacles share one).
    let mut entries: Vec<(String, ShapeStyle)> = Vec::new();
    for a in &aims {
        if !entries.iter().any(|(n, _)| n == aim_name(a)) {
            entries.push((aim_name(a).to_string(), aim_style(a)));
        }
    }
    if runs.len() <= LEGEND_MAX {
        entries.extend(
            runs.iter()
                .enumerate()
                .map(|(i, r)| (r.label.clone(), colour(i).stroke_width(2))),
        );
    }
    let area = legend_beside(area, &entries)?;
    let Some([a, b]) = runs.first().and_then(|r| r.plane) else {
        return Ok(());
    };
    let mut points: Vec<(f64, f64)> = runs
        .iter()
        .flat_map(|r| (0..=r.record.steps()).map(move |n| (r.record.x(n)[a], r.record.x(n)[b])))
        .collect();
    points.extend(aims.iter().flat_map(|a| aim_extent(a)));
    let (Some((x0, x1)), Some((y0, y1))) = (
        range(points.iter().map(|p| p.0)),
        range(points.iter().map(|p| p.1)),
    ) else {
        return Ok(());
    };
    // Equal scales on both axes: the larger span decides.
    let span = (x1 - x0).max(y1 - y0) * 1.1;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (x0, x1, y0, y1) = (
        cx - span / 2.0,
        cx + span / 2.0,
        cy - span / 2.0,
        cy + span / 2.0,
    );
    let mut chart = ChartBuilder::on(&area)
        .caption(title, ("sans-serif", 18))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(50)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| e.to_string())?;
    let names = &runs[0].state_names;
    chart
        .configure_mesh()
        .x_desc(format!("{} [m]", names[a]))
        .y_desc(format!("{} [m]", names[b]))
        .draw()
        .map_err(|e| e.to_string())?;
    for aim in &aims {
        draw_aim(&mut chart, aim, 8)?;
    }
    let arrow = 0.04 * span;
    for (i, run) in runs.iter().enumerate() {
        let c = colour(i);
        let rec = &run.record;
        let pts: Vec<(f64, f64)> = (0..=rec.steps())
            .map(|n| (rec.x(n)[a], rec.x(n)[b]))
            .collect();
        chart
            .draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(Circle::new(pts[0], 4, c.filled())))
            .map_err(|e| e.to_string())?;
        if [a, b] == [0, 1] && has_orientation(run) {
            // About eight arrows per run, always including the start and the end.
            let n = rec.steps();
            let every = (n / 8).max(1);
            let mut at: Vec<usize> = (0..=n).step_by(every).collect();
            if at.last() != Some(&n) {
                at.push(n);
            }
            for k in at {
                let x = rec.x(k);
                let (s, co) = x[2].sin_cos();
                let tip = (x[0] + arrow * co, x[1] + arrow * s);
                let head = |a: f64| {
                    let (s, co) = (x[2] + a).sin_cos();
                    (tip.0 + 0.35 * arrow * co, tip.1 + 0.35 * arrow * s)
                };
                for seg in [
                    vec![(x[0], x[1]), tip],
                    vec![tip, head(2.6)],
                    vec![tip, head(-2.6)],
                ] {
                    chart
                        .draw_series(std::iter::once(PathElement::new(seg, c.stroke_width(2))))
                        .map_err(|e| e.to_string())?;
                }
            }
        }
    }
    Ok(())
}

/// The arm's joint positions for joint angles q (planar 3R, links of [`ARM_LINK`]).
fn arm_points(q: &[f64]) -> Vec<(f64, f64)> {
    let mut p = vec![(0.0, 0.0)];
    let mut angle = 0.0;
    for &qi in q.iter().take(3) {
        angle += qi;
        let (s, c) = angle.sin_cos();
        let last = *p.last().expect("starts at the base");
        p.push((last.0 + ARM_LINK * c, last.1 + ARM_LINK * s));
    }
    p
}

/// Rows and columns of the pose panels: at most four per row.
fn pose_grid(runs: usize) -> (usize, usize) {
    let cols = runs.clamp(1, 4);
    (runs.div_ceil(cols).max(1), cols)
}

/// Arm poses along each run (one panel per run), lighter early, with the end-effector's
/// path and the target.
fn arm_poses(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    runs: &[&ScenarioRun],
) -> Result<(), String> {
    let (rows, cols) = pose_grid(runs.len());
    let panels = area.split_evenly((rows, cols));
    let reach = 3.0 * ARM_LINK * 1.05;
    for (run, panel) in runs.iter().zip(panels.iter()) {
        let mut chart = ChartBuilder::on(panel)
            .caption(&run.label, ("sans-serif", 14))
            .margin(8)
            .x_label_area_size(24)
            .y_label_area_size(34)
            .build_cartesian_2d(-reach..reach, -reach..reach)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_labels(5)
            .y_labels(5)
            .draw()
            .map_err(|e| e.to_string())?;
        let rec = &run.record;
        let n = rec.steps();
        let tip: Vec<(f64, f64)> = (0..=n)
            .map(|k| *arm_points(rec.x(k)).last().expect("four points"))
            .collect();
        chart
            .draw_series(LineSeries::new(tip, RGBColor(200, 60, 60).stroke_width(1)))
            .map_err(|e| e.to_string())?;
        let poses = 6.min(n + 1);
        for j in 0..poses {
            let k = if poses == 1 { 0 } else { j * n / (poses - 1) };
            let shade = (200.0 * (1.0 - j as f64 / (poses.max(2) - 1) as f64)) as u8;
            let c = RGBColor(shade, shade, 255u8.saturating_sub(shade / 4));
            let pts = arm_points(rec.x(k));
            chart
                .draw_series(LineSeries::new(pts.clone(), c.stroke_width(3)))
                .map_err(|e| e.to_string())?;
            chart
                .draw_series(pts.into_iter().map(|p| Circle::new(p, 3, c.filled())))
                .map_err(|e| e.to_string())?;
        }
        for aim in &run.aims {
            draw_aim(&mut chart, aim, 6)?;
        }
    }
    Ok(())
}

/// Every plot of `runs`, written into `dir`.
pub fn all(runs: &[ScenarioRun], dir: &Path) -> CliResult<Vec<Plot>> {
    let mut plots = Vec::new();
    for (scenario, group) in by_scenario(runs) {
        let s = slug(scenario);
        let chapter = scenario.split('-').next().unwrap_or("");

        let plane = group.first().and_then(|r| r.plane);
        if plane.is_some()
            && group
                .iter()
                .all(|r| r.plane == plane && plane.is_some_and(|p| p[1] < r.state_names.len()))
        {
            let file = format!("{s}-paths.svg");
            let title = format!("{scenario}: closed-loop paths");
            svg(dir, &file, (720 + LEGEND_WIDTH, 720), |a| {
                planar_paths(a, &title, &group)
            })?;
            plots.push(Plot {
                file,
                scenario: scenario.into(),
                title: title.clone(),
                caption: if group.iter().any(|r| has_orientation(r)) {
                    "Closed-loop paths in the plane from every initial condition (dot: start) over what they aim at (cross: target, dashed: reference path, red line: boundary to stay inside); arrows show the orientation x₃.".into()
                } else {
                    "Closed-loop paths in the plane from every initial condition (dot: start) over what they aim at (cross: target, dashed: reference path, red line: boundary to stay inside).".into()
                },
            });
        }
        if chapter == "ch6" && group.iter().all(|r| r.state_names.len() >= 3) {
            let file = format!("{s}-poses.svg");
            let rows = group.len().div_ceil(4).max(1) as u32;
            svg(dir, &file, (1000, 260 * rows + 20), |a| {
                arm_poses(a, &group)
            })?;
            plots.push(Plot {
                file,
                scenario: scenario.into(),
                title: format!("{scenario}: arm poses"),
                caption: "Arm poses along each closed loop (light: early, dark: late), the end-effector path (red) and the target x* (black cross); joint angles are the first three states.".into(),
            });
        }

        // Value function on a log scale.
        let v: Vec<(String, Vec<(f64, f64)>)> = group
            .iter()
            .map(|r| {
                let pts = r
                    .record
                    .value_function
                    .iter()
                    .enumerate()
                    .map(|(n, v)| (time(r, n), *v))
                    .collect();
                (r.label.clone(), pts)
            })
            .collect();
        if v.iter().any(|(_, p)| p.iter().any(|q| q.1 > 0.0)) {
            let file = format!("{s}-value-function.svg");
            let title = format!("{scenario}: value function V_N");
            svg(dir, &file, (800 + LEGEND_WIDTH, 500), |a| {
                lines(a, &title, "V_N", &v, true)
            })?;
            plots.push(Plot {
                file,
                scenario: scenario.into(),
                title,
                caption: "Evolution of the value function V_N along the closed loop (log scale): it decreases monotonically when the loop is stable.".into(),
            });
        }

        // Controls: one panel per component.
        let nu = group
            .iter()
            .map(|r| r.control_names.len())
            .min()
            .unwrap_or(0);
        if nu > 0 && group.iter().any(|r| r.record.steps() > 0) {
            let file = format!("{s}-controls.svg");
            let names = group[0].control_names.clone();
            svg(
                dir,
                &file,
                (800 + LEGEND_WIDTH, 230 * nu as u32 + 20),
                |a| {
                    for (j, panel) in a.split_evenly((nu, 1)).iter().enumerate() {
                        let series: Vec<(String, Vec<(f64, f64)>)> = group
                            .iter()
                            .map(|r| {
                                let pts = (0..r.record.steps())
                                    .map(|n| (time(r, n), r.record.u(n)[j]))
                                    .collect();
                                (r.label.clone(), pts)
                            })
                            .collect();
                        lines(panel, &names[j], &names[j], &series, false)?;
                    }
                    Ok(())
                },
            )?;
            plots.push(Plot {
                file,
                scenario: scenario.into(),
                title: format!("{scenario}: controls"),
                caption: format!(
                    "Applied controls over time ({}): the MPC feedback u*(0) of every step.",
                    names.join(", ")
                ),
            });
        }

        // Every named series.
        let mut names: Vec<(String, String)> = Vec::new();
        for r in &group {
            for sr in &r.series {
                if !names.iter().any(|(n, _)| *n == sr.name) {
                    names.push((sr.name.clone(), sr.unit.clone()));
                }
            }
        }
        for (name, unit) in names {
            let series: Vec<(String, Vec<(f64, f64)>)> = group
                .iter()
                .filter_map(|r| {
                    r.series(&name).map(|sr| {
                        let pts = sr
                            .values
                            .iter()
                            .enumerate()
                            .map(|(n, v)| (time(r, n), *v))
                            .collect();
                        (r.label.clone(), pts)
                    })
                })
                .collect();
            let file = format!("{s}-{}.svg", slug(&name));
            let title = format!("{scenario}: {name}");
            let y = if unit.is_empty() {
                name.clone()
            } else {
                format!("{name} [{unit}]")
            };
            svg(dir, &file, (800 + LEGEND_WIDTH, 500), |a| {
                lines(a, &title, &y, &series, false)
            })?;
            plots.push(Plot {
                file,
                scenario: scenario.into(),
                title,
                caption: format!("{} over time, every run of the scenario.", capitalise(&y)),
            });
        }
    }
    Ok(plots)
}

fn capitalise(s: &str) -> String {
    let mut c = s.chars();
    match c.next() {
        Some(f) => f.to_uppercase().chain(c).collect(),
        None => String::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn slugs_are_file_names() {
        assert_eq!(slug("max wheel speed"), "max-wheel-speed");
        assert_eq!(slug("ch5-sinusoid"), "ch5-sinusoid");
        assert_eq!(slug("V_N/l*"), "v-n-l");
    }

    #[test]
    fn arm_forward_kinematics() {
        // Stretched along x, then folded back by π at the second joint.
        let p = arm_points(&[0.0, 0.0, 0.0]);
        assert!((p[3].0 - 1.5).abs() < 1e-15 && p[3].1.abs() < 1e-15);
        let p = arm_points(&[std::f64::consts::FRAC_PI_2, std::f64::consts::PI, 0.0]);
        assert!(p[2].0.abs() < 1e-15 && p[2].1.abs() < 1e-15);
        assert!((p[3].1 + 0.5).abs() < 1e-15);
    }
}
