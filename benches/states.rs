//! Cell dynamics: a 4-state gene network (a repressilator-like loop with a read-out of a
//! morphogen) in 10,000 cells, one integrator step of all cells at a time.
//!
//! cargo bench --bench states
//!
//! Group `cell_step`, throughput in cell-steps (divide by 4 for the cost per state):
//! - `jit/euler`, `jit/rk4`, `jit/rosenbrock`: the model's compiled rates (and Jacobian);
//! - `interp/euler`: the reference interpreter, for scale;
//! - `rust/euler`, `rust/rk4`: the same rates written by hand in Rust, through the same
//!   integrator. The JIT's target is within 1.5x of these; RK4 about 4x Euler (four rate
//!   evaluations per step).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use polymorph::dynamics::step::{Stepper, System};
use polymorph::ir::expr::{CellAttr, CellRef, Input};
use polymorph::ir::model::{CellMethod, Choice, ModelIr};
use polymorph::lang::check::{Options, check_source};
use polymorph::sim::exec::Kernels;
use polymorph::sim::states::CellSystem;
use std::hint::black_box;
use std::path::Path;

const N: usize = 10_000;
const H: f64 = 1e-3;

const MODEL: &str = "
model network4
time { dt = 1e-3; end = 1 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { hexagonal(rows: 1, cols: 1, size: 1) }
species m { diffusivity = 1; reaction = -m }
param n = 3
state a { initial = 1; rate = 2 / (1 + c^n) - 0.5 * a + 0.1 * m }
state b { initial = 0.5; rate = 2 / (1 + a^n) - 0.5 * b }
state c { initial = 0.2; rate = 2 / (1 + b^n) - 0.5 * c }
state r { initial = 0; rate = a * m / (1 + a * m) - 0.1 * r }
";

/// The model with `cell_method` (the Jacobian kernel is compiled only for the stiff method).
fn model(method: CellMethod) -> ModelIr {
    let source = format!("{MODEL}numerics {{ cell_method = {} }}\n", method.word());
    check_source(&source, Path::new("network4.pm"), &Options::default())
        .ir
        .expect("the model checks")
}

/// The morphogen each cell reads, varying over the cells.
fn morphogen(p: usize) -> f64 {
    (p % 100) as f64 * 0.01
}

fn frozen(input: Input) -> Vec<f64> {
    match input {
        Input::Species(_) | Input::Cell(CellRef::This, CellAttr::Species(_)) => {
            (0..N).map(morphogen).collect()
        }
        Input::Cell(CellRef::This, CellAttr::Area) => vec![1.0; N],
        other => panic!("the bench model does not read {other:?}"),
    }
}

fn initial() -> Vec<f64> {
    let mut y = vec![0.0; 4 * N];
    for p in 0..N {
        y[p] = 1.0 + 0.001 * (p % 7) as f64;
        y[N + p] = 0.5;
        y[2 * N + p] = 0.2;
    }
    y
}

/// The same network by hand: what the JIT's code is measured against.
struct ByHand {
    m: Vec<f64>,
}

/// `2 / (1 + x^n)` with the param n = 3, as the checker lowers it: a whole exponent up to 4
/// becomes products.
fn hill(x: f64) -> f64 {
    2.0 / (1.0 + x * x * x)
}

impl System for ByHand {
    fn states(&self) -> usize {
        4
    }
    fn cells(&self) -> usize {
        N
    }
    fn rates(&mut self, _t: f64, y: &[f64], out: &mut [f64]) {
        let (a, rest) = y.split_at(N);
        let (b, rest) = rest.split_at(N);
        let (c, r) = rest.split_at(N);
        let (da, rest) = out.split_at_mut(N);
        let (db, rest) = rest.split_at_mut(N);
        let (dc, dr) = rest.split_at_mut(N);
        for p in 0..N {
            let m = self.m[p];
            da[p] = hill(c[p]) - 0.5 * a[p] + 0.1 * m;
            db[p] = hill(a[p]) - 0.5 * b[p];
            dc[p] = hill(b[p]) - 0.5 * c[p];
            dr[p] = a[p] * m / (1.0 + a[p] * m) - 0.1 * r[p];
        }
    }
    fn jacobian(&mut self, _t: f64, _y: &[f64], _jac: &mut [f64], _dfdt: &mut [f64]) {
        unreachable!("the explicit methods need no Jacobian")
    }
}

fn step_bench(c: &mut Criterion) {
    let explicit = model(CellMethod::Euler);
    let stiff = model(CellMethod::Rosenbrock);
    let jit = Kernels::new(&explicit, true).expect("the kernels compile");
    let jit_stiff = Kernels::new(&stiff, true).expect("the kernels compile");
    let interp = Kernels::new(&explicit, false).expect("the interpreter builds");
    let mut group = c.benchmark_group("cell_step");
    group.throughput(Throughput::Elements(N as u64));
    let y0 = initial();
    let cases = [
        ("jit", CellMethod::Euler),
        ("jit", CellMethod::Rk4),
        ("jit", CellMethod::Rosenbrock),
        ("interp", CellMethod::Euler),
    ];
    for (backend, method) in cases {
        let kernels = match (backend, method) {
            ("interp", _) => &interp,
            (_, CellMethod::Rosenbrock) => &jit_stiff,
            _ => &jit,
        };
        let mut sys = CellSystem::new(kernels, 4, 0, N, &frozen);
        let mut stepper = Stepper::new();
        let mut y = y0.clone();
        group.bench_function(format!("{backend}/{}", method.word()), |bench| {
            bench.iter(|| {
                stepper
                    .step(method, &mut sys, 0.0, H, &mut y)
                    .expect("a step");
                black_box(&y);
            })
        });
    }
    for method in [CellMethod::Euler, CellMethod::Rk4] {
        let mut sys = ByHand {
            m: (0..N).map(morphogen).collect(),
        };
        let mut stepper = Stepper::new();
        let mut y = y0.clone();
        group.bench_function(format!("rust/{}", method.word()), |bench| {
            bench.iter(|| {
                stepper
                    .step(method, &mut sys, 0.0, H, &mut y)
                    .expect("a step");
                black_box(&y);
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30);
    targets = step_bench
}
criterion_main!(benches);
