//! A sweep on this machine: `jobs` children at a time, each `polymorph sweep-task DIR ID` (this
//! very binary), so that a crash or a kill of one run touches no other, and the one code path
//! that runs a run is the one SLURM's tasks use. Each child's output goes to
//! `DIR/logs/run_NNNN.log` (appended, so a resumed run's log keeps its earlier attempts).

use super::plan::{LOGS, Manifest, run_dir, run_name};
use super::task::{State, Status, state};
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

pub struct Options {
    /// Runs at a time.
    pub jobs: usize,
    /// `--threads` of every run; `None`: the manifest's threads per run.
    pub threads: Option<usize>,
    /// The `polymorph` binary to start.
    pub exe: PathBuf,
}

/// How the runs went.
#[derive(Debug, Default)]
pub struct Outcome {
    pub finished: usize,
    /// (run id, exit code), by id.
    pub failed: Vec<(usize, i32)>,
}

/// Runs `ids` of the sweep in `dir`, printing one line per run as it ends.
pub fn run(dir: &Path, manifest: &Manifest, ids: &[usize], opts: &Options) -> Outcome {
    let logs = dir.join(LOGS);
    let _ = std::fs::create_dir_all(&logs);
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let outcome = Mutex::new(Outcome::default());
    let width = ids.len().to_string().len();
    std::thread::scope(|s| {
        for _ in 0..opts.jobs.clamp(1, ids.len().max(1)) {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&id) = ids.get(i) else { break };
                    let started = Instant::now();
                    let log = logs.join(format!("{}.log", run_name(id)));
                    let code = run_child(dir, id, &log, opts);
                    let k = done.fetch_add(1, Ordering::SeqCst) + 1;
                    let label = manifest
                        .runs
                        .get(id)
                        .map(|r| manifest.label(r))
                        .unwrap_or_default();
                    let label = if label.is_empty() {
                        String::new()
                    } else {
                        format!(" ({label})")
                    };
                    let mut o = outcome.lock().expect("no worker panics");
                    if code == 0 {
                        o.finished += 1;
                        eprintln!(
                            "[{k:>width$}/{}] {}{label} finished in {:.2} s",
                            ids.len(),
                            run_name(id),
                            started.elapsed().as_secs_f64()
                        );
                    } else {
                        o.failed.push((id, code));
                        let why = match state(dir, id) {
                            State::Failed { reason, .. } => format!(": {reason}"),
                            _ => String::new(),
                        };
                        eprintln!(
                            "[{k:>width$}/{}] {}{label} failed with exit {code}{why}\n  log: {}",
                            ids.len(),
                            run_name(id),
                            log.display()
                        );
                    }
                }
            });
        }
    });
    let mut o = outcome.into_inner().expect("no worker panics");
    o.failed.sort();
    o
}

/// Runs one `sweep-task` child and returns its exit code (128 + the signal if one killed it).
fn run_child(dir: &Path, id: usize, log: &Path, opts: &Options) -> i32 {
    let open = || std::fs::File::options().create(true).append(true).open(log);
    let (out, err) = match (open(), open()) {
        (Ok(a), Ok(b)) => (a, b),
        (Err(e), _) | (_, Err(e)) => {
            eprintln!("error: cannot write the log {}: {e}", log.display());
            return crate::exit::IO;
        }
    };
    let mut cmd = Command::new(&opts.exe);
    cmd.arg("sweep-task").arg(dir).arg(id.to_string());
    if let Some(t) = opts.threads {
        cmd.arg("--threads").arg(t.to_string());
    }
    cmd.stdin(Stdio::null()).stdout(out).stderr(err);
    let mut child = match cmd.spawn() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: cannot start {}: {e}", opts.exe.display());
            return crate::exit::IO;
        }
    };
    let pid = child.id();
    let status = match child.wait() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: lost the run {} (pid {pid}): {e}", run_name(id));
            return crate::exit::IO;
        }
    };
    match (status.code(), status.signal()) {
        (Some(c), _) => c,
        (None, Some(sig)) => {
            // The task could not record its own end: record it for `collect`.
            let rd = run_dir(dir, id);
            if let Some(mut t) = Status::read(&rd).filter(|t| t.pid == pid && t.state == "running")
            {
                t.state = "exited".into();
                t.exit_code = Some(128 + sig);
                t.signal = Some(sig);
                let _ = t.write(&rd);
            }
            128 + sig
        }
        (None, None) => crate::exit::IO,
    }
}
