//! `fglc check`, `fglc ir`, `fglc fmt`: the front end.

use super::not_built_yet;
use crate::diag::Failure;
use std::path::Path;

pub fn check(_spec: &Path) -> Result<u8, Failure> {
    not_built_yet("check")
}

pub fn ir(_spec: &Path) -> Result<u8, Failure> {
    not_built_yet("ir")
}

pub fn fmt(_spec: &Path, _check: bool) -> Result<u8, Failure> {
    not_built_yet("fmt")
}
