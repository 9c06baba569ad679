//! Evaluation of the IR: the kernels and their ABI, the Cranelift code generator, the
//! reference interpreter (the oracle, and the `--no-jit` path), and the one safe way to call
//! either ([`call`]). Every `unsafe` of the kernel calls is in this folder.

pub mod call;
pub mod codegen;
pub mod interp;
pub mod kernel;
