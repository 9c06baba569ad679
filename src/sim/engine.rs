//! The engine: one step runs mechanics, scatter, chemistry, gather, cell rules and events, in
//! that order, each only if the plan enables it.

use super::cells::Layout;
use super::checks::CellStiffness;
use super::error::{Failure, GridNode, RestoreError, Stage, StageError};
use super::exec::{KernelRef, Kernels};
use super::grid::GridState;
use super::inputs::{PairContext, PairStore, StepInputs, run_once};
use super::plan::Plan;
use super::states::CellDynamics;
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::{
    Action, Boundary, CellRuleKind, CellValue, ModelIr, PairRuleKind, Side, Tissue as TissueDef,
    Trigger,
};
use crate::jit::call::Arg;
use crate::jit::kernel::{Output, Role};
use crate::mechanics::forces::Walls;
use crate::mechanics::random::Streams;
use crate::mechanics::{MechParams, Mechanics, Tissue};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

mod dynamics;

pub use super::error::{NumericalFailure, SetupError};

/// How many times each stage ran: the plan's proof that an effect that is off costs nothing.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Counters {
    pub steps: u64,
    pub mechanics: u64,
    pub scatter: u64,
    pub velocity: u64,
    pub chemistry: u64,
    pub gather: u64,
    pub cell_rules: u64,
    pub pair_calls: u64,
    pub events_fired: u64,
    pub divisions: u64,
    pub removals: u64,
    /// Steps of the cell states' integrator (each covering `cell_dt`).
    #[serde(default)]
    pub cell_dynamics: u64,
}

/// Wall time per stage.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StageTimers {
    pub mechanics: Duration,
    pub scatter: Duration,
    pub chemistry: Duration,
    pub gather: Duration,
    pub rules: Duration,
    pub states: Duration,
    pub events: Duration,
    pub output: Duration,
}

impl StageTimers {
    pub fn entries(&self) -> [(&'static str, Duration); 8] {
        [
            ("mechanics", self.mechanics),
            ("scatter", self.scatter),
            ("chemistry", self.chemistry),
            ("gather", self.gather),
            ("rules", self.rules),
            ("states", self.states),
            ("events", self.events),
            ("output", self.output),
        ]
    }
}

/// Everything a run is, at one instant.
pub struct Engine {
    pub ir: ModelIr,
    pub plan: Plan,
    kernels: Kernels,
    pub layout: Layout,
    pub tissue: Tissue,
    pub mechanics: Mechanics,
    pub streams: Streams,
    pub time: f64,
    pub step: u64,
    /// Current value of every param (events may change the mutable ones).
    pub params: Vec<f64>,
    /// Per event: whether it has fired (each fires once).
    pub fired: Vec<bool>,
    pub counters: Counters,
    pub timers: StageTimers,
    pub grid: Option<GridState>,
    /// The cell states' integrator (a model with states only).
    dynamics: Option<CellDynamics>,
}

fn param_values(ir: &ModelIr) -> Vec<f64> {
    ir.params.iter().map(|p| p.value).collect()
}

/// The tissue the model starts from.
pub(super) fn initial_tissue(ir: &ModelIr) -> Result<Tissue, SetupError> {
    let mp = MechParams::from_model(&ir.mechanics);
    Ok(match &ir.tissue {
        TissueDef::None => Tissue::new(),
        TissueDef::Load { path, .. } => {
            let (off, _) = crate::io::off::read_off(path).map_err(|source| SetupError::Tissue {
                path: path.clone(),
                source,
            })?;
            Tissue::from_off(&off)
        }
        TissueDef::Circle {
            radius,
            vertices,
            x,
            y,
        } => Tissue::circle(*radius, *vertices, *x, *y),
        TissueDef::Hexagonal {
            rows,
            cols,
            size,
            x,
            y,
        } => Tissue::hexagonal(*rows, *cols, *size, *x, *y, mp.h, mp.lmax),
    })
}

impl Engine {
    /// A run of `ir` from t = 0 with the given seed.
    pub fn new(ir: ModelIr, seed: u64, jit: bool) -> Result<Engine, SetupError> {
        let plan = Plan::new(&ir);
        let kernels = Kernels::new(&ir, jit)?;
        let rule_outputs: Vec<String> = kernels
            .get(Role::Cell)
            .map(|k| k.kernel.outputs.iter().map(|(n, _)| n.clone()).collect())
            .unwrap_or_default();
        let layout = Layout::new(&ir, &rule_outputs);
        let streams = Streams::new(seed);
        let mut tissue = initial_tissue(&ir)?;
        layout.install(&ir, &mut tissue, &streams);
        let d = &ir.domain;
        let walls = Walls {
            x0: d.x0,
            x1: d.x1,
            y0: d.y0,
            y1: d.y1,
        };
        let mechanics = Mechanics::new(MechParams::from_model(&ir.mechanics), Some(walls));
        let fired = vec![false; ir.events.len()];
        let params = param_values(&ir);
        let mut e = Engine {
            ir,
            plan,
            kernels,
            layout,
            tissue,
            mechanics,
            streams,
            time: 0.0,
            step: 0,
            params,
            fired,
            counters: Counters::default(),
            timers: StageTimers::default(),
            grid: None,
            dynamics: None,
        };
        if e.plan.cell_dynamics {
            e.initial_states().map_err(SetupError::Numerical)?;
            e.dynamics = Some(CellDynamics::new(&e.ir));
        }
        if e.plan.mechanics {
            // The coefficients given by expressions, which the first scatter reads.
            e.cell_rules(true);
            e.check_diffusivities().map_err(SetupError::Numerical)?;
        }
        if e.plan.grid {
            // The grid's arrays are the run's biggest allocation: an error if they cannot be had.
            let grid_bytes = crate::report::memory_needed(&e.ir).grid as u64;
            let xy = 16 * e.ir.domain.nodes() as u64;
            super::memory::reserve(grid_bytes + xy, "the grid's arrays")?;
            let mut g = GridState::new(&e.ir, &e.plan, &e.kernels)?;
            e.scatter_into(&mut g).map_err(SetupError::Numerical)?;
            g.initial(&e.kernels, &e.params);
            g.boundaries(&e.ir, &e.kernels, &e.params, 0.0, true);
            g.impose_boundaries(&e.ir);
            e.grid = Some(g);
            e.gather().map_err(SetupError::Numerical)?;
        }
        if e.plan.cell_rules {
            e.couple().map_err(SetupError::Numerical)?;
        } else if e.plan.mechanics {
            // Every rule is a constant (the plan has no per-step stage for them): set once
            // here; a division copies the values to both daughters.
            e.cell_rules(false);
            e.check_diffusivities().map_err(SetupError::Numerical)?;
        }
        // Events due at t = 0 (`at 0`, a condition that already holds) fire before the
        // first step.
        if e.plan.events {
            e.events().map_err(SetupError::Numerical)?;
        }
        Ok(e)
    }

    /// The species fields at the grid nodes (empty without a grid).
    pub fn fields(&self) -> Vec<&[f64]> {
        match &self.grid {
            Some(g) => (0..g.chem.species())
                .map(|s| g.chem.concentration(s))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The amount of species `s` on the grid: the integral of its field with each node's
    /// own area (dx dy inside, half on an edge, a quarter at a corner), the quantity the
    /// solver conserves with zero-flux sides. 0 without a grid.
    pub fn amount(&self, s: usize) -> f64 {
        self.grid.as_ref().map_or(0.0, |g| g.chem.mass(s))
    }

    /// Puts a saved state in place (see [`super::checkpoint`]).
    #[allow(clippy::too_many_arguments)]
    pub fn restore(
        &mut self,
        step: u64,
        time: f64,
        params: Vec<f64>,
        fired: Vec<bool>,
        tissue: Tissue,
        fields: Vec<Vec<f64>>,
        counters: Counters,
    ) -> Result<(), RestoreError> {
        if fields.len() != self.fields().len() {
            return Err(RestoreError::SpeciesCount {
                stored: fields.len(),
                model: self.fields().len(),
            });
        }
        self.step = step;
        self.time = time;
        self.params = params;
        self.fired = fired;
        self.tissue = tissue;
        if let Some(g) = &mut self.grid {
            for (s, f) in fields.into_iter().enumerate() {
                let c = g.chem.concentration_mut(s);
                if c.len() != f.len() {
                    return Err(RestoreError::FieldSize {
                        species: s,
                        stored: f.len(),
                        nodes: c.len(),
                    });
                }
                c.copy_from_slice(&f);
            }
        }
        // The scatter depends only on the restored tissue; the gathered values are columns.
        if let Some(mut g) = self.grid.take() {
            let r = self.scatter_into(&mut g);
            g.boundaries(&self.ir, &self.kernels, &self.params, self.time, true);
            self.grid = Some(g);
            r.map_err(RestoreError::Scatter)?;
        }
        // After the scatter, which counts itself: the counters are the stored run's, as if
        // it had never stopped.
        self.counters = counters;
        Ok(())
    }

    /// The tissue's bytes once the first remeshing has split every edge longer than lmax
    /// (each in halves until short enough): a coarse outline of a large tissue grows there.
    pub fn remeshed_tissue_bytes(&self) -> u64 {
        let estimate = crate::report::memory_needed(&self.ir);
        let t = &self.tissue;
        let lmax = self.mechanics.params.lmax;
        let vertices: f64 = (0..t.cell_count())
            .map(|p| {
                let r = t.range(p);
                let (x, y) = (&t.x[r.clone()], &t.y[r]);
                let n = x.len();
                (0..n)
                    .map(|i| {
                        let j = (i + 1) % n;
                        let pieces = (x[j] - x[i]).hypot(y[j] - y[i]) / lmax;
                        if pieces > 1.0 {
                            pieces.log2().ceil().exp2()
                        } else {
                            1.0
                        }
                    })
                    .sum::<f64>()
            })
            .sum();
        // The estimate counts the outline the IR implies; the real one may be longer.
        let per_vertex = crate::report::BYTES_PER_VERTEX as f64;
        let extra = (vertices - estimate.vertices).max(0.0) * per_vertex;
        (estimate.tissue + extra).min(u64::MAX as f64) as u64
    }

    pub fn uses_jit(&self) -> bool {
        self.kernels.is_jit()
    }

    /// The number of steps of the whole run.
    pub fn total_steps(&self) -> u64 {
        self.ir.time.steps
    }

    /// The stages after mechanics: scatter, chemistry, gather, cell rules.
    fn couple(&mut self) -> Result<(), NumericalFailure> {
        if self.plan.cell_rules {
            let clock = Instant::now();
            self.cell_rules(false);
            self.counters.cell_rules += 1;
            self.timers.rules += clock.elapsed();
            self.check_rules()?;
            self.check_diffusivities()?;
        }
        Ok(())
    }

    /// `failure` at the present step and time.
    fn failed(&self, failure: Failure) -> NumericalFailure {
        NumericalFailure {
            failure,
            step: self.step,
            time: self.time,
        }
    }

    fn stage_failed(&self, stage: Stage, error: StageError) -> NumericalFailure {
        self.failed(Failure::Stage { stage, error })
    }

    /// Scatter (and the velocity field) for the present tissue.
    fn scatter_into(&mut self, g: &mut GridState) -> Result<(), NumericalFailure> {
        if !self.plan.scatter {
            return Ok(());
        }
        let clock = Instant::now();
        let value = |a: CellAttr| self.cell_input(Input::Cell(CellRef::This, a));
        g.scatter(
            &self.ir,
            &self.layout,
            &self.tissue,
            &value,
            self.plan.velocity,
        )
        .map_err(|e| self.stage_failed(Stage::Scatter, e.into()))?;
        self.counters.scatter += 1;
        self.counters.velocity += self.plan.velocity as u64;
        self.timers.scatter += clock.elapsed();
        Ok(())
    }

    /// Gather: the cells' concentrations and gradients from the grid.
    fn gather(&mut self) -> Result<(), NumericalFailure> {
        if !self.plan.gather.iter().any(|g| g.value || g.gradient) {
            return Ok(());
        }
        let clock = Instant::now();
        let mut g = self.grid.take().expect("a grid");
        let r = g.gather(&self.plan, &self.layout, &mut self.tissue);
        self.grid = Some(g);
        r.map_err(|e| self.stage_failed(Stage::Gather, e.into()))?;
        self.counters.gather += 1;
        self.timers.gather += clock.elapsed();
        Ok(())
    }

    /// A rule that gives NaN or infinity stops the run at the cell where it happened.
    fn check_rules(&self) -> Result<(), NumericalFailure> {
        let t = &self.tissue;
        for (name, col) in &self.layout.rule {
            if let Some(p) = t.columns[*col].iter().position(|v| !v.is_finite()) {
                let (cx, cy) = t.centroid(p);
                return Err(self.failed(Failure::Rule {
                    rule: name.clone(),
                    cell: p,
                    birth_id: t.birth_id[p],
                    centroid: (cx, cy),
                    value: t.columns[*col][p],
                    cause: self.rule_cause(name, p),
                }));
            }
        }
        Ok(())
    }

    /// The operation of rule `name` that first gives a value that is not a number in cell
    /// `p` (the interpreter, at the cell's present inputs).
    fn rule_cause(&self, name: &str, p: usize) -> Option<super::error::Cause> {
        let k = self.kernels.get(Role::Cell)?;
        let root = match k.kernel.output(name)? {
            Output::Slot(j) => k.kernel.computed[j],
            Output::Const(_) => return None,
        };
        let span = self
            .ir
            .cell_rules
            .iter()
            .find(|(kind, _)| name.split('.').next() == Some(kind.name()))
            .map(|(_, r)| r.span);
        let env = |i: Input| self.cell_input(i)[p];
        super::diagnose::cause(&self.ir, root, &env, span)
    }

    /// A diffusivity expression that turns negative in a cell stops the run there: diffusion
    /// with D < 0 is ill-posed (every scheme blows up or is refused at the stability check).
    fn check_diffusivities(&self) -> Result<(), NumericalFailure> {
        let t = &self.tissue;
        for (s, sp) in self.ir.species.iter().enumerate() {
            if !matches!(sp.diffusivity.inside, CellValue::Expr(_)) {
                continue;
            }
            let Some(col) = self.layout.rule(&sp.diffusivity.name) else {
                continue;
            };
            if let Some(p) = t.columns[col].iter().position(|&d| d < 0.0) {
                return Err(self.failed(Failure::Diffusivity {
                    species: s,
                    name: sp.name.clone(),
                    cell: p,
                    birth_id: t.birth_id[p],
                    centroid: t.centroid(p),
                    value: t.columns[col][p],
                }));
            }
        }
        Ok(())
    }

    /// One whole step.
    pub fn advance(&mut self) -> Result<(), NumericalFailure> {
        let dt = self.ir.time.dt;
        if self.plan.mechanics {
            let clock = Instant::now();
            let pair_calls = AtomicU64::new(0);
            let first_id = self.tissue.next_birth_id;
            let inputs = self.step_inputs();
            let (mut adhesion, mut friction) = (PairStore::default(), PairStore::default());
            let pairs = PairContext {
                kernels: &self.kernels,
                ir: &self.ir,
                plan: &self.plan,
                time: self.time,
                params: &self.params,
                per_cell: &inputs.per_cell,
                calls: &pair_calls,
            };
            let adhesion = pairs.field(PairRuleKind::Adhesion, &mut adhesion);
            let friction = pairs.field(PairRuleKind::Friction, &mut friction);
            let events = self.mechanics.step(
                &mut self.tissue,
                &inputs.cell_inputs(adhesion, friction),
                dt,
                self.time,
                &self.streams,
            );
            if let Some(c) = &events.collapse {
                let k = |i: usize| match &inputs.stiffness[i] {
                    (Some(v), _) => v[c.cell],
                    (None, v) => *v,
                };
                let stiffness = CellStiffness {
                    area_stiffness: k(0),
                    contractility: k(1),
                    line_tension: k(2),
                    bending_stiffness: k(3),
                };
                let failure = super::checks::collapse(c, &stiffness, &self.mechanics.params, dt);
                self.step += 1;
                self.time = self.step as f64 * dt;
                return Err(self.failed(failure));
            }
            // Daughter 1 keeps the mother's draws; daughter 2 draws its own (physics.md s. 4).
            // A division gives daughter 1 the next birth id and daughter 2 the one after, so
            // daughters 2 are the odd offsets from the ids before the step (indices from the
            // step's report may be shifted by a removal after the division).
            for p in 0..self.tissue.cell_count() {
                let id = self.tissue.birth_id[p];
                if id >= first_id && (id - first_id) % 2 == 1 {
                    self.layout
                        .draw_cell(&self.ir, &mut self.tissue, p, &self.streams);
                }
            }
            self.counters.mechanics += 1;
            self.counters.divisions += events.divisions.len() as u64;
            self.counters.removals += events.removed as u64;
            self.counters.pair_calls += pair_calls.load(Ordering::Relaxed);
            self.timers.mechanics += clock.elapsed();
        }
        self.step += 1;
        self.time = self.step as f64 * dt;
        self.counters.steps += 1;
        if self.plan.mechanics {
            self.check_tissue()?;
        }
        if self.grid.is_some() {
            let mut g = self.grid.take().expect("a grid");
            let r = self.scatter_into(&mut g).and_then(|_| {
                let clock = Instant::now();
                let ran = g
                    .chemistry(&self.ir, &self.kernels, &self.params, self.time, self.step)
                    .map_err(|e| match e {
                        StageError::NonFinite {
                            species,
                            node,
                            value,
                            culprit,
                        } => self.failed(Failure::Species {
                            species,
                            name: self.ir.species[species].name.clone(),
                            node,
                            value,
                            culprit,
                        }),
                        e => self.stage_failed(Stage::Chemistry, e),
                    })?;
                self.counters.chemistry += ran as u64;
                self.timers.chemistry += clock.elapsed();
                Ok(())
            });
            self.grid = Some(g);
            r?;
            self.gather()?;
        }
        self.step_states()?;
        self.couple()?;
        if self.plan.events {
            let clock = Instant::now();
            self.events()?;
            self.timers.events += clock.elapsed();
        }
        Ok(())
    }

    /// The state before the first step: an initial value that is not a number (`log(x)` at
    /// x <= 0) is the model's failure at t = 0, not the first step's.
    pub fn check_initial(&self) -> Result<(), NumericalFailure> {
        if let Some(g) = &self.grid
            && let Err(crate::chemistry::ChemistryError::NonFinite {
                species,
                i,
                j,
                x,
                y,
                value,
                ..
            }) = g.chem.check_finite()
        {
            // A Dirichlet side's node holds the boundary value, not `initial`.
            let d = &self.ir.domain;
            let side = [
                (Side::West, i == 0),
                (Side::East, i + 1 == d.nx),
                (Side::South, j == 0),
                (Side::North, j + 1 == d.ny),
            ]
            .into_iter()
            .filter(|(side, on)| {
                *on && matches!(
                    self.ir.species[species].boundaries[*side as usize],
                    Boundary::Dirichlet(_)
                )
            })
            .last();
            let name = self.ir.species[species].name.clone();
            let node = GridNode { i, j, x, y };
            return Err(self.failed(match side {
                Some((side, _)) => Failure::Boundary {
                    species,
                    name,
                    side,
                    node,
                    value,
                },
                None => Failure::Initial {
                    species,
                    name,
                    node,
                    value,
                },
            }));
        }
        Ok(())
    }

    fn check_tissue(&self) -> Result<(), NumericalFailure> {
        let dt = self.ir.time.dt;
        super::checks::tissue(&self.tissue, &self.mechanics.params, &self.ir.domain, dt)
            .map_err(|f| self.failed(f))
    }

    /// Every cell's outline a simple polygon: checked as a frame is written (a cell that
    /// crosses itself is no cell, and no checkpoint may hold one).
    pub fn check_shapes(&self) -> Result<(), NumericalFailure> {
        if !self.plan.mechanics {
            return Ok(());
        }
        super::checks::shapes(&self.tissue).map_err(|f| self.failed(f))
    }

    /// One per-cell value of a kernel input (cell scope).
    fn cell_input(&self, input: Input) -> Vec<f64> {
        let t = &self.tissue;
        let n = t.cell_count();
        let col = |c: usize| t.columns[c].clone();
        match input {
            Input::Cell(_, a) => match a {
                CellAttr::Area => (0..n).map(|p| t.area(p)).collect(),
                CellAttr::Perimeter => (0..n).map(|p| t.perimeter(p)).collect(),
                CellAttr::Type => t.cell_type.iter().map(|&k| k as f64).collect(),
                CellAttr::Index => (0..n).map(|p| p as f64).collect(),
                CellAttr::Age => t.birth_time.iter().map(|b| self.time - b).collect(),
                CellAttr::CentroidX => (0..n).map(|p| t.centroid(p).0).collect(),
                CellAttr::CentroidY => (0..n).map(|p| t.centroid(p).1).collect(),
                CellAttr::Phase => t.phase.iter().map(|&k| k as f64).collect(),
                CellAttr::TargetArea => t.target_area.clone(),
                CellAttr::Attr(i) => col(self.layout.attr[i as usize]),
                CellAttr::Kinetic(i) => match self.layout.kinetic[i as usize] {
                    Some(c) => col(c),
                    None => vec![self.ir.kinetics[i as usize].outside; n],
                },
                CellAttr::Species(s) => col(self.layout.conc[s as usize]),
                CellAttr::GradX(s) => col(self.layout.grad_x[s as usize]),
                CellAttr::GradY(s) => col(self.layout.grad_y[s as usize]),
                CellAttr::State(s) => col(self.layout.state[s as usize]),
            },
            Input::Time => vec![self.time; n],
            Input::Param(p) => vec![self.params[p as usize]; n],
            Input::CellCount => vec![n as f64; n],
            Input::X | Input::Y | Input::Inside | Input::Species(_) | Input::Kinetic(_) => {
                unreachable!("grid input {input:?} in a cell kernel: the checker rejects it")
            }
        }
    }

    /// Runs the cell kernel and stores its outputs in the rule columns; applies `type`. With
    /// `coefficients_only`, stores only the coefficients given by expressions (at the start,
    /// before the first scatter and gather: the rules may read what the gather brings).
    fn cell_rules(&mut self, coefficients_only: bool) {
        let Some(k) = self.kernels.get(Role::Cell) else {
            return;
        };
        let n = self.tissue.cell_count();
        if n == 0 {
            return;
        }
        let outs = self.run_per_cell(&k, n);
        let ir = &self.ir;
        let is_coefficient = |name: &str| {
            ir.kinetics
                .iter()
                .any(|c| c.name == name && matches!(c.inside, CellValue::Expr(_)))
                || ir.species.iter().any(|s| {
                    s.diffusivity.name == name && matches!(s.diffusivity.inside, CellValue::Expr(_))
                })
        };
        for (name, o) in &k.kernel.outputs {
            if coefficients_only && !is_coefficient(name) {
                continue;
            }
            let col = self.layout.rule(name).expect("a column per output");
            match *o {
                Output::Const(v) => self.tissue.columns[col].fill(v),
                Output::Slot(s) => self.tissue.columns[col].copy_from_slice(&outs[s]),
            }
        }
        if coefficients_only {
            return;
        }
        if let Some(col) = self.layout.rule(CellRuleKind::Type.name()) {
            let types = self.ir.cell_types.len().max(1) as u32;
            for (ty, &v) in self
                .tissue
                .cell_type
                .iter_mut()
                .zip(&self.tissue.columns[col])
            {
                *ty = (v.max(0.0) as u32).min(types - 1);
            }
        }
    }

    /// Per-cell arrays of what the pair kernel reads about a and b (when called per contact).
    fn per_cell_for_pairs(&self) -> Vec<Vec<f64>> {
        match self.kernels.get(Role::Pair) {
            Some(k) if self.plan.pair_kernel => k
                .kernel
                .inputs
                .iter()
                .map(|&i| match i {
                    Input::Cell(_, a) => self.cell_input(Input::Cell(CellRef::This, a)),
                    Input::Time => vec![self.time],
                    Input::Param(p) => vec![self.params[p as usize]],
                    Input::CellCount => vec![self.tissue.cell_count() as f64],
                    _ => unreachable!("grid input in a pair kernel"),
                })
                .collect(),
            _ => Vec::new(),
        }
    }

    /// The mechanics' per-cell inputs, copied out of the tissue's columns (the mechanics step
    /// changes the tissue while it reads them).
    fn step_inputs(&self) -> StepInputs {
        let t = &self.tissue;
        let rule = |k: CellRuleKind| self.layout.rule(k.name()).map(|c| t.columns[c].clone());
        let attr = |k: CellRuleKind, i: usize| {
            rule(k).unwrap_or_else(|| t.columns[self.layout.attr[i]].clone())
        };
        let constant = |k: CellRuleKind| self.ir.mechanics.get(k.name());
        let acceleration = match (
            self.layout.rule("acceleration.x"),
            self.layout.rule("acceleration.y"),
        ) {
            (Some(x), Some(y)) => Some((t.columns[x].clone(), t.columns[y].clone())),
            _ => None,
        };
        let stiffness = [
            CellRuleKind::AreaStiffness,
            CellRuleKind::Contractility,
            CellRuleKind::LineTension,
            CellRuleKind::BendingStiffness,
        ]
        .map(|k| (rule(k), constant(k)));
        StepInputs {
            stiffness,
            growth_rate: attr(CellRuleKind::GrowthRate, 0),
            max_area: attr(CellRuleKind::MaxArea, 1),
            acceleration,
            per_cell: self.per_cell_for_pairs(),
        }
    }

    /// Fires the events whose time or condition has come. A removal re-scatters the grid, so
    /// that the frame written now shows the cells that are left.
    fn events(&mut self) -> Result<(), NumericalFailure> {
        let dt = self.ir.time.dt;
        let mut removed_any = false;
        let n_events = self.ir.events.len();
        let mut global: Option<Vec<(String, f64)>> = None;
        for e in 0..n_events {
            if self.fired[e] {
                continue;
            }
            let due = match &self.ir.events[e].trigger {
                // The first step that ends at or after `at` (less round-off in step * dt).
                Trigger::At(at) => self.time >= *at - 1e-9 * dt,
                Trigger::When(_) => {
                    let g = global.get_or_insert_with(|| self.eval_global());
                    let key = format!("{}.when", self.ir.events[e].name);
                    g.iter().any(|(n, v)| *n == key && *v != 0.0)
                }
            };
            if !due {
                continue;
            }
            self.fired[e] = true;
            self.counters.events_fired += 1;
            let g = global.get_or_insert_with(|| self.eval_global()).clone();
            let actions = self.ir.events[e].actions.clone();
            let name = self.ir.events[e].name.clone();
            for (i, a) in actions.iter().enumerate() {
                match a {
                    Action::Set { param, .. } => {
                        let key = format!("{name}.set{i}");
                        if let Some((_, v)) = g.iter().find(|(n, _)| *n == key) {
                            self.params[*param as usize] = *v;
                        }
                    }
                    Action::Remove(cond) => {
                        let n = self.tissue.cell_count();
                        let keep: Vec<bool> = match cond {
                            None => vec![false; n],
                            Some(_) => {
                                let hit = self.eval_remove(&format!("{name}.remove{i}"));
                                hit.iter().map(|&h| !h).collect()
                            }
                        };
                        let removed = keep.iter().filter(|&&k| !k).count();
                        self.tissue.retain_cells(&keep);
                        self.counters.removals += removed as u64;
                        removed_any |= removed > 0;
                    }
                    Action::SetState { state, .. } => {
                        let values = self.per_cell_values(&format!("{name}.setstate{i}"));
                        let col = self.layout.state[*state as usize];
                        self.tissue.columns[col] = values;
                        self.check_states(false)?;
                    }
                }
            }
            // A removal or a new param value changes what the rules see.
            global = None;
        }
        if removed_any && let Some(mut g) = self.grid.take() {
            let r = self.scatter_into(&mut g);
            self.grid = Some(g);
            r?;
        }
        Ok(())
    }

    /// The event kernel's outputs (global scope) by name.
    fn eval_global(&self) -> Vec<(String, f64)> {
        let Some(k) = self.kernels.get(Role::Event) else {
            return Vec::new();
        };
        let values: Vec<f64> = k
            .kernel
            .inputs
            .iter()
            .map(|&i| match i {
                Input::Time => self.time,
                Input::Param(p) => self.params[p as usize],
                Input::CellCount => self.tissue.cell_count() as f64,
                _ => unreachable!("non-global input in the event kernel"),
            })
            .collect();
        let outs = run_once(&k, &values);
        k.kernel
            .outputs
            .iter()
            .map(|(n, o)| {
                (
                    n.clone(),
                    match *o {
                        Output::Const(v) => v,
                        Output::Slot(s) => outs[s],
                    },
                )
            })
            .collect()
    }

    /// A cell-scope kernel over all `n` cells: its computed outputs, one array each.
    fn run_per_cell(&self, k: &KernelRef, n: usize) -> Vec<Vec<f64>> {
        let values: Vec<Vec<f64>> = k
            .kernel
            .inputs
            .iter()
            .map(|&i| self.cell_input(i))
            .collect();
        let mut outs: Vec<Vec<f64>> = vec![vec![0.0; n]; k.kernel.computed.len()];
        let args: Vec<Arg> = values.iter().map(|v| Arg::Array(v)).collect();
        let mut out_arrays: Vec<&mut [f64]> = outs.iter_mut().map(|v| &mut v[..]).collect();
        k.run_par(&args, &mut out_arrays, n);
        outs
    }

    /// Per cell: the value of the named output of the per-cell event kernel.
    fn per_cell_values(&self, name: &str) -> Vec<f64> {
        let n = self.tissue.cell_count();
        let k = self
            .kernels
            .get(Role::Remove)
            .expect("a per-cell event kernel");
        match k.kernel.output(name) {
            Some(Output::Const(v)) => vec![v; n],
            Some(Output::Slot(s)) if n > 0 => self.run_per_cell(&k, n).swap_remove(s),
            _ => vec![0.0; n],
        }
    }

    /// Per cell: whether the named remove condition holds.
    fn eval_remove(&self, name: &str) -> Vec<bool> {
        let n = self.tissue.cell_count();
        let Some(k) = self.kernels.get(Role::Remove) else {
            return vec![false; n];
        };
        match k.kernel.output(name) {
            None => vec![false; n],
            Some(Output::Const(v)) => vec![v != 0.0; n],
            Some(Output::Slot(s)) => self.run_per_cell(&k, n)[s]
                .iter()
                .map(|&v| v != 0.0)
                .collect(),
        }
    }
}
