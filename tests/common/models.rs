//! Models for the tests: the bundled ones, and model text checked as if it stood in
//! `models/`.

use polymorph::ir::ModelIr;
use polymorph::lang::check::{Options, check_file, check_source};
use polymorph::sim::engine::Engine;
use std::path::{Path, PathBuf};

/// The `.pm` files in `dir`, in name order.
pub fn pm_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pm"))
        .collect();
    v.sort();
    v
}

/// The bundled models, `models/*.pm`, in name order.
pub fn bundled() -> Vec<PathBuf> {
    pm_files(&super::root().join("models"))
}

/// The IR of a model file that checks.
pub fn file_ir(path: &Path) -> ModelIr {
    let (_, checked) = check_file(path, &Options::default())
        .unwrap_or_else(|d| panic!("{}: {}", path.display(), d.message));
    checked.ir.unwrap_or_else(|| {
        panic!(
            "{} does not check: {:?}",
            path.display(),
            checked.diagnostics
        )
    })
}

/// The IR of model text that checks, placed in `models/` (where its `load` paths start).
pub fn ir(source: &str) -> ModelIr {
    let file = super::root().join("models/inline.pm");
    let checked = check_source(source, &file, &Options::default());
    checked
        .ir
        .unwrap_or_else(|| panic!("model does not check: {:?}", checked.diagnostics))
}

/// An engine for model text placed in `models/`.
pub fn engine(source: &str, seed: u64) -> Engine {
    Engine::new(ir(source), seed, true).unwrap()
}
