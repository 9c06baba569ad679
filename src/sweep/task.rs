//! `polymorph sweep-task DIR ID`: one run of a sweep, the same here and under SLURM. It is
//! idempotent: a finished run is skipped, a run with a checkpoint resumes from it, any other
//! starts afresh. While it runs it holds an exclusive lock on `run_NNNN/.lock`, so that two
//! tasks never write one folder, and it records its state in `run_NNNN/task.json`.

use super::error::Error;
use super::plan::{Manifest, run_dir, run_name};
use crate::exit;
use crate::sim::output::write_atomically;
use crate::sim::run::Request;
use std::fs::{File, TryLockError};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// The task's record in the run folder.
pub const STATUS: &str = "task.json";
/// Held (flock) by the process that runs the run.
pub const LOCK: &str = ".lock";

/// `task.json`: `running` while a task runs the run, `exited` with its exit code after.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Status {
    pub state: String,
    pub exit_code: Option<i32>,
    /// Set when the process was killed by a signal (the exit code is then 128 + signal).
    #[serde(default)]
    pub signal: Option<i32>,
    pub pid: u32,
    pub host: String,
    /// How many times a task started this run.
    pub attempts: u32,
}

impl Status {
    pub fn read(run_dir: &Path) -> Option<Status> {
        let text = std::fs::read_to_string(run_dir.join(STATUS)).ok()?;
        serde_json::from_str(&text).ok()
    }

    pub fn write(&self, run_dir: &Path) -> std::io::Result<()> {
        let json = serde_json::to_string_pretty(self).expect("the status serialises");
        write_atomically(&run_dir.join(STATUS), json.as_bytes())
    }
}

pub fn host_name() -> String {
    std::fs::read_to_string("/proc/sys/kernel/hostname")
        .map(|s| s.trim().to_string())
        .ok()
        .filter(|s| !s.is_empty())
        .or_else(|| std::env::var("HOSTNAME").ok())
        .unwrap_or_else(|| "unknown".into())
}

/// What a run's folder says about it.
#[derive(Debug, Clone, PartialEq)]
pub enum State {
    /// Nothing written yet.
    Missing,
    /// A process holds the run's lock.
    Running,
    /// `run.json` says finished.
    Finished,
    /// The run or its task failed: the exit code (if a task recorded one) and why.
    Failed {
        exit_code: Option<i32>,
        reason: String,
    },
    /// Started, not finished, and nobody runs it now (killed, or its node went away):
    /// `sweep --resume` continues it.
    Stopped,
}

impl State {
    pub fn name(&self) -> &'static str {
        match self {
            State::Missing => "missing",
            State::Running => "running",
            State::Finished => "finished",
            State::Failed { .. } => "failed",
            State::Stopped => "stopped",
        }
    }
}

/// The `status` field of the run's `run.json`, if it has one.
fn run_status(run_dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(run_dir.join("run.json")).ok()?;
    let json: serde_json::Value = serde_json::from_str(&text).ok()?;
    json["status"].as_str().map(str::to_string)
}

/// Whether another process holds the run's lock now.
fn locked(run_dir: &Path) -> bool {
    let Ok(f) = File::open(run_dir.join(LOCK)) else {
        return false;
    };
    matches!(f.try_lock_shared(), Err(TryLockError::WouldBlock))
}

/// The state of run `id` of the sweep in `dir`.
pub fn state(dir: &Path, id: usize) -> State {
    let rd = run_dir(dir, id);
    if !rd.is_dir() {
        return State::Missing;
    }
    if locked(&rd) {
        return State::Running;
    }
    let status = run_status(&rd);
    let task = Status::read(&rd);
    if status.as_deref() == Some("finished") {
        return State::Finished;
    }
    let code = task.as_ref().and_then(|t| t.exit_code);
    if let Some(s) = status.as_deref().and_then(|s| s.strip_prefix("failed: ")) {
        return State::Failed {
            exit_code: code,
            reason: s.to_string(),
        };
    }
    match code {
        Some(c) if c != 0 => State::Failed {
            exit_code: Some(c),
            reason: match task.and_then(|t| t.signal) {
                Some(sig) => format!("killed by signal {sig}"),
                None => format!("exit {c}; the run's log says why"),
            },
        },
        _ if status.is_some() || task.is_some() => State::Stopped,
        _ => State::Missing,
    }
}

/// What a task does with its run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Start afresh (deleting what an earlier start left without a checkpoint).
    Fresh,
    /// Continue from `checkpoint.bin`.
    Resume,
}

/// One run to execute: the request, its folder, and how.
pub struct Job {
    pub request: Request,
    pub dir: PathBuf,
    pub action: Action,
    pub threads: usize,
}

/// Takes the run's lock, waiting a little: `collect` takes it for an instant to see whether
/// the run is running.
fn lock(run_dir: &Path) -> Result<File, Error> {
    let path = run_dir.join(LOCK);
    let f = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| Error::new(exit::IO, format!("cannot open {}: {e}", path.display())))?;
    let start = Instant::now();
    loop {
        match f.try_lock() {
            Ok(()) => return Ok(f),
            Err(TryLockError::WouldBlock) if start.elapsed() < Duration::from_secs(3) => {
                std::thread::sleep(Duration::from_millis(50));
            }
            Err(TryLockError::WouldBlock) => {
                let who = Status::read(run_dir)
                    .map(|s| format!(" (pid {} on {})", s.pid, s.host))
                    .unwrap_or_default();
                return Err(Error::new(
                    exit::IO,
                    format!("{} is being run by another process{who}", run_dir.display()),
                )
                .help("wait for it to finish; a sweep never runs one run twice at a time"));
            }
            Err(TryLockError::Error(e)) => {
                return Err(
                    Error::new(exit::IO, format!("cannot lock {}: {e}", path.display()))
                        .help("the file system must support file locks (flock)"),
                );
            }
        }
    }
}

/// Runs task `id` of the sweep in `dir`: `execute` runs the run itself (the engine lives in
/// the binary) and returns its exit code. Returns the task's exit code.
pub fn run_task(
    dir: &Path,
    id: usize,
    threads: Option<usize>,
    execute: impl FnOnce(&Job) -> i32,
) -> Result<i32, Error> {
    let manifest = Manifest::read(dir)?;
    let run = manifest.run(id)?.clone();
    let rd = run_dir(dir, id);
    std::fs::create_dir_all(&rd)
        .map_err(|e| Error::new(exit::IO, format!("cannot make {}: {e}", rd.display())))?;
    let _lock = lock(&rd)?;
    let name = run_name(id);
    let label = manifest.label(&run);
    let label = if label.is_empty() {
        String::new()
    } else {
        format!(" ({label})")
    };
    let request = manifest.request(&run);
    let status = run_status(&rd);
    if let Some(s) = &status {
        check_same_request(&rd, &request)?;
        if s == "finished" {
            eprintln!("{name}{label}: finished already, nothing to do");
            let mut t = Status::read(&rd).unwrap_or_else(|| new_status(0));
            if t.exit_code != Some(0) {
                t.state = "exited".into();
                t.exit_code = Some(0);
                t.signal = None;
                write_status(&rd, &t)?;
            }
            return Ok(exit::OK);
        }
    }
    let action = if status.is_some() && rd.join("checkpoint.bin").is_file() {
        Action::Resume
    } else {
        Action::Fresh
    };
    let attempts = Status::read(&rd)
        .map_or(0, |s| s.attempts)
        .saturating_add(1);
    let mut t = new_status(attempts);
    write_status(&rd, &t)?;
    eprintln!(
        "{name}{label}: {} (seed {}, attempt {attempts}, pid {} on {})\n  the same run alone: {}",
        match action {
            Action::Fresh => "starting",
            Action::Resume => "resuming from its checkpoint",
        },
        run.seed,
        t.pid,
        t.host,
        manifest.run_command(&run)
    );
    let job = Job {
        request,
        dir: rd.clone(),
        action,
        threads: threads.unwrap_or(manifest.threads_per_run),
    };
    let code = execute(&job);
    t.state = "exited".into();
    t.exit_code = Some(code);
    write_status(&rd, &t)?;
    Ok(code)
}

fn new_status(attempts: u32) -> Status {
    Status {
        state: "running".into(),
        exit_code: None,
        signal: None,
        pid: std::process::id(),
        host: host_name(),
        attempts,
    }
}

fn write_status(rd: &Path, t: &Status) -> Result<(), Error> {
    t.write(rd).map_err(|e| {
        Error::new(
            exit::IO,
            format!("cannot write {}: {e}", rd.join(STATUS).display()),
        )
    })
}

/// A run folder whose `run.json` asks for another run than the sweep's is not touched.
fn check_same_request(rd: &Path, expected: &Request) -> Result<(), Error> {
    let text = std::fs::read_to_string(rd.join("run.json")).unwrap_or_default();
    let found = serde_json::from_str::<serde_json::Value>(&text)
        .map(|j| j["request"].clone())
        .unwrap_or_default();
    let expected = serde_json::to_value(expected).expect("a request serialises");
    if found == expected {
        return Ok(());
    }
    Err(Error::new(
        exit::IO,
        format!(
            "{} holds a run that is not this sweep's (another model, values or seed)",
            rd.display()
        ),
    )
    .help("move it away, or start the sweep over with --force"))
}
