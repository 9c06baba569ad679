//! Reaction kernels over a 1024 x 1024 node array: the JIT against the reference interpreter
//! and a hand-written Rust closure of the same reactions.
//!
//! cargo bench --bench kernels
//!
//! Groups: `reaction` (the default scene's two reactions) and `reaction_turing4` (a
//! four-species activator-inhibitor system with Hill functions), throughput per node; and
//! `jit_compile`, the Cranelift compile and link of all kernels of each bundled model (the
//! JIT issue's target: under 50 ms per model).

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use polymorph::ir::ModelIr;
use polymorph::ir::expr::{CellAttr, Input};
use polymorph::jit::codegen;
use polymorph::jit::kernel::{Interpreted, Role, Slot, SlotMut, kernel_specs};
use polymorph::lang::check::{Options, check_file, check_source};
use std::hint::black_box;
use std::path::Path;

const N: usize = 1024 * 1024;

struct Fields {
    columns: Vec<Vec<f64>>,
    outputs: Vec<Vec<f64>>,
}

/// One input column per kernel input: varying per node, or a broadcast value (uniform kinetics, t).
fn fields(ir: &ModelIr, inputs: &[Input], outputs: usize) -> (Fields, Vec<bool>) {
    let mut broadcast = Vec::new();
    let columns = inputs
        .iter()
        .enumerate()
        .map(|(k, &input)| {
            let uniform = match input {
                Input::Kinetic(j) => ir.kinetics[j as usize].is_uniform(),
                Input::Time => true,
                _ => false,
            };
            broadcast.push(uniform);
            let len = if uniform { 1 } else { N };
            (0..len)
                .map(|i| match input {
                    Input::Cell(_, CellAttr::Type) => [-1.0, -1.0, 0.0, 1.0, 2.0][i % 5],
                    Input::Kinetic(j) => {
                        ir.kinetics[j as usize].outside
                            * (1.0 + 0.1 * ((i * 7 + k) % 13) as f64 / 13.0)
                    }
                    _ => ((i * 31 + k * 17) % 1000) as f64 * 1e-3,
                })
                .collect()
        })
        .collect();
    (
        Fields {
            columns,
            outputs: vec![vec![0.0; N]; outputs],
        },
        broadcast,
    )
}

fn slots(f: &mut Fields, broadcast: &[bool]) -> (Vec<Slot>, Vec<SlotMut>) {
    let ins = f
        .columns
        .iter()
        .zip(broadcast)
        .map(|(c, &b)| {
            if b {
                Slot::broadcast(&c[0])
            } else {
                Slot::array(c)
            }
        })
        .collect();
    let outs = f.outputs.iter_mut().map(|c| SlotMut::array(c)).collect();
    (ins, outs)
}

fn bench_model(
    c: &mut Criterion,
    group: &str,
    ir: &ModelIr,
    native: &dyn Fn(&Fields, &mut [Vec<f64>]),
) {
    let compiled = codegen::compile(&ir.arena, &kernel_specs(ir)).unwrap();
    let node = compiled.kernel(Role::Node).unwrap();
    let interp = Interpreted::new(&ir.arena, node.kernel.clone());
    let (mut f, broadcast) = fields(ir, &node.kernel.inputs, node.kernel.computed.len());
    let mut g = c.benchmark_group(group);
    g.throughput(Throughput::Elements(N as u64));
    g.sample_size(10);
    g.bench_function("jit", |b| {
        b.iter(|| {
            let (ins, outs) = slots(&mut f, &broadcast);
            // Row segments of 1024 nodes: the call cost is paid per row, as the engine does.
            for row in 0..1024 {
                let ins: Vec<Slot> = ins
                    .iter()
                    .map(|s| Slot {
                        base: unsafe { s.base.offset(s.stride * 1024 * row) },
                        stride: s.stride,
                    })
                    .collect();
                let outs: Vec<SlotMut> = outs
                    .iter()
                    .map(|s| SlotMut {
                        base: unsafe { s.base.offset(s.stride * 1024 * row) },
                        stride: s.stride,
                    })
                    .collect();
                unsafe { node.run(&ins, &outs, 1024) };
            }
            black_box(&f.outputs);
        })
    });
    g.bench_function("interpreter", |b| {
        b.iter(|| {
            let (ins, outs) = slots(&mut f, &broadcast);
            unsafe { interp.run(&ins, &outs, N) };
            black_box(&f.outputs);
        })
    });
    g.bench_function("native", |b| {
        b.iter(|| {
            let mut outs = std::mem::take(&mut f.outputs);
            native(&f, &mut outs);
            f.outputs = outs;
            black_box(&f.outputs);
        })
    });
    g.finish();
}

fn default_scene(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/morphogen_growth.pm");
    let ir = check_file(&path, &Options::default())
        .unwrap()
        .1
        .ir
        .unwrap();
    let inputs = kernel_specs(&ir);
    let node = polymorph::jit::kernel::Kernel::new(&ir.arena, &inputs[0]);
    let col = |input: Input| node.inputs.iter().position(|&i| i == input).unwrap();
    let k1 = col(Input::Kinetic(0));
    let (c1, c2) = (col(Input::Species(0)), col(Input::Species(1)));
    let ty = col(Input::Cell(
        polymorph::ir::expr::CellRef::This,
        CellAttr::Type,
    ));
    // k2 and k3 are uniform: the checker folded them into the kernel as numbers.
    assert_eq!(
        node.inputs.len(),
        4,
        "k2 and k3 are not inputs: {:?}",
        node.inputs
    );
    let (k2v, k3v) = (ir.kinetics[1].outside, ir.kinetics[2].outside);
    // R1 = -k1 c1 + (type == founder) k3, R2 = -k2 c2.
    let native = move |f: &Fields, out: &mut [Vec<f64>]| {
        let (a, b) = out.split_at_mut(1);
        for (i, (r1, r2)) in a[0].iter_mut().zip(b[0].iter_mut()).enumerate() {
            let founder = if f.columns[ty][i] == 0.0 { 1.0 } else { 0.0 };
            *r1 = -f.columns[k1][i] * f.columns[c1][i] + founder * k3v;
            *r2 = -k2v * f.columns[c2][i];
        }
    };
    bench_model(c, "reaction", &ir, &native);
}

const TURING4: &str = "model turing4
time { dt = 1e-3; end = 1 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 0.5 }
kinetic k = 0.5
species a { reaction = hill(a, 0.5, 2) / (1 + b) - k * a + 0.01 }
species b { reaction = hill(a, 0.8, 3) - 0.3 * b }
species c { reaction = 2 * hill(d, 1, 4) * (1 - c) - 0.1 * c }
species d { reaction = hill(c, 0.7, 2) - d * (0.2 + 0.1 * a) }
";

fn turing4(c: &mut Criterion) {
    let ir = check_source(TURING4, Path::new("turing4.pm"), &Options::default())
        .ir
        .unwrap();
    let node = polymorph::jit::kernel::Kernel::new(&ir.arena, &kernel_specs(&ir)[0]);
    let col = |input: Input| node.inputs.iter().position(|&i| i == input).unwrap();
    let (a, b, cc, d) = (
        col(Input::Species(0)),
        col(Input::Species(1)),
        col(Input::Species(2)),
        col(Input::Species(3)),
    );
    let hill = polymorph::ir::ops::hill;
    let native = move |f: &Fields, out: &mut [Vec<f64>]| {
        let k = 0.5;
        for i in 0..N {
            let (av, bv, cv, dv) = (
                f.columns[a][i],
                f.columns[b][i],
                f.columns[cc][i],
                f.columns[d][i],
            );
            out[0][i] = hill(av, 0.5, 2.0) / (1.0 + bv) - k * av + 0.01;
            out[1][i] = hill(av, 0.8, 3.0) - 0.3 * bv;
            out[2][i] = 2.0 * hill(dv, 1.0, 4.0) * (1.0 - cv) - 0.1 * cv;
            out[3][i] = hill(cv, 0.7, 2.0) - dv * (0.2 + 0.1 * av);
        }
    };
    bench_model(c, "reaction_turing4", &ir, &native);
}

/// Compile and link every kernel of each bundled model, as `polymorph run` does once at start.
fn jit_compile(c: &mut Criterion) {
    let models = Path::new(env!("CARGO_MANIFEST_DIR")).join("models");
    let mut files: Vec<_> = std::fs::read_dir(&models)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "pm"))
        .collect();
    files.sort();
    let mut g = c.benchmark_group("jit_compile");
    g.sample_size(20);
    for file in files {
        let ir = check_file(&file, &Options::default())
            .unwrap()
            .1
            .ir
            .unwrap();
        let specs = kernel_specs(&ir);
        let name = file.file_stem().unwrap().to_string_lossy().into_owned();
        g.bench_function(name, |b| {
            b.iter(|| black_box(codegen::compile(&ir.arena, &specs).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, default_scene, turing4, jit_compile);
criterion_main!(benches);
