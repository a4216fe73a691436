//! Errors located in a file, as `FILE:line:col: error: message` (line and column 1-based,
//! the column counted in characters), the form editors and terminals turn into links.
//!
//! Spans come from proc-macro2, whose `span-locations` feature (enabled in the workspace)
//! records line and column for code parsed outside a macro.

use std::path::Path;

use proc_macro2::Span;

use crate::error::CliError;

/// `FILE:line:col: error: message` at the start of `span`.
pub fn located(path: &Path, span: Span, message: &str) -> String {
    let start = span.start();
    format!(
        "{}:{}:{}: error: {}",
        path.display(),
        start.line,
        start.column + 1,
        message
    )
}

/// Every message of a (combined) syn error, one located line each, as a task failure.
pub fn located_error(path: &Path, error: &syn::Error) -> CliError {
    let lines: Vec<String> = error
        .clone()
        .into_iter()
        .map(|e| located(path, e.span(), &e.to_string()))
        .collect();
    let n = lines.len();
    CliError::Located(format!(
        "{}\n{} error{} in {}",
        lines.join("\n"),
        n,
        if n == 1 { "" } else { "s" },
        path.display()
    ))
}

/// `FILE:line:col` of a byte offset in `text`.
pub fn position(path: &Path, text: &str, offset: usize) -> String {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    format!("{}:{line}:{column}", path.display())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_offsets_become_lines_and_character_columns() {
        let p = Path::new("f.toml");
        let text = "a = 1\nλ = 2\n";
        assert_eq!(position(p, text, 0), "f.toml:1:1");
        assert_eq!(position(p, text, 6), "f.toml:2:1");
        // "λ" is two bytes but one column.
        assert_eq!(position(p, text, 9), "f.toml:2:3");
    }

    #[test]
    fn syn_errors_carry_their_positions() {
        let err = syn::parse_file("fn f() {\n    let = 1;\n}").unwrap_err();
        let msg = located_error(Path::new("m.rs"), &err).to_string();
        assert!(msg.starts_with("m.rs:2:9: error: "), "{msg}");
        assert!(msg.ends_with("1 error in m.rs"), "{msg}");
    }
}
