//! Compiled modules release their code when dropped. In its own test binary, so that no
//! other test allocates while resident memory is measured.

mod common;

use common::models::file_ir;
use common::root;
use polymorph::jit::codegen;
use polymorph::jit::kernel::kernel_specs;

fn resident_kib() -> usize {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap();
    let pages: usize = statm.split_whitespace().nth(1).unwrap().parse().unwrap();
    pages * 4
}

#[test]
fn dropped_models_release_their_code() {
    let ir = file_ir(&root().join("models/morphogen_growth.pm"));
    let specs = kernel_specs(&ir);
    let mut after_warmup = 0;
    for i in 0..1000 {
        let compiled = codegen::compile(&ir.arena, &specs).unwrap();
        assert!(compiled.kernels.iter().any(|k| k.kernel.needs_call()));
        drop(compiled);
        if i == 99 {
            after_warmup = resident_kib();
        }
    }
    let grown = resident_kib().saturating_sub(after_warmup);
    // Each module maps at least a page of code; 900 leaked modules would be several MiB.
    assert!(
        grown < 2048,
        "resident memory grew by {grown} KiB over 900 compile-and-drop cycles"
    );
}
