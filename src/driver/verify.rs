//! `fglc verify`: check any mesh file.

use super::not_built_yet;
use crate::diag::Failure;
use std::path::Path;

pub fn verify(_mesh: &Path, _spec: Option<&Path>, _json: bool) -> Result<u8, Failure> {
    not_built_yet("verify")
}
