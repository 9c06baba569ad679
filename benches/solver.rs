//! The grid solver: one step over every node and species, against a plain copy of the same
//! arrays (the memory-bandwidth yardstick).
//!
//! cargo bench --bench solver -- --warm-up-time 1 --measurement-time 3
//!
//! Group `solver`; throughput is nodes x species, so criterion's elements/s is node-steps per
//! species per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use polymorph::chemistry::{
    BoundaryCondition, Chemistry, Grid, NodeValues, Reactions, Schemes, SpeciesInputs, StepInputs,
};
use polymorph::ir::ModelIr;
use polymorph::ir::expr::{CellAttr, CellRef, Input};
use polymorph::ir::model::{DiffusionScheme, Side};
use polymorph::jit::codegen::{self, CompiledKernel};
use polymorph::jit::kernel::{Output, Role, Slot, SlotMut, kernel_specs};
use polymorph::lang::check::{Options, check_file};
use std::hint::black_box;
use std::path::Path;

const N: usize = 1024;

/// Where a node-kernel input comes from.
enum Column {
    Species(usize),
    PerNode(Vec<f64>),
    Broadcast(f64),
    Time,
}

/// The model's node kernel as the solver's reactions: one kernel call per row.
struct Jit<'a> {
    node: &'a CompiledKernel,
    columns: Vec<Column>,
    /// For each species: its output slot, or the folded constant.
    outputs: Vec<Output>,
    nx: usize,
}

impl Reactions for Jit<'_> {
    fn rates(&self, t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        for (s, o) in self.outputs.iter().enumerate() {
            if let Output::Const(v) = o {
                out[s].fill(*v);
            }
        }
        let nx = self.nx;
        for row in 0..c[0].len() / nx {
            let at = row * nx;
            let ins: Vec<Slot> = self
                .columns
                .iter()
                .map(|col| match col {
                    Column::Species(s) => Slot::array(&c[*s][at..at + nx]),
                    Column::PerNode(v) => Slot::array(&v[first + at..first + at + nx]),
                    Column::Broadcast(v) => Slot::broadcast(v),
                    Column::Time => Slot::broadcast(&t),
                })
                .collect();
            let mut slots = vec![
                SlotMut {
                    base: std::ptr::null_mut(),
                    stride: 1
                };
                self.node.kernel.computed.len()
            ];
            for (s, o) in self.outputs.iter().enumerate() {
                if let Output::Slot(k) = o {
                    slots[*k] = SlotMut::array(&mut out[s][at..at + nx]);
                }
            }
            // SAFETY: every slot covers the nx nodes of this row.
            unsafe { self.node.run(&ins, &slots, nx) };
        }
    }
}

/// Per-node inputs of the default scene's node kernel: one founder cell of radius 1 at the
/// centre (type 0, k1 = 1.2 inside), background outside (type -1, k1 = 1).
fn jit_reactions<'a>(ir: &ModelIr, node: &'a CompiledKernel, g: &Grid) -> Jit<'a> {
    let inside: Vec<bool> = (0..g.nodes())
        .map(|p| {
            let (x, y) = (g.x(p % g.nx), g.y(p / g.nx));
            let (cx, cy) = (
                g.x0 + 0.5 * (g.nx - 1) as f64 * g.dx,
                g.y0 + 0.5 * (g.ny - 1) as f64 * g.dy,
            );
            (x - cx).powi(2) + (y - cy).powi(2) < 1.0
        })
        .collect();
    let columns = node
        .kernel
        .inputs
        .iter()
        .map(|&input| match input {
            Input::Species(s) => Column::Species(s as usize),
            Input::Time => Column::Time,
            Input::Inside => {
                Column::PerNode(inside.iter().map(|&b| f64::from(u8::from(b))).collect())
            }
            Input::Cell(CellRef::This, CellAttr::Type) => {
                Column::PerNode(inside.iter().map(|&b| if b { 0.0 } else { -1.0 }).collect())
            }
            Input::Kinetic(k) => {
                let kc = &ir.kinetics[k as usize];
                if kc.is_uniform() {
                    Column::Broadcast(kc.outside)
                } else {
                    Column::PerNode(
                        inside
                            .iter()
                            .map(|&b| if b { 1.2 * kc.outside } else { kc.outside })
                            .collect(),
                    )
                }
            }
            other => panic!("the default scene's node kernel does not read {other:?}"),
        })
        .collect();
    let outputs = ir
        .species
        .iter()
        .map(|s| node.kernel.output(&s.name).expect("one output per species"))
        .collect();
    Jit {
        node,
        columns,
        outputs,
        nx: g.nx,
    }
}

fn default_model() -> ModelIr {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/morphogen_growth.pm");
    check_file(&path, &Options::default())
        .unwrap()
        .1
        .ir
        .unwrap()
}

fn solver(c: &mut Criterion) {
    let ir = default_model();
    let compiled = codegen::compile(&ir.arena, &kernel_specs(&ir)).unwrap();
    let node = compiled.kernel(Role::Node).unwrap();

    let big = Grid::new(N, N, 0.0, 0.0, 1.0 / N as f64, 1.0 / N as f64).unwrap();
    let elements = (big.nodes() * 2) as u64;
    // D dt (1/dx^2 + 1/dy^2) = 0.4: a stable explicit step.
    let dt = 0.4 / (2.0 * (N * N) as f64);
    let setup = |scheme: DiffusionScheme| {
        let mut chem = Chemistry::new(
            big,
            Schemes {
                diffusion: scheme,
                ..Schemes::default()
            },
            2,
        );
        chem.fill(0, |x, y| (6.0 * x).sin() * (4.0 * y).cos() + 1.0);
        chem.fill(1, |x, y| x * y);
        chem
    };
    let hetero: Vec<f64> = (0..big.nodes())
        .map(|p| 0.5 + 0.5 * ((p * 2654435761) % 1000) as f64 / 1000.0)
        .collect();
    let uniform = StepInputs {
        species: vec![SpeciesInputs::uniform(1.0); 2],
        velocity: None,
    };
    let per_node = StepInputs {
        species: vec![
            SpeciesInputs {
                diffusivity: NodeValues::PerNode(&hetero),
                ..SpeciesInputs::uniform(1.0)
            };
            2
        ],
        velocity: None,
    };
    let jit_big = jit_reactions(&ir, node, &big);

    let mut g = c.benchmark_group("solver");
    g.sample_size(10);
    g.throughput(Throughput::Elements(elements));
    let mut chem = setup(DiffusionScheme::Explicit);
    g.bench_function("diffusion_1024", |b| {
        b.iter(|| chem.step(dt, &uniform, None).unwrap())
    });
    g.bench_function("diffusion_hetero_1024", |b| {
        b.iter(|| chem.step(dt, &per_node, None).unwrap())
    });
    g.bench_function("reaction_diffusion_1024", |b| {
        b.iter(|| chem.step(dt, &per_node, Some(&jit_big)).unwrap())
    });
    let mut adi = setup(DiffusionScheme::Adi);
    g.bench_function("adi_1024", |b| {
        b.iter(|| adi.step(100.0 * dt, &uniform, None).unwrap())
    });
    let src: Vec<Vec<f64>> = (0..2).map(|s| vec![s as f64 + 0.5; big.nodes()]).collect();
    let mut dst: Vec<Vec<f64>> = vec![vec![0.0; big.nodes()]; 2];
    g.bench_function("stream_copy_1024", |b| {
        b.iter(|| {
            for (d, s) in dst.iter_mut().zip(&src) {
                d.copy_from_slice(s);
            }
            black_box(&dst);
        })
    });

    // The default scene: 101 x 101 nodes, D = 32 (30 in the founder cell), c2 = 1 on the
    // west side, the model's reactions through the JIT, dt = 1e-4.
    let d = &ir.domain;
    let scene = Grid::new(d.nx, d.ny, d.x0, d.y0, d.dx, d.dy).unwrap();
    let jit_scene = jit_reactions(&ir, node, &scene);
    let d_scene: Vec<f64> = (0..scene.nodes())
        .map(|p| {
            let (x, y) = (scene.x(p % scene.nx), scene.y(p / scene.nx));
            if x * x + y * y < 1.0 { 30.0 } else { 32.0 }
        })
        .collect();
    let west = vec![1.0; scene.ny];
    let c1 = SpeciesInputs {
        diffusivity: NodeValues::PerNode(&d_scene),
        ..SpeciesInputs::uniform(32.0)
    };
    let mut c2 = c1;
    c2.boundaries[Side::West as usize] = BoundaryCondition::Dirichlet(&west);
    let scene_inputs = StepInputs {
        species: vec![c1, c2],
        velocity: None,
    };
    let mut chem = Chemistry::new(scene, Schemes::default(), 2);
    g.throughput(Throughput::Elements((scene.nodes() * 2) as u64));
    g.bench_function("reaction_diffusion_default", |b| {
        b.iter(|| {
            chem.step(ir.time.dt, &scene_inputs, Some(&jit_scene))
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, solver);
criterion_main!(benches);
