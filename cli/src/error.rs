//! Errors of the `nmpc` command and their exit codes.
//!
//! The exit code says who has to act: `2` when the command line itself is wrong (an unknown
//! flag, a value that does not parse or lies outside its range — clap's own errors use the
//! same code), `1` when the command was well formed but the task failed (a model with
//! errors, an unreadable or invalid file, a build or a scenario that failed).

use std::fmt;
use std::process::ExitCode;

/// Why a command failed.
#[derive(Debug)]
pub enum CliError {
    /// The command line is invalid (exit code 2).
    Usage(String),
    /// The task failed (exit code 1); the message may span several lines.
    Failure(String),
    /// The task failed on errors located in a file (exit code 1): lines of
    /// `FILE:line:col: error: message`, printed as they are.
    Located(String),
}

impl CliError {
    /// A usage error.
    pub fn usage(message: impl Into<String>) -> Self {
        CliError::Usage(message.into())
    }

    /// A task failure.
    pub fn failure(message: impl Into<String>) -> Self {
        CliError::Failure(message.into())
    }

    /// The process exit code: 2 for usage errors, 1 for failures.
    pub fn exit_code(&self) -> ExitCode {
        match self {
            CliError::Usage(_) => ExitCode::from(2),
            CliError::Failure(_) | CliError::Located(_) => ExitCode::from(1),
        }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            CliError::Usage(m) | CliError::Failure(m) | CliError::Located(m) => f.write_str(m),
        }
    }
}

impl std::error::Error for CliError {}

/// The result type of every command.
pub type CliResult<T = ()> = Result<T, CliError>;
