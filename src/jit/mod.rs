//! Evaluation of the IR: the reference interpreter (the oracle, and the `--no-jit` path).

pub mod interp;
