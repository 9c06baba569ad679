//! What one mechanics step reads per cell and per pair: the rule values copied out of the
//! tissue's columns, and the pair coefficients as a table by cell type or a kernel call per
//! contact.

use super::exec::{KernelRef, Kernels};
use super::plan::Plan;
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::{ModelIr, PairRuleKind};
use crate::jit::call::Arg;
use crate::jit::kernel::{Output, Role};
use crate::mechanics::CellInputs;
use crate::mechanics::params::{Field, PairField};
use std::sync::atomic::{AtomicU64, Ordering};

/// One output of the pair kernel for one pair, reading each input through `value`.
pub fn eval_pair(k: &KernelRef, slot: usize, value: impl Fn(Input) -> f64) -> f64 {
    let values: Vec<f64> = k.kernel.inputs.iter().map(|&i| value(i)).collect();
    run_once(k, &values)[slot]
}

/// A kernel for one element, its inputs given in input order: its computed outputs.
pub fn run_once(k: &KernelRef, values: &[f64]) -> Vec<f64> {
    let args: Vec<Arg> = values.iter().map(|&v| Arg::Broadcast(v)).collect();
    let mut outs = vec![0.0; k.kernel.computed.len()];
    let mut out_arrays: Vec<&mut [f64]> = outs.chunks_mut(1).collect();
    k.run(&args, &mut out_arrays, 1);
    outs
}

/// What the mechanics reads per cell in one step (owned copies).
pub struct StepInputs {
    /// area_stiffness, contractility, line_tension, bending_stiffness: rule values or constant.
    pub stiffness: [(Option<Vec<f64>>, f64); 4],
    pub growth_rate: Vec<f64>,
    pub max_area: Vec<f64>,
    pub acceleration: Option<(Vec<f64>, Vec<f64>)>,
    /// What the pair kernel reads about each cell (when it is called per contact).
    pub per_cell: Vec<Vec<f64>>,
}

impl StepInputs {
    pub fn cell_inputs<'a>(
        &'a self,
        adhesion: PairField<'a>,
        friction: PairField<'a>,
    ) -> CellInputs<'a> {
        let f = |i: usize| match &self.stiffness[i] {
            (Some(v), _) => Field::PerCell(v),
            (None, c) => Field::Uniform(*c),
        };
        CellInputs {
            area_stiffness: f(0),
            contractility: f(1),
            line_tension: f(2),
            bending_stiffness: f(3),
            growth_rate: Field::PerCell(&self.growth_rate),
            max_area: Field::PerCell(&self.max_area),
            acceleration: self.acceleration.as_ref().map(|(x, y)| (&x[..], &y[..])),
            adhesion,
            friction,
        }
    }
}

/// Storage for one pair coefficient's table or per-contact function.
#[derive(Default)]
pub struct PairStore<'a> {
    pub table: Vec<f64>,
    pub call: Option<Box<dyn Fn(usize, usize) -> f64 + Sync + 'a>>,
}

pub struct PairContext<'a> {
    pub kernels: &'a Kernels,
    pub ir: &'a ModelIr,
    pub plan: &'a Plan,
    pub time: f64,
    pub params: &'a [f64],
    pub per_cell: &'a [Vec<f64>],
    pub calls: &'a AtomicU64,
}

impl<'a> PairContext<'a> {
    /// A pair coefficient: the rule if there is one, else the mechanics constant.
    pub fn field<'s>(&self, kind: PairRuleKind, store: &'s mut PairStore<'a>) -> PairField<'s>
    where
        'a: 's,
    {
        let constant = PairField::Uniform(self.ir.mechanics.get(kind.name()));
        let Some(k) = self.kernels.get(Role::Pair) else {
            return constant;
        };
        let slot = match k.kernel.output(kind.name()) {
            None => return constant,
            Some(Output::Const(v)) => return PairField::Uniform(v),
            Some(Output::Slot(s)) => s,
        };
        let types = self.ir.cell_types.len().max(1);
        if !self.plan.pair_kernel {
            // Depends on the two types (and params, time) only: one call per pair of types.
            store.table.clear();
            for ta in 0..types {
                for tb in 0..types {
                    store.table.push(eval_pair(&k, slot, |i| match i {
                        Input::Cell(CellRef::A, CellAttr::Type) => ta as f64,
                        Input::Cell(CellRef::B, CellAttr::Type) => tb as f64,
                        Input::Time => self.time,
                        Input::Param(p) => self.params[p as usize],
                        _ => unreachable!("the plan checked the pair kernel's inputs"),
                    }));
                }
            }
            return PairField::ByType {
                table: &store.table[..],
                types,
            };
        }
        let (kernels, per_cell, calls) = (self.kernels, self.per_cell, self.calls);
        let f = move |a: usize, b: usize| {
            calls.fetch_add(1, Ordering::Relaxed);
            let k = kernels.get(Role::Pair).expect("a pair kernel");
            let inputs = &k.kernel.inputs;
            eval_pair(&k, slot, |i| {
                let at = inputs.iter().position(|&j| j == i).expect("an input");
                match i {
                    Input::Cell(CellRef::A, _) => per_cell[at][a],
                    Input::Cell(CellRef::B, _) => per_cell[at][b],
                    _ => per_cell[at][0],
                }
            })
        };
        store.call = Some(Box::new(f));
        PairField::Fn(store.call.as_deref().expect("just set"))
    }
}
