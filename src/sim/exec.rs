//! The model's kernels as the engine calls them: compiled by Cranelift, or interpreted
//! (`--no-jit`), behind one interface, with a parallel driver that splits the elements into
//! fixed chunks (each element is computed by exactly one call, so results do not depend on
//! the thread count).

use crate::ir::model::ModelIr;
use crate::jit::codegen::{self, Compiled, JitError};
use crate::jit::kernel::{Interpreted, Kernel, Role, Slot, SlotMut, kernel_specs};
use rayon::prelude::*;

/// Elements per parallel call of a kernel.
const CHUNK: usize = 2048;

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

/// Raw slots made shareable between the threads of one call.
#[derive(Clone, Copy)]
struct Shared<T>(T);
// SAFETY: the slots point into arrays that outlive the call; each chunk writes a disjoint
// range of every output.
unsafe impl<T> Send for Shared<T> {}
unsafe impl<T> Sync for Shared<T> {}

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
    /// # Safety
    /// Every slot must be valid for `n` elements at its stride (the kernel ABI).
    pub unsafe fn run(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        // SAFETY: passed on from the caller.
        unsafe {
            match self.run {
                Runner::Jit(k) => k.run(inputs, outputs, n),
                Runner::Interp(k) => k.run(inputs, outputs, n),
            }
        }
    }

    /// [`KernelRef::run`] over chunks of the elements in parallel.
    ///
    /// # Safety
    /// As [`KernelRef::run`]; outputs must not alias each other or any input.
    pub unsafe fn run_par(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        if n <= CHUNK {
            // SAFETY: passed on from the caller.
            unsafe { self.run(inputs, outputs, n) };
            return;
        }
        let (ins, outs) = (Shared(inputs), Shared(outputs));
        (0..n.div_ceil(CHUNK)).into_par_iter().for_each(|c| {
            let (ins, outs) = (ins, outs);
            let first = c * CHUNK;
            let len = CHUNK.min(n - first);
            let i: Vec<Slot> = ins
                .0
                .iter()
                .map(|s| Slot {
                    // SAFETY: within the arrays the caller vouches for.
                    base: unsafe { s.base.offset(first as isize * s.stride) },
                    stride: s.stride,
                })
                .collect();
            let o: Vec<SlotMut> = outs
                .0
                .iter()
                .map(|s| SlotMut {
                    // SAFETY: as above.
                    base: unsafe { s.base.offset(first as isize * s.stride) },
                    stride: s.stride,
                })
                .collect();
            // SAFETY: the chunk's slots cover `len` elements.
            unsafe { self.run(&i, &o, len) };
        });
    }
}
