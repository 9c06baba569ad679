//! The `polymorph` command line.

use clap::{Parser, Subcommand};
use polymorph::exit;
use polymorph::ir::model::ModelIr;
use polymorph::jit::codegen;
use polymorph::jit::kernel::{Kernel, KernelSpec, kernel_specs};
use polymorph::lang::check::{self, Options};
use polymorph::lang::diagnostics::{Diagnostic, Renderer};
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;

macro_rules! emitln {
    ($($arg:tt)*) => { emit(&format!("{}\n", format!($($arg)*))) };
}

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
    Check {
        /// The model file (.pm).
        model: PathBuf,
        /// Override a param: --set NAME=VALUE (repeatable).
        #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
        set: Vec<(String, f64)>,
        /// Print the checked model's typed IR.
        #[arg(long)]
        ir: bool,
        /// Use the reference interpreter instead of compiling the kernels.
        #[arg(long)]
        no_jit: bool,
        /// Print how long parsing, checking and compiling each kernel took.
        #[arg(long)]
        timings: bool,
    },
    /// Run a model: frames, summary and checkpoints into an output folder.
    Run(RunArgs),
    /// Print a rounded per-frame summary of a (short) run, or compare it with a stored one.
    Snapshot(SnapshotArgs),
    /// Draw every frame of a run as a PNG: the grid field as a heat map, the cells on top.
    Render(RenderArgs),
    /// Run a model for every combination of param values, with replicate seeds, here or as a
    /// SLURM job array.
    Sweep(SweepArgs),
    /// Run one run of a sweep (what `sweep` and SLURM's array tasks call): skip it if finished,
    /// resume it from its checkpoint, or start it.
    #[command(name = "sweep-task")]
    SweepTask(SweepTaskArgs),
    /// Join every run of a sweep with its final summary into one CSV.
    Collect(CollectArgs),
}

/// What `run` and `sweep` may change about a model's run besides its params.
#[derive(clap::Args)]
struct Overrides {
    /// End time instead of the model's.
    #[arg(long)]
    end: Option<f64>,
    /// Number of frames instead of the model's.
    #[arg(long)]
    frames: Option<u64>,
    /// Use the reference interpreter instead of compiling the kernels.
    #[arg(long)]
    no_jit: bool,
}

#[derive(clap::Args)]
struct SweepArgs {
    /// The model file (.pm); not with --resume.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    model: Option<PathBuf>,
    /// A param and its values (repeatable): NAME=a,b,c, NAME=START:STOP:COUNT or
    /// NAME=log:START:STOP:COUNT.
    #[arg(long = "vary", value_name = "NAME=SPEC")]
    vary: Vec<String>,
    /// Runs per combination of values, each with its own seed.
    #[arg(long, default_value_t = 1)]
    replicates: u32,
    /// The sweep's seed; every run's seed derives from it and the run id.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// The sweep folder [default: out/<model name>-sweep/].
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    out: Option<PathBuf>,
    /// Runs at a time on this machine [default: cores / threads per run]; with --emit slurm,
    /// the most array tasks at a time [default: no limit].
    #[arg(long)]
    jobs: Option<usize>,
    /// Worker threads of each run (SLURM: --cpus-per-task) [default: 1].
    #[arg(long = "threads-per-run", value_name = "M")]
    threads_per_run: Option<usize>,
    /// Fix a param for every run: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    set: Vec<(String, f64)>,
    #[command(flatten)]
    overrides: Overrides,
    /// Start over in a folder that holds an earlier sweep (deletes what the sweep wrote).
    #[arg(long)]
    force: bool,
    /// Continue the sweep in DIR: finished runs are skipped, stopped ones resume.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["vary", "replicates", "seed", "out", "set", "end", "frames", "no_jit", "force"])]
    resume: Option<PathBuf>,
    /// Write a SLURM job-array script DIR/sweep.sbatch instead of running anything.
    #[arg(long, value_enum, value_name = "WHAT")]
    emit: Option<Emit>,
    /// SLURM: the time limit of each run.
    #[arg(long, default_value = "01:00:00", requires = "emit")]
    time: String,
    /// SLURM: the memory of each run.
    #[arg(long, default_value = "2G", requires = "emit")]
    mem: String,
    /// SLURM: the partition.
    #[arg(long, requires = "emit")]
    partition: Option<String>,
    /// SLURM: the account charged.
    #[arg(long, requires = "emit")]
    account: Option<String>,
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum Emit {
    /// A SLURM job-array script.
    Slurm,
}

#[derive(clap::Args)]
struct SweepTaskArgs {
    /// The sweep folder.
    dir: PathBuf,
    /// The run id (the first column of sweep.csv).
    id: usize,
    /// Worker threads [default: the sweep's threads per run].
    #[arg(long)]
    threads: Option<usize>,
}

#[derive(clap::Args)]
struct CollectArgs {
    /// The sweep folder.
    dir: PathBuf,
    /// One row per frame of every run instead of its final summary.
    #[arg(long)]
    frames: bool,
    /// Where the table goes (`-`: standard output) [default: DIR/collect.csv, with --frames
    /// DIR/collect_frames.csv].
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    out: Option<PathBuf>,
}

#[derive(clap::Args)]
struct SnapshotArgs {
    /// The model file (.pm).
    model: PathBuf,
    /// End time instead of the model's (keep snapshots short).
    #[arg(long)]
    end: Option<f64>,
    /// Number of frames instead of the model's.
    #[arg(long)]
    frames: Option<u64>,
    /// Override a param: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    set: Vec<(String, f64)>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads; the snapshot does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Use the reference interpreter instead of compiling the kernels.
    #[arg(long)]
    no_jit: bool,
    /// Compare with a stored snapshot: a unified diff and exit 1 if they differ.
    #[arg(long, value_name = "FILE", conflicts_with = "update")]
    check: Option<PathBuf>,
    /// Write the snapshot to FILE.
    #[arg(long, value_name = "FILE")]
    update: Option<PathBuf>,
}

#[derive(clap::Args)]
struct RunArgs {
    /// The model file (.pm); not with --resume.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    model: Option<PathBuf>,
    /// Output folder [default: out/<model name>/].
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    out: Option<PathBuf>,
    /// Override a param: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    set: Vec<(String, f64)>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Worker threads [default: all cores]; results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    overrides: Overrides,
    /// Start over in a folder that holds an earlier run.
    #[arg(long)]
    force: bool,
    /// One line per frame instead of a progress bar.
    #[arg(long)]
    quiet: bool,
    /// Continue the run in DIR from its last checkpoint.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["set", "end", "frames", "force", "seed", "no_jit", "out"])]
    resume: Option<PathBuf>,
    /// Print the wall time per stage at the end.
    #[arg(long)]
    timings: bool,
    /// Also write frame_NNNNNN.png pictures as the frames are written.
    #[arg(long)]
    render: bool,
}

#[derive(clap::Args)]
struct RenderArgs {
    /// The output folder of a run.
    dir: PathBuf,
    /// The grid field of the heat map [default: the first species].
    #[arg(long)]
    field: Option<String>,
    /// The per-cell field that colours the cells [default: the cell type].
    #[arg(long = "cells-by", value_name = "NAME")]
    cells_by: Option<String>,
    /// Where the PNGs go [default: DIR].
    #[arg(short = 'o', long = "out", value_name = "OUTDIR")]
    out: Option<PathBuf>,
}

fn parse_set(s: &str) -> Result<(String, f64), String> {
    let (name, value) = s
        .split_once('=')
        .ok_or_else(|| format!("`{s}` is not NAME=VALUE (e.g. --set T=20)"))?;
    let name = name.trim();
    if name.is_empty() {
        return Err(format!("`{s}` has no name before `=`"));
    }
    let v: f64 = value
        .trim()
        .parse()
        .map_err(|_| format!("`{}` is not a number (in --set {s})", value.trim()))?;
    if !v.is_finite() {
        return Err(format!(
            "`{}` is not a finite number (in --set {s}){}",
            value.trim(),
            if v.is_nan() { "" } else { ": it overflows" }
        ));
    }
    Ok((name.to_string(), v))
}

fn renderer() -> Renderer {
    if std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none() {
        Renderer::coloured()
    } else {
        Renderer::plain()
    }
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
    let code = match cli.command {
        Command::Check {
            model,
            set,
            ir,
            no_jit,
            timings,
        } => cmd_check(model, set, ir, !no_jit, timings),
        Command::Run(args) => cmd_run(args),
        Command::Snapshot(args) => cmd_snapshot(args),
        Command::Render(args) => cmd_render(args),
        Command::Sweep(args) => cmd_sweep(args),
        Command::SweepTask(args) => cmd_sweep_task(args),
        Command::Collect(args) => cmd_collect(args),
    };
    ExitCode::from(code as u8)
}

fn print_diagnostics(diags: &[Diagnostic], file: &str, source: &str) {
    let r = renderer();
    for d in diags {
        eprint!("{}", r.render(d, file, source));
        eprintln!();
    }
}

/// Writes to standard output; a closed pipe (`polymorph check m.pm | head`) ends the program
/// quietly instead of panicking.
fn emit(text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if out
        .write_all(text.as_bytes())
        .and_then(|_| out.flush())
        .is_err()
    {
        std::process::exit(exit::OK);
    }
}

fn ms(d: std::time::Duration) -> String {
    format!("{:.2} ms", d.as_secs_f64() * 1e3)
}

fn cmd_check(
    model: PathBuf,
    set: Vec<(String, f64)>,
    dump_ir: bool,
    jit: bool,
    timings: bool,
) -> i32 {
    let display = model.display().to_string();
    let opts = Options { overrides: set };
    let (source, checked) = match check::check_file(&model, &opts) {
        Ok(x) => x,
        Err(d) => {
            print_diagnostics(&[d], &display, "");
            return exit::INVALID;
        }
    };
    print_diagnostics(&checked.diagnostics, &display, &source);
    let Some(ir) = checked.ir else {
        let n = checked.diagnostics.iter().filter(|d| d.is_error()).count();
        eprintln!(
            "error: {display} has {n} error{}",
            if n == 1 { "" } else { "s" }
        );
        return exit::INVALID;
    };
    if dump_ir {
        emit(&polymorph::ir::dump::dump(&ir));
    }
    let specs = kernel_specs(&ir);
    let compiled = if jit {
        match codegen::compile(&ir.arena, &specs) {
            Ok(c) => Some(c),
            Err(e) => {
                report_ice(&e, &specs, &display, &source);
                return exit::INVALID;
            }
        }
    } else {
        None
    };
    let (text, stable) = polymorph::report::summary(&ir, &source, &display);
    if !dump_ir {
        emit(&text);
        emit(&polymorph::sim::plan::Plan::new(&ir).text());
    }
    let kernels: Vec<String> = specs
        .iter()
        .map(|spec| {
            let k = Kernel::new(&ir.arena, spec);
            let n = k.computed.len();
            if n == 0 {
                format!("{} (constant: folded, never called)", spec.role.name())
            } else {
                format!(
                    "{} ({n} of {} outputs from {} inputs)",
                    spec.role.name(),
                    k.outputs.len(),
                    k.inputs.len()
                )
            }
        })
        .collect();
    let how = if jit {
        "compiled with Cranelift"
    } else {
        "interpreted (--no-jit)"
    };
    if !dump_ir {
        emitln!(
            "kernels    {how}: {}",
            if kernels.is_empty() {
                "none".into()
            } else {
                kernels.join(", ")
            }
        );
    }
    if timings {
        emitln!(
            "timings    parse {}, check {}",
            ms(checked.parse_time),
            ms(checked.check_time)
        );
        if let Some(c) = &compiled {
            let mut total = c.finalize_time;
            let parts: Vec<String> = c
                .kernels
                .iter()
                .map(|k| {
                    total += k.compile_time;
                    format!("{} {}", k.kernel.role.name(), ms(k.compile_time))
                })
                .collect();
            emitln!(
                "           jit {}, link {}; all kernels {}",
                parts.join(", "),
                ms(c.finalize_time),
                ms(total)
            );
        }
    }
    if stable { exit::OK } else { exit::INVALID }
}

/// A code generator failure is our bug: say so, with the kernel and the model text it came from.
fn report_ice(e: &codegen::JitError, specs: &[KernelSpec], display: &str, source: &str) {
    let span = specs
        .iter()
        .find(|s| s.role.name() == e.kernel)
        .and_then(|s| s.span);
    let mut d = Diagnostic::error(
        "pm::internal",
        format!("internal compiler error in the {} kernel", e.kernel),
    )
    .help(format!(
        "this is a bug in PolyMorph, not in your model; please report it with the model file. \
             `--no-jit` runs the interpreter instead. Details: {}",
        e.message.lines().next().unwrap_or("")
    ));
    if let Some(sp) = span {
        d = d.at(sp, "while compiling this");
    }
    print_diagnostics(&[d], display, source);
    eprintln!(
        "internal compiler error: the {} kernel failed to compile",
        e.kernel
    );
}

/// Checks a model for `run`: diagnostics printed, the IR or the exit code.
fn load_model(
    path: &std::path::Path,
    source: Option<&str>,
    set: &[(String, f64)],
) -> Result<(String, ModelIr), i32> {
    let display = path.display().to_string();
    let opts = Options {
        overrides: set.to_vec(),
    };
    let (source, checked) = match source {
        Some(s) => (s.to_string(), check::check_source(s, path, &opts)),
        None => match check::check_file(path, &opts) {
            Ok(x) => x,
            Err(d) => {
                print_diagnostics(&[d], &display, "");
                return Err(exit::INVALID);
            }
        },
    };
    print_diagnostics(&checked.diagnostics, &display, &source);
    match checked.ir {
        Some(ir) => Ok((source, ir)),
        None => {
            let n = checked.diagnostics.iter().filter(|d| d.is_error()).count();
            eprintln!(
                "error: {display} has {n} error{}",
                if n == 1 { "" } else { "s" }
            );
            Err(exit::INVALID)
        }
    }
}

fn cmd_run(args: RunArgs) -> i32 {
    match pool(args.threads) {
        Ok(p) => p.install(|| run_in_pool(args)),
        Err(c) => c,
    }
}

fn run_in_pool(args: RunArgs) -> i32 {
    use polymorph::sim::run::Request;
    // The request: from the command line, or from the folder being resumed.
    let (request, dir) = match &args.resume {
        Some(dir) => {
            let path = dir.join("run.json");
            let text = match std::fs::read_to_string(&path) {
                Ok(t) => t,
                Err(e) => {
                    eprintln!(
                        "error: cannot resume {}: cannot read {}: {e}",
                        dir.display(),
                        path.display()
                    );
                    return exit::IO;
                }
            };
            let json: serde_json::Value = match serde_json::from_str(&text) {
                Ok(j) => j,
                Err(e) => {
                    eprintln!(
                        "error: cannot resume {}: {} is not a run manifest: {e}",
                        dir.display(),
                        path.display()
                    );
                    return exit::INVALID;
                }
            };
            match serde_json::from_value::<Request>(json["request"].clone()) {
                Ok(r) => {
                    // The stored text is what runs: it must be the text the run started with.
                    let hash = polymorph::hash::fnv1a64(r.model_text.as_bytes());
                    if hash != r.model_hash {
                        eprintln!(
                            "error: cannot resume {}: {} is damaged: its model text has hash {hash}, not the stored model_hash {}",
                            dir.display(),
                            path.display(),
                            r.model_hash
                        );
                        eprintln!(
                            "  help: the model text was changed after the run started; restore it, or run the changed model as a new run with `polymorph run MODEL -o OTHER_DIR`"
                        );
                        return exit::INVALID;
                    }
                    (r, dir.clone())
                }
                Err(e) => {
                    eprintln!(
                        "error: cannot resume {}: {} has no valid request: {e}",
                        dir.display(),
                        path.display()
                    );
                    return exit::INVALID;
                }
            }
        }
        None => {
            let model = args.model.clone().expect("clap requires MODEL");
            let request = match request_for(
                &model,
                &args.set,
                args.seed,
                args.overrides.end,
                args.overrides.frames,
                !args.overrides.no_jit,
            ) {
                Ok(r) => r,
                Err(c) => return c,
            };
            (request, PathBuf::new())
        }
    };
    let how = Execution {
        out: if args.resume.is_some() {
            Some(dir)
        } else {
            args.out.clone()
        },
        resume: args.resume.is_some(),
        force: args.force,
        quiet: args.quiet,
        timings: args.timings,
        render: args.render,
    };
    execute(&request, &how)
}

/// How a run is executed: where, and what it prints.
struct Execution {
    /// The output folder [default: out/<model name>/].
    out: Option<PathBuf>,
    /// Continue from the folder's checkpoint.
    resume: bool,
    force: bool,
    quiet: bool,
    timings: bool,
    render: bool,
}

/// Runs `request` (inside the worker pool) and returns the exit code.
fn execute(request: &polymorph::sim::run::Request, how: &Execution) -> i32 {
    use polymorph::sim::checkpoint;
    use polymorph::sim::engine::Engine;
    use polymorph::sim::output::RunFolder;
    use polymorph::sim::run::{self as runner, RunError};
    let mut engine = match prepare(request) {
        Ok(e) => e,
        Err(code) => return code,
    };
    let name = engine.ir.name.clone();
    let dir = how
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&name));
    let (mut folder, first) = if how.resume {
        let path = dir.join("checkpoint.bin");
        let r = match checkpoint::read(&path, &mut engine, &request.model_hash) {
            Ok(r) => r,
            Err(e) => {
                eprintln!(
                    "error: cannot resume {}: {} {e}",
                    dir.display(),
                    path.display()
                );
                // A file that is there but wrong is invalid input; one that cannot be read, I/O.
                if let checkpoint::ReadError::Io(_) = e {
                    eprintln!(
                        "  help: a run folder that can be resumed holds the run.json and checkpoint.bin its run wrote"
                    );
                    return exit::IO;
                }
                eprintln!(
                    "  help: the run cannot continue from this file; start it again with `polymorph run {} -o {} --force` and the --set, --seed, --end and --frames in run.json's request",
                    request.model_path.display(),
                    dir.display()
                );
                return exit::INVALID;
            }
        };
        match RunFolder::reopen(&dir, &engine, r.frame) {
            Ok(f) => (f, r.frame + 1),
            Err(e) => {
                eprintln!("error: cannot resume: {e}");
                use polymorph::sim::output::FolderError;
                let mismatch = match &e {
                    FolderError::ShortSummary { .. } => true,
                    FolderError::Io { source, .. } => {
                        source.kind() == std::io::ErrorKind::InvalidData
                    }
                    _ => false,
                };
                if !mismatch {
                    return exit::IO;
                }
                eprintln!(
                    "  help: the folder's files do not match its checkpoint.bin; start the run again with `polymorph run {} -o {} --force`",
                    request.model_path.display(),
                    dir.display()
                );
                return exit::INVALID;
            }
        }
    } else {
        match RunFolder::create(&dir, how.force) {
            Ok(f) => (f, 0),
            Err(e) => {
                eprintln!("error: {e}");
                return exit::IO;
            }
        }
    };
    let frames = engine.ir.time.frames;
    let started = std::time::Instant::now();
    let start_step = engine.step;
    let bar = (!how.quiet && std::io::stderr().is_terminal()).then(|| {
        let b = indicatif::ProgressBar::new(frames);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{bar:30} frame {pos}/{len}  {msg}  ({eta} left)",
            )
            .expect("a valid template"),
        );
        b
    });
    let render = how.render;
    let mut report = |e: &Engine, k: u64| -> std::io::Result<()> {
        let rate = (e.step - start_step) as f64 / started.elapsed().as_secs_f64().max(1e-9);
        let line = format!(
            "t = {:.4}  cells {}  {:.0} steps/s",
            e.time,
            e.tissue.cell_count(),
            rate
        );
        match &bar {
            Some(b) => {
                b.set_position(k);
                b.set_message(line);
            }
            None => eprintln!("frame {k}/{frames}  {line}"),
        }
        if render {
            render_written_frame(&dir, e, k).map_err(std::io::Error::other)?;
        }
        Ok(())
    };
    let result = runner::run(&mut engine, &mut folder, request, first, &mut report);
    if let Some(b) = &bar {
        b.finish_and_clear();
    }
    match result {
        Ok(()) => {
            eprintln!(
                "{name}: {} steps to t = {} in {:.2} s; output in {}",
                engine.step,
                engine.time,
                started.elapsed().as_secs_f64(),
                dir.display()
            );
            let removing_events = engine.ir.events.iter().any(|ev| {
                ev.actions
                    .iter()
                    .any(|a| matches!(a, polymorph::ir::model::Action::Remove(_)))
            });
            if engine.counters.removals > 0 && !removing_events {
                eprintln!(
                    "note: {} cell(s) were removed for an area below min_area = {}; with no \
                     shrinking cells in the model that means cells collapsed or turned inside \
                     out (a mechanical blow-up: try a smaller dt)",
                    engine.counters.removals, engine.mechanics.params.min_area
                );
            }
            if how.timings {
                for (stage, d) in engine.timers.entries() {
                    eprintln!("  {stage:<10} {:>9.3} s", d.as_secs_f64());
                }
            }
            exit::OK
        }
        Err(RunError::Numerical(e)) => {
            eprintln!("error: the run stopped: {e}");
            if e.step == 0 {
                eprintln!(
                    "  help: the starting state is not a number there: check that value's expression (log, sqrt, division) for that place and t = 0"
                );
            } else {
                eprintln!(
                    "  help: frames up to the last whole one are kept in {}; a smaller dt or a stable scheme (numerics) may help",
                    dir.display()
                );
            }
            exit::NUMERICAL
        }
        Err(RunError::Io(e)) => {
            eprintln!("error: cannot write the output in {}: {e}", dir.display());
            exit::IO
        }
    }
}

/// The checked model, with the time overrides, the stability guard and the engine made.
fn prepare(request: &polymorph::sim::run::Request) -> Result<polymorph::sim::engine::Engine, i32> {
    use polymorph::sim::engine::{Engine, SetupError};
    let (source, mut ir) = load_model(
        &request.model_path,
        Some(&request.model_text),
        &request.overrides,
    )?;
    if let Err(m) = polymorph::sim::run::apply_time(&mut ir.time, request.end, request.frames) {
        eprintln!("error: {m}");
        return Err(exit::USAGE);
    }
    // An explicit scheme that would blow up is refused before anything runs.
    let display = request.model_path.display().to_string();
    let (summary, stable) = polymorph::report::summary(&ir, &source, &display);
    if !stable {
        eprintln!(
            "error: {display}: this model is numerically unstable as set up; nothing was run"
        );
        for line in summary.lines().filter(|l| l.contains("UNSTABLE")) {
            eprintln!("  {}", line.trim());
        }
        eprintln!("  help: `polymorph check {display}` shows every stability number");
        return Err(exit::INVALID);
    }
    Engine::new(ir, request.seed, request.jit).map_err(|e| {
        eprintln!("error: {e}");
        match e {
            SetupError::Numerical(_) => exit::NUMERICAL,
            _ => exit::INVALID,
        }
    })
}

/// A fresh request from the command line (the model file is read here).
fn request_for(
    model: &std::path::Path,
    set: &[(String, f64)],
    seed: u64,
    end: Option<f64>,
    frames: Option<u64>,
    jit: bool,
) -> Result<polymorph::sim::run::Request, i32> {
    let text = match polymorph::io::read_input_text(model) {
        Ok(t) => t,
        // check_file reports it in the model's terms.
        Err(_) => return Err(load_model(model, None, set).err().unwrap_or(exit::INVALID)),
    };
    Ok(polymorph::sim::run::Request {
        model_hash: polymorph::hash::fnv1a64(text.as_bytes()),
        model_text: text,
        model_path: model.to_path_buf(),
        overrides: set.to_vec(),
        seed,
        end,
        frames,
        jit,
    })
}

/// The worker pool a run's stages share. The whole run executes inside it, so that every
/// parallel stage starts from a worker (no hand-over from the main thread at each stage).
fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, i32> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        check_threads(n)?;
        b = b.num_threads(n);
    }
    b.build().map_err(|e| {
        eprintln!("error: cannot start the worker threads: {e}");
        exit::USAGE
    })
}

/// A worker count a run can start: at least one, and no more than a sweep allows per run
/// (starting tens of thousands of threads takes longer than most runs).
fn check_threads(n: usize) -> Result<(), i32> {
    use polymorph::sweep::plan::MAX_THREADS_PER_RUN;
    if !(1..=MAX_THREADS_PER_RUN).contains(&n) {
        eprintln!("error: --threads {n}: give 1 to {MAX_THREADS_PER_RUN} threads");
        return Err(exit::USAGE);
    }
    Ok(())
}

fn cmd_snapshot(args: SnapshotArgs) -> i32 {
    match pool(args.threads) {
        Ok(p) => p.install(|| snapshot_in_pool(args)),
        Err(c) => c,
    }
}

fn snapshot_in_pool(args: SnapshotArgs) -> i32 {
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
    let mut engine = match prepare(&request) {
        Ok(e) => e,
        Err(c) => return c,
    };
    let text = match polymorph::sim::snapshot::snapshot(&mut engine) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: the run stopped: {e}");
            return exit::NUMERICAL;
        }
    };
    if let Some(path) = &args.update {
        if let Err(e) = polymorph::sim::output::write_atomically(path, text.as_bytes()) {
            eprintln!("error: cannot write the snapshot {}: {e}", path.display());
            return exit::IO;
        }
        eprintln!("snapshot written to {}", path.display());
        return exit::OK;
    }
    if let Some(path) = &args.check {
        let stored = match std::fs::read_to_string(path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!(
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
            eprintln!("snapshot matches {}", path.display());
            return exit::OK;
        }
        let diff = similar::TextDiff::from_lines(&stored, &text);
        emit(
            &diff
                .unified_diff()
                .header(&path.display().to_string(), "this run")
                .to_string(),
        );
        eprintln!(
            "error: the snapshot differs from {} (- stored, + this run)\n  help: if the change is intended, rewrite it with --update {}",
            path.display(),
            path.display()
        );
        return exit::INVALID;
    }
    emit(&text);
    exit::OK
}

fn cmd_render(args: RenderArgs) -> i32 {
    use polymorph::io::render::{RenderError, RenderOptions, render_folder};
    // The type names, from the run's manifest when it has one.
    let type_names: Vec<String> = std::fs::read_to_string(args.dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| serde_json::from_value(j["cell_types"].clone()).ok())
        .unwrap_or_default();
    let opts = RenderOptions {
        field: args.field,
        cells_by: args.cells_by,
        type_names,
        ..RenderOptions::default()
    };
    let out = args.out.unwrap_or_else(|| args.dir.clone());
    match render_folder(&args.dir, &opts, &out) {
        Ok(files) => {
            eprintln!("{} picture(s) in {}", files.len(), out.display());
            exit::OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                RenderError::Unwritable { .. } | RenderError::Write { .. } => exit::IO,
                _ => exit::INVALID,
            }
        }
    }
}

/// `run --render`: the frame just written, read back and drawn over the model's domain.
fn render_written_frame(
    dir: &std::path::Path,
    e: &polymorph::sim::engine::Engine,
    k: u64,
) -> Result<(), String> {
    use polymorph::io::render::{RenderOptions, render_frame};
    use polymorph::io::vtk_read::{read_vtp, read_vts};
    let cells = if e.plan.mechanics {
        Some(read_vtp(&dir.join(format!("cells_{k:06}.vtp"))).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let grid = if e.plan.grid {
        Some(read_vts(&dir.join(format!("grid_{k:06}.vts"))).map_err(|e| e.to_string())?)
    } else {
        None
    };
    let d = &e.ir.domain;
    let opts = RenderOptions {
        domain: Some([d.x0, d.x1, d.y0, d.y1]),
        same_scales_for_all_frames: false,
        type_names: e.ir.cell_types.clone(),
        ..RenderOptions::default()
    };
    render_frame(
        cells.as_ref(),
        grid.as_ref(),
        &opts,
        e.time,
        &dir.join(format!("frame_{k:06}.png")),
    )
    .map_err(|e| e.to_string())
}

/// Prints a sweep error the way every command prints one and returns its exit code.
fn sweep_error(e: polymorph::sweep::Error) -> i32 {
    eprintln!("error: {e}");
    e.code
}

fn cmd_sweep(args: SweepArgs) -> i32 {
    match sweep(args) {
        Ok(code) => code,
        Err(e) => sweep_error(e),
    }
}

/// `polymorph sweep`: plans (or, with --resume, reads) the sweep, then runs it here or writes
/// its SLURM script.
fn sweep(args: SweepArgs) -> Result<i32, polymorph::sweep::Error> {
    use polymorph::sweep::{Error, folder, local, plan, slurm, spec, task};
    let usage = |m: String| Error::new(exit::USAGE, m);
    if let Some(t) = args.threads_per_run
        && !(1..=plan::MAX_THREADS_PER_RUN).contains(&t)
    {
        return Err(usage(format!(
            "--threads-per-run {t}: give 1 to {} threads",
            plan::MAX_THREADS_PER_RUN
        )));
    }
    if args.jobs == Some(0) {
        return Err(usage("--jobs must be at least 1".into()));
    }
    // Everything that goes into the script is checked before anything is written.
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
    let exe = std::env::current_exe().map_err(|e| {
        Error::new(
            exit::IO,
            format!("cannot find the polymorph binary to start runs with: {e}"),
        )
    })?;
    if args.emit.is_some() {
        slurm::plain_path(&exe, "the polymorph binary")?;
    }
    let (dir, manifest) = match &args.resume {
        Some(dir) => (dir.clone(), plan::Manifest::read(dir)?),
        None => {
            let model = args.model.clone().expect("clap requires MODEL");
            // The size is checked after each --vary, before the next one's values are made.
            let mut vary = Vec::new();
            for v in &args.vary {
                vary.push(spec::parse(v)?);
                plan::check_size(&vary, args.replicates.max(1))?;
            }
            // Its diagnostics are printed already.
            let (text, ir) = match load_model(&model, None, &args.set) {
                Ok(x) => x,
                Err(code) => return Ok(code),
            };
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
            let command = std::env::args_os()
                .map(|a| a.to_string_lossy().into_owned())
                .collect();
            let m = plan::Manifest::plan(&path, &text, &ir, &settings, command)?;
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
            (dir, m)
        }
    };
    let dir = std::path::absolute(&dir).unwrap_or(dir);
    let shown = dir.display();
    let states: Vec<task::State> = (0..manifest.runs.len())
        .map(|id| task::state(&dir, id))
        .collect();
    let running_elsewhere: Vec<usize> = (0..states.len())
        .filter(|&id| states[id] == task::State::Running)
        .collect();
    let todo: Vec<usize> = (0..states.len())
        .filter(|&id| !matches!(states[id], task::State::Finished | task::State::Running))
        .collect();
    let total = manifest.runs.len();
    if args.resume.is_some() {
        eprintln!(
            "resuming the sweep in {shown}: {} of {total} runs finished, {} to run",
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
    let threads = args.threads_per_run.unwrap_or(manifest.threads_per_run);
    if let Some(opts) = slurm_opts {
        let opts = slurm::Options { threads, ..opts };
        if todo.is_empty() {
            eprintln!("every run is finished or running: no script written");
            return Ok(exit::OK);
        }
        let text = slurm::script(&dir, &exe, &manifest, &todo, &opts)?;
        let logs = dir.join(plan::LOGS);
        std::fs::create_dir_all(&logs)
            .map_err(|e| Error::new(exit::IO, format!("cannot make {}: {e}", logs.display())))?;
        let path = dir.join(slurm::SCRIPT);
        polymorph::sim::output::write_atomically(&path, text.as_bytes())
            .map_err(|e| Error::new(exit::IO, format!("cannot write {}: {e}", path.display())))?;
        if let Some(w) = slurm::array_size_warning(&todo) {
            eprintln!("{w}");
        }
        eprintln!(
            "{}: {} array task{} of {total} runs; submit with `sbatch {}`, then `polymorph collect {shown}`",
            path.display(),
            todo.len(),
            if todo.len() == 1 { "" } else { "s" },
            path.display()
        );
        return Ok(exit::OK);
    }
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
        exe,
    };
    let outcome = local::run(&dir, &manifest, &todo, &opts);
    let finished = (0..total)
        .filter(|&id| task::state(&dir, id) == task::State::Finished)
        .count();
    eprintln!(
        "{total} runs: {finished} finished, {} failed this time; `polymorph collect {shown}` makes the table",
        outcome.failed.len()
    );
    match outcome.failed.first() {
        None => Ok(exit::OK),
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
            Ok(code.clamp(1, 255))
        }
    }
}

fn cmd_sweep_task(args: SweepTaskArgs) -> i32 {
    use polymorph::sweep::task::{self, Action};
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

fn cmd_collect(args: CollectArgs) -> i32 {
    use polymorph::sweep::collect;
    let table = match collect::collect(&args.dir, args.frames) {
        Ok(t) => t,
        Err(e) => return sweep_error(e),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        args.dir.join(if args.frames {
            collect::FRAMES_TABLE
        } else {
            collect::TABLE
        })
    });
    if let Err(e) = collect::write(&out, &table.csv) {
        return sweep_error(e);
    }
    for w in &table.warnings {
        eprintln!("{w}");
    }
    eprintln!("{}", collect::progress(&args.dir, &table.states));
    if out != std::path::Path::new("-") {
        let rows = table.csv.lines().count().saturating_sub(1);
        eprintln!("{rows} rows in {}", out.display());
    }
    exit::OK
}
