//! From a model file or a stored request to an engine ready to run, each step printing what
//! stops it and giving the exit code: the part that `run`, `snapshot`, `sweep` and
//! `sweep-task` share.

use super::console::{print_diagnostics, sayln};
use crate::exit;
use crate::ir::model::ModelIr;
use crate::lang::check::{self, Options};
use crate::sim::engine::{Engine, SetupError};
use crate::sim::memory::{self, Need};
use crate::sim::run::Request;
use std::path::Path;

/// Checks a model for `run`: diagnostics printed, the IR or the exit code.
pub fn load_model(
    path: &Path,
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
            sayln!(
                "error: {display} has {n} error{}",
                if n == 1 { "" } else { "s" }
            );
            Err(exit::INVALID)
        }
    }
}

/// The checked model, with the time overrides, the stability guard, the memory check (against
/// the machine, the process's limits and `max_memory`) and the engine made.
pub fn prepare(request: &Request, max_memory: Option<u64>) -> Result<Engine, i32> {
    let (source, mut ir) = load_model(
        &request.model_path,
        Some(&request.model_text),
        &request.overrides,
    )?;
    if let Err(m) = crate::sim::run::apply_time(&mut ir.time, request.end, request.frames) {
        sayln!("error: {m}");
        use crate::lang::check::suggest;
        use crate::sim::run::TimeError;
        match m {
            TimeError::NotWholeSteps { end, dt } => {
                sayln!("  help: {}", suggest::end_help(end, dt));
            }
            TimeError::FramesDoNotDivide { frames, steps } => {
                sayln!("  help: {}", suggest::frames_help(steps, frames));
            }
            _ => {}
        }
        return Err(exit::USAGE);
    }
    // An explicit scheme that would blow up, or a coefficient negative in a starting cell,
    // is refused before anything runs.
    let display = request.model_path.display().to_string();
    let assessed = crate::sim::start::assess(&ir, &source, &display, request.seed);
    if !assessed.errors.is_empty() {
        print_diagnostics(&assessed.errors, &display, &source);
        sayln!(
            "error: {display}: a coefficient is out of range in the starting cells; nothing was run"
        );
        return Err(exit::INVALID);
    }
    if !assessed.stable {
        sayln!("error: {display}: this model is numerically unstable as set up; nothing was run");
        for line in assessed.unstable_lines() {
            sayln!("  {line}");
        }
        sayln!("  help: `polymorph check {display}` shows every stability number");
        return Err(exit::INVALID);
    }
    let available = memory::available(max_memory);
    let estimate = crate::report::memory_needed(&ir);
    let need = Need {
        grid: estimate.grid as u64,
        tissue: estimate.tissue as u64,
    };
    refuse_memory(&display, memory::check(need, available))?;
    let engine = Engine::new(ir, request.seed, request.jit).map_err(|e| {
        sayln!("error: {e}");
        match e {
            SetupError::Numerical(_) => exit::NUMERICAL,
            SetupError::Memory(_) => exit::IO,
            _ => exit::INVALID,
        }
    })?;
    // The first remeshing splits every edge longer than lmax: the tissue it makes must fit.
    let need = Need {
        grid: need.grid,
        tissue: engine.remeshed_tissue_bytes(),
    };
    refuse_memory(&display, memory::check(need, available))?;
    Ok(engine)
}

/// A run that does not fit: exit 1 with the estimate and the bound.
fn refuse_memory(display: &str, r: Result<(), memory::MemoryError>) -> Result<(), i32> {
    r.map_err(|e| {
        sayln!("error: {display}: {e}; nothing was run");
        sayln!(
            "  help: a coarser grid (dx), a smaller domain or tissue, or a larger max_edge_length need less; --max-memory sets the bound yourself"
        );
        exit::INVALID
    })
}

/// A fresh request from the command line (the model file is read here).
pub fn request_for(
    model: &Path,
    set: &[(String, f64)],
    seed: u64,
    end: Option<f64>,
    frames: Option<u64>,
    jit: bool,
) -> Result<Request, i32> {
    let text = match crate::io::read_input_text(model) {
        Ok(t) => t,
        // check_file reports it in the model's terms.
        Err(_) => return Err(load_model(model, None, set).err().unwrap_or(exit::INVALID)),
    };
    Ok(Request {
        model_hash: crate::hash::fnv1a64(text.as_bytes()),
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
pub fn pool(threads: Option<usize>) -> Result<rayon::ThreadPool, i32> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        check_threads(n)?;
        b = b.num_threads(n);
    }
    b.build().map_err(|e| {
        sayln!("error: cannot start the worker threads: {e}");
        exit::USAGE
    })
}

/// A worker count a run can start: at least one, and no more than a sweep allows per run
/// (starting tens of thousands of threads takes longer than most runs).
pub fn check_threads(n: usize) -> Result<(), i32> {
    use crate::sweep::plan::MAX_THREADS_PER_RUN;
    if !(1..=MAX_THREADS_PER_RUN).contains(&n) {
        sayln!("error: --threads {n}: give 1 to {MAX_THREADS_PER_RUN} threads");
        return Err(exit::USAGE);
    }
    Ok(())
}
