//! The tissue-grid coupling (physics.md section 6): scatter (every node's parent cell by
//! scanline rasterisation) and gather (per-cell means of a field and its gradient).
//!
//! cargo bench --bench coupling -- --warm-up-time 1 --measurement-time 3
//! RAYON_NUM_THREADS=1 cargo bench --bench coupling -- --warm-up-time 1 --measurement-time 3
//!
//! Group `coupling`, throughput = grid nodes inside the tissue's bounding box (criterion's
//! time per element is the time per such node):
//! - `scatter_default`: a 60-cell hexagonal patch (6 x 10 cells of circumradius 1, 30
//!   vertices each) around (15, 15) on the default scene's 101 x 101 grid over 30 x 30
//!   (dx = 0.3);
//! - `scatter_hex_10000`: a 100 x 100 hexagonal sheet on a 1024 x 1024 grid covering it;
//! - `gather_hex_10000`: the same, gathering one field with its gradient.
//!
//! Group `velocity`, the advection velocity on the default scene's grid around the 60-cell
//! patch, vertices moving radially outward (throughput = every grid node), each call inside
//! the worker pool as in `polymorph run`:
//! - `zero`, `bilinear`, `idw_default`: one call with each exterior rule; `idw_default` has
//!   the default cutoff, 4 sqrt(mean target area).
//!
//! Each scatter clears the nodes the last one marked and rasterises every cell again, as a
//! simulation step does (the tissue moves every step).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use polymorph::coupling::{Coupling, Exterior, GridGeometry};
use polymorph::mechanics::Tissue;
use std::hint::black_box;

fn nodes_in_bbox(g: &GridGeometry, t: &Tissue) -> u64 {
    let fold = |v: &[f64]| {
        v.iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)))
    };
    let ((x0, x1), (y0, y1)) = (fold(&t.x), fold(&t.y));
    let cols = (0..g.nx)
        .filter(|&i| (x0..=x1).contains(&g.node_x(i)))
        .count();
    let rows = (0..g.ny)
        .filter(|&j| (y0..=y1).contains(&g.node_y(j)))
        .count();
    (cols * rows) as u64
}

fn default_scene() -> (GridGeometry, Tissue) {
    let g = GridGeometry::new(101, 101, 0.0, 0.0, 0.3, 0.3).unwrap();
    let t = Tissue::hexagonal(6, 10, 1.0, 15.0, 15.0, 0.01, 0.2);
    (g, t)
}

fn hex_10000() -> (GridGeometry, Tissue) {
    let t = Tissue::hexagonal(100, 100, 1.0, 0.0, 0.0, 0.01, 0.2);
    let fold = |v: &[f64]| {
        v.iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &x| (a.min(x), b.max(x)))
    };
    let ((x0, x1), (y0, y1)) = (fold(&t.x), fold(&t.y));
    // A square grid a little larger than the sheet.
    let d = 1.01 * (x1 - x0).max(y1 - y0) / 1023.0;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let g = GridGeometry::new(1024, 1024, cx - 511.5 * d, cy - 511.5 * d, d, d).unwrap();
    (g, t)
}

fn scatter(c: &mut Criterion, name: &str, (g, t): (GridGeometry, Tissue)) {
    let mut cp = Coupling::new(g).unwrap();
    let mut group = c.benchmark_group("coupling");
    group.throughput(Throughput::Elements(nodes_in_bbox(&g, &t)));
    group.bench_function(name, |b| {
        b.iter(|| {
            cp.scatter(black_box(&t)).unwrap();
            black_box(cp.parent()[g.len() / 2])
        })
    });
    group.finish();
}

fn scatter_default(c: &mut Criterion) {
    scatter(c, "scatter_default", default_scene());
}

fn scatter_hex_10000(c: &mut Criterion) {
    scatter(c, "scatter_hex_10000", hex_10000());
}

fn gather_hex_10000(c: &mut Criterion) {
    let (g, t) = hex_10000();
    let mut cp = Coupling::new(g).unwrap();
    cp.scatter(&t).unwrap();
    let field: Vec<f64> = (0..g.len()).map(|k| (k as f64 * 1e-3).sin()).collect();
    let n = t.cell_count();
    let (mut m, mut gx, mut gy) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut group = c.benchmark_group("coupling");
    group.throughput(Throughput::Elements(nodes_in_bbox(&g, &t)));
    group.bench_function("gather_hex_10000", |b| {
        b.iter(|| {
            cp.gather(&t, black_box(&field), &mut m, Some((&mut gx, &mut gy)))
                .unwrap();
            black_box(m[n / 2])
        })
    });
    group.finish();
}

fn velocity_default(c: &mut Criterion) {
    let (g, mut t) = default_scene();
    for k in 0..t.vertex_count() {
        t.vx[k] = 0.1 * (t.x[k] - 15.0);
        t.vy[k] = 0.1 * (t.y[k] - 15.0);
    }
    let mut cp = Coupling::new(g).unwrap();
    cp.scatter(&t).unwrap();
    let (mut vx, mut vy) = (vec![0.0; g.len()], vec![0.0; g.len()]);
    // As `polymorph run` does: the call starts on a worker of the pool (RAYON_NUM_THREADS
    // threads), so its parallel loops do not each hand work over from the bench's thread.
    let pool = rayon::ThreadPoolBuilder::new().build().unwrap();
    let mut group = c.benchmark_group("velocity");
    group.throughput(Throughput::Elements(g.len() as u64));
    for (name, exterior) in [
        ("zero", Exterior::Zero),
        ("bilinear", Exterior::Bilinear),
        ("idw_default", Exterior::idw_default(&t).unwrap()),
    ] {
        group.bench_function(name, |b| {
            b.iter(|| {
                pool.install(|| {
                    cp.velocity(&t, black_box(exterior), &mut vx, &mut vy)
                        .unwrap()
                });
                black_box(vx[g.len() / 2])
            })
        });
    }
    group.finish();
}

criterion_group!(
    benches,
    scatter_default,
    scatter_hex_10000,
    gather_hex_10000,
    velocity_default
);
criterion_main!(benches);
