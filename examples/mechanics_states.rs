//! The mechanics benches' states as `.off` files, and our mechanics step timed on any `.off`:
//! the PolyMorph side of a same-machine comparison with another program that reads the same
//! files (docs/performance.md, "December 18: the seed on this machine").
//!
//! cargo run --release --example mechanics_states -- export DIR
//!     DIR/hex_1000.off, DIR/hex_10000.off: the sheets of `mechanics/hex_1000` and
//!     `mechanics/hex_10000` after their 300 relaxing steps; DIR/default_60.off: the default
//!     scene's saved 60-cell state (`mechanics/default_60_cells`).
//! cargo run --release --example mechanics_states -- time FILE.off WARMUP STEPS REPEATS
//!     FILE as `tissue { load }` reads it (target areas and rest lengths from the file, at
//!     rest), default constants, no growth, no walls: WARMUP steps, then STEPS timed steps,
//!     REPEATS times from the file.
//! cargo run --release --example mechanics_states -- time default_60 WARMUP STEPS REPEATS
//!     The default scene from its saved state, the mechanics stage alone (the engine's own
//!     timer, as `mechanics/default_60_cells`), the chemistry running untimed between steps.
//!
//! Each repeat prints the wall time per vertex-step: the time over the sum of the vertex counts
//! at the start of each timed step. Threads: RAYON_NUM_THREADS.

use polymorph::io::off::{read_off, write_off_file};
use polymorph::mechanics::Tissue;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[path = "../benches/support/default_scene.rs"]
mod support;

#[path = "../benches/support/hex_sheet.rs"]
mod hex_sheet;
use hex_sheet::{DT, engine, no_growth};

const USAGE: &str = "usage: mechanics_states export DIR\n       \
                     mechanics_states time FILE.off|default_60 WARMUP STEPS REPEATS";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["export", dir] => export(Path::new(dir)),
        ["time", what, warmup, steps, repeats] => {
            match (warmup.parse(), steps.parse(), repeats.parse()) {
                (Ok(w), Ok(s), Ok(r)) if s > 0 => time(what, w, s, r),
                _ => Err(format!(
                    "WARMUP, STEPS and REPEATS are counts (STEPS > 0)\n{USAGE}"
                )),
            }
        }
        _ => Err(USAGE.to_string()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn export(dir: &Path) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create {}: {e}", dir.display()))?;
    let write = |name: &str, t: &Tissue| -> Result<(), String> {
        let path: PathBuf = dir.join(name);
        write_off_file(&t.to_off(), &path)
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        println!(
            "{}: {} cells, {} vertices",
            path.display(),
            t.cell_count(),
            t.vertex_count()
        );
        Ok(())
    };
    write("hex_1000.off", &hex_sheet::relaxed(25, 40).1)?;
    write("hex_10000.off", &hex_sheet::relaxed(100, 100).1)?;
    write("default_60.off", &support::default_scene().tissue)
}

fn time(what: &str, warmup: usize, steps: usize, repeats: usize) -> Result<(), String> {
    let pool = rayon::ThreadPoolBuilder::new()
        .build()
        .map_err(|e| e.to_string())?;
    println!("{what}: {} threads", pool.current_num_threads());
    let file = if what == "default_60" {
        None
    } else {
        let (off, _) = read_off(Path::new(what)).map_err(|e| e.to_string())?;
        Some(Tissue::from_off(&off))
    };
    for r in 0..repeats {
        let (vertex_steps, seconds, end) = match &file {
            None => {
                let mut e = pool.install(support::default_scene);
                let (mut vertex_steps, mut spent) = (0.0, Duration::ZERO);
                for k in 0..warmup + steps {
                    let (before, count) = (e.timers.mechanics, e.tissue.vertex_count());
                    pool.install(|| e.advance()).map_err(|e| e.to_string())?;
                    if k >= warmup {
                        vertex_steps += count as f64;
                        spent += e.timers.mechanics - before;
                    }
                }
                (vertex_steps, spent.as_secs_f64(), e.tissue.vertex_count())
            }
            Some(start) => {
                let mut t = start.clone();
                let (mut m, s) = engine();
                let inputs = no_growth();
                let mut step = |t: &mut Tissue, k: usize| {
                    pool.install(|| m.step(t, &inputs, DT, k as f64 * DT, &s));
                };
                for k in 0..warmup {
                    step(&mut t, k);
                }
                let mut vertex_steps = 0.0;
                let clock = Instant::now();
                for k in warmup..warmup + steps {
                    vertex_steps += t.vertex_count() as f64;
                    step(&mut t, k);
                }
                (
                    vertex_steps,
                    clock.elapsed().as_secs_f64(),
                    t.vertex_count(),
                )
            }
        };
        println!(
            "  repeat {r}: {:.1} ns per vertex-step ({steps} steps, {end} vertices at the end)",
            1e9 * seconds / vertex_steps
        );
    }
    Ok(())
}
