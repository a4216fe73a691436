//! A printable result: named sections of certificate [`Figure`]s and small tables, shown
//! as aligned text for people or as JSON for programs.
//!
//! The numbers themselves always come from the library (`nmpc_certify`, the chapters'
//! certificates in `nmpc_models` and the scenario runs); this module only lays them out.

use nmpc_certify::{Figure, FigureValue};
use serde_json::{json, Map, Value};

/// A table: named columns, rows of values. In JSON it is an array of objects keyed by the
/// column names.
#[derive(Clone, Debug, PartialEq)]
pub struct Table {
    /// Machine-readable name (the JSON key of the table).
    pub key: String,
    /// Heading shown above the table.
    pub title: String,
    /// Column names.
    pub columns: Vec<String>,
    /// Rows, each with one value per column.
    pub rows: Vec<Vec<FigureValue>>,
}

impl Table {
    /// An empty table with the given columns.
    pub fn new(key: &str, title: &str, columns: &[&str]) -> Self {
        Table {
            key: key.to_string(),
            title: title.to_string(),
            columns: columns.iter().map(|c| c.to_string()).collect(),
            rows: Vec::new(),
        }
    }

    /// Appends a row (it must have one value per column).
    pub fn push(&mut self, row: Vec<FigureValue>) {
        debug_assert_eq!(row.len(), self.columns.len());
        self.rows.push(row);
    }

    /// The table as aligned text, one line per row under a header line.
    pub fn to_text(&self) -> String {
        let cells: Vec<Vec<String>> = self
            .rows
            .iter()
            .map(|r| r.iter().map(|v| v.to_string()).collect())
            .collect();
        let rows: Vec<Vec<&str>> = cells
            .iter()
            .map(|r| r.iter().map(String::as_str).collect())
            .collect();
        let header: Vec<&str> = self.columns.iter().map(String::as_str).collect();
        aligned(&header, &rows)
    }

    /// The rows as a JSON array of objects.
    pub fn to_json(&self) -> Value {
        Value::Array(
            self.rows
                .iter()
                .map(|row| {
                    let mut obj = Map::new();
                    for (c, v) in self.columns.iter().zip(row) {
                        obj.insert(c.clone(), value_json(v));
                    }
                    Value::Object(obj)
                })
                .collect(),
        )
    }
}

/// Text columns padded to their widest cell (counted in characters, so that Greek letters
/// and subscripts line up), separated by two spaces.
pub fn aligned(header: &[&str], rows: &[Vec<&str>]) -> String {
    let width = |s: &str| s.chars().count();
    let mut widths: Vec<usize> = header.iter().map(|h| width(h)).collect();
    for row in rows {
        for (i, c) in row.iter().enumerate() {
            if i < widths.len() {
                widths[i] = widths[i].max(width(c));
            }
        }
    }
    let line = |cells: &[&str]| {
        let mut s = String::new();
        for (i, c) in cells.iter().enumerate() {
            if i > 0 {
                s.push_str("  ");
            }
            s.push_str(c);
            if i + 1 < cells.len() {
                s.extend(std::iter::repeat_n(' ', widths[i].saturating_sub(width(c))));
            }
        }
        s.trim_end().to_string()
    };
    let mut out = line(header);
    out.push('\n');
    let rule: Vec<String> = widths.iter().map(|w| "-".repeat(*w)).collect();
    let rule: Vec<&str> = rule.iter().map(String::as_str).collect();
    out.push_str(&line(&rule));
    out.push('\n');
    for row in rows {
        out.push_str(&line(row));
        out.push('\n');
    }
    out
}

/// A figure value as JSON (the library's own `serde` encoding: exact rationals as
/// `{"exact", "approx"}`, non-finite reals as `null`).
pub fn value_json(v: &FigureValue) -> Value {
    serde_json::to_value(v).unwrap_or(Value::Null)
}

/// A group of figures, tables and notes under one heading.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Section {
    /// Machine-readable name (the JSON key of the section).
    pub key: String,
    /// Heading.
    pub title: String,
    /// The certificate's figures.
    pub figures: Vec<Figure>,
    /// Tables (γ per k, α per N, thesis comparisons, ...).
    pub tables: Vec<Table>,
    /// Remarks, one sentence or paragraph each.
    pub notes: Vec<String>,
}

impl Section {
    /// An empty section.
    pub fn new(key: &str, title: &str) -> Self {
        Section {
            key: key.to_string(),
            title: title.to_string(),
            ..Section::default()
        }
    }
}

/// A whole result: a title, the parameters it was computed for, and sections.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// Machine-readable name of what was computed.
    pub key: String,
    /// Title line.
    pub title: String,
    /// The parameters, by name.
    pub parameters: Vec<(String, FigureValue)>,
    /// The sections.
    pub sections: Vec<Section>,
}

impl Report {
    /// The report as text for a terminal.
    pub fn to_text(&self) -> String {
        let mut out = format!(
            "{}\n{}\n",
            self.title,
            "=".repeat(self.title.chars().count())
        );
        if !self.parameters.is_empty() {
            out.push_str("\nParameters\n");
            let cells: Vec<(String, String)> = self
                .parameters
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect();
            let width = cells
                .iter()
                .map(|(k, _)| k.chars().count())
                .max()
                .unwrap_or(0);
            for (k, v) in &cells {
                let pad = width - k.chars().count();
                out.push_str(&format!("  {k}{}  {v}\n", " ".repeat(pad)));
            }
        }
        for s in &self.sections {
            out.push_str(&format!(
                "\n{}\n{}\n",
                s.title,
                "-".repeat(s.title.chars().count())
            ));
            if !s.figures.is_empty() {
                let rows: Vec<[String; 4]> = s
                    .figures
                    .iter()
                    .map(|f| {
                        [
                            f.key.to_string(),
                            f.equation.to_string(),
                            f.value.to_string(),
                            f.description.to_string(),
                        ]
                    })
                    .collect();
                let rows: Vec<Vec<&str>> = rows
                    .iter()
                    .map(|r| r.iter().map(String::as_str).collect())
                    .collect();
                out.push_str(&aligned(&["figure", "eq.", "value", "meaning"], &rows));
            }
            for t in &s.tables {
                out.push_str(&format!("\n{}\n", t.title));
                out.push_str(&t.to_text());
            }
            for n in &s.notes {
                out.push_str(&format!("\nnote: {n}\n"));
            }
        }
        out
    }

    /// The report as a JSON object:
    /// `{"certificate", "title", "parameters": {...}, "sections": {key: {"title",
    /// "figures": [...], <table key>: [...], "notes": [...]}}}`, with figures as the library
    /// serialises them (`{"key", "description", "equation", "value"}`).
    pub fn to_json(&self) -> Value {
        let mut params = Map::new();
        for (k, v) in &self.parameters {
            params.insert(k.clone(), value_json(v));
        }
        let mut sections = Map::new();
        for s in &self.sections {
            let figures = serde_json::to_value(&s.figures).unwrap_or(Value::Null);
            let mut obj = Map::new();
            obj.insert("title".into(), Value::String(s.title.clone()));
            obj.insert("figures".into(), figures);
            for t in &s.tables {
                obj.insert(t.key.clone(), t.to_json());
            }
            obj.insert("notes".into(), json!(s.notes));
            sections.insert(s.key.clone(), Value::Object(obj));
        }
        json!({
            "certificate": self.key,
            "title": self.title,
            "parameters": Value::Object(params),
            "sections": Value::Object(sections),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn aligned_columns_count_characters_not_bytes() {
        let text = aligned(&["α", "value"], &[vec!["ᾱ₂", "1"], vec!["k", "22"]]);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "α   value");
        assert_eq!(lines[1], "--  -----");
        assert_eq!(lines[2], "ᾱ₂  1");
        assert_eq!(lines[3], "k   22");
    }

    #[test]
    fn tables_become_arrays_of_objects() {
        let mut t = Table::new("alpha", "α per N", &["N", "alpha"]);
        t.push(vec![FigureValue::Integer(2), FigureValue::Real(0.5)]);
        assert_eq!(t.to_json(), json!([{"N": 2, "alpha": 0.5}]));
    }
}
