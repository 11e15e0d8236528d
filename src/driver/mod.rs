//! The driver: one entry per command — read the inputs, call the library (the stages, or
//! `pipeline` for the whole sequence), write the outputs. It is the only place that reads
//! or writes files; everything it calls takes and returns plain data.
//!
//! Each command returns its exit status (LANGUAGE.md §2) or a `Failure` with diagnostics
//! for `main.rs` to render; pipeline errors become diagnostics in `pipeline::Error` only.

pub mod build;
pub mod cell;
pub mod check;
pub mod io;
pub mod optimize;
pub mod output;
pub mod progress;
pub mod spec;
pub mod verify;

use crate::cli::{Cli, Command};
use crate::diag::Failure;

/// The thread count of a run: `--threads`, or all cores.
pub fn threads(run: &crate::cli::RunOptions) -> usize {
    crate::pipeline::threads_or_cores(run.threads.map(usize::from))
}

/// Run one command. `Ok(status)` for a finished run (0, or 1 for "built/verified but
/// failed a check"); `Err` for input errors to render.
pub fn run(cli: Cli) -> Result<u8, Failure> {
    match cli.command {
        Command::Build { spec, run } => build::build(&spec, &run),
        Command::Optimize { spec, run } => optimize::optimize(&spec, &run),
        Command::Cell {
            diameter,
            cell: kind,
            size,
            sides,
            tolerance,
            output,
            json,
        } => cell::cell(
            diameter,
            &kind,
            size,
            sides,
            tolerance,
            output.as_deref(),
            json,
        ),
        Command::Check { spec } => check::check(&spec),
        Command::Ir { spec } => check::ir(&spec),
        Command::Verify { mesh, spec, json } => verify::verify(&mesh, spec.as_deref(), json),
        Command::Fmt { spec, check } => check::fmt(&spec, check),
    }
}
