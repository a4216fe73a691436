//! `nmpc export`: a standalone controller crate from a model file.
//!
//! The model file is read with syn and its `#[nmpc_model]` module goes through the same
//! library calls as the macro (`nmpc_codegen::front::parse_model`, then
//! `nmpc_codegen::pipeline::source` with the runtime as the crate path), so the exported
//! kernels are the ones `#[nmpc_model(crate = ::nmpc_runtime)]` would generate. The
//! controller configuration (`controller.toml`, see [`config`]) is checked against the
//! model's sizes and written into the crate as Rust constants; the crate's layout is in
//! [`files`].

pub mod config;
pub mod diagnostics;
pub mod files;
pub mod model;
pub mod python;

use std::path::{Path, PathBuf};

use clap::Args;

use crate::error::{CliError, CliResult};
use files::{Inputs, RuntimeSource};

/// The sizes and time domain of a model.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ModelShape {
    /// The model's name.
    pub name: String,
    /// States.
    pub nx: usize,
    /// Controls.
    pub nu: usize,
    /// Parameters.
    pub np: usize,
    /// Path constraints.
    pub ng: usize,
    /// Terminal constraints.
    pub ngt: usize,
    /// Whether the dynamics are continuous-time (RK4-discretised).
    pub continuous: bool,
}

/// Options of `nmpc export`.
#[derive(Debug, Args)]
pub struct ExportArgs {
    /// The Rust file holding the `#[nmpc_model]` module.
    #[arg(long, value_name = "FILE.rs")]
    pub model: PathBuf,
    /// The module to export, if the file has several.
    #[arg(long, value_name = "NAME")]
    pub module: Option<String>,
    /// Directory of the crate to write (created; must be empty or an earlier export).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Controller configuration: horizon, bounds, parameters, solver settings.
    #[arg(long, value_name = "controller.toml")]
    pub config: Option<PathBuf>,
    /// Package name of the crate [default: MODULE-controller, MODULE the module name].
    #[arg(long = "crate-name", value_name = "NAME")]
    pub crate_name: Option<String>,
    /// Path of the nmpc-runtime crate to depend on [default: this repository's runtime].
    #[arg(long, value_name = "DIR", conflicts_with = "runtime_version")]
    pub runtime_path: Option<PathBuf>,
    /// Depend on nmpc-runtime from crates.io with this version requirement instead.
    #[arg(long, value_name = "VERSION")]
    pub runtime_version: Option<String>,
}

/// The file that marks a directory as written by `nmpc export` (so that exporting again
/// may overwrite it, and nothing else is ever overwritten).
pub const MARKER: &str = ".nmpc-export";

/// This repository's root, as known when the binary was built.
pub(crate) fn repository_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_default()
}

/// What an export wrote.
#[derive(Debug)]
pub struct Exported {
    /// The crate's directory.
    pub dir: PathBuf,
    /// Its package name.
    pub package: String,
    /// The files written, relative to `dir`.
    pub files: Vec<PathBuf>,
    /// Whether rustfmt formatted the sources.
    pub formatted: String,
}

/// Runs `nmpc export` and returns a summary to print.
pub fn run(args: &ExportArgs) -> CliResult<String> {
    let e = export(args)?;
    let mut s = format!("exported `{}` to {}\n", e.package, e.dir.display());
    for f in &e.files {
        s.push_str(&format!("  {}\n", f.display()));
    }
    s.push_str(&format!("({})\n", e.formatted));
    s.push_str(&format!(
        "build and run it with:\n  cd {0} && cargo run --release --example closed_loop\n\
         its C library (c/, header in c/include/):\n  \
         cd {0} && cargo build --release -p {1}-c\n\
         or from Python (in a virtual environment):\n  \
         pip install {0} && python {0}/examples/closed_loop.py\n",
        e.dir.display(),
        e.package
    ));
    Ok(s)
}

/// Writes the crate.
pub fn export(args: &ExportArgs) -> CliResult<Exported> {
    let read = model::read(&args.model, args.module.as_deref())?;
    let config = match &args.config {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| CliError::failure(format!("cannot read {}: {e}", path.display())))?;
            let locate = |e: config::ConfigError| {
                let at = e
                    .span
                    .as_ref()
                    .map(|s| diagnostics::position(path, &text, s.start))
                    .unwrap_or_else(|| path.display().to_string());
                CliError::Located(format!("{at}: error: {}", e.message))
            };
            let parsed = config::parse(&text).map_err(locate)?;
            config::resolve(&parsed, &read.shape).map_err(locate)?
        }
        None => {
            config::resolve(&config::ControllerConfig::default(), &read.shape).map_err(|e| {
                CliError::failure(format!(
                    "{}: error: {} (pass --config controller.toml)",
                    args.model.display(),
                    e.message
                ))
            })?
        }
    };
    let package = args
        .crate_name
        .clone()
        .unwrap_or_else(|| format!("{}-controller", read.module.replace('_', "-")));
    if !valid_package_name(&package) {
        return Err(CliError::usage(format!(
            "--crate-name: `{package}` is not a valid package name (letters, digits, `-`, `_`; \
             starting with a letter)"
        )));
    }
    let runtime = match (&args.runtime_path, &args.runtime_version) {
        (_, Some(v)) => RuntimeSource::Version(v.clone()),
        (Some(p), None) => RuntimeSource::Path(absolute(p)?.display().to_string()),
        (None, None) => {
            let p = repository_root().join("runtime");
            if !p.join("Cargo.toml").is_file() {
                return Err(CliError::failure(format!(
                    "this repository's runtime is not at {} any more: pass --runtime-path or \
                     --runtime-version",
                    p.display()
                )));
            }
            RuntimeSource::Path(p.display().to_string())
        }
    };
    let inputs = Inputs {
        package: &package,
        module: &read.module,
        shape: &read.shape,
        docs: &read.docs,
        config: &config,
        model_file: &args.model.display().to_string(),
        runtime: &runtime,
    };

    prepare_dir(&args.out)?;
    let mut written = Vec::new();
    let mut write = |rel: &str, text: &str| -> CliResult {
        let path = args.out.join(rel);
        if let Some(parent) = path.parent() {
            std::fs::create_dir_all(parent).map_err(|e| io_error(parent, e))?;
        }
        std::fs::write(&path, text).map_err(|e| io_error(&path, e))?;
        written.push(PathBuf::from(rel));
        Ok(())
    };
    write(
        MARKER,
        "This directory was written by `nmpc export`; exporting again overwrites it.\n",
    )?;
    write("Cargo.toml", &files::cargo_toml(&inputs))?;
    write("README.md", &files::readme(&inputs))?;
    write("controller.toml", &files::controller_toml(&inputs))?;
    write("src/lib.rs", &files::lib_rs(&inputs))?;
    write(
        &format!("src/{}.rs", read.module),
        &files::model_rs(&inputs, &read.module_source, &read.generated_source),
    )?;
    write("src/controller.rs", &files::controller_rs(&inputs))?;
    write("examples/closed_loop.rs", &files::example_rs(&inputs))?;
    write("c/Cargo.toml", &files::c_cargo_toml(&inputs))?;
    write("c/src/lib.rs", &files::ffi_rs(&inputs))?;
    write(
        &format!("c/include/{}_controller.h", read.module),
        &files::c_header(&inputs),
    )?;
    write("c/examples/closed_loop.c", &files::c_example(&inputs))?;
    write("pyproject.toml", &python::pyproject_toml(&inputs))?;
    write("python/Cargo.toml", &python::cargo_toml(&inputs))?;
    write("python/src/lib.rs", &python::lib_rs(&inputs))?;
    write(
        &format!("{}.pyi", python::module_name(&inputs)),
        &python::stubs(&inputs),
    )?;
    write("examples/closed_loop.py", &python::example_py(&inputs))?;
    // With this repository's runtime, its lock file pins the versions the runtime is
    // tested with (and lets the crate build offline); cargo drops the unused entries.
    if matches!(runtime, RuntimeSource::Path(_)) && args.runtime_path.is_none() {
        let lock = repository_root().join("Cargo.lock");
        if let Ok(text) = std::fs::read_to_string(&lock) {
            write("Cargo.lock", &text)?;
            // The Python package starts from the same versions; cargo adds PyO3's.
            write("python/Cargo.lock", &text)?;
        }
    }
    let formatted = rustfmt(&args.out, &written);
    Ok(Exported {
        dir: args.out.clone(),
        package,
        files: written,
        formatted,
    })
}

/// Formats the written Rust files with rustfmt, as `cargo fmt` would (edition 2021,
/// default style), if rustfmt is installed: the engine's output (prettyplease) is already
/// tidy, this makes it identical to hand-formatted code. Returns what happened, for the
/// summary; a missing or failing rustfmt leaves the files as generated, which compile all
/// the same.
fn rustfmt(dir: &Path, files: &[PathBuf]) -> String {
    let rust: Vec<PathBuf> = files
        .iter()
        .filter(|f| f.extension().is_some_and(|e| e == "rs"))
        .map(|f| dir.join(f))
        .collect();
    let rustfmt = std::env::var_os("RUSTFMT").unwrap_or_else(|| "rustfmt".into());
    match std::process::Command::new(rustfmt)
        .arg("--edition")
        .arg("2021")
        .args(&rust)
        .output()
    {
        Ok(out) if out.status.success() => "formatted with rustfmt".to_string(),
        Ok(out) => format!(
            "rustfmt failed, files left as generated: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ),
        Err(_) => "rustfmt not found, files left as generated".to_string(),
    }
}

/// Creates `dir`, or checks that it is empty or an earlier export.
fn prepare_dir(dir: &Path) -> CliResult {
    if dir.exists() {
        if !dir.is_dir() {
            return Err(CliError::failure(format!(
                "{} exists and is not a directory",
                dir.display()
            )));
        }
        let empty = std::fs::read_dir(dir)
            .map_err(|e| io_error(dir, e))?
            .next()
            .is_none();
        if !empty && !dir.join(MARKER).is_file() {
            return Err(CliError::failure(format!(
                "{} is not empty and was not written by nmpc export: refusing to overwrite it",
                dir.display()
            )));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| io_error(dir, e))
}

fn io_error(path: &Path, e: std::io::Error) -> CliError {
    CliError::failure(format!("{}: {e}", path.display()))
}

fn absolute(p: &Path) -> CliResult<PathBuf> {
    std::path::absolute(p).map_err(|e| io_error(p, e))
}

/// Cargo's rule for package names, restricted to ASCII.
fn valid_package_name(name: &str) -> bool {
    name.chars().next().is_some_and(|c| c.is_ascii_alphabetic())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
}
