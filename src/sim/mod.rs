//! The simulation: the plan, the engine that steps the model, and what it writes.

pub mod cells;
pub mod checkpoint;
pub mod engine;
pub mod error;
pub mod exec;
pub mod grid;
pub mod inputs;
pub mod numbers;
pub mod output;
pub mod plan;
pub mod run;
pub mod snapshot;
pub mod states;
