//! `fglc cell`: one standalone BCC unit cell.

use super::not_built_yet;
use crate::diag::Failure;
use std::path::Path;

pub fn cell(
    _diameter: f64,
    _size: f64,
    _sides: usize,
    _tolerance: Option<f64>,
    _output: Option<&Path>,
    _json: bool,
) -> Result<u8, Failure> {
    not_built_yet("cell")
}
