//! Helpers shared by the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;
use std::process::{Command, Output};

/// Path of the `fglc` binary built for these tests.
pub fn fglc_bin() -> PathBuf {
    PathBuf::from(env!("CARGO_BIN_EXE_fglc"))
}

/// Run `fglc` with arguments, no stdin.
pub fn fglc(args: &[&str]) -> Output {
    Command::new(fglc_bin())
        .args(args)
        .stdin(std::process::Stdio::null())
        .output()
        .expect("the fglc binary runs")
}

/// The crate root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `shared/` beside the checkout (the verifier's mesh corpus lives there).
pub fn shared() -> PathBuf {
    if let Ok(p) = std::env::var("FGLC_SHARED") {
        return PathBuf::from(p);
    }
    root().join("..").join("shared")
}
