//! The model's kernels as the engine calls them: compiled by Cranelift, or interpreted
//! (`--no-jit`), behind one interface. Every call goes through the safe door of
//! [`crate::jit::call`]: slices in, slices out, checked once.

use crate::ir::model::ModelIr;
use crate::jit::call::Arg;
use crate::jit::codegen::{self, Compiled, JitError};
use crate::jit::kernel::{Interpreted, Kernel, Role, kernel_specs};

enum Backend {
    Jit(Compiled),
    Interp(Vec<Interpreted>),
}

/// All kernels of one model.
pub struct Kernels {
    backend: Backend,
}

/// One kernel: its interface and a way to run it.
pub struct KernelRef<'a> {
    pub kernel: &'a Kernel,
    run: Runner<'a>,
}

#[derive(Clone, Copy)]
enum Runner<'a> {
    Jit(&'a codegen::CompiledKernel),
    Interp(&'a Interpreted),
}

impl Kernels {
    pub fn new(ir: &ModelIr, jit: bool) -> Result<Kernels, JitError> {
        let specs = kernel_specs(ir);
        let backend = if jit {
            Backend::Jit(codegen::compile(&ir.arena, &specs)?)
        } else {
            Backend::Interp(
                specs
                    .iter()
                    .map(|s| Interpreted::new(&ir.arena, Kernel::new(&ir.arena, s)))
                    .collect(),
            )
        };
        Ok(Kernels { backend })
    }

    pub fn get(&self, role: Role) -> Option<KernelRef<'_>> {
        match &self.backend {
            Backend::Jit(c) => c.kernel(role).map(|k| KernelRef {
                kernel: &k.kernel,
                run: Runner::Jit(k),
            }),
            Backend::Interp(v) => v.iter().find(|k| k.kernel.role == role).map(|k| KernelRef {
                kernel: &k.kernel,
                run: Runner::Interp(k),
            }),
        }
    }

    pub fn is_jit(&self) -> bool {
        matches!(self.backend, Backend::Jit(_))
    }
}

impl KernelRef<'_> {
    /// Runs the kernel for the elements `0..n` (see [`crate::jit::call`]).
    pub fn run(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        match self.run {
            Runner::Jit(k) => k.call(inputs, outputs, n),
            Runner::Interp(k) => k.call(inputs, outputs, n),
        }
    }

    /// [`KernelRef::run`] over chunks of the elements in parallel.
    pub fn run_par(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        match self.run {
            Runner::Jit(k) => k.call_par(inputs, outputs, n),
            Runner::Interp(k) => k.call_par(inputs, outputs, n),
        }
    }
}
