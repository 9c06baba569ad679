//! PolyMorph: 2D tissue morphogenesis from declarative `.pm` model files.
//!
//! The pipeline runs one way: text ([`lang::parse`]) to syntax tree, checked and lowered
//! ([`lang::check`]) to the typed IR ([`ir`]), evaluated by the reference interpreter
//! ([`jit::interp`]) or compiled, then run by the engine.

pub mod chemistry;
pub mod cli;
pub mod coupling;
pub mod dynamics;
pub mod geometry;
pub mod hash;
pub mod io;
pub mod ir;
pub mod jit;
pub mod lang;
pub mod mechanics;
pub mod report;
pub mod sbml;
pub mod sim;
pub mod sweep;
pub mod text;

/// Exit codes shared by every command.
pub mod exit {
    pub const OK: i32 = 0;
    /// Invalid model or input file (diagnostics printed).
    pub const INVALID: i32 = 1;
    /// Command-line usage error.
    pub const USAGE: i32 = 2;
    /// Numerical failure while running.
    pub const NUMERICAL: i32 = 3;
    /// Output or I/O failure.
    pub const IO: i32 = 4;
}
