//! What a folder's `run.json` proves: that a PolyMorph run wrote the folder, which model file
//! it ran, and which files are that run's. `--force`, and a rerun into the default folder,
//! delete only those files; a folder without such a `run.json` is never cleared.

use super::request::Request;
use std::path::{Path, PathBuf};

/// The parts of a `run.json` that prove whose files are in its folder.
#[derive(Debug, Clone)]
pub struct RunRecord {
    pub request: Request,
    /// `status` as written (`running`, `finished`, `failed: ...`).
    pub status: String,
    /// The run's frame count: its frame files are numbered 0 to this.
    pub frames: u64,
}

/// Why a folder's `run.json` proves nothing.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    #[error("it has no run.json")]
    Missing,
    #[error("its run.json cannot be read: {0}")]
    Io(std::io::Error),
    #[error("its run.json is not the manifest of a PolyMorph run")]
    NotAManifest,
}

impl RunRecord {
    /// The record of the run in `dir`.
    pub fn read(dir: &Path) -> Result<RunRecord, RecordError> {
        let path = dir.join("run.json");
        let text = match std::fs::symlink_metadata(&path) {
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                return Err(RecordError::Missing);
            }
            // A link or a device proves nothing (and a FIFO would block the read).
            Ok(m) if !m.is_file() => return Err(RecordError::NotAManifest),
            Err(e) => return Err(RecordError::Io(e)),
            Ok(m) if m.len() > MAX_MANIFEST_BYTES => return Err(RecordError::NotAManifest),
            Ok(_) => std::fs::read_to_string(&path).map_err(RecordError::Io)?,
        };
        let json: serde_json::Value =
            serde_json::from_str(&text).map_err(|_| RecordError::NotAManifest)?;
        let status = json["status"].as_str();
        let frames = json["time"]["frames"].as_u64();
        let request = serde_json::from_value::<Request>(json["request"].clone()).ok();
        match (json["polymorph"].as_str(), status, frames, request) {
            (Some(_), Some(status), Some(frames), Some(request)) => Ok(RunRecord {
                request,
                status: status.to_string(),
                frames,
            }),
            _ => Err(RecordError::NotAManifest),
        }
    }

    /// Whether `name` is a file this run writes: its frames (numbered up to its frame
    /// count), time series, summary, final state, manifest, checkpoint, pictures, and the
    /// temporary files these are written through.
    pub fn wrote(&self, name: &str) -> bool {
        if self.writes(name) {
            return true;
        }
        // `NAME.tmp` (summary.csv.tmp, checkpoint.tmp) or `.NAME.PID.N.tmp` (frames, final.off).
        let Some(stem) = name.strip_suffix(".tmp") else {
            return false;
        };
        if matches!(stem, "checkpoint" | ".polymorph-write-test") || self.writes(stem) {
            return true;
        }
        let Some(hidden) = stem.strip_prefix('.') else {
            return false;
        };
        let mut parts = hidden.rsplitn(3, '.');
        let (n, pid, file) = (parts.next(), parts.next(), parts.next());
        let digits = |s: Option<&str>| s.is_some_and(|s| s.bytes().all(|b| b.is_ascii_digit()));
        digits(n) && digits(pid) && file.is_some_and(|f| self.writes(f))
    }

    /// The files themselves (not their temporary names).
    fn writes(&self, name: &str) -> bool {
        let frame = |prefix: &str, ext: &str| {
            name.strip_prefix(prefix)
                .and_then(|r| r.strip_suffix(ext))
                .filter(|d| d.len() >= 6 && d.bytes().all(|b| b.is_ascii_digit()))
                .and_then(|d| d.parse::<u64>().ok())
                .is_some_and(|k| k <= self.frames)
        };
        frame("cells_", ".vtp")
            || frame("grid_", ".vts")
            || frame("frame_", ".png")
            || FIXED.contains(&name)
    }

    /// Whether this record's run ran the model file `model` (the same file, however named).
    pub fn ran(&self, model: &Path) -> bool {
        same_file(&self.request.model_path, model)
    }
}

/// The names every run writes whatever its frames.
const FIXED: [&str; 6] = [
    "cells.pvd",
    "grid.pvd",
    "summary.csv",
    "final.off",
    "run.json",
    "checkpoint.bin",
];

/// A manifest is a few kilobytes and the model text; anything far larger is not one.
const MAX_MANIFEST_BYTES: u64 = 64 << 20;

fn same_file(a: &Path, b: &Path) -> bool {
    let canon = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| PathBuf::from(p));
    a == b || canon(a) == canon(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(frames: u64) -> RunRecord {
        RunRecord {
            request: Request {
                model_path: "m.pm".into(),
                model_text: String::new(),
                model_hash: String::new(),
                overrides: Vec::new(),
                seed: 1,
                end: None,
                frames: None,
                jit: true,
            },
            status: "finished".into(),
            frames,
        }
    }

    #[test]
    fn a_record_proves_its_own_files_and_no_others() {
        let r = record(40);
        for ours in [
            "cells_000000.vtp",
            "grid_000040.vts",
            "frame_000012.png",
            "summary.csv",
            "run.json",
            "checkpoint.bin",
            "summary.csv.tmp",
            "checkpoint.tmp",
            ".cells_000003.vtp.123.4.tmp",
            ".final.off.99.0.tmp",
        ] {
            assert!(r.wrote(ours), "{ours}");
        }
        for theirs in [
            "cells_000041.vtp",
            "cells_000099.vtp",
            "cells_1.vtp",
            "notes.txt",
            "summary.csv.bak",
            "mine.tmp",
            ".notes.txt.1.2.tmp",
            ".lock",
            "task.json",
        ] {
            assert!(!r.wrote(theirs), "{theirs}");
        }
    }
}
