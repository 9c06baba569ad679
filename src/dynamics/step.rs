//! One step of a cell system for a batch of cells. States are laid out state-major,
//! `y[k * n + p]` for state k of cell p, so that the compiled rate kernel reads and writes one
//! contiguous array per state. Every cell's arithmetic is its own: the result does not depend
//! on how the cells are split among threads.

use super::dense::Lu;
use super::method::Method;
use super::tableau::{RODAS4, Tableau};
use rayon::prelude::*;

/// A system of `states()` ODEs per cell for `cells()` cells, evaluated for all at once.
pub trait System {
    fn states(&self) -> usize;
    fn cells(&self) -> usize;
    /// `out[k * n + p]`: the rate of state k of cell p at time t, with states `y`.
    fn rates(&mut self, t: f64, y: &[f64], out: &mut [f64]);
    /// `jac[(i * m + j) * n + p]` = d rate_i / d y_j and `dfdt[i * n + p]` = d rate_i / dt,
    /// for m states and n cells.
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64], dfdt: &mut [f64]);
}

/// Why a step could not be taken.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The Rosenbrock matrix I / (h gamma) - J of a cell is singular.
    #[error("the matrix I / (h gamma) - J of cell {cell} is singular at this step")]
    Singular { cell: usize },
}

/// Buffers reused from step to step.
#[derive(Debug, Default)]
pub struct Stepper {
    stage: Vec<f64>,
    k: Vec<Vec<f64>>,
    f: Vec<f64>,
    jac: Vec<f64>,
    dfdt: Vec<f64>,
    lu: Vec<Lu>,
    /// The last Rosenbrock step's error estimate, state-major like `y`.
    pub error: Vec<f64>,
}

/// Cells per task in the per-cell linear algebra: enough to cover a task's overhead.
const CELLS_PER_TASK: usize = 256;

impl Stepper {
    pub fn new() -> Stepper {
        Stepper::default()
    }

    /// Advances `y` from t to t + h.
    pub fn step(
        &mut self,
        method: Method,
        sys: &mut dyn System,
        t: f64,
        h: f64,
        y: &mut [f64],
    ) -> Result<(), StepError> {
        let len = sys.states() * sys.cells();
        debug_assert_eq!(y.len(), len);
        match method {
            Method::Euler => {
                self.f.resize(len, 0.0);
                sys.rates(t, y, &mut self.f);
                for (y, f) in y.iter_mut().zip(&self.f) {
                    *y += h * f;
                }
                Ok(())
            }
            Method::Rk4 => {
                self.rk4(sys, t, h, y);
                Ok(())
            }
            Method::Rosenbrock => self.rosenbrock(&RODAS4, sys, t, h, y),
        }
    }

    fn rk4(&mut self, sys: &mut dyn System, t: f64, h: f64, y: &mut [f64]) {
        let len = y.len();
        self.k.resize_with(4, Vec::new);
        for k in &mut self.k {
            k.resize(len, 0.0);
        }
        self.stage.resize(len, 0.0);
        let half = 0.5 * h;
        sys.rates(t, y, &mut self.k[0]);
        for (s, (y, k)) in self.stage.iter_mut().zip(y.iter().zip(&self.k[0])) {
            *s = y + half * k;
        }
        sys.rates(t + half, &self.stage, &mut self.k[1]);
        for (s, (y, k)) in self.stage.iter_mut().zip(y.iter().zip(&self.k[1])) {
            *s = y + half * k;
        }
        sys.rates(t + half, &self.stage, &mut self.k[2]);
        for (s, (y, k)) in self.stage.iter_mut().zip(y.iter().zip(&self.k[2])) {
            *s = y + h * k;
        }
        sys.rates(t + h, &self.stage, &mut self.k[3]);
        let sixth = h / 6.0;
        let [k0, k1, k2, k3] = &self.k[..] else {
            unreachable!("four stages")
        };
        for ((((y, a), b), c), d) in y.iter_mut().zip(k0).zip(k1).zip(k2).zip(k3) {
            *y += sixth * (a + 2.0 * b + 2.0 * c + d);
        }
    }

    fn rosenbrock(
        &mut self,
        tab: &Tableau,
        sys: &mut dyn System,
        t: f64,
        h: f64,
        y: &mut [f64],
    ) -> Result<(), StepError> {
        let (m, n) = (sys.states(), sys.cells());
        let len = m * n;
        self.jac.resize(m * m * n, 0.0);
        self.dfdt.resize(len, 0.0);
        sys.jacobian(t, y, &mut self.jac, &mut self.dfdt);
        // One LU per cell of G = I / (h gamma) - J.
        let diag = 1.0 / (h * tab.gamma);
        let jac = &self.jac;
        self.lu.resize_with(n, Lu::default);
        let singular = self
            .lu
            .par_iter_mut()
            .with_min_len(CELLS_PER_TASK)
            .enumerate()
            .filter_map(|(p, lu)| {
                lu.factor(m, |i, j| {
                    let d = if i == j { diag } else { 0.0 };
                    d - jac[(i * m + j) * n + p]
                })
                .is_err()
                .then_some(p)
            })
            .min();
        if let Some(cell) = singular {
            return Err(StepError::Singular { cell });
        }
        self.k.resize_with(tab.stages, Vec::new);
        for k in &mut self.k {
            k.resize(len, 0.0);
        }
        self.stage.resize(len, 0.0);
        self.f.resize(len, 0.0);
        for i in 0..tab.stages {
            if tab.new_f[i] {
                self.stage.copy_from_slice(y);
                for (j, &a) in tab.a[i].iter().enumerate() {
                    if a != 0.0 {
                        for (s, k) in self.stage.iter_mut().zip(&self.k[j]) {
                            *s += a * k;
                        }
                    }
                }
                sys.rates(t + tab.alpha[i] * h, &self.stage, &mut self.f);
            }
            // The right-hand side, then the solve, cell by cell.
            let (done, rest) = self.k.split_at_mut(i);
            let ki = &mut rest[0];
            ki.copy_from_slice(&self.f);
            for (j, &c) in tab.c[i].iter().enumerate() {
                let w = c / h;
                for (r, k) in ki.iter_mut().zip(&done[j]) {
                    *r += w * k;
                }
            }
            if tab.gamma_i[i] != 0.0 {
                let w = h * tab.gamma_i[i];
                for (r, d) in ki.iter_mut().zip(&self.dfdt) {
                    *r += w * d;
                }
            }
            solve_each(&self.lu, ki, m, n);
        }
        self.error.resize(len, 0.0);
        self.error.fill(0.0);
        for (j, (&mj, &ej)) in tab.m.iter().zip(tab.e).enumerate() {
            for ((y, e), k) in y.iter_mut().zip(self.error.iter_mut()).zip(&self.k[j]) {
                *y += mj * k;
                *e += ej * k;
            }
        }
        Ok(())
    }
}

/// Solves each cell's system in place: `x[k * n + p]` is component k of cell p.
fn solve_each(lu: &[Lu], x: &mut [f64], m: usize, n: usize) {
    // Gathered per cell, solved, scattered back: the state-major layout strides by n.
    let solved: Vec<f64> = lu
        .par_iter()
        .with_min_len(CELLS_PER_TASK)
        .enumerate()
        .flat_map_iter(|(p, lu)| {
            let mut b: Vec<f64> = (0..m).map(|k| x[k * n + p]).collect();
            lu.solve(&mut b);
            b
        })
        .collect();
    for p in 0..n {
        for k in 0..m {
            x[k * n + p] = solved[p * m + k];
        }
    }
}
