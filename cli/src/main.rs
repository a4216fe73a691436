//! The `nmpc` binary: see the `nmpc_cli` library for the commands.

fn main() -> std::process::ExitCode {
    nmpc_cli::run(std::env::args_os())
}
