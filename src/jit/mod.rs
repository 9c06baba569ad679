//! Evaluation of the IR: the kernels and their ABI, the Cranelift code generator, and the
//! reference interpreter (the oracle, and the `--no-jit` path).

pub mod codegen;
pub mod interp;
pub mod kernel;
