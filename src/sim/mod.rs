//! The simulation: the plan, the engine that steps the model, and what it writes.

pub mod cells;
pub mod checkpoint;
pub mod checks;
pub mod diagnose;
pub mod engine;
pub mod error;
pub mod exec;
pub mod grid;
pub mod inputs;
pub mod lock;
pub mod memory;
pub mod numbers;
pub mod output;
pub mod plan;
pub mod record;
pub mod request;
pub mod run;
pub mod snapshot;
pub mod start;
pub mod states;
