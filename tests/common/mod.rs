//! Helpers shared by the integration tests. Each file under `tests/` is a crate of its own and
//! takes these with `mod common;`: the crate root and scratch folders here, the binary in
//! [`binary`], model text and files in [`models`], error measures and exact solutions in
//! [`numerics`], geometry checks in [`tissue`].

// Each test crate uses only some of the helpers.
#![allow(dead_code)]

pub mod binary;
pub mod models;
pub mod numerics;
pub mod tissue;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The crate root: the models, the test models and the docs are below it.
pub fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A path in the temporary folder that nothing holds, named after the test crate, the
/// process and `name` (what an earlier run left there is removed). Not created.
pub fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "pm-{}-{}-{name}",
        env!("CARGO_CRATE_NAME"),
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A new empty folder of its own, even for a name that tests running at once share.
pub fn fresh_dir(name: &str) -> PathBuf {
    static N: AtomicUsize = AtomicUsize::new(0);
    let d = scratch(&format!("{name}-{}", N.fetch_add(1, Ordering::Relaxed)));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` as `dir/file`, creating `dir`, and returns the file's path.
pub fn write(dir: &Path, file: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    path
}

/// `f` run on a pool of `threads` threads.
pub fn with_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}
