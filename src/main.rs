//! The `polymorph` command line: its arguments and the dispatch to the command's entry point
//! in [`polymorph::cli`].

use clap::{Parser, Subcommand};
use polymorph::cli::{check, collect, render, run, snapshot, sweep, task};
use polymorph::exit;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "polymorph",
    version,
    about = "2D tissue morphogenesis from declarative .pm model files"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Check a model and print what it sets up: grid, tissue, stability numbers, memory.
    Check(check::CheckArgs),
    /// Run a model: frames, summary and checkpoints into an output folder.
    Run(run::RunArgs),
    /// Print a rounded per-frame summary of a (short) run, or compare it with a stored one.
    Snapshot(snapshot::SnapshotArgs),
    /// Draw every frame of a run as a PNG: the grid field as a heat map, the cells on top.
    Render(render::RenderArgs),
    /// Run a model for every combination of param values, with replicate seeds, here or as a
    /// SLURM job array.
    Sweep(sweep::SweepArgs),
    /// Run one run of a sweep (what `sweep` and SLURM's array tasks call): skip it if finished,
    /// resume it from its checkpoint, or start it.
    #[command(name = "sweep-task")]
    SweepTask(task::SweepTaskArgs),
    /// Join every run of a sweep with its final summary into one CSV.
    Collect(collect::CollectArgs),
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() {
                exit::USAGE
            } else {
                exit::OK
            };
            let _ = e.print();
            return ExitCode::from(code as u8);
        }
    };
    let code = match &cli.command {
        Command::Check(args) => check::check(args),
        Command::Run(args) => run::run(args),
        Command::Snapshot(args) => snapshot::snapshot(args),
        Command::Render(args) => render::render(args),
        Command::Sweep(args) => sweep::sweep(args),
        Command::SweepTask(args) => task::sweep_task(args),
        Command::Collect(args) => collect::collect(args),
    };
    ExitCode::from(code as u8)
}
