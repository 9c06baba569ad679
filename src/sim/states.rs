//! The cells' states over one step: the compiled rates (and Jacobian) as a system of every
//! cell at once for the integrators of [`crate::dynamics`], with everything but the states
//! and `t` held at its value at the start of the step; then the exchanged amounts put on the
//! grid, so that what leaves the cells is what arrives there.

use super::exec::{KernelRef, Kernels};
use crate::chemistry::Chemistry;
use crate::dynamics::step::{StepError, Stepper, System};
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::{CellMethod, ModelIr};
use crate::jit::call::Arg;
use crate::jit::kernel::{Kernel, Output, Role};
use crate::mechanics::Tissue;

/// How the states step, and the integrator's buffers.
pub struct CellDynamics {
    pub method: CellMethod,
    /// The integrator's step.
    pub h: f64,
    /// Integrator steps per mechanics step (>= 1), when cell_dt <= dt.
    pub substeps: usize,
    /// Mechanics steps per integrator step (>= 1), when cell_dt > dt.
    pub every: u64,
    /// Per exchange, in the rates kernel's order: (state, species).
    pub exchanges: Vec<(usize, usize)>,
    stepper: Stepper,
}

impl CellDynamics {
    pub fn new(ir: &ModelIr) -> CellDynamics {
        let (dt, h) = (ir.time.dt, ir.numerics.cell_dt);
        let (substeps, every) = if h <= dt {
            ((dt / h).round().max(1.0) as usize, 1)
        } else {
            (1, (h / dt).round().max(1.0) as u64)
        };
        let exchanges = ir
            .states
            .iter()
            .enumerate()
            .flat_map(|(k, s)| s.exchanges.iter().map(move |e| (k, e.species as usize)))
            .collect();
        CellDynamics {
            method: ir.numerics.cell_method,
            h,
            substeps,
            every,
            exchanges,
            stepper: Stepper::new(),
        }
    }

    /// Whether the states step at the end of mechanics step `step` (1, 2, ...).
    pub fn due(&self, step: u64) -> bool {
        step.is_multiple_of(self.every)
    }

    /// Advances `y` (the m states of n cells, then one exported amount per exchange, all
    /// state-major) over the interval that ends at `t_end`: `substeps` steps of `h`, or one
    /// step of `h` covering `every` mechanics steps.
    pub fn advance(
        &mut self,
        sys: &mut CellSystem,
        t_end: f64,
        y: &mut [f64],
    ) -> Result<(), StepError> {
        let steps = self.substeps;
        let t0 = t_end - self.h * steps as f64;
        for k in 0..steps {
            let t = t0 + k as f64 * self.h;
            self.stepper.step(self.method, sys, t, self.h, y)?;
        }
        Ok(())
    }
}

/// The arguments of `k` for `n` cells: states from `y`, `t` as given, every other input from
/// `frozen` (indexed like the kernel's inputs).
fn bind<'a>(k: &Kernel, y: &'a [f64], t: f64, frozen: &'a [Vec<f64>], n: usize) -> Vec<Arg<'a>> {
    k.inputs
        .iter()
        .zip(frozen)
        .map(|(input, f)| match *input {
            Input::Cell(CellRef::This, CellAttr::State(s)) => {
                let s = s as usize;
                Arg::Array(&y[s * n..(s + 1) * n])
            }
            Input::Time => Arg::Broadcast(t),
            _ => Arg::Array(f),
        })
        .collect()
}

/// The rates (and Jacobian) kernels bound to the cells of one step.
pub struct CellSystem<'k> {
    rates: KernelRef<'k>,
    rates_frozen: Vec<Vec<f64>>,
    jacobian: Option<(KernelRef<'k>, Vec<Vec<f64>>)>,
    /// The row of the rates' output for each computed slot, when no two outputs share one
    /// (then the kernel writes into the integrator's array directly), and the rows that are
    /// constants.
    direct: Option<Vec<usize>>,
    constant_rows: Vec<(usize, f64)>,
    /// States (m) and exchanges (e) per cell; n cells.
    m: usize,
    e: usize,
    n: usize,
    outs: Vec<Vec<f64>>,
}

impl<'k> CellSystem<'k> {
    /// `frozen(input)` gives each cell's value of a kernel input that is neither a state
    /// nor `t`.
    pub fn new(
        kernels: &'k Kernels,
        states: usize,
        exchanges: usize,
        n: usize,
        frozen: &dyn Fn(Input) -> Vec<f64>,
    ) -> CellSystem<'k> {
        let rates = kernels
            .get(Role::Rates)
            .expect("a model with states has a rates kernel");
        let freeze = |k: &Kernel| -> Vec<Vec<f64>> {
            k.inputs
                .iter()
                .map(|&i| match i {
                    Input::Cell(CellRef::This, CellAttr::State(_)) | Input::Time => Vec::new(),
                    other => frozen(other),
                })
                .collect()
        };
        let rates_frozen = freeze(rates.kernel);
        let (direct, constant_rows) = direct_rows(rates.kernel, states);
        let jacobian = kernels.get(Role::Jacobian).map(|j| {
            let f = freeze(j.kernel);
            (j, f)
        });
        CellSystem {
            direct,
            constant_rows,
            rates,
            rates_frozen,
            jacobian,
            m: states,
            e: exchanges,
            n,
            outs: Vec::new(),
        }
    }

    /// Runs `k` and writes output `name` of row r to `into(r)`.
    fn run(
        k: &KernelRef,
        args: &[Arg],
        outs: &mut Vec<Vec<f64>>,
        n: usize,
        mut into: impl FnMut(&str, &[f64], Option<f64>),
    ) {
        let computed = k.kernel.computed.len();
        outs.resize_with(computed, Vec::new);
        for o in outs.iter_mut() {
            o.resize(n, 0.0);
        }
        let mut slots: Vec<&mut [f64]> = outs.iter_mut().map(|v| &mut v[..n]).collect();
        if computed > 0 {
            k.run_par(args, &mut slots, n);
        }
        for (name, o) in &k.kernel.outputs {
            match *o {
                Output::Slot(s) => into(name, &outs[s], None),
                Output::Const(v) => into(name, &[], Some(v)),
            }
        }
    }
}

/// The row of `out` each computed slot of the rates kernel fills (outputs come as `rate.X` in
/// state order, then `flux.X.S`), if each slot is one output's; and the constant rows.
fn direct_rows(k: &Kernel, m: usize) -> (Option<Vec<usize>>, Vec<(usize, f64)>) {
    let mut rows = vec![usize::MAX; k.computed.len()];
    let mut constants = Vec::new();
    let (mut rate, mut flux) = (0, 0);
    let mut shared = false;
    for (name, o) in &k.outputs {
        let row = if name.starts_with("rate.") {
            rate += 1;
            rate - 1
        } else {
            flux += 1;
            m + flux - 1
        };
        match *o {
            Output::Slot(s) if rows[s] == usize::MAX => rows[s] = row,
            Output::Slot(_) => shared = true,
            Output::Const(v) => constants.push((row, v)),
        }
    }
    let complete = rows.iter().all(|&r| r != usize::MAX);
    ((complete && !shared).then_some(rows), constants)
}

/// Fills `dst` with `src`, or with `constant` where the output is a constant.
fn put(dst: &mut [f64], src: &[f64], constant: Option<f64>) {
    match constant {
        Some(v) => dst.fill(v),
        None => dst.copy_from_slice(src),
    }
}

impl System for CellSystem<'_> {
    fn states(&self) -> usize {
        self.m + self.e
    }
    fn cells(&self) -> usize {
        self.n
    }

    fn rates(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        let args = bind(self.rates.kernel, y, t, &self.rates_frozen, n);
        if let Some(rows) = &self.direct {
            // Each computed slot is one row of `out`: the kernel writes there, no copy.
            let mut chunks: Vec<Option<&mut [f64]>> = out.chunks_mut(n).map(Some).collect();
            let mut slots: Vec<&mut [f64]> = rows
                .iter()
                .map(|&r| chunks[r].take().expect("one slot per row"))
                .collect();
            if !slots.is_empty() {
                self.rates.run_par(&args, &mut slots, n);
            }
            for (row, c) in &self.constant_rows {
                out[row * n..(row + 1) * n].fill(*c);
            }
            return;
        }
        let mut flux = 0;
        // Outputs come as `rate.X` in state order, then `flux.X.S` in exchange order.
        let mut rate = 0;
        Self::run(&self.rates, &args, &mut self.outs, n, |name, v, c| {
            let row = if name.starts_with("rate.") {
                rate += 1;
                rate - 1
            } else {
                flux += 1;
                m + flux - 1
            };
            put(&mut out[row * n..(row + 1) * n], v, c);
        });
    }

    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64], dfdt: &mut [f64]) {
        let (m, n) = (self.m, self.n);
        let size = self.m + self.e;
        jac.fill(0.0);
        let (k, frozen) = self
            .jacobian
            .as_ref()
            .expect("the stiff method has a Jacobian kernel");
        let args = bind(k.kernel, y, t, frozen, n);
        Self::run(k, &args, &mut self.outs, n, |name, v, c| {
            // `d.ROW.J` or `dt.ROW`.
            let mut parts = name.split('.').skip(1);
            let row: usize = parts.next().and_then(|r| r.parse().ok()).expect("a row");
            match parts.next() {
                Some(j) => {
                    let j: usize = j.parse().expect("a column");
                    debug_assert!(j < m);
                    let at = (row * size + j) * n;
                    put(&mut jac[at..at + n], v, c);
                }
                None => put(&mut dfdt[row * n..(row + 1) * n], v, c),
            }
        });
    }
}

/// Puts each cell's exported amount of a species on the grid: spread evenly (in
/// concentration) over the nodes the cell covers, or on the node nearest its centroid when it
/// covers none. The grid's amount (the node-area-weighted sum that the solver conserves)
/// grows by exactly the sum of `amounts`, to round-off.
pub fn deposit(
    chem: &mut Chemistry,
    parent: &[u32],
    tissue: &Tissue,
    species: usize,
    amounts: &[f64],
) {
    let g = *chem.grid();
    let n = tissue.cell_count();
    // Each cell's covered area.
    let mut area = vec![0.0; n];
    for j in 0..g.ny {
        for i in 0..g.nx {
            let p = parent[g.index(i, j)] as usize;
            if p < n {
                area[p] += g.node_area(i, j);
            }
        }
    }
    let c = chem.concentration_mut(species);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let k = g.index(i, j);
            let p = parent[k] as usize;
            if p < n && area[p] > 0.0 {
                c[k] += amounts[p] / area[p];
            }
        }
    }
    for p in (0..n).filter(|&p| area[p] == 0.0 && amounts[p] != 0.0) {
        let (cx, cy) = tissue.centroid(p);
        let i = (((cx - g.x0) / g.dx).round().max(0.0) as usize).min(g.nx - 1);
        let j = (((cy - g.y0) / g.dy).round().max(0.0) as usize).min(g.ny - 1);
        c[g.index(i, j)] += amounts[p] / g.node_area(i, j);
    }
}
