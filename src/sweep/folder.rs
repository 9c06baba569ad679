//! The sweep folder: made ready for a new sweep, and cleared of what an earlier one wrote
//! (it knows every file the sweep's parts write, so it sits above them).

use super::error::Error;
use super::plan::{LOGS, MANIFEST, TABLE};
use super::slurm::SCRIPT;
use super::{collect, task};
use crate::exit;
use std::path::Path;

/// Names a sweep writes into its folder (besides the run folders).
fn is_sweep_file(name: &str) -> bool {
    matches!(
        name,
        MANIFEST | TABLE | SCRIPT | collect::TABLE | collect::FRAMES_TABLE
    ) || name.ends_with(".tmp")
}

fn is_run_folder(name: &str) -> bool {
    name.strip_prefix("run_")
        .is_some_and(|d| d.len() >= 4 && d.bytes().all(|b| b.is_ascii_digit()))
}

/// Makes `dir` ready for a new sweep. A folder that holds anything is refused unless `force`,
/// which deletes what a sweep wrote there (its files, logs, and the run folders' run files)
/// and nothing else.
pub fn prepare(dir: &Path, force: bool) -> Result<(), Error> {
    let io = |p: &Path, e: std::io::Error| {
        Error::new(
            exit::IO,
            format!("cannot use the sweep folder {}: {e}", p.display()),
        )
    };
    std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
    let entries: Vec<std::fs::DirEntry> = std::fs::read_dir(dir)
        .map_err(|e| io(dir, e))?
        .collect::<Result<_, _>>()
        .map_err(|e| io(dir, e))?;
    if entries.is_empty() {
        return Ok(());
    }
    let shown = dir.display();
    if !force {
        return Err(if dir.join(MANIFEST).exists() {
            Error::new(exit::IO, format!("the sweep folder {shown} holds a sweep already")).help(format!(
                "`polymorph sweep --resume {shown}` continues it, --force starts over (deleting its runs), -o chooses another folder"
            ))
        } else {
            Error::new(exit::IO, format!("the sweep folder {shown} is not empty")).help(
                "choose another folder with -o, or add --force (which deletes only what a sweep wrote there)",
            )
        });
    }
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        if is_sweep_file(&name) && path.is_file() {
            std::fs::remove_file(&path).map_err(|e| io(&path, e))?;
        } else if name == LOGS && path.is_dir() {
            clear(&path, |n| n.starts_with("run_") && n.ends_with(".log"))
                .map_err(|e| io(&path, e))?;
        } else if is_run_folder(&name) && path.is_dir() {
            clear(&path, |n| {
                crate::sim::output::is_ours(n) || n == task::STATUS || n == task::LOCK
            })
            .map_err(|e| io(&path, e))?;
        }
    }
    Ok(())
}

/// Deletes the files of `dir` that `ours` names, and `dir` itself if that empties it.
fn clear(dir: &Path, ours: impl Fn(&str) -> bool) -> std::io::Result<()> {
    for e in std::fs::read_dir(dir)? {
        let e = e?;
        if e.file_type()?.is_file() && ours(&e.file_name().to_string_lossy()) {
            std::fs::remove_file(e.path())?;
        }
    }
    if std::fs::read_dir(dir)?.next().is_none() {
        std::fs::remove_dir(dir)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn run_folders_are_recognised() {
        assert!(is_run_folder("run_0000"));
        assert!(is_run_folder("run_12345"));
        assert!(!is_run_folder("run_12"));
        assert!(!is_run_folder("run_00a0"));
    }
}
