//! The engine's grid side: the chemistry solver's fields and inputs, the coupling to the
//! tissue (scatter, velocity, gather), and the node, initial and boundary kernels that feed
//! them. Only what the plan enables is allocated or computed.

use super::cells::Layout;
use super::error::{Culprit, GridNode, StageError};
use super::exec::{KernelRef, Kernels};
use super::plan::Plan;
use crate::chemistry::{
    BoundaryCondition, Chemistry, Grid, NodeValues, Reactions, Schemes, SpeciesInputs, StepInputs,
    Velocity,
};
use crate::coupling::{Coupling, CouplingError, Exterior, GridGeometry};
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::{Boundary, CellValue, ModelIr, ReactionScheme, Side, VelocityOutside};
use crate::jit::call::Arg;
use crate::jit::kernel::{Output, Role};
use crate::mechanics::Tissue;
use rayon::prelude::*;
use std::sync::Mutex;

/// Per-node arrays a kernel may read, filled by the scatter (or constant without a tissue).
#[derive(Debug, Clone, Default)]
pub struct NodeArrays {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// 1 inside a cell, 0 outside (only if read).
    pub inside: Option<Vec<f64>>,
    /// Per kinetic coefficient, when it differs between cells and background.
    pub kinetic: Vec<Option<Vec<f64>>>,
    /// Per species, when its diffusivity differs between cells and background.
    pub diffusivity: Vec<Option<Vec<f64>>>,
    /// The parent cell's attributes read at nodes (`cell.type` is -1 outside cells).
    pub cell: Vec<(CellAttr, Vec<f64>)>,
    /// Per species (exponential scheme only): the linear decay rate -dR/dc.
    pub decay: Vec<Option<Vec<f64>>>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
}

/// Boundary values per species and side (Dirichlet values or Neumann derivatives).
type SideValues = Vec<[Option<Vec<f64>>; 4]>;

/// The nodes of the four sides, one side after the other (west, east, south, north): where
/// the boundary kernel is evaluated.
#[derive(Debug, Clone, Default)]
struct SideNodes {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Side k's nodes are `start[k] .. start[k + 1]`.
    start: [usize; 5],
}

impl SideNodes {
    fn new(g: &Grid) -> SideNodes {
        let mut s = SideNodes::default();
        for (k, side) in Side::ALL.iter().enumerate() {
            s.start[k] = s.x.len();
            for m in 0..g.side_len(*side) {
                let (i, j) = match side {
                    Side::West => (0, m),
                    Side::East => (g.nx - 1, m),
                    Side::South => (m, 0),
                    Side::North => (m, g.ny - 1),
                };
                s.x.push(g.x(i));
                s.y.push(g.y(j));
            }
        }
        s.start[4] = s.x.len();
        s
    }
}

pub struct GridState {
    pub chem: Chemistry,
    pub coupling: Option<Coupling>,
    pub nodes: NodeArrays,
    sides: SideValues,
    /// The side values at the end of a chemistry step whose values change (see `chemistry`).
    sides_end: SideValues,
    side_nodes: SideNodes,
    /// Whether the boundary values change with time or params (else computed once).
    sides_vary: bool,
    /// Chemistry steps per mechanics step (>= 1), or mechanics steps per chemistry step.
    pub substeps: usize,
    pub every: u64,
    pub chem_dt: f64,
    exterior: Exterior,
    /// The largest coefficients the model can produce, per species (for the guard).
    model_bounds: Vec<crate::chemistry::SpeciesBounds>,
}

/// The solver's grid and the coupling's geometry of the model's domain.
pub fn geometry(ir: &ModelIr) -> (Grid, GridGeometry) {
    let d = &ir.domain;
    let g = Grid {
        nx: d.nx,
        ny: d.ny,
        x0: d.x0,
        y0: d.y0,
        dx: d.dx,
        dy: d.dy,
    };
    let geom = GridGeometry {
        nx: d.nx,
        ny: d.ny,
        x0: d.x0,
        y0: d.y0,
        dx: d.dx,
        dy: d.dy,
    };
    (g, geom)
}

/// Which `cell.` attributes the node and initial kernels read.
fn node_cell_attrs(kernels: &Kernels) -> Vec<CellAttr> {
    let mut out = Vec::new();
    for role in [Role::Node, Role::Initial] {
        if let Some(k) = kernels.get(role) {
            for i in &k.kernel.inputs {
                if let Input::Cell(CellRef::This, a) = i
                    && !out.contains(a)
                {
                    out.push(*a);
                }
            }
        }
    }
    out
}

fn reads(kernels: &Kernels, input: Input) -> bool {
    [Role::Node, Role::Initial].iter().any(|&r| {
        kernels
            .get(r)
            .is_some_and(|k| k.kernel.inputs.contains(&input))
    })
}

impl GridState {
    pub fn new(ir: &ModelIr, plan: &Plan, kernels: &Kernels) -> Result<GridState, CouplingError> {
        let (grid, geom) = geometry(ir);
        let n = grid.nodes();
        let chem = Chemistry::new(grid, Schemes::from_numerics(&ir.numerics), ir.species.len());
        let coupling = if plan.scatter {
            Some(Coupling::new(geom)?)
        } else {
            None
        };
        let mut nodes = NodeArrays {
            x: (0..n).map(|p| grid.x(p % grid.nx)).collect(),
            y: (0..n).map(|p| grid.y(p / grid.nx)).collect(),
            ..Default::default()
        };
        if reads(kernels, Input::Inside) {
            nodes.inside = Some(vec![0.0; n]);
        }
        nodes.kinetic = ir
            .kinetics
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let shown = ir.output.grid.contains(&k.name);
                (!k.is_uniform() && (shown || reads(kernels, Input::Kinetic(i as u32))))
                    .then(|| vec![k.outside; n])
            })
            .collect();
        nodes.diffusivity = ir
            .species
            .iter()
            .map(|s| (!s.diffusivity.is_uniform()).then(|| vec![s.diffusivity.outside; n]))
            .collect();
        nodes.cell = node_cell_attrs(kernels)
            .into_iter()
            .map(|a| (a, vec![outside_value(a); n]))
            .collect();
        nodes.decay = ir
            .species
            .iter()
            .map(|_| (ir.numerics.reaction == ReactionScheme::Exponential).then(|| vec![0.0; n]))
            .collect();
        if plan.velocity {
            nodes.vx = vec![0.0; n];
            nodes.vy = vec![0.0; n];
        }
        let dt = ir.time.dt;
        let chem_dt = ir.numerics.chemistry_dt;
        let (substeps, every) = if chem_dt < dt {
            ((dt / chem_dt).round().max(1.0) as usize, 1)
        } else {
            (1, (chem_dt / dt).round().max(1.0) as u64)
        };
        let boundary = kernels.get(Role::Boundary);
        let sides_vary = boundary.as_ref().is_some_and(|k| {
            k.kernel
                .inputs
                .iter()
                .any(|i| matches!(i, Input::Time | Input::Param(_)))
        });
        let exterior = match ir.numerics.velocity_outside {
            VelocityOutside::Idw => Exterior::Idw {
                cutoff: ir.idw_radius(),
            },
            VelocityOutside::Bilinear => Exterior::Bilinear,
            VelocityOutside::Zero => Exterior::Zero,
        };
        let sides = ir
            .species
            .iter()
            .map(|s| {
                std::array::from_fn(|k| match s.boundaries[k] {
                    Boundary::ZeroFlux => None,
                    _ => Some(vec![0.0; grid.side_len(Side::ALL[k])]),
                })
            })
            .collect::<SideValues>();
        Ok(GridState {
            chem,
            coupling,
            nodes,
            sides_end: sides.clone(),
            sides,
            side_nodes: SideNodes::new(&grid),
            sides_vary,
            substeps,
            every,
            chem_dt: if chem_dt < dt {
                dt / substeps as f64
            } else {
                dt * every as f64
            },
            exterior,
            model_bounds: crate::report::species_bounds(ir),
        })
    }

    /// Scatter: each node's parent, then the per-node values the plan needs.
    pub fn scatter(
        &mut self,
        ir: &ModelIr,
        layout: &Layout,
        tissue: &Tissue,
        cell_value: &dyn Fn(CellAttr) -> Vec<f64>,
        want_velocity: bool,
    ) -> Result<(), CouplingError> {
        let Some(c) = &mut self.coupling else {
            return Ok(());
        };
        c.scatter(tissue)?;
        let nodes = &mut self.nodes;
        if let Some(inside) = &mut nodes.inside {
            c.fill_inside(inside)?;
        }
        let n_cells = tissue.cell_count();
        for (k, arr) in nodes.kinetic.iter_mut().enumerate() {
            if let Some(arr) = arr {
                let per_cell = coefficient_per_cell(ir, layout, tissue, Coef::Kinetic(k), n_cells);
                c.fill(&per_cell, ir.kinetics[k].outside, arr)?;
            }
        }
        for (s, arr) in nodes.diffusivity.iter_mut().enumerate() {
            if let Some(arr) = arr {
                let per_cell =
                    coefficient_per_cell(ir, layout, tissue, Coef::Diffusivity(s), n_cells);
                c.fill(&per_cell, ir.species[s].diffusivity.outside, arr)?;
            }
        }
        for (a, arr) in &mut nodes.cell {
            let per_cell = cell_value(*a);
            c.fill(&per_cell, outside_value(*a), arr)?;
        }
        if want_velocity {
            c.velocity(tissue, self.exterior, &mut nodes.vx, &mut nodes.vy)?;
        }
        Ok(())
    }

    /// Gather: the cells' mean concentrations and gradients into their columns.
    pub fn gather(
        &mut self,
        plan: &Plan,
        layout: &Layout,
        tissue: &mut Tissue,
    ) -> Result<(), CouplingError> {
        let Some(c) = &mut self.coupling else {
            return Ok(());
        };
        let n = tissue.cell_count();
        for (s, g) in plan.gather.iter().enumerate() {
            if !(g.value || g.gradient) {
                continue;
            }
            let mut mean = vec![0.0; n];
            let (mut gx, mut gy) = (vec![0.0; n], vec![0.0; n]);
            let grad = g.gradient.then_some((&mut gx[..], &mut gy[..]));
            c.gather(tissue, self.chem.concentration(s), &mut mean, grad)?;
            tissue.columns[layout.conc[s]] = mean;
            if g.gradient {
                tissue.columns[layout.grad_x[s]] = gx;
                tissue.columns[layout.grad_y[s]] = gy;
            }
        }
        Ok(())
    }

    /// Sets every species from the initial kernel (after the first scatter).
    pub fn initial(&mut self, kernels: &Kernels, params: &[f64]) {
        let Some(k) = kernels.get(Role::Initial) else {
            return;
        };
        let n = self.chem.grid().nodes();
        let mut outs: Vec<Vec<f64>> = vec![vec![0.0; n]; k.kernel.computed.len()];
        {
            let args = self.node_args(&k, 0.0, params, &[]);
            let mut out_arrays: Vec<&mut [f64]> = outs.iter_mut().map(|v| &mut v[..]).collect();
            k.run_par(&args, &mut out_arrays, n);
        }
        for (s, (_, o)) in k.kernel.outputs.iter().enumerate() {
            let c = self.chem.concentration_mut(s);
            match *o {
                Output::Const(v) => c.fill(v),
                Output::Slot(j) => c.copy_from_slice(&outs[j]),
            }
        }
    }

    /// The arguments of a node-scope kernel over all nodes; species from `species` (or the
    /// solver's fields when empty).
    fn node_args<'a>(
        &'a self,
        k: &KernelRef,
        t: f64,
        params: &'a [f64],
        species: &[&'a [f64]],
    ) -> Vec<Arg<'a>> {
        node_args(&self.nodes, Some(&self.chem), k, t, params, species, 0)
    }
}

/// The arguments of a node-scope kernel from node `first` on.
fn node_args<'a>(
    nodes: &'a NodeArrays,
    chem: Option<&'a Chemistry>,
    k: &KernelRef,
    t: f64,
    params: &'a [f64],
    species: &[&'a [f64]],
    first: usize,
) -> Vec<Arg<'a>> {
    {
        k.kernel
            .inputs
            .iter()
            .map(|&i| match i {
                Input::Time => Arg::Broadcast(t),
                Input::X => Arg::Array(&nodes.x[first..]),
                Input::Y => Arg::Array(&nodes.y[first..]),
                Input::Inside => {
                    Arg::Array(&nodes.inside.as_deref().expect("inside array")[first..])
                }
                Input::Param(p) => Arg::Broadcast(params[p as usize]),
                Input::Species(s) => Arg::Array(match chem {
                    Some(chem) => &chem.concentration(s as usize)[first..],
                    None => species[s as usize],
                }),
                Input::Kinetic(k) => Arg::Array(
                    &nodes.kinetic[k as usize]
                        .as_deref()
                        .expect("a non-uniform kinetic array")[first..],
                ),
                Input::Cell(CellRef::This, a) => Arg::Array(
                    &nodes
                        .cell
                        .iter()
                        .find(|(b, _)| *b == a)
                        .expect("a node cell array")
                        .1[first..],
                ),
                Input::CellCount | Input::Cell(..) => {
                    unreachable!("{i:?} in a node kernel")
                }
            })
            .collect()
    }
}

/// A value at a node outside every cell: -1 for `cell.type` and `cell.index`, else 0.
fn outside_value(a: CellAttr) -> f64 {
    match a {
        CellAttr::Type | CellAttr::Index => -1.0,
        _ => 0.0,
    }
}

enum Coef {
    Kinetic(usize),
    Diffusivity(usize),
}

/// A coefficient's value in each cell: its sampled column, its rule column, or the constant.
fn coefficient_per_cell(ir: &ModelIr, layout: &Layout, t: &Tissue, c: Coef, n: usize) -> Vec<f64> {
    let (coef, col) = match c {
        Coef::Kinetic(k) => (&ir.kinetics[k], layout.kinetic[k]),
        Coef::Diffusivity(s) => (&ir.species[s].diffusivity, layout.diffusivity[s]),
    };
    match &coef.inside {
        CellValue::Sampled(_) => match col {
            Some(col) => t.columns[col].clone(),
            None => vec![coef.outside; n],
        },
        CellValue::Expr(_) => match layout.rule(&coef.name) {
            Some(col) => t.columns[col].clone(),
            None => vec![coef.outside; n],
        },
    }
}

/// The node kernel as the solver's reaction source.
struct NodeReactions<'a> {
    k: KernelRef<'a>,
    nodes: &'a NodeArrays,
    params: &'a [f64],
    /// The earliest (time, node) where a reaction gave a value that is not a number from
    /// finite concentrations: the species and the concentrations there.
    first_bad: Mutex<Option<BadRate>>,
}

/// See [`NodeReactions::first_bad`].
#[derive(Debug, Clone)]
struct BadRate {
    t: f64,
    node: usize,
    species: usize,
    concentrations: Vec<f64>,
}

impl NodeReactions<'_> {
    /// Records the first node of `out` (rates from `c`, the block from node `first`) whose
    /// rate is not finite where every concentration is.
    fn watch(&self, t: f64, first: usize, c: &[&[f64]], out: &[&mut [f64]]) {
        if out.iter().all(|o| all_finite(o)) {
            return;
        }
        let n = c.first().map_or(0, |c| c.len());
        let bad = (0..n).find_map(|i| {
            let finite = c.iter().all(|s| s[i].is_finite());
            let species = out.iter().position(|o| !o[i].is_finite())?;
            finite.then(|| BadRate {
                t,
                node: first + i,
                species,
                concentrations: c.iter().map(|s| s[i]).collect(),
            })
        });
        if let Some(b) = bad {
            let mut slot = self.first_bad.lock().expect("no thread panics holding it");
            if slot.as_ref().is_none_or(|o| (b.t, b.node) < (o.t, o.node)) {
                *slot = Some(b);
            }
        }
    }
}

/// Whether every value is finite: x * 0 is 0 for a finite x and NaN otherwise, summed in four
/// lanes that the compiler vectorizes (the check runs on every reaction evaluation of every
/// node, so it must cost next to nothing).
fn all_finite(v: &[f64]) -> bool {
    let mut acc = [0.0f64; 4];
    let chunks = v.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..4 {
            acc[k] += c[k] * 0.0;
        }
    }
    let tail: f64 = rest.iter().map(|x| x * 0.0).sum();
    (acc[0] + acc[1] + acc[2] + acc[3] + tail) == 0.0
}

impl Reactions for NodeReactions<'_> {
    fn rates(&self, t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        let n = c.first().map_or(0, |c| c.len());
        let args = node_args(self.nodes, None, &self.k, t, self.params, c, first);
        // Species s's rates go to its output's array, or are its folded constant.
        let mut arrays: Vec<Option<&mut [f64]>> = Vec::new();
        arrays.resize_with(self.k.kernel.computed.len(), || None);
        for ((_, o), out) in self.k.kernel.outputs.iter().zip(out.iter_mut()) {
            match *o {
                Output::Const(v) => out.fill(v),
                Output::Slot(j) => arrays[j] = Some(&mut **out),
            }
        }
        let mut arrays: Vec<&mut [f64]> = arrays
            .into_iter()
            .map(|a| a.expect("a species per computed output"))
            .collect();
        self.k.run(&args, &mut arrays, n);
        self.watch(t, first, c, out);
    }
}

impl GridState {
    /// The Dirichlet values and Neumann derivatives on every side at time `t` (only the
    /// `first` time when they depend on neither time nor params).
    pub fn boundaries(
        &mut self,
        ir: &ModelIr,
        kernels: &Kernels,
        params: &[f64],
        t: f64,
        first: bool,
    ) {
        if first || self.sides_vary {
            eval_sides(&mut self.sides, &self.side_nodes, ir, kernels, params, t);
        }
    }

    /// Sets the Dirichlet sides of every field to the present side values (from the last
    /// [`GridState::boundaries`]): on the initial field, so that t = 0 shows them too.
    pub fn impose_boundaries(&mut self, ir: &ModelIr) {
        let inputs = step_inputs(ir, &self.nodes, &self.sides);
        self.chem
            .impose_dirichlet(&inputs)
            .expect("the side values fit the grid");
    }

    /// The exponential scheme's decay rates -dR/dc per node (reference interpreter).
    fn decay_rates(&mut self, ir: &ModelIr, params: &[f64], t: f64) {
        let nodes = &self.nodes;
        let chem = &self.chem;
        let n = chem.grid().nodes();
        let rates: Vec<Option<Vec<f64>>> = ir
            .species
            .iter()
            .enumerate()
            .map(|(s, sp)| {
                nodes.decay[s].as_ref()?;
                Some(
                    (0..n)
                        .into_par_iter()
                        .map(|p| {
                            let env = |i: Input| node_input(nodes, chem, params, t, p, i);
                            let (_, d) = crate::jit::interp::derivative(
                                &ir.arena,
                                sp.reaction,
                                Input::Species(s as u32),
                                &env,
                            );
                            (-d).max(0.0)
                        })
                        .collect(),
                )
            })
            .collect();
        self.nodes.decay = rates;
    }

    /// One mechanics step's worth of chemistry from `t` (several sub-steps, or one long step
    /// every few mechanics steps). Returns whether it ran.
    pub fn chemistry(
        &mut self,
        ir: &ModelIr,
        kernels: &Kernels,
        params: &[f64],
        t: f64,
        step: u64,
    ) -> Result<bool, StageError> {
        // With chemistry_dt > dt the chemistry steps at the end of every `every`-th step,
        // covering the interval just ended.
        if !step.is_multiple_of(self.every) {
            return Ok(false);
        }
        let t0 = t - self.chem_dt * self.substeps as f64;
        self.boundaries(ir, kernels, params, t0, false);
        if ir.numerics.reaction == ReactionScheme::Exponential {
            self.decay_rates(ir, params, t0);
        }
        self.chem.set_time(t0);
        let names: Vec<&str> = ir.species.iter().map(|s| s.name.as_str()).collect();
        let GridState {
            chem,
            nodes,
            sides,
            sides_end,
            side_nodes,
            sides_vary,
            substeps,
            chem_dt,
            model_bounds,
            ..
        } = self;
        let inputs = step_inputs(ir, nodes, sides);
        let interval = *chem_dt * *substeps as f64;
        // The guard: D and |v| as they are now; the decay rate as the model can produce it
        // (the explicit reaction step never sees a decay array).
        let mut bounds = chem.bounds(&names, &inputs);
        for (b, m) in bounds.iter_mut().zip(model_bounds.iter()) {
            b.decay_max = b.decay_max.max(m.decay_max);
        }
        let sch = chem.schemes();
        let sub = crate::chemistry::stability::check(
            chem.grid(),
            sch.diffusion,
            sch.advection,
            sch.reaction,
            ir.numerics.substep,
            *chem_dt,
            &bounds,
        )
        .map_err(StageError::Unstable)?;
        let node_reactions = kernels.get(Role::Node).map(|k| NodeReactions {
            k,
            nodes,
            params,
            first_bad: Mutex::new(None),
        });
        let reactions = node_reactions.as_ref().map(|r| r as &dyn Reactions);
        let n = *substeps * sub;
        if !*sides_vary {
            // The solver imposes the (constant) Dirichlet values at each step's start and end.
            chem.advance(interval, n, &inputs, reactions)?;
        } else {
            // Each step sees the boundary values at its start and at its end (the implicit
            // schemes solve with the end values), and the field ends with the values at the
            // interval's end t (what the frame and the gather show).
            drop(inputs);
            let h = interval / n as f64;
            for k in 0..n {
                // Times from the interval's start, as `Chemistry::advance` counts them.
                let tk = t0 + k as f64 * h;
                let end = if k + 1 == n {
                    t
                } else {
                    t0 + (k + 1) as f64 * h
                };
                eval_sides(sides_end, side_nodes, ir, kernels, params, end);
                chem.set_time(tk);
                let ends = dirichlet_values(ir, sides_end);
                chem.step_to(h, &step_inputs(ir, nodes, sides), Some(&ends), reactions)?;
                std::mem::swap(sides, sides_end);
            }
            chem.set_time(t0 + n as f64 * h);
            chem.impose_dirichlet(&step_inputs(ir, nodes, sides))?;
        }
        if let Err(crate::chemistry::ChemistryError::NonFinite {
            species,
            i,
            j,
            x,
            y,
            value,
            ..
        }) = chem.check_finite()
        {
            let bad = node_reactions
                .as_ref()
                .and_then(|r| r.first_bad.lock().ok().and_then(|b| b.clone()));
            let culprit = bad
                .and_then(|b| culprit(ir, nodes, chem, params, &b))
                .map(Box::new);
            return Err(StageError::NonFinite {
                species,
                node: GridNode { i, j, x, y },
                value,
                culprit,
            });
        }
        Ok(true)
    }
}

/// The boundary kernel at the side nodes at time `t`, into `sides`.
fn eval_sides(
    sides: &mut SideValues,
    at: &SideNodes,
    ir: &ModelIr,
    kernels: &Kernels,
    params: &[f64],
    t: f64,
) {
    let Some(k) = kernels.get(Role::Boundary) else {
        // Every value is a constant: the kernel spec was folded away entirely.
        for (s, sp) in ir.species.iter().enumerate() {
            for side in 0..4 {
                if let (Some(v), Boundary::Dirichlet(h) | Boundary::Neumann(h)) =
                    (&mut sides[s][side], &sp.boundaries[side])
                {
                    v.fill(ir.arena.as_const(*h).unwrap_or(0.0));
                }
            }
        }
        return;
    };
    let n = at.x.len();
    let args: Vec<Arg> = k
        .kernel
        .inputs
        .iter()
        .map(|&i| match i {
            Input::X => Arg::Array(&at.x),
            Input::Y => Arg::Array(&at.y),
            Input::Time => Arg::Broadcast(t),
            Input::Param(p) => Arg::Broadcast(params[p as usize]),
            other => unreachable!("{other:?} in a boundary kernel"),
        })
        .collect();
    let mut outs: Vec<Vec<f64>> = vec![vec![0.0; n]; k.kernel.computed.len()];
    let mut out_arrays: Vec<&mut [f64]> = outs.iter_mut().map(|v| &mut v[..]).collect();
    k.run(&args, &mut out_arrays, n);
    let start = at.start;
    for (s, sp) in ir.species.iter().enumerate() {
        for (side_k, side) in Side::ALL.iter().enumerate() {
            let Some(v) = &mut sides[s][side_k] else {
                continue;
            };
            let name = format!("{}.{}", sp.name, side.name());
            match k.kernel.output(&name) {
                Some(Output::Const(c)) => v.fill(c),
                Some(Output::Slot(j)) => {
                    v.copy_from_slice(&outs[j][start[side_k]..start[side_k + 1]])
                }
                None => {}
            }
        }
    }
}

/// The solver's inputs of every species: diffusivities, decay rates and boundary values.
fn species_inputs<'a>(
    ir: &ModelIr,
    nodes: &'a NodeArrays,
    sides: &'a SideValues,
) -> Vec<SpeciesInputs<'a>> {
    ir.species
        .iter()
        .enumerate()
        .map(|(s, sp)| SpeciesInputs {
            diffusivity: match &nodes.diffusivity[s] {
                Some(a) => NodeValues::PerNode(a),
                None => NodeValues::Uniform(sp.diffusivity.outside),
            },
            anisotropy: sp.anisotropy,
            decay: match &nodes.decay[s] {
                Some(a) => NodeValues::PerNode(a),
                None => NodeValues::Uniform(0.0),
            },
            boundaries: std::array::from_fn(|k| match (&sp.boundaries[k], &sides[s][k]) {
                (Boundary::Dirichlet(_), Some(v)) => BoundaryCondition::Dirichlet(v),
                (Boundary::Neumann(_), Some(v)) => BoundaryCondition::Neumann(v),
                _ => BoundaryCondition::ZeroFlux,
            }),
            advected: sp.advection && !nodes.vx.is_empty(),
        })
        .collect()
}

/// The values of every species' Dirichlet sides in `sides`.
fn dirichlet_values<'a>(
    ir: &ModelIr,
    sides: &'a SideValues,
) -> Vec<crate::chemistry::SideValues<'a>> {
    ir.species
        .iter()
        .zip(sides)
        .map(|(sp, v)| {
            std::array::from_fn(|k| match (&sp.boundaries[k], &v[k]) {
                (Boundary::Dirichlet(_), Some(v)) => Some(&v[..]),
                _ => None,
            })
        })
        .collect()
}

/// A chemistry step's inputs: [`species_inputs`] and the node velocities.
fn step_inputs<'a>(ir: &ModelIr, nodes: &'a NodeArrays, sides: &'a SideValues) -> StepInputs<'a> {
    StepInputs {
        species: species_inputs(ir, nodes, sides),
        velocity: (!nodes.vx.is_empty()).then(|| Velocity {
            vx: &nodes.vx,
            vy: &nodes.vy,
        }),
    }
}

/// The reaction that gave `bad`'s rate, re-evaluated there by the interpreter.
fn culprit(
    ir: &ModelIr,
    nodes: &NodeArrays,
    chem: &Chemistry,
    params: &[f64],
    bad: &BadRate,
) -> Option<Culprit> {
    let env = |i: Input| match i {
        Input::Species(s) => bad.concentrations[s as usize],
        other => node_input(nodes, chem, params, bad.t, bad.node, other),
    };
    let sp = &ir.species[bad.species];
    let cause = super::diagnose::cause(ir, sp.reaction, &env, sp.reaction_span.or(Some(sp.span)))?;
    let g = chem.grid();
    let (i, j) = (bad.node % g.nx, bad.node / g.nx);
    Some(Culprit {
        species: bad.species,
        name: sp.name.clone(),
        node: GridNode {
            i,
            j,
            x: g.x(i),
            y: g.y(j),
        },
        time: bad.t,
        cause,
    })
}

/// One node's value of a node-scope input.
fn node_input(
    nodes: &NodeArrays,
    chem: &Chemistry,
    params: &[f64],
    t: f64,
    p: usize,
    i: Input,
) -> f64 {
    match i {
        Input::Time => t,
        Input::X => nodes.x[p],
        Input::Y => nodes.y[p],
        Input::Inside => nodes.inside.as_ref().map_or(0.0, |a| a[p]),
        Input::Param(k) => params[k as usize],
        Input::Species(s) => chem.concentration(s as usize)[p],
        Input::Kinetic(k) => nodes.kinetic[k as usize].as_ref().map_or(0.0, |a| a[p]),
        Input::Cell(CellRef::This, a) => nodes
            .cell
            .iter()
            .find(|(b, _)| *b == a)
            .map_or(outside_value(a), |(_, v)| v[p]),
        _ => 0.0,
    }
}
