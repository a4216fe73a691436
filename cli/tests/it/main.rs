//! The `nmpc` command's integration tests, one binary with a module per subcommand. The
//! slow one is `export::exported_controller_builds_offline_and_matches_the_macro_path`
//! (with its siblings): each builds an exported crate with a nested `cargo build`, and
//! `export_python` builds its Python package with maturin in a virtual environment.

mod certify;
mod demo;
mod export;
mod export_errors;
mod export_no_std;
mod export_python;
