//! `polymorph run`: a model's run into an output folder (frames, summary, checkpoints), or
//! with `--resume DIR` the continuation of one from its last checkpoint.

use super::args::{Overrides, parse_set, parse_size};
use super::console::sayln;
use super::setup::{pool, prepare, request_for};
use crate::exit;
use crate::sim::checkpoint::{self, ReadError};
use crate::sim::engine::Engine;
use crate::sim::lock::FolderLock;
use crate::sim::numbers::tidy;
use crate::sim::output::{FolderError, Replace, RunFolder};
use crate::sim::run::{self as runner, Request, RunError};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// The model file (.pm); not with --resume.
    #[arg(required_unless_present = "resume", conflicts_with = "resume")]
    pub model: Option<PathBuf>,
    /// Output folder [default: out/<model name>/].
    #[arg(short = 'o', long = "out", value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Override a param: --set NAME=VALUE (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub set: Vec<(String, f64)>,
    /// Seed of every random stream.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Worker threads [default: all cores]; results do not depend on it.
    #[arg(long)]
    pub threads: Option<usize>,
    #[command(flatten)]
    pub overrides: Overrides,
    /// Start over in a folder that holds an earlier run (deleting only that run's files).
    #[arg(long)]
    pub force: bool,
    /// Print errors and the final line only (no progress bar, no line per frame).
    #[arg(long)]
    pub quiet: bool,
    /// Continue the run in DIR from its last checkpoint.
    #[arg(long, value_name = "DIR", conflicts_with_all = ["set", "end", "frames", "force", "seed", "no_jit", "out"])]
    pub resume: Option<PathBuf>,
    /// Print the wall time per stage at the end.
    #[arg(long)]
    pub timings: bool,
    /// Also write frame_NNNNNN.png pictures as the frames are written.
    #[arg(long)]
    pub render: bool,
    /// Refuse to start a run that needs more memory than this (e.g. 4G) [default: what the
    /// machine and the process's limits allow].
    #[arg(long, value_name = "SIZE", value_parser = parse_size)]
    pub max_memory: Option<u64>,
    /// Do not draw the first and last frame as pictures at the end.
    #[arg(long)]
    pub no_pictures: bool,
}

/// Runs `polymorph run` inside its own worker pool; returns the exit code.
pub fn run(args: &RunArgs) -> i32 {
    match pool(args.threads) {
        Ok(p) => p.install(|| run_in_pool(args)),
        Err(c) => c,
    }
}

fn run_in_pool(args: &RunArgs) -> i32 {
    // The request: from the command line, or from the folder being resumed.
    let (request, out) = match &args.resume {
        Some(dir) => match resumed_request(dir) {
            Ok((_, status)) if status == "finished" => {
                sayln!(
                    "{}: the run is finished already; nothing to do",
                    dir.display()
                );
                sayln!(
                    "  help: its files are in {}; `polymorph run MODEL -o {} --force` runs it again",
                    dir.display(),
                    dir.display()
                );
                return exit::OK;
            }
            Ok((r, _)) => (r, Some(dir.clone())),
            Err(code) => return code,
        },
        None => {
            let model = args.model.clone().expect("clap requires MODEL");
            let o = &args.overrides;
            match request_for(&model, &args.set, args.seed, o.end, o.frames, !o.no_jit) {
                Ok(r) => (r, args.out.clone()),
                Err(c) => return c,
            }
        }
    };
    let how = Execution {
        out,
        resume: args.resume.is_some(),
        force: args.force,
        quiet: args.quiet,
        timings: args.timings,
        render: args.render,
        held: false,
        max_memory: args.max_memory,
        pictures: !args.no_pictures,
    };
    execute(&request, &how)
}

/// The request stored in `dir/run.json`, checked against its model text's hash, and the
/// run's status there.
fn resumed_request(dir: &Path) -> Result<(Request, String), i32> {
    let path = dir.join("run.json");
    let shown = (dir.display(), path.display());
    let text = std::fs::read_to_string(&path).map_err(|e| {
        sayln!(
            "error: cannot resume {}: cannot read {}: {e}",
            shown.0,
            shown.1
        );
        exit::IO
    })?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        sayln!(
            "error: cannot resume {}: {} is not a run manifest: {e}",
            shown.0,
            shown.1
        );
        exit::INVALID
    })?;
    let status = json["status"].as_str().unwrap_or_default().to_string();
    let r = serde_json::from_value::<Request>(json["request"].clone()).map_err(|e| {
        sayln!(
            "error: cannot resume {}: {} has no valid request: {e}",
            shown.0,
            shown.1
        );
        exit::INVALID
    })?;
    // The stored text is what runs: it must be the text the run started with.
    let hash = crate::hash::fnv1a64(r.model_text.as_bytes());
    if hash != r.model_hash {
        sayln!(
            "error: cannot resume {}: {} is damaged: its model text has hash {hash}, not the stored model_hash {}",
            shown.0,
            shown.1,
            r.model_hash
        );
        sayln!(
            "  help: the model text was changed after the run started; restore it, or run the changed model as a new run with `polymorph run MODEL -o OTHER_DIR`"
        );
        return Err(exit::INVALID);
    }
    Ok((r, status))
}

/// How a run is executed: where, and what it prints.
#[derive(Debug, Clone, Default)]
pub struct Execution {
    /// The output folder [default: out/<model name>/].
    pub out: Option<PathBuf>,
    /// Continue from the folder's checkpoint.
    pub resume: bool,
    pub force: bool,
    pub quiet: bool,
    pub timings: bool,
    pub render: bool,
    /// The caller holds the folder's lock (a sweep task, whose `task.json` is there too).
    pub held: bool,
    /// `--max-memory`, in bytes.
    pub max_memory: Option<u64>,
    /// Draw the first and last frame at the end.
    pub pictures: bool,
}

/// Runs `request` (inside the worker pool) and returns the exit code.
pub fn execute(request: &Request, how: &Execution) -> i32 {
    let mut engine = match prepare(request, how.max_memory) {
        Ok(e) => e,
        Err(code) => return code,
    };
    let dir = how
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&engine.ir.name));
    let opened = if how.resume {
        reopen(&dir, &mut engine, request, how.held)
    } else {
        create(&dir, request, how)
    };
    let (mut folder, first) = match opened {
        Ok(x) => x,
        Err(code) => return code,
    };
    let resumed = (first > 0).then(|| (first - 1, engine.step, engine.time));
    if let Some((frame, _, t)) = resumed
        && !how.quiet
    {
        sayln!(
            "resuming {} from frame {frame} of {} at t = {}",
            dir.display(),
            engine.ir.time.frames,
            tidy(t)
        );
    }
    let started = Instant::now();
    let mut reporter = Reporter::new(&engine, how, &dir, started);
    let result = runner::run(
        &mut engine,
        &mut folder,
        request,
        first,
        &mut |e: &Engine, k: u64| reporter.frame(e, k),
    );
    reporter.finish();
    if result.is_ok() {
        note_new_extremes(&engine, &folder);
    }
    let end = End {
        request,
        dir: &dir,
        started,
        resumed,
    };
    finished(&engine, result, how, &end)
}

/// A fresh run's folder: `--force` replaces an earlier run's files, and so does a rerun into
/// the default folder of the same model file; an explicit `-o` is otherwise strict.
fn create(dir: &Path, request: &Request, how: &Execution) -> Result<(RunFolder, u64), i32> {
    let replace = if how.force {
        Replace::EarlierRun
    } else if how.out.is_none() {
        Replace::EarlierRunOf(request.model_path.clone())
    } else {
        Replace::Nothing
    };
    let created = RunFolder::create(dir, &replace, how.held).map_err(|e| {
        sayln!("error: {e}");
        exit::IO
    })?;
    if let Some(earlier) = &created.replaced
        && !how.force
        && !how.quiet
    {
        sayln!(
            "note: replacing the earlier run of this model in {} (it was {})",
            dir.display(),
            earlier.status
        );
    }
    Ok((created.folder, 0))
}

/// The folder of a run to resume, locked, with the frame to continue from: the checkpoint
/// restored into `engine`.
fn reopen(
    dir: &Path,
    engine: &mut Engine,
    request: &Request,
    held: bool,
) -> Result<(RunFolder, u64), i32> {
    let lock = if held {
        None
    } else {
        Some(FolderLock::acquire(dir).map_err(|e| {
            sayln!("error: cannot resume {}: {e}", dir.display());
            exit::IO
        })?)
    };
    let path = dir.join("checkpoint.bin");
    let r = checkpoint::read(&path, engine, request).map_err(|e| {
        sayln!(
            "error: cannot resume {}: {} {e}",
            dir.display(),
            path.display()
        );
        // A file that is there but wrong is invalid input; one that cannot be read, I/O.
        if let ReadError::Io(_) = e {
            sayln!(
                "  help: a run folder that can be resumed holds the run.json and checkpoint.bin its run wrote"
            );
            return exit::IO;
        }
        sayln!(
            "  help: the run cannot continue from this file; start it again with `polymorph run {} -o {} --force` and the --set, --seed, --end and --frames in run.json's request",
            request.model_path.display(),
            dir.display()
        );
        exit::INVALID
    })?;
    let folder = RunFolder::reopen(dir, engine, r.frame, lock).map_err(|e| {
        sayln!("error: cannot resume: {e}");
        let mismatch = match &e {
            FolderError::ShortSummary { .. } => true,
            FolderError::Io { source, .. } => source.kind() == std::io::ErrorKind::InvalidData,
            _ => false,
        };
        if !mismatch {
            return exit::IO;
        }
        sayln!(
            "  help: the folder's files do not match its checkpoint.bin; start the run again with `polymorph run {} -o {} --force`",
            request.model_path.display(),
            dir.display()
        );
        exit::INVALID
    })?;
    Ok((folder, r.frame + 1))
}

/// What a run shows as its frames are written: a progress bar on a terminal, else a line per
/// frame (a batch job's log), nothing with `--quiet`; with `--render`, the frame's picture.
struct Reporter<'a> {
    bar: Option<indicatif::ProgressBar>,
    /// A line per frame (not on a terminal, not quiet).
    lines: bool,
    frames: u64,
    start_step: u64,
    started: Instant,
    /// The folder to draw pictures in (`--render`).
    render: Option<&'a Path>,
}

impl<'a> Reporter<'a> {
    fn new(engine: &Engine, how: &Execution, dir: &'a Path, started: Instant) -> Reporter<'a> {
        let frames = engine.ir.time.frames;
        let terminal = std::io::stderr().is_terminal();
        let bar = (!how.quiet && terminal).then(|| {
            let b = indicatif::ProgressBar::new(frames);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "{bar:30} frame {pos}/{len}  {msg}  ({eta} left)",
                )
                .expect("a valid template"),
            );
            b
        });
        Reporter {
            bar,
            lines: !how.quiet && !terminal,
            frames,
            start_step: engine.step,
            started,
            render: how.render.then_some(dir),
        }
    }

    fn frame(&mut self, e: &Engine, k: u64) -> std::io::Result<()> {
        let line = super::progress::progress_line(
            e.time,
            e.tissue.cell_count(),
            e.step - self.start_step,
            self.started.elapsed(),
        );
        match &self.bar {
            Some(b) => {
                // Both, then one draw: each setter draws only when its rate limit allows, so
                // the one set second would show a frame late.
                b.set_message(line);
                b.set_position(k);
                b.force_draw();
            }
            None if self.lines => sayln!("frame {k}/{}  {line}", self.frames),
            None => {}
        }
        if let Some(dir) = self.render {
            render_written_frame(dir, e, k)?;
        }
        Ok(())
    }

    fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

/// Where a run ended up: its folder, when this part started, and for a resumed run the frame,
/// step and time it resumed from.
struct End<'a> {
    request: &'a Request,
    dir: &'a Path,
    started: Instant,
    resumed: Option<(u64, u64, f64)>,
}

/// What the run's end prints, and its exit code.
fn finished(engine: &Engine, result: Result<(), RunError>, how: &Execution, end: &End) -> i32 {
    let dir = end.dir;
    match result {
        Ok(()) => {
            let wall = end.started.elapsed().as_secs_f64();
            match end.resumed {
                Some((frame, step, t)) => sayln!(
                    "{}: resumed from frame {frame} (t = {}): {} steps to t = {} in {wall:.2} s ({} steps in all); output in {}",
                    engine.ir.name,
                    tidy(t),
                    engine.step - step,
                    tidy(engine.time),
                    engine.step,
                    dir.display()
                ),
                None => sayln!(
                    "{}: {} steps to t = {} in {wall:.2} s; output in {}",
                    engine.ir.name,
                    engine.step,
                    tidy(engine.time),
                    dir.display()
                ),
            }
            let removing_events = engine.ir.events.iter().any(|ev| {
                ev.actions
                    .iter()
                    .any(|a| matches!(a, crate::ir::model::Action::Remove(_)))
            });
            if engine.counters.removals > 0 && !removing_events {
                sayln!(
                    "note: {}",
                    crate::report::removal_note(
                        &engine.ir,
                        engine.counters.removals,
                        engine.mechanics.params.min_area
                    )
                );
            }
            if how.timings {
                for (stage, d) in engine.timers.entries() {
                    sayln!("  {stage:<10} {:>9.3} s", d.as_secs_f64());
                }
            }
            let end = super::pictures::EndOfRun {
                pictures: how.pictures,
                rendered: how.render,
                report: !how.quiet,
                timings: how.timings,
            };
            super::pictures::end_of_run(engine, dir, end);
            exit::OK
        }
        Err(RunError::Numerical(e)) => {
            sayln!("error: the run stopped: {e}");
            if let Some(cause) = e.cause() {
                if let Some(span) = cause.span {
                    let (line, column) = line_column(&end.request.model_text, span.start);
                    sayln!("  --> {}:{line}:{column}", end.request.model_path.display());
                }
                if cause.overflow {
                    sayln!(
                        "  help: the values grew until `{}` overflowed: a model that grows without bound, or an explicit step too long for it (a smaller dt or a stable scheme may help)",
                        cause.expression
                    );
                } else {
                    sayln!(
                        "  help: the model's expression has no value there, whatever the step size: guard it (a division by zero, the log or square root of a negative number)"
                    );
                }
            } else if e.step == 0 {
                sayln!(
                    "  help: the starting state is not a number there: check that value's expression (log, sqrt, division) for that place and t = 0"
                );
            } else {
                sayln!(
                    "  help: frames up to the last whole one are kept in {}; a smaller dt or a stable scheme (numerics) may help",
                    dir.display()
                );
            }
            exit::NUMERICAL
        }
        Err(e @ RunError::Io(_)) => {
            sayln!("error: cannot write the output in {}: {e}", dir.display());
            sayln!(
                "  help: run.json says why; once there is room, `polymorph run --resume {}` continues from the last whole frame",
                dir.display()
            );
            e.exit_code()
        }
        Err(e @ RunError::Internal(_)) => {
            sayln!("error: the run stopped on an {e} (a bug in PolyMorph: please report it)");
            e.exit_code()
        }
    }
}

/// A note for each advected species that left its initial range: new extremes that no
/// reaction or boundary made are central advection's oscillations.
fn note_new_extremes(engine: &Engine, folder: &RunFolder) {
    use crate::ir::model::AdvectionScheme;
    let central = engine.ir.numerics.advection == AdvectionScheme::Central;
    for x in folder.new_extremes(engine) {
        let num = crate::sim::output::number;
        let mut parts = Vec::new();
        if x.reached.0 < x.initial.0 {
            parts.push(format!(
                "went below its initial minimum {} to {}",
                num(x.initial.0),
                num(x.reached.0)
            ));
        }
        if x.reached.1 > x.initial.1 {
            parts.push(format!(
                "rose above its initial maximum {} to {}",
                num(x.initial.1),
                num(x.reached.1)
            ));
        }
        let why = if central {
            "central advection oscillates where the cell Peclet number v dx / D is above 2; `numerics { advection = van_leer }` (the default) makes no new extremes"
        } else {
            "reactions, sources and boundary values can do this; the advection scheme makes no new extremes"
        };
        sayln!(
            "note: species `{}` {} ({why})",
            x.species,
            parts.join(" and ")
        );
    }
}

/// The 1-based line and column (in characters) of byte `at` of `text`.
fn line_column(text: &str, at: usize) -> (usize, usize) {
    let mut k = at.min(text.len());
    while !text.is_char_boundary(k) {
        k -= 1;
    }
    let before = &text[..k];
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, column)
}

/// `run --render`: the frame just written, read back and drawn over the model's domain.
fn render_written_frame(dir: &Path, e: &Engine, k: u64) -> std::io::Result<()> {
    use crate::io::render::{RenderOptions, render_frame};
    use crate::io::vtk_read::{read_vtp, read_vts};
    use std::io::Error;
    let cells = if e.plan.mechanics {
        Some(read_vtp(&dir.join(format!("cells_{k:06}.vtp"))).map_err(Error::other)?)
    } else {
        None
    };
    let grid = if e.plan.grid {
        Some(read_vts(&dir.join(format!("grid_{k:06}.vts"))).map_err(Error::other)?)
    } else {
        None
    };
    let d = &e.ir.domain;
    let opts = RenderOptions {
        domain: Some([d.x0, d.x1, d.y0, d.y1]),
        same_scales_for_all_frames: false,
        type_names: e.ir.cell_types.clone(),
        type_colours: e.ir.cell_type_colours.clone(),
        title: Some(e.ir.name.clone()),
        ..RenderOptions::default()
    };
    render_frame(
        cells.as_ref(),
        grid.as_ref(),
        &opts,
        e.time,
        &dir.join(format!("frame_{k:06}.png")),
    )
    .map_err(Error::other)
}
