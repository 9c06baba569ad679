//! A whole run: frames, checkpoints and the manifest around the engine's steps.

use super::checkpoint;
use super::engine::Engine;
use super::error::NumericalFailure;
use super::numbers::readable;
use super::output::{RunFolder, write_atomically};
use std::io;
use std::time::Instant;

pub use super::request::Request;

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("numerical failure: {0}")]
    Numerical(#[from] NumericalFailure),
    #[error("cannot write the run's output: {0}")]
    Io(#[from] io::Error),
    /// A step panicked: a defect of PolyMorph, recorded before the program ends.
    #[error("internal error: {0}")]
    Internal(String),
}

impl RunError {
    /// The exit code of a run that stopped this way (see [`crate::exit`]).
    pub fn exit_code(&self) -> i32 {
        match self {
            RunError::Numerical(_) => crate::exit::NUMERICAL,
            RunError::Io(_) => crate::exit::IO,
            RunError::Internal(_) => INTERNAL_EXIT,
        }
    }

    /// What `run.json` says after `failed: `.
    pub fn reason(&self) -> String {
        match self {
            RunError::Numerical(e) => e.to_string(),
            e => e.to_string(),
        }
    }
}

/// The exit code of a panic (Rust's own), which a run records before it ends.
pub const INTERNAL_EXIT: i32 = 101;

/// Called after every frame is written: (engine, frame index); an error stops the run.
pub type Progress<'a> = &'a mut dyn FnMut(&Engine, u64) -> io::Result<()>;

/// A run's state in `run.json`: `status` and `exit_code`.
#[derive(Debug, Clone, PartialEq)]
pub enum Status {
    Running,
    Finished,
    /// Stopped: why, and the exit code.
    Failed(String, i32),
}

/// Steps `engine` to the end, writing frames `first_frame..` into `folder`. Whatever stops
/// it (a numerical failure, a file that cannot be written, a panic) is recorded in
/// `run.json` as `failed: ...` with its exit code, as far as the disk still allows.
pub fn run(
    engine: &mut Engine,
    folder: &mut RunFolder,
    request: &Request,
    first_frame: u64,
    progress: Progress,
) -> Result<(), RunError> {
    let started = Instant::now();
    let run_json = folder.dir.join("run.json");
    let manifest = |engine: &Engine, status: &Status| -> io::Result<()> {
        let json = manifest(engine, request, status, started.elapsed().as_secs_f64());
        let text = serde_json::to_string_pretty(&json).expect("manifest serialises");
        write_atomically(&run_json, text.as_bytes())
    };
    let body = std::panic::AssertUnwindSafe(|| {
        steps(engine, folder, request, first_frame, progress, &manifest)
    });
    let result = std::panic::catch_unwind(body).unwrap_or_else(|p| {
        let what = p
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| p.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        Err(RunError::Internal(what))
    });
    if let Err(e) = &result {
        let status = Status::Failed(e.reason(), e.exit_code());
        if manifest(engine, &status).is_err() {
            // A full disk may have no room for the temporary copy: the file itself, in place.
            let json = manifest_json(engine, request, &status, started);
            let _ = std::fs::write(&run_json, json.as_bytes());
        }
    }
    result
}

fn manifest_json(engine: &Engine, request: &Request, status: &Status, started: Instant) -> String {
    let json = manifest(engine, request, status, started.elapsed().as_secs_f64());
    serde_json::to_string_pretty(&json).expect("manifest serialises")
}

/// The steps and frames of [`run`], `manifest` writing `run.json`.
fn steps(
    engine: &mut Engine,
    folder: &mut RunFolder,
    request: &Request,
    first_frame: u64,
    progress: Progress,
    manifest: &dyn Fn(&Engine, &Status) -> io::Result<()>,
) -> Result<(), RunError> {
    let every = engine.ir.time.every;
    let steps = engine.total_steps();
    manifest(engine, &Status::Running)?;
    if first_frame == 0 {
        engine.check_initial()?;
        frame(engine, folder, request, 0)?;
        progress(engine, 0)?;
    }
    while engine.step < steps {
        engine.advance()?;
        if engine.step.is_multiple_of(every) {
            let k = engine.step / every;
            engine.check_shapes()?;
            frame(engine, folder, request, k)?;
            manifest(engine, &Status::Running)?;
            progress(engine, k)?;
        }
    }
    let clock = Instant::now();
    folder.write_final(engine)?;
    engine.timers.output += clock.elapsed();
    manifest(engine, &Status::Finished)?;
    Ok(())
}

fn frame(engine: &mut Engine, folder: &mut RunFolder, request: &Request, k: u64) -> io::Result<()> {
    let clock = Instant::now();
    folder.write_frame(engine, k)?;
    let path = folder.dir.join("checkpoint.bin");
    checkpoint::write(&path, engine, k, request)?;
    engine.timers.output += clock.elapsed();
    Ok(())
}

/// The contents of `run.json`.
pub fn manifest(
    engine: &Engine,
    request: &Request,
    status: &Status,
    wall: f64,
) -> serde_json::Value {
    let (status, exit_code) = match status {
        Status::Running => ("running".to_string(), None),
        Status::Finished => ("finished".to_string(), Some(crate::exit::OK)),
        Status::Failed(why, code) => (format!("failed: {why}"), Some(*code)),
    };
    let ir = &engine.ir;
    // At the start (the model's values after --set), and now (after any event's set).
    let params: serde_json::Map<String, serde_json::Value> = ir
        .params
        .iter()
        .map(|p| (p.name.clone(), serde_json::json!(p.value)))
        .collect();
    let params_now: serde_json::Map<String, serde_json::Value> = ir
        .params
        .iter()
        .zip(&engine.params)
        .map(|(p, v)| (p.name.clone(), serde_json::json!(v)))
        .collect();
    let timings: serde_json::Map<String, serde_json::Value> = engine
        .timers
        .entries()
        .iter()
        .map(|(n, d)| (n.to_string(), serde_json::json!(d.as_secs_f64())))
        .collect();
    serde_json::json!({
        "polymorph": env!("CARGO_PKG_VERSION"),
        "status": status,
        "exit_code": exit_code,
        "model": { "name": ir.name, "path": request.model_path, "hash": request.model_hash },
        "seed": request.seed,
        "threads": rayon::current_num_threads(),
        "jit": engine.uses_jit(),
        "time": { "dt": ir.time.dt, "end": ir.time.end, "steps": ir.time.steps,
                  "frames": ir.time.frames, "every": ir.time.every },
        "params": params,
        "params_now": params_now,
        "cell_types": ir.cell_types,
        "cell_type_colours": ir.cell_type_colours.iter()
            .map(|c| c.map(crate::text::colour_hex)).collect::<Vec<_>>(),
        "plan": engine.plan.effects,
        "counters": engine.counters,
        "step": engine.step,
        "t": engine.time,
        "cells": engine.tissue.cell_count(),
        "wall_seconds": wall,
        "stage_seconds": timings,
        "request": request,
    })
}

/// The most steps a run may take (as the model's `time` block allows).
pub const MAX_STEPS: f64 = 1e15;

/// Why `--end` or `--frames` cannot apply to the model's time settings.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimeError {
    #[error("--end {end}: the end time must be a positive number")]
    NotPositive { end: f64 },
    #[error("--end {end} is not a whole number of time steps (dt = {dt})")]
    NotWholeSteps { end: f64, dt: f64 },
    #[error(
        "--end {end} is {} time steps of dt = {dt}, more than the {MAX_STEPS:e} a run may take",
        readable(*steps)
    )]
    TooManySteps { end: f64, steps: f64, dt: f64 },
    /// No divisor of the step count near steps / frames (a prime count, say): the frame
    /// spacing `every` would give far more frames than asked for.
    #[error(
        "--end {end} is {steps} steps, which cannot be cut into about {asked} whole frames (the nearest is {} frames of {every} steps)",
        steps / every
    )]
    NoFrameSpacing {
        end: f64,
        steps: u64,
        asked: u64,
        every: u64,
    },
    #[error("--frames {frames} does not divide the {steps} steps into whole frames")]
    FramesDoNotDivide { frames: u64, steps: u64 },
}

/// Applies `--end` and `--frames` to the model's time settings; the frame spacing must stay a
/// whole number of steps.
pub fn apply_time(
    time: &mut crate::ir::model::Time,
    end: Option<f64>,
    frames: Option<u64>,
) -> Result<(), TimeError> {
    if let Some(end) = end {
        if !(end.is_finite() && end > 0.0) {
            return Err(TimeError::NotPositive { end });
        }
        let steps = (end / time.dt).round();
        if steps < 1.0 || ((steps * time.dt - end) / end).abs() > 1e-9 {
            return Err(TimeError::NotWholeSteps { end, dt: time.dt });
        }
        if steps > MAX_STEPS {
            return Err(TimeError::TooManySteps {
                end,
                steps,
                dt: time.dt,
            });
        }
        time.steps = steps as u64;
        time.end = end;
        if frames.is_none() {
            // Keep the frame spacing; the last frame is at the end.
            if !time.steps.is_multiple_of(time.every) {
                let asked = time.frames.max(1);
                let target = time.steps.div_ceil(asked).max(1);
                let every = crate::ir::model::largest_divisor_at_most(time.steps, target);
                // A step count with no divisor near steps / frames (a prime one, say) would
                // give a frame every few steps: let the user choose.
                if time.steps / every > 10 * asked {
                    return Err(TimeError::NoFrameSpacing {
                        end,
                        steps: time.steps,
                        asked,
                        every,
                    });
                }
                time.every = every;
            }
            time.frames = time.steps / time.every;
        }
    }
    if let Some(frames) = frames {
        if frames == 0 || !time.steps.is_multiple_of(frames) {
            return Err(TimeError::FramesDoNotDivide {
                frames,
                steps: time.steps,
            });
        }
        time.frames = frames;
        time.every = time.steps / frames;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ir::model::Time;

    fn time() -> Time {
        Time {
            dt: 1e-4,
            end: 1.0,
            steps: 10_000,
            frames: 100,
            every: 100,
        }
    }

    #[test]
    fn an_end_beyond_the_step_limit_is_refused() {
        let mut t = time();
        let e = apply_time(&mut t, Some(1e13), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("1e17 time steps") && e.contains("1e15"), "{e}");
        assert_eq!(t, time(), "nothing changed");
    }

    #[test]
    fn a_new_end_keeps_about_the_frames_asked_for_or_says_why_not() {
        // 30,000 steps: the spacing of 100 steps still divides them, 300 frames.
        let mut t = time();
        apply_time(&mut t, Some(3.0), None).unwrap();
        assert_eq!((t.steps, t.every, t.frames), (30_000, 100, 300));
        // 30,020 steps (2^2 x 5 x 19 x 79): the largest divisor at most 30,020 / 100 is 190,
        // 158 frames.
        let mut t = time();
        apply_time(&mut t, Some(3.002), None).unwrap();
        assert_eq!((t.steps, t.every, t.frames), (30_020, 190, 158));
        // 30,010 steps (2 x 5 x 3001): at most 10 steps a frame, 3,001 frames, more than ten
        // times the 100 asked for: refused.
        let mut t = time();
        let e = apply_time(&mut t, Some(3.001), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("3001 frames of 10 steps"), "{e}");
        // 999,999,999,989 steps is prime: refused at once (trial division up to its square
        // root, not a count down from steps / 100).
        let mut t = time();
        let e = apply_time(&mut t, Some(99_999_999.998_9), None)
            .unwrap_err()
            .to_string();
        assert!(e.contains("999999999989 frames of 1 steps"), "{e}");
        use crate::ir::model::largest_divisor_at_most as divisor;
        assert_eq!(
            (divisor(30_010, 301), divisor(100, 30), divisor(7, 100)),
            (10, 25, 7)
        );
    }
}
