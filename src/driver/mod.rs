//! The driver: runs the stages of each command in order. It is the only place that reads
//! or writes files; every stage it calls is a function from plain data to plain data.
//!
//! Each command returns its exit status (LANGUAGE.md §2) or a `Failure` with diagnostics
//! for `main.rs` to render.

pub mod io;

use crate::cli::{Cli, Command};
use crate::diag::{Diagnostic, Failure};

/// Run one command. `Ok(status)` for a finished run (0, or 1 for "built/verified but
/// failed a check"); `Err` for input errors to render.
pub fn run(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::Build { .. } => not_built_yet("build"),
        Command::Optimize { .. } => not_built_yet("optimize"),
        Command::Cell { .. } => not_built_yet("cell"),
        Command::Check { .. } => not_built_yet("check"),
        Command::Ir { .. } => not_built_yet("ir"),
        Command::Verify { .. } => not_built_yet("verify"),
        Command::Fmt { .. } => not_built_yet("fmt"),
    }
}

fn not_built_yet(cmd: &str) -> Result<u8, Failure> {
    Err(Failure::input(
        Diagnostic::error(
            "fgl::cli::not_built_yet",
            format!("`fglc {cmd}` is not built yet in this version"),
        )
        .with_help("see the project's issue tracker for the stage that brings it"),
    ))
}
