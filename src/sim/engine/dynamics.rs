//! The engine's cell states: each cell's values, their totals, and the integrator's step with
//! the amounts it exchanges with the grid.

use super::Engine;
use crate::ir::expr::Input;
use crate::jit::kernel::{Output, Role};
use crate::sim::error::{Failure, NumericalFailure};
use crate::sim::states::{CellDynamics, CellSystem, deposit};
use std::time::Instant;

impl Engine {
    /// Each cell's value of state `s` (`ir.states[s]`).
    pub fn state(&self, s: usize) -> &[f64] {
        &self.tissue.columns[self.layout.state[s]]
    }

    /// State `s` over the cells: its mean value, the amount the cells hold (the sum of the
    /// values for a `split` state, of value times area for a `copy` one) and the amount that
    /// removed cells carried out of the tissue.
    pub fn state_totals(&self, s: usize) -> (f64, f64, f64) {
        let t = &self.tissue;
        let col = self.layout.state[s];
        let v = &t.columns[col];
        let n = v.len();
        let mean = if n == 0 {
            0.0
        } else {
            v.iter().sum::<f64>() / n as f64
        };
        let total = match self.ir.states[s].division {
            crate::ir::model::Division::Split => v.iter().sum(),
            crate::ir::model::Division::Copy => (0..n).map(|p| v[p] * t.area(p)).sum(),
        };
        (mean, total, t.removed[col])
    }

    /// The starting cells' states given by expressions (the drawn ones are drawn with the
    /// attributes); every initial state must be a number.
    pub(super) fn initial_states(&mut self) -> Result<(), NumericalFailure> {
        let n = self.tissue.cell_count();
        if let Some(k) = self.kernels.get(Role::StateInitial)
            && n > 0
        {
            let outs = self.run_per_cell(&k, n);
            for (name, o) in &k.kernel.outputs {
                let s = self
                    .ir
                    .states
                    .iter()
                    .position(|s| s.name == *name)
                    .expect("a state");
                let col = &mut self.tissue.columns[self.layout.state[s]];
                match *o {
                    Output::Const(v) => col.fill(v),
                    Output::Slot(j) => col.copy_from_slice(&outs[j]),
                }
            }
        }
        self.check_states(true)
    }

    /// A state that is not a finite number stops the run at the first such cell.
    pub(super) fn check_states(&self, initial: bool) -> Result<(), NumericalFailure> {
        for (s, &col) in self.layout.state.iter().enumerate() {
            if let Some(p) = self.tissue.columns[col].iter().position(|v| !v.is_finite()) {
                return Err(self.failed(Failure::State {
                    state: self.ir.states[s].name.clone(),
                    cell: p,
                    birth_id: self.tissue.birth_id[p],
                    initial,
                    value: self.tissue.columns[col][p],
                }));
            }
        }
        Ok(())
    }

    /// The cell states' integrator over the step just taken, then the exchanged amounts onto
    /// the grid.
    pub(super) fn step_states(&mut self) -> Result<(), NumericalFailure> {
        let Some(mut d) = self.dynamics.take() else {
            return Ok(());
        };
        let r = if d.due(self.step) && self.tissue.cell_count() > 0 {
            self.states_with(&mut d)
        } else {
            Ok(())
        };
        self.dynamics = Some(d);
        r
    }

    fn states_with(&mut self, d: &mut CellDynamics) -> Result<(), NumericalFailure> {
        let clock = Instant::now();
        let n = self.tissue.cell_count();
        let (m, e) = (self.layout.state.len(), d.exchanges.len());
        // The states, then the amounts each exchange exports (from 0), state-major.
        let mut y = vec![0.0; (m + e) * n];
        for (k, &col) in self.layout.state.iter().enumerate() {
            y[k * n..(k + 1) * n].copy_from_slice(&self.tissue.columns[col]);
        }
        let stepped = {
            let frozen = |i: Input| self.cell_input(i);
            let mut sys = CellSystem::new(&self.kernels, m, e, n, &frozen);
            d.advance(&mut sys, self.time, &mut y)
        };
        if let Err(crate::dynamics::step::StepError::Singular { cell }) = stepped {
            return Err(self.failed(Failure::Singular {
                cell,
                birth_id: self.tissue.birth_id[cell],
                cell_dt: d.h,
            }));
        }
        for (k, &col) in self.layout.state.iter().enumerate() {
            self.tissue.columns[col].copy_from_slice(&y[k * n..(k + 1) * n]);
        }
        self.check_states(false)?;
        if let Some(g) = &mut self.grid
            && let Some(c) = &g.coupling
        {
            for (x, &(_, species)) in d.exchanges.iter().enumerate() {
                let amounts = &y[(m + x) * n..(m + x + 1) * n];
                deposit(&mut g.chem, c.parent(), &self.tissue, species, amounts);
            }
        }
        self.counters.cell_dynamics += 1;
        self.timers.states += clock.elapsed();
        Ok(())
    }
}
