//! Files replaced whole or not at all, so that a reader (ParaView watching a running
//! simulation, a resumed run) never sees half a file.

use std::ffi::OsString;
use std::fs::{File, OpenOptions};
use std::io::{self, BufWriter};
use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Why [`replace`] wrote nothing.
#[derive(Debug)]
pub enum ReplaceError {
    /// The path names no file (it ends in `..` or is a root).
    NoFileName,
    Io(io::Error),
}

/// Writes what `body` writes to a new hidden file beside `path` (its name unique to this
/// process and call), syncs it to disk, renames it over `path` and syncs the folder (best
/// effort). On error the temporary file is removed and `path` is as it was.
pub fn replace(
    path: &Path,
    body: impl FnOnce(&mut BufWriter<File>) -> io::Result<()>,
) -> Result<(), ReplaceError> {
    let Some(name) = path.file_name() else {
        return Err(ReplaceError::NoFileName);
    };
    let mut tmp_name = OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| {
        let file = OpenOptions::new().write(true).create_new(true).open(&tmp)?;
        let mut w = BufWriter::with_capacity(1 << 16, file);
        body(&mut w)?;
        let file = w.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        drop(file);
        std::fs::rename(&tmp, path)
    })();
    match result {
        Ok(()) => {
            sync_parent(path);
            Ok(())
        }
        Err(e) => {
            let _ = std::fs::remove_file(&tmp);
            Err(ReplaceError::Io(e))
        }
    }
}

/// Best effort: makes the rename itself durable by syncing the folder.
fn sync_parent(path: &Path) {
    #[cfg(unix)]
    {
        let parent = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        };
        if let Ok(dir) = File::open(parent) {
            let _ = dir.sync_all();
        }
    }
    #[cfg(not(unix))]
    let _ = path;
}
