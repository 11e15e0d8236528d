//! Emitters: stage results → bytes (the driver writes them).

pub mod vti;
