//! The front end: `.pm` text to syntax tree (pest), then the checker to the typed IR.

pub mod ast;
pub mod check;
pub mod diagnostics;
mod excerpt;
pub mod parse;
