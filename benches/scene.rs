//! Whole engine steps (mechanics, scatter, chemistry, gather, rules), as `polymorph run` takes
//! them, without the output.
//!
//! cargo bench --bench scene
//! RAYON_NUM_THREADS=1 cargo bench --bench scene
//!
//! Group `scene`:
//! - `default_1000_steps`: steps 1,000 steps of the default scene (models/morphogen_growth.pm,
//!   seed 1) from its state at t = 10.6 (60 cells, 2,679 vertices), saved in
//!   `models/morphogen_growth_60_cells.ckpt` (`polymorph run models/morphogen_growth.pm
//!   --end 10.6` wrote it as the run folder's checkpoint.bin; see `support/default_scene.rs`).
//!   Each sample starts from the saved state.
//! - `hex_100k_10_steps`: 10 steps of a sheet of 100,000 hexagonal cells with the default
//!   scene's two species on a 2048 x 2048 grid (`scale::model`, also used by
//!   `cargo run --release --example scale`).
//!
//! Throughput is the vertex count, so criterion's time per element is the time of the whole
//! batch of steps per vertex: divide by the steps for the time per vertex-step.

use criterion::{BatchSize, Criterion, Throughput, criterion_group, criterion_main};
use polymorph::lang::check::{Options, check_source};
use polymorph::sim::engine::Engine;
use std::path::Path;

#[path = "../examples/scale/model.rs"]
mod scale;
#[path = "support/default_scene.rs"]
mod support;
use support::default_scene;

fn default_1000_steps(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let vertices = pool.install(default_scene).tissue.vertex_count();
    let mut g = c.benchmark_group("scene");
    g.throughput(Throughput::Elements(vertices as u64));
    g.sample_size(10);
    g.bench_function("default_1000_steps", |b| {
        b.iter_batched(
            || pool.install(default_scene),
            |mut e| {
                pool.install(|| {
                    for _ in 0..1000 {
                        e.advance().expect("the default scene steps");
                    }
                });
                e
            },
            BatchSize::PerIteration,
        )
    });
    g.finish();
}

fn hex_100k_10_steps(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let text = scale::model(316, 316, 2048);
    let checked = check_source(&text, Path::new("hex_100k.pm"), &Options::default());
    let ir = checked.ir.expect("the scale model checks");
    let mut e = pool
        .install(|| Engine::new(ir, 1, true))
        .expect("the scale model sets up");
    let mut g = c.benchmark_group("scene");
    g.throughput(Throughput::Elements(e.tissue.vertex_count() as u64));
    g.sample_size(10);
    g.bench_function("hex_100k_10_steps", |b| {
        b.iter(|| {
            pool.install(|| {
                for _ in 0..10 {
                    e.advance().expect("the scale model steps");
                }
            })
        })
    });
    g.finish();
}

criterion_group!(benches, default_1000_steps, hex_100k_10_steps);
criterion_main!(benches);
