//! The syntax of FGL: source text → spanned AST (`parser`, `ast`), and back to canonical
//! text (`format`, for `fglc fmt`).
//!
//! **Architecture invariant:** `syntax` knows nothing of the IR or of which blocks and keys
//! exist; it only knows the generic shape of blocks, assignments and values.

pub mod ast;
mod errors;
pub mod format;
mod parser;

pub use parser::parse;
