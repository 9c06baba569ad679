//! The exclusive lock a run holds on its folder for its whole life (`.lock`, flock), so that
//! two writers never mix their files in one folder: a second `run -o` into it, or a
//! `--resume` of a run that is still going, is refused with the holder's pid. The kernel
//! drops the lock when the process ends, however it ends (SIGKILL included).

use std::fs::{File, TryLockError};
use std::io::{self, Read, Seek, Write};
use std::path::{Path, PathBuf};

/// The lock file in a run folder (the same name `sweep` uses for its runs' folders).
pub const LOCK: &str = ".lock";

/// A held lock; dropping it (or the process ending) releases it.
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
}

#[derive(Debug, thiserror::Error)]
pub enum LockError {
    /// Another process holds the lock; `holder` is what it wrote about itself, if anything.
    #[error(
        "the folder {} is in use by another run{}\n  help: wait for that run to end (or stop it); a folder holds one run at a time",
        dir.display(),
        holder.as_ref().map(|h| format!(" ({h})")).unwrap_or_default()
    )]
    Held {
        dir: PathBuf,
        holder: Option<String>,
    },
    #[error("cannot lock the folder {}: {source}\n  help: the file system must support file locks (flock)", dir.display())]
    Io { dir: PathBuf, source: io::Error },
}

impl FolderLock {
    /// Takes the lock of `dir` (which must exist) without waiting, and writes this process's
    /// pid into the lock file for whoever is refused next.
    pub fn acquire(dir: &Path) -> Result<FolderLock, LockError> {
        let io_err = |source| LockError::Io {
            dir: dir.to_path_buf(),
            source,
        };
        let path = dir.join(LOCK);
        let mut file = File::options()
            .create(true)
            .truncate(false)
            .read(true)
            .write(true)
            .open(&path)
            .map_err(io_err)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                return Err(LockError::Held {
                    dir: dir.to_path_buf(),
                    holder: holder(&mut file, dir),
                });
            }
            Err(TryLockError::Error(e)) => return Err(io_err(e)),
        }
        let me = format!("pid {} on {}\n", std::process::id(), host_name());
        // Who holds it is a courtesy to the next one refused: a full disk must not stop the run.
        let _ = file
            .set_len(0)
            .and_then(|_| file.rewind())
            .and_then(|_| file.write_all(me.as_bytes()));
        Ok(FolderLock { _file: file })
    }
}

/// What the holder of a lock wrote in the lock file ("pid N on HOST"), or the pid a sweep task
/// recorded in its `task.json` next to it.
fn holder(file: &mut File, dir: &Path) -> Option<String> {
    let mut text = String::new();
    let _ = Read::by_ref(file).take(200).read_to_string(&mut text);
    let text = text.trim();
    if text.starts_with("pid ") {
        return Some(text.to_string());
    }
    let task = std::fs::read_to_string(dir.join("task.json")).ok()?;
    let json: serde_json::Value = serde_json::from_str(&task).ok()?;
    let pid = json["pid"].as_u64()?;
    Some(match json["host"].as_str() {
        Some(h) => format!("pid {pid} on {h}"),
        None => format!("pid {pid}"),
    })
}

/// The machine's name, for the lock file and the sweep's task records.
pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_is_refused_with_the_holder_and_freed_on_drop() {
        let d = std::env::temp_dir().join(format!("pm-lock-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let first = FolderLock::acquire(&d).unwrap();
        match FolderLock::acquire(&d) {
            Err(LockError::Held { holder, .. }) => {
                let h = holder.expect("the holder wrote its pid");
                assert!(h.starts_with(&format!("pid {}", std::process::id())), "{h}");
            }
            other => panic!("{other:?}"),
        }
        drop(first);
        FolderLock::acquire(&d).expect("free again");
        let _ = std::fs::remove_dir_all(&d);
    }
}
