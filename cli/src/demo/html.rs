//! `index.html`: every plot with a one-line caption, grouped by scenario, and the text
//! report (tables and certificate summary) below.

use nmpc_models::{RunLength, ScenarioRun};

use super::plots::Plot;
use super::tables::by_scenario;

/// HTML-escapes text.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

/// The page.
pub fn index(
    runs: &[ScenarioRun],
    plots: &[Plot],
    report: &str,
    notes: &[String],
    length: RunLength,
) -> String {
    let mut body = String::new();
    if length == RunLength::Short {
        body.push_str(
            "<p class=\"note\">Shortened closed loops (test mode): the figures are not the thesis' full runs.</p>\n",
        );
    }
    if !notes.is_empty() {
        body.push_str("<ul class=\"note\">\n");
        for n in notes {
            body.push_str(&format!("  <li>{}</li>\n", escape(n)));
        }
        body.push_str("</ul>\n");
    }
    for (scenario, group) in by_scenario(runs) {
        body.push_str(&format!(
            "<h2 id=\"{id}\">{name}</h2>\n<p>{n} run{s}: {labels}</p>\n",
            id = escape(scenario),
            name = escape(scenario),
            n = group.len(),
            s = if group.len() == 1 { "" } else { "s" },
            labels = escape(
                &group
                    .iter()
                    .map(|r| r.label.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
        for p in plots.iter().filter(|p| p.scenario == scenario) {
            body.push_str(&format!(
                "<figure>\n  <img src=\"{src}\" alt=\"{alt}\"/>\n  <figcaption>{caption}</figcaption>\n</figure>\n",
                src = escape(&p.file),
                alt = escape(&p.title),
                caption = escape(&p.caption),
            ));
        }
    }
    if runs.is_empty() {
        body.push_str("<p>No scenario ran, so there are no plots.</p>\n");
    }
    format!(
        r#"<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8"/>
<title>nmpc demo: the thesis scenarios</title>
<style>
body {{ font-family: sans-serif; max-width: 1100px; margin: 2em auto; padding: 0 1em; }}
figure {{ margin: 1.5em 0; }}
img {{ max-width: 100%; border: 1px solid #ddd; }}
figcaption {{ color: #444; margin-top: 0.3em; }}
pre {{ background: #f6f6f6; padding: 1em; overflow-x: auto; font-size: 0.85em; }}
.note {{ color: #8a5a00; }}
</style>
</head>
<body>
<h1>nmpc demo: the thesis scenarios</h1>
<p>Closed loops of every scenario in the models crate, solved by nmpc's generated kernels and SQP solver. Written by <code>nmpc demo</code>.</p>
{body}<h2>Tables and certificates</h2>
<pre>{report}</pre>
</body>
</html>
"#,
        report = escape(report),
    )
}
