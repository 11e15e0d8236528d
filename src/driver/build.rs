//! `fglc build`: the whole pipeline.

use super::not_built_yet;
use crate::cli::RunOptions;
use crate::diag::Failure;
use std::path::Path;

pub fn build(_spec: &Path, _run: &RunOptions) -> Result<u8, Failure> {
    not_built_yet("build")
}
