//! `polymorph snapshot MODEL`: a rounded per-frame summary of a (short) run, printed, written
//! (`--update FILE`) or compared with a stored one (`--check FILE`).

use super::args::parse_set;
use super::console::{emit, sayln};
use super::setup::{pool, prepare, request_for};
use crate::exit;
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, clap::Args)]
pub struct SnapshotArgs {
    /// The model file (.pm).
    pub model: PathBuf,
    /// End time instead of the model's (keep snapshots short).
    #[arg(long)]
    pub end: Option<f64>,
    /// Number of frames instead of the model's.
    #[arg(long)]
    pub frames: Option<u64>,
    /// Override a param: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, f64)>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads; the snapshot does not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Use the reference interpreter instead of compiling the kernels.
    #[arg(long)]
    pub no_jit: bool,
    /// Compare with a stored snapshot: a unified diff and exit 1 if they differ.
    #[arg(long, value_name = "FILE", conflicts_with = "update")]
    pub check: Option<PathBuf>,
    /// Write the snapshot to FILE.
    #[arg(long, value_name = "FILE")]
    pub update: Option<PathBuf>,
}

/// Runs `polymorph snapshot` inside its own worker pool; returns the exit code.
pub fn snapshot(args: &SnapshotArgs) -> i32 {
    match pool(args.threads) {
        Ok(p) => p.install(|| snapshot_in_pool(args)),
        Err(c) => c,
    }
}

fn snapshot_in_pool(args: &SnapshotArgs) -> i32 {
    let request = match request_for(
        &args.model,
        &args.set,
        args.seed,
        args.end,
        args.frames,
        !args.no_jit,
    ) {
        Ok(r) => r,
        Err(c) => return c,
    };
    let mut engine = match prepare(&request, None) {
        Ok(e) => e,
        Err(c) => return c,
    };
    let text = match crate::sim::snapshot::snapshot_with(&mut engine, &args.set) {
        Ok(t) => t,
        Err(e) => {
            sayln!("error: the run stopped: {e}");
            return exit::NUMERICAL;
        }
    };
    if let Some(path) = &args.update {
        if let Err(e) = crate::sim::output::write_atomically(path, text.as_bytes()) {
            sayln!("error: cannot write the snapshot {}: {e}", path.display());
            return exit::IO;
        }
        sayln!("snapshot written to {}", path.display());
        return exit::OK;
    }
    if let Some(path) = &args.check {
        return compare(path, &text);
    }
    emit(&text);
    exit::OK
}

/// `--check FILE`: the snapshot against the stored one, a unified diff if they differ.
fn compare(path: &Path, text: &str) -> i32 {
    let stored = match std::fs::read_to_string(path) {
        Ok(s) => s,
        Err(e) => {
            sayln!(
                "error: cannot read the stored snapshot {}: {e}\n  help: create it with --update {}",
                path.display(),
                path.display()
            );
            return exit::IO;
        }
    };
    // A checkout on Windows may have turned the stored file's line ends into CRLF.
    let stored = stored.replace("\r\n", "\n");
    if stored == text {
        sayln!("snapshot matches {}", path.display());
        return exit::OK;
    }
    let diff = similar::TextDiff::from_lines(stored.as_str(), text);
    emit(
        &diff
            .unified_diff()
            .header(&path.display().to_string(), "this run")
            .to_string(),
    );
    sayln!(
        "error: the snapshot differs from {} (- stored, + this run)\n  help: if the change is intended, rewrite it with --update {}",
        path.display(),
        path.display()
    );
    exit::INVALID
}
