//! The one integration-test binary. Each module tests one stage or command through the
//! public library API or the `fglc` binary.

mod cli;
mod common;
mod fem;
mod optimize;
mod frontend;
mod verify;
