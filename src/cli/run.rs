//! `polymorph run`: a model's run into an output folder (frames, summary, checkpoints), or
//! with `--resume DIR` the continuation of one from its last checkpoint.

use super::args::{Overrides, parse_set};
use super::setup::{pool, prepare, request_for};
use crate::exit;
use crate::sim::checkpoint::{self, ReadError};
use crate::sim::engine::Engine;
use crate::sim::output::{FolderError, RunFolder};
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
    /// Start over in a folder that holds an earlier run.
    #[arg(long)]
    pub force: bool,
    /// One line per frame instead of a progress bar.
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
            Ok(r) => (r, Some(dir.clone())),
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
        pictures: !args.no_pictures,
    };
    execute(&request, &how)
}

/// The request stored in `dir/run.json`, checked against its model text's hash.
fn resumed_request(dir: &Path) -> Result<Request, i32> {
    let path = dir.join("run.json");
    let shown = (dir.display(), path.display());
    let text = std::fs::read_to_string(&path).map_err(|e| {
        eprintln!(
            "error: cannot resume {}: cannot read {}: {e}",
            shown.0, shown.1
        );
        exit::IO
    })?;
    let json: serde_json::Value = serde_json::from_str(&text).map_err(|e| {
        eprintln!(
            "error: cannot resume {}: {} is not a run manifest: {e}",
            shown.0, shown.1
        );
        exit::INVALID
    })?;
    let r = serde_json::from_value::<Request>(json["request"].clone()).map_err(|e| {
        eprintln!(
            "error: cannot resume {}: {} has no valid request: {e}",
            shown.0, shown.1
        );
        exit::INVALID
    })?;
    // The stored text is what runs: it must be the text the run started with.
    let hash = crate::hash::fnv1a64(r.model_text.as_bytes());
    if hash != r.model_hash {
        eprintln!(
            "error: cannot resume {}: {} is damaged: its model text has hash {hash}, not the stored model_hash {}",
            shown.0, shown.1, r.model_hash
        );
        eprintln!(
            "  help: the model text was changed after the run started; restore it, or run the changed model as a new run with `polymorph run MODEL -o OTHER_DIR`"
        );
        return Err(exit::INVALID);
    }
    Ok(r)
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
    /// Draw the first and last frame at the end.
    pub pictures: bool,
}

/// Runs `request` (inside the worker pool) and returns the exit code.
pub fn execute(request: &Request, how: &Execution) -> i32 {
    let mut engine = match prepare(request) {
        Ok(e) => e,
        Err(code) => return code,
    };
    let dir = how
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(&engine.ir.name));
    let opened = if how.resume {
        reopen(&dir, &mut engine, request)
    } else {
        RunFolder::create(&dir, how.force)
            .map(|f| (f, 0))
            .map_err(|e| {
                eprintln!("error: {e}");
                exit::IO
            })
    };
    let (mut folder, first) = match opened {
        Ok(x) => x,
        Err(code) => return code,
    };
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
    finished(&engine, result, how, &dir, started)
}

/// The folder of a run to resume, with the frame to continue from: the checkpoint restored
/// into `engine`.
fn reopen(dir: &Path, engine: &mut Engine, request: &Request) -> Result<(RunFolder, u64), i32> {
    let path = dir.join("checkpoint.bin");
    let r = checkpoint::read(&path, engine, &request.model_hash).map_err(|e| {
        eprintln!(
            "error: cannot resume {}: {} {e}",
            dir.display(),
            path.display()
        );
        // A file that is there but wrong is invalid input; one that cannot be read, I/O.
        if let ReadError::Io(_) = e {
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
        exit::INVALID
    })?;
    let folder = RunFolder::reopen(dir, engine, r.frame).map_err(|e| {
        eprintln!("error: cannot resume: {e}");
        let mismatch = match &e {
            FolderError::ShortSummary { .. } => true,
            FolderError::Io { source, .. } => source.kind() == std::io::ErrorKind::InvalidData,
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
        exit::INVALID
    })?;
    Ok((folder, r.frame + 1))
}

/// What a run shows as its frames are written: a progress bar on a terminal, else a line per
/// frame; with `--render`, the frame's picture.
struct Reporter<'a> {
    bar: Option<indicatif::ProgressBar>,
    frames: u64,
    start_step: u64,
    started: Instant,
    /// The folder to draw pictures in (`--render`).
    render: Option<&'a Path>,
}

impl<'a> Reporter<'a> {
    fn new(engine: &Engine, how: &Execution, dir: &'a Path, started: Instant) -> Reporter<'a> {
        let frames = engine.ir.time.frames;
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
        Reporter {
            bar,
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
            None => eprintln!("frame {k}/{}  {line}", self.frames),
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

/// What the run's end prints, and its exit code.
fn finished(
    engine: &Engine,
    result: Result<(), RunError>,
    how: &Execution,
    dir: &Path,
    started: Instant,
) -> i32 {
    match result {
        Ok(()) => {
            eprintln!(
                "{}: {} steps to t = {} in {:.2} s; output in {}",
                engine.ir.name,
                engine.step,
                engine.time,
                started.elapsed().as_secs_f64(),
                dir.display()
            );
            let removing_events = engine.ir.events.iter().any(|ev| {
                ev.actions
                    .iter()
                    .any(|a| matches!(a, crate::ir::model::Action::Remove(_)))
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
