//! The `nmpc` command: how a newcomer meets the project.
//!
//! ```text
//! nmpc demo    [--out DIR] [--scenario NAME]...     every thesis scenario: tables, SVG plots, index.html
//! nmpc export  --model FILE.rs --out DIR [...]      a standalone controller crate from a model file
//! nmpc certify point-stabilization | path-following | acceleration [--json]
//! ```
//!
//! Exit codes: 0 success, 1 the task failed, 2 the command line is invalid (see [`error`]).
//! The binary (`src/main.rs`) only calls [`run`]; everything lives in this library so that
//! the tests can drive the same code.
#![warn(missing_docs)]

pub mod certify;
pub mod demo;
pub mod error;
pub mod export;
pub mod report;

use std::ffi::OsString;
use std::io::Write;
use std::process::ExitCode;

use clap::{Parser, Subcommand};

use error::CliResult;

/// Command-line interface of `nmpc`.
#[derive(Debug, Parser)]
#[command(
    name = "nmpc",
    version,
    about = "Nonlinear MPC code generator: thesis demo, controller export, stability certificates",
    long_about = None,
    propagate_version = true
)]
pub struct Cli {
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Debug, Subcommand)]
#[allow(clippy::large_enum_variant)] // Parsed once per process; boxing buys nothing.
pub enum Command {
    /// Stability certificates of the thesis (minimal horizons, performance indices).
    Certify {
        /// Which certificate.
        #[command(subcommand)]
        certificate: certify::CertifyCommand,
    },
    /// Run every thesis scenario: tables in the thesis' layout, a certificate summary, SVG
    /// plots and an index.html.
    Demo(demo::DemoArgs),
    /// Export a standalone controller crate (depending on nmpc-runtime only) from a model
    /// file with a `#[nmpc_model]` module.
    Export(export::ExportArgs),
}

/// Parses `args` (including the program name), runs the command, prints its output and
/// returns the exit code.
pub fn run<I, T>(args: I) -> ExitCode
where
    I: IntoIterator<Item = T>,
    T: Into<OsString> + Clone,
{
    let cli = match Cli::try_parse_from(args) {
        Ok(cli) => cli,
        Err(e) => {
            // clap prints help and version to stdout (exit 0) and errors to stderr (exit 2).
            let _ = e.print();
            return ExitCode::from(e.exit_code().clamp(0, 255) as u8);
        }
    };
    match execute(&cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            match &e {
                error::CliError::Located(m) => eprintln!("{m}"),
                other => eprintln!("error: {other}"),
            }
            e.exit_code()
        }
    }
}

/// Runs a parsed command.
pub fn execute(cli: &Cli) -> CliResult {
    match &cli.command {
        Command::Certify { certificate } => {
            let out = certify::run(certificate)?;
            print(&out);
            Ok(())
        }
        Command::Demo(args) => {
            print(&demo::run(args)?);
            Ok(())
        }
        Command::Export(args) => {
            print(&export::run(args)?);
            Ok(())
        }
    }
}

/// Writes to stdout, ignoring a closed pipe (`nmpc certify ... | head` must not panic).
fn print(s: &str) {
    let mut stdout = std::io::stdout().lock();
    let _ = stdout.write_all(s.as_bytes());
    let _ = stdout.flush();
}
