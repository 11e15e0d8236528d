//! `fglc` binary: arguments → driver → rendered diagnostics → exit status. Nothing else.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = fglc::cli::Cli::parse();
    match fglc::driver::run(cli) {
        Ok(status) => ExitCode::from(status),
        Err(failure) => {
            let color = fglc::driver::color::stderr();
            let text = fglc::diag::render(&failure.diagnostics, failure.source.as_ref(), color);
            eprint!("{text}");
            ExitCode::from(failure.exit)
        }
    }
}
