//! `polymorph sweep-task DIR ID`: one run of a sweep, what `sweep` and SLURM's array tasks
//! call: skipped if finished, resumed from its checkpoint, or started.

use super::console::sweep_error;
use super::run::{Execution, execute};
use super::setup::{check_threads, pool};
use crate::sweep::task::{self, Action};
use std::path::PathBuf;

#[derive(Debug, Clone, clap::Args)]
pub struct SweepTaskArgs {
    /// The sweep folder.
    pub dir: PathBuf,
    /// The run id (the first column of sweep.csv).
    pub id: usize,
    /// Worker threads [default: the sweep's threads per run].
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Runs `polymorph sweep-task`; returns the exit code (the run's, or the sweep error's).
pub fn sweep_task(args: &SweepTaskArgs) -> i32 {
    if let Some(n) = args.threads
        && let Err(code) = check_threads(n)
    {
        return code;
    }
    let result = task::run_task(&args.dir, args.id, args.threads, |job| {
        let how = Execution {
            out: Some(job.dir.clone()),
            resume: job.action == Action::Resume,
            // A fresh start deletes what an earlier start left without a checkpoint.
            force: true,
            quiet: true,
            timings: false,
            render: false,
            // run_task holds the run folder's lock while it runs the run.
            held: true,
            max_memory: None,
            // A sweep's runs are many: `polymorph render` draws the ones wanted.
            pictures: false,
        };
        match pool(Some(job.threads)) {
            Ok(p) => p.install(|| execute(&job.request, &how)),
            Err(c) => c,
        }
    });
    match result {
        Ok(code) => code,
        Err(e) => sweep_error(e),
    }
}
