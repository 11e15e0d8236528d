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

/// The codes a failing input expects: `# expect: a, b` lines in its header
/// (comment and blank lines before the first line of the spec).
pub fn expected_codes(text: &str) -> Vec<String> {
    text.lines()
        .take_while(|l| l.trim_start().starts_with('#') || l.trim().is_empty())
        .filter_map(|l| {
            l.trim_start()
                .trim_start_matches('#')
                .trim()
                .strip_prefix("expect:")
        })
        .flat_map(|rest| rest.split(',').map(|c| c.trim().to_string()))
        .filter(|c| !c.is_empty())
        .collect()
}
