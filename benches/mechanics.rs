//! One mechanics step of a relaxed, touching hexagonal sheet with the default parameters and
//! no growth (physics.md sections 2-4): the per-cell forces, the contact with its cell list,
//! the integration and the (idle) remeshing and division checks.
//!
//! cargo bench --bench mechanics
//! RAYON_NUM_THREADS=1 cargo bench --bench mechanics
//!
//! Group `mechanics`: `hex_1000` (25 x 40 cells) and `hex_10000` (100 x 100 cells), 36
//! vertices per cell (edges of 0.166, below the remeshing length lmax = 0.2). Throughput is per
//! vertex, so criterion's time per element is the time per vertex-step. Each sheet is relaxed
//! once before it is measured; the measured steps go on from there (without growth the relaxed
//! sheet stays relaxed: its vertex count changes in about 1 step in 100).
//!
//! `default_60_cells`: the mechanics stage alone (the engine's per-cell inputs from the
//! compiled rules, `Mechanics::step`, the daughters' draws) of the default scene
//! (models/morphogen_growth.pm, seed 1) from its saved 60-cell state (2,679 vertices, t = 10.6,
//! `models/morphogen_growth_60_cells.ckpt`), with the chemistry and the coupling running between
//! the steps as in `polymorph run` but not timed: the workload of the seed's "mechanics step,
//! 63-cell tissue of 2,850 vertices" figure. The state is restored every 1,000 steps, so the
//! tissue stays within a few percent of the vertex count criterion divides by.
//!
//! Edges generated just under lmax (0.199, 30 vertices per cell, as this bench had them up to
//! December 2026) are stretched past it by the adhesion, so such a sheet is never relaxed:
//! it is remeshed in most steps and its vertex count grows by 15 % over 1,000 steps, while
//! criterion divides by the count it started with.
//!
//! The sheets come from benches/support/hex_sheet.rs. The same states as `.off` files, and our
//! step timed on them, for a comparison with another program on the same machine:
//! `examples/mechanics_states.rs` (docs/performance.md, "December 18: the seed on this
//! machine").

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;

#[path = "support/default_scene.rs"]
mod support;

#[path = "support/hex_sheet.rs"]
mod hex_sheet;
use hex_sheet::{DT, no_growth, relaxed};

/// Steps of `default_60_cells` between restorations of the saved state.
const RESTORE_EVERY: u64 = 1000;

fn sheet(c: &mut Criterion, name: &str, rows: usize, cols: usize) {
    // As `polymorph run` does: the step runs inside the worker pool (RAYON_NUM_THREADS
    // threads), so its parallel stages start from a worker.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let (mut m, mut t, s, mut k) = pool.install(|| relaxed(rows, cols));
    let inputs = no_growth();
    let mut g = c.benchmark_group("mechanics");
    g.throughput(Throughput::Elements(t.vertex_count() as u64));
    g.sample_size(20);
    g.bench_function(name, |b| {
        b.iter(|| {
            let e = pool.install(|| m.step(&mut t, &inputs, DT, k as f64 * DT, &s));
            k += 1;
            black_box(e.contacts)
        })
    });
    g.finish();
}

fn hex_1000(c: &mut Criterion) {
    sheet(c, "hex_1000", 25, 40);
}

fn hex_10000(c: &mut Criterion) {
    sheet(c, "hex_10000", 100, 100);
}

fn default_60_cells(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let mut e = pool.install(support::default_scene);
    let mut g = c.benchmark_group("mechanics");
    g.throughput(Throughput::Elements(e.tissue.vertex_count() as u64));
    g.sample_size(20);
    let mut since_restore = 0;
    g.bench_function("default_60_cells", |b| {
        b.iter_custom(|iters| {
            let mut spent = Duration::ZERO;
            for _ in 0..iters {
                if since_restore == RESTORE_EVERY {
                    e = pool.install(support::default_scene);
                    since_restore = 0;
                }
                let before = e.timers.mechanics;
                pool.install(|| e.advance())
                    .expect("the default scene steps");
                spent += e.timers.mechanics - before;
                since_restore += 1;
            }
            spent
        })
    });
    g.finish();
}

criterion_group!(benches, hex_1000, hex_10000, default_60_cells);
criterion_main!(benches);
