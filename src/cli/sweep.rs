//! `polymorph sweep`: plans a sweep (or, with `--resume`, reads one), then runs its unfinished
//! runs here, `--jobs` at a time, or writes the SLURM job array that runs them.

use super::args::{Overrides, parse_set};
use super::console::sweep_error;
use super::setup::load_model;
use crate::exit;
use crate::sweep::plan::{self, Manifest};
use crate::sweep::{Error, folder, local, slurm, spec, task};
use std::path::{Path, PathBuf};

#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// The model file (.pm); not with --resume.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub model: Option<PathBuf>,
    /// A param and its values (repeatable): NAME=a,b,c, NAME=START:STOP:COUNT or
    /// NAME=log:START:STOP:COUNT.
    #[arg(long = "vary", value_name = "NAME=SPEC")]
    pub vary: Vec<String>,
    /// Runs per combination of values, each with its own seed.
    #[arg(long, default_value_t = 1)]
    pub replicates: u32,
    /// The sweep's seed; every run's seed derives from it and the run id.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// The sweep folder [default: out/<model name>-sweep/].
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Runs at a time on this machine [default: cores / threads per run]; with --emit slurm,
    /// the most array tasks at a time [default: no limit].
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Worker threads of each run (SLURM: --cpus-per-task) [default: 1].
    #[arg(long = "threads-per-run", value_name = "M")]
    pub threads_per_run: Option<usize>,
    /// Fix a param for every run: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, f64)>,
    #[command(flatten)]
    pub overrides: Overrides,
    /// Start over in a folder that holds an earlier sweep (deletes what the sweep wrote).
    #[arg(long)]
    pub force: bool,
    /// Continue the sweep in DIR: finished runs are skipped, stopped ones resume.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["vary", "replicates", "seed", "out", "set", "end", "frames", "no_jit", "force"])]
    pub resume: Option<PathBuf>,
    /// Write a SLURM job-array script DIR/sweep.sbatch instead of running anything.
    #[arg(long, value_enum, value_name = "WHAT")]
    pub emit: Option<Emit>,
    /// SLURM: the time limit of each run.
    #[arg(long, default_value = "01:00:00", requires = "emit")]
    pub time: String,
    /// SLURM: the memory of each run.
    #[arg(long, default_value = "2G", requires = "emit")]
    pub mem: String,
    /// SLURM: the partition.
    #[arg(long, requires = "emit")]
    pub partition: Option<String>,
    /// SLURM: the account charged.
    #[arg(long, requires = "emit")]
    pub account: Option<String>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Emit {
    /// A SLURM job-array script.
    Slurm,
}

/// The binary that runs the sweep's tasks (`polymorph sweep-task`), and the command line that
/// `sweep.json` records.
#[derive(Debug, Clone)]
pub struct Launch {
    pub exe: PathBuf,
    pub command: Vec<String>,
}

impl Launch {
    /// This process's binary and arguments.
    pub fn this_process() -> Result<Launch, Error> {
        let exe = std::env::current_exe().map_err(|e| {
            Error::new(
                exit::IO,
                format!("cannot find the polymorph binary to start runs with: {e}"),
            )
        })?;
        let command = std::env::args_os()
            .map(|a| a.to_string_lossy().into_owned())
            .collect();
        Ok(Launch { exe, command })
    }
}

/// Why a sweep stops early: an error to print, or an exit code whose reason is printed
/// already (the model's diagnostics).
enum Stop {
    Error(Error),
    Printed(i32),
}

impl From<Error> for Stop {
    fn from(e: Error) -> Stop {
        Stop::Error(e)
    }
}

/// Runs `polymorph sweep`, its tasks started from this process's binary; returns the exit
/// code.
pub fn sweep(args: &SweepArgs) -> i32 {
    finish(check_args(args).and_then(|slurm| {
        let launch = Launch::this_process()?;
        go(args, slurm, &launch)
    }))
}

/// [`sweep`] with its tasks started from `launch.exe`.
pub fn sweep_with(args: &SweepArgs, launch: &Launch) -> i32 {
    finish(check_args(args).and_then(|slurm| go(args, slurm, launch)))
}

fn finish(r: Result<i32, Stop>) -> i32 {
    match r {
        Ok(code) => code,
        Err(Stop::Error(e)) => sweep_error(e),
        Err(Stop::Printed(code)) => code,
    }
}

/// The checks of the options alone; the SLURM options if the script is asked for. Everything
/// that goes into the script is checked before anything is written.
fn check_args(args: &SweepArgs) -> Result<Option<slurm::Options>, Stop> {
    let usage = |m: String| Error::new(exit::USAGE, m);
    if let Some(t) = args.threads_per_run
        && !(1..=plan::MAX_THREADS_PER_RUN).contains(&t)
    {
        return Err(usage(format!(
            "--threads-per-run {t}: give 1 to {} threads",
            plan::MAX_THREADS_PER_RUN
        ))
        .into());
    }
    if args.jobs == Some(0) {
        return Err(usage("--jobs must be at least 1".into()).into());
    }
    let slurm_opts = args.emit.map(|_| slurm::Options {
        time: args.time.clone(),
        mem: args.mem.clone(),
        partition: args.partition.clone(),
        account: args.account.clone(),
        max_running: args.jobs,
        threads: 0,
    });
    if let Some(o) = &slurm_opts {
        slurm::check_options(o)?;
    }
    Ok(slurm_opts)
}

/// Plans or reads the sweep, then runs what is left of it or writes its script.
fn go(args: &SweepArgs, slurm_opts: Option<slurm::Options>, launch: &Launch) -> Result<i32, Stop> {
    if args.emit.is_some() {
        slurm::plain_path(&launch.exe, "the polymorph binary")?;
    }
    let (dir, manifest) = match &args.resume {
        Some(dir) => (dir.clone(), Manifest::read(dir)?),
        None => plan_new(args, launch)?,
    };
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let states: Vec<task::State> = (0..manifest.runs.len())
        .map(|id| task::state(&dir, id))
        .collect();
    let running_elsewhere: Vec<usize> = (0..states.len())
        .filter(|&id| states[id] == task::State::Running)
        .collect();
    let todo: Vec<usize> = (0..states.len())
        .filter(|&id| !matches!(states[id], task::State::Finished | task::State::Running))
        .collect();
    if args.resume.is_some() {
        print_resumed(&dir, manifest.runs.len(), &todo, &running_elsewhere);
    }
    let threads = args.threads_per_run.unwrap_or(manifest.threads_per_run);
    match slurm_opts {
        Some(opts) => {
            let opts = slurm::Options { threads, ..opts };
            Ok(write_script(&dir, &launch.exe, &manifest, &todo, &opts)?)
        }
        None => Ok(run_here(args, &dir, &manifest, &todo, threads, launch)),
    }
}

/// A new sweep: the `--vary` values, the model checked at every point, the folder made ready
/// and `sweep.json` written.
fn plan_new(args: &SweepArgs, launch: &Launch) -> Result<(PathBuf, Manifest), Stop> {
    let model = args.model.clone().expect("clap requires MODEL");
    // The size is checked after each --vary, before the next one's values are made.
    let mut vary = Vec::new();
    for v in &args.vary {
        vary.push(spec::parse(v).map_err(Error::from)?);
        plan::check_size(&vary, args.replicates.max(1))?;
    }
    // Its diagnostics are printed already.
    let (text, ir) = load_model(&model, None, &args.set).map_err(Stop::Printed)?;
    let settings = plan::Settings {
        vary,
        set: args.set.clone(),
        replicates: args.replicates,
        seed: args.seed,
        end: args.overrides.end,
        frames: args.overrides.frames,
        jit: !args.overrides.no_jit,
        threads_per_run: args.threads_per_run.unwrap_or(1),
    };
    let path = std::path::absolute(&model).unwrap_or(model.clone());
    let m = Manifest::plan(&path, &text, &ir, &settings, launch.command.clone())?;
    plan::check_points(&m)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("{}-sweep", ir.name)));
    if args.emit.is_some() {
        let abs = std::path::absolute(&dir).unwrap_or(dir.clone());
        slurm::plain_path(&abs, "the sweep folder")?;
    }
    folder::prepare(&dir, args.force)?;
    m.write(&dir)?;
    Ok((dir, m))
}

/// `--resume`: how much of the sweep is done, and which runs another process holds.
fn print_resumed(dir: &Path, total: usize, todo: &[usize], running_elsewhere: &[usize]) {
    eprintln!(
        "resuming the sweep in {}: {} of {total} runs finished, {} to run",
        dir.display(),
        total - todo.len() - running_elsewhere.len(),
        todo.len()
    );
    if !running_elsewhere.is_empty() {
        let names: Vec<String> = running_elsewhere
            .iter()
            .map(|&id| plan::run_name(id))
            .collect();
        eprintln!(
            "  {} running in another process, left to it: {}",
            names.len(),
            names.join(", ")
        );
    }
}

/// `--emit slurm`: the job-array script of the runs in `todo`, and the logs folder.
fn write_script(
    dir: &Path,
    exe: &Path,
    manifest: &Manifest,
    todo: &[usize],
    opts: &slurm::Options,
) -> Result<i32, Error> {
    if todo.is_empty() {
        eprintln!("every run is finished or running: no script written");
        return Ok(exit::OK);
    }
    let text = slurm::script(dir, exe, manifest, todo, opts)?;
    let logs = dir.join(plan::LOGS);
    std::fs::create_dir_all(&logs)
        .map_err(|e| Error::new(exit::IO, format!("cannot make {}: {e}", logs.display())))?;
    let path = dir.join(slurm::SCRIPT);
    crate::sim::output::write_atomically(&path, text.as_bytes())
        .map_err(|e| Error::new(exit::IO, format!("cannot write {}: {e}", path.display())))?;
    if let Some(w) = slurm::array_size_warning(todo) {
        eprintln!("{w}");
    }
    eprintln!(
        "{}: {} array task{} of {} runs; submit with `sbatch {}`, then `polymorph collect {}`",
        path.display(),
        todo.len(),
        if todo.len() == 1 { "" } else { "s" },
        manifest.runs.len(),
        path.display(),
        dir.display()
    );
    Ok(exit::OK)
}

/// The runs in `todo` on this machine, `--jobs` at a time; the first failed run's exit code.
fn run_here(
    args: &SweepArgs,
    dir: &Path,
    manifest: &Manifest,
    todo: &[usize],
    threads: usize,
    launch: &Launch,
) -> i32 {
    let shown = dir.display();
    let total = manifest.runs.len();
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = args.jobs.unwrap_or((cores / threads).max(1));
    if args.resume.is_none() {
        eprintln!(
            "sweep of {} in {shown}: {total} runs, {jobs} at a time, {threads} thread{} each",
            manifest.model.name,
            if threads == 1 { "" } else { "s" }
        );
    }
    let opts = local::Options {
        jobs,
        threads: args.threads_per_run,
        exe: launch.exe.clone(),
    };
    let outcome = local::run(dir, manifest, todo, &opts);
    let finished = (0..total)
        .filter(|&id| task::state(dir, id) == task::State::Finished)
        .count();
    eprintln!(
        "{total} runs: {finished} finished, {} failed this time; `polymorph collect {shown}` makes the table",
        outcome.failed.len()
    );
    match outcome.failed.first() {
        None => exit::OK,
        Some(&(_, code)) => {
            let list: Vec<String> = outcome
                .failed
                .iter()
                .map(|&(id, c)| format!("{} (exit {c})", plan::run_name(id)))
                .collect();
            eprintln!(
                "error: {} run{} failed: {}\n  help: the logs are in {}; `polymorph sweep --resume {shown}` runs every unfinished run again",
                list.len(),
                if list.len() == 1 { "" } else { "s" },
                list.join(", "),
                dir.join(plan::LOGS).display()
            );
            code.clamp(1, 255)
        }
    }
}
