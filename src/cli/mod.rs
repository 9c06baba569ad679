//! The commands of the `polymorph` binary, one module and one entry point each, so that a
//! test or another program drives a command the way the binary does: [`check::check`],
//! [`run::run`], [`snapshot::snapshot`], [`render::render`], [`sweep::sweep`],
//! [`task::sweep_task`] and [`collect::collect`]. Each takes its command's arguments (the
//! clap structs `main.rs` parses), prints what the command prints and returns its exit code
//! ([`crate::exit`]).

pub mod args;
pub mod check;
pub mod collect;
pub mod console;
pub mod pictures;
pub mod progress;
pub mod render;
pub mod run;
pub mod setup;
pub mod snapshot;
pub mod sweep;
pub mod task;
