//! The one safe door to the kernels: slices in, slices out.
//!
//! The ABI ([`super::kernel`]) takes raw slots. [`CompiledKernel::call`] and
//! [`Interpreted::call`] take an [`Arg`] per input (an array, or one value for every element)
//! and a mutable array per computed output, check once that they fit the kernel for the `n`
//! elements, and only then build the slots: every array covers the `n` elements at stride 1,
//! every broadcast is one live value at stride 0, and the borrows keep the outputs apart from
//! each other and from every input. `call_par` splits the elements into fixed chunks of
//! [`CHUNK`] run in parallel; each element is computed by exactly one call, so the results do
//! not depend on the thread count.

use super::codegen::CompiledKernel;
use super::kernel::{Interpreted, Kernel, Slot, SlotMut};
use rayon::prelude::*;

/// Elements per parallel call of `call_par`.
pub const CHUNK: usize = 2048;

/// One input of a kernel call.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Arg<'a> {
    /// One value per element (at least `n` of them; the rest is not read).
    Array(&'a [f64]),
    /// One value for every element.
    Broadcast(f64),
}

impl<'a> Arg<'a> {
    /// The argument for the elements from `first` on.
    fn from(self, first: usize) -> Arg<'a> {
        match self {
            Arg::Array(a) => Arg::Array(&a[first..]),
            b @ Arg::Broadcast(_) => b,
        }
    }
}

/// A kernel entered through the raw ABI.
trait Entry: Sync {
    fn kernel(&self) -> &Kernel;

    /// # Safety
    /// As [`CompiledKernel::run`]: one slot per input and computed output, each valid for `n`
    /// elements at its stride, the outputs aliasing neither each other nor an input.
    unsafe fn enter(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize);
}

impl Entry for CompiledKernel {
    fn kernel(&self) -> &Kernel {
        &self.kernel
    }
    unsafe fn enter(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        // SAFETY: passed on from the caller.
        unsafe { self.run(inputs, outputs, n) }
    }
}

impl Entry for Interpreted {
    fn kernel(&self) -> &Kernel {
        &self.kernel
    }
    unsafe fn enter(&self, inputs: &[Slot], outputs: &[SlotMut], n: usize) {
        // SAFETY: passed on from the caller.
        unsafe { self.run(inputs, outputs, n) }
    }
}

/// Panics unless the arguments fit the kernel for `n` elements (a bug of the caller's).
fn check(k: &Kernel, inputs: &[Arg], outputs: &[&mut [f64]], n: usize) {
    k.assert_slots(inputs.len(), outputs.len());
    for (a, i) in inputs.iter().zip(&k.inputs) {
        if let Arg::Array(a) = a {
            assert!(
                a.len() >= n,
                "input {i:?}: {} values for {n} elements",
                a.len()
            );
        }
    }
    for (j, o) in outputs.iter().enumerate() {
        assert!(
            o.len() >= n,
            "output {j}: room for {} of {n} elements",
            o.len()
        );
    }
}

fn call<K: Entry>(k: &K, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
    check(k.kernel(), inputs, outputs, n);
    let slots: Vec<Slot> = inputs
        .iter()
        .map(|a| match a {
            Arg::Array(a) => Slot::array(a),
            Arg::Broadcast(v) => Slot::broadcast(v),
        })
        .collect();
    let outs: Vec<SlotMut> = outputs.iter_mut().map(|o| SlotMut::array(o)).collect();
    // SAFETY: `check` saw one argument per input and one array per computed output, every
    // array covering n elements; broadcasts point at values in `inputs`, alive for the call;
    // the outputs are distinct mutable borrows, so they alias nothing.
    unsafe { k.enter(&slots, &outs, n) }
}

fn call_par<K: Entry>(k: &K, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
    if n <= CHUNK {
        return call(k, inputs, outputs, n);
    }
    check(k.kernel(), inputs, outputs, n);
    let mut chunks: Vec<Vec<&mut [f64]>> = (0..n.div_ceil(CHUNK))
        .map(|_| Vec::with_capacity(outputs.len()))
        .collect();
    for o in outputs.iter_mut() {
        for (c, part) in o[..n].chunks_mut(CHUNK).enumerate() {
            chunks[c].push(part);
        }
    }
    chunks
        .into_par_iter()
        .enumerate()
        .for_each(|(c, mut outs)| {
            let first = c * CHUNK;
            let ins: Vec<Arg> = inputs.iter().map(|a| a.from(first)).collect();
            call(k, &ins, &mut outs, CHUNK.min(n - first));
        });
}

impl CompiledKernel {
    /// Runs the kernel for the elements `0..n`: `outputs[j][i]` receives computed output `j`
    /// of element `i`.
    ///
    /// # Panics
    /// Unless there is one argument per input and one array per computed output, and every
    /// array has at least `n` values.
    pub fn call(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        call(self, inputs, outputs, n)
    }

    /// [`CompiledKernel::call`] over chunks of [`CHUNK`] elements in parallel.
    pub fn call_par(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        call_par(self, inputs, outputs, n)
    }
}

impl Interpreted {
    /// As [`CompiledKernel::call`].
    pub fn call(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        call(self, inputs, outputs, n)
    }

    /// As [`CompiledKernel::call_par`].
    pub fn call_par(&self, inputs: &[Arg], outputs: &mut [&mut [f64]], n: usize) {
        call_par(self, inputs, outputs, n)
    }
}
