//! How stiff a model's cell system is, before the run: the eigenvalues of its Jacobian at the
//! starting values and along a pilot run of one cell, and the largest `cell_dt` the chosen
//! method takes without a decaying mode blowing up. `check` prints it and refuses an
//! explicit method that would blow up.

use super::adaptive::{Adaptive, Tolerances};
use super::step::System;
use crate::ir::expr::{CellAttr, CellRef, Handle, Input};
use crate::ir::model::{CellMethod, CellValue, ModelIr};
use crate::jit::interp;

/// The stiffness numbers of a model's cell system.
#[derive(Debug, Clone, PartialEq)]
pub struct Stiffness {
    /// Largest |lambda| at the starting values (over cell types and concentrations 0 and 1).
    pub start: f64,
    /// Largest |lambda| along the pilot runs.
    pub pilot: f64,
    /// How far the pilot ran (the run's end, or less where it stopped).
    pub pilot_end: f64,
    /// The largest stable step of the chosen method over every mode seen, if it is limited.
    pub max_cell_dt: Option<f64>,
    /// The mode that sets that step (re, im).
    pub limiting: Option<(f64, f64)>,
    pub method: CellMethod,
    pub cell_dt: f64,
}

impl Stiffness {
    pub fn stable(&self) -> bool {
        self.max_cell_dt.is_none_or(|h| self.cell_dt <= h)
    }
}

/// Where one cell of a type is sampled: its attributes at their means, a typical area, the
/// gathered concentrations at `c`.
#[derive(Clone, Copy)]
struct Sample {
    ty: usize,
    c: f64,
}

fn area_of(ir: &ModelIr) -> f64 {
    match &ir.cell_attrs[1].init {
        CellValue::Sampled(d) if d.mean().is_finite() => 0.75 * d.mean(),
        _ => std::f64::consts::PI,
    }
}

/// The value of a frozen input of the sampled cell (states and `t` are the caller's).
fn frozen(ir: &ModelIr, s: Sample, i: Input) -> f64 {
    let area = area_of(ir);
    match i {
        Input::Param(p) => ir.params[p as usize].value,
        Input::CellCount => 1.0,
        Input::Cell(_, a) => match a {
            CellAttr::Type => s.ty as f64,
            CellAttr::Area | CellAttr::TargetArea => area,
            CellAttr::Perimeter => 2.0 * (std::f64::consts::PI * area).sqrt(),
            CellAttr::Attr(k) => match &ir.cell_attrs[k as usize].init {
                CellValue::Sampled(d) => d.mean(),
                CellValue::Expr(_) => 0.0,
            },
            CellAttr::Kinetic(k) => match &ir.kinetics[k as usize].inside {
                CellValue::Sampled(d) => d.mean(),
                CellValue::Expr(_) => ir.kinetics[k as usize].outside,
            },
            CellAttr::Species(_) => s.c,
            _ => 0.0,
        },
        _ => 0.0,
    }
}

/// One sampled cell's system through the interpreter.
struct OneCell<'a> {
    ir: &'a ModelIr,
    sample: Sample,
}

impl OneCell<'_> {
    fn eval(&self, h: Handle, t: f64, y: &[f64]) -> f64 {
        let env = |i: Input| match i {
            Input::Time => t,
            Input::Cell(CellRef::This, CellAttr::State(k)) => y[k as usize],
            other => frozen(self.ir, self.sample, other),
        };
        interp::eval(&self.ir.arena, h, &env).f64()
    }

    /// The states' Jacobian (m x m, row-major) at (t, y).
    fn jacobian_at(&self, t: f64, y: &[f64]) -> Vec<f64> {
        let m = self.ir.states.len();
        (0..m * m)
            .map(|k| self.eval(self.ir.cell_jacobian.d_states[k], t, y))
            .collect()
    }
}

impl System for OneCell<'_> {
    fn states(&self) -> usize {
        self.ir.states.len()
    }
    fn cells(&self) -> usize {
        1
    }
    fn rates(&mut self, t: f64, y: &[f64], out: &mut [f64]) {
        for (o, s) in out.iter_mut().zip(&self.ir.states) {
            *o = self.eval(s.net_rate, t, y);
        }
    }
    fn jacobian(&mut self, t: f64, y: &[f64], jac: &mut [f64], dfdt: &mut [f64]) {
        let m = self.ir.states.len();
        jac.copy_from_slice(&self.jacobian_at(t, y));
        for (i, d) in dfdt.iter_mut().enumerate().take(m) {
            *d = self.eval(self.ir.cell_jacobian.d_time[i], t, y);
        }
    }
}

/// The eigenvalues of an m x m matrix (row-major) as (re, im).
pub fn eigenvalues(m: usize, a: &[f64]) -> Vec<(f64, f64)> {
    if m == 0 || a.iter().any(|v| !v.is_finite()) {
        return Vec::new();
    }
    let mat = nalgebra::DMatrix::from_row_slice(m, m, a);
    mat.complex_eigenvalues()
        .iter()
        .map(|z| (z.re, z.im))
        .collect()
}

/// The starting states of the sampled cell: the distributions' means, the expressions at
/// the sampled attributes.
fn start(ir: &ModelIr, s: Sample) -> Vec<f64> {
    ir.states
        .iter()
        .map(|st| match &st.initial {
            CellValue::Sampled(d) => d.mean(),
            CellValue::Expr(h) => {
                let env = |i: Input| frozen(ir, s, i);
                interp::eval(&ir.arena, *h, &env).f64()
            }
        })
        .collect()
}

/// Pilot intervals per run: where the Jacobian is sampled along the way.
const PILOT_POINTS: usize = 200;

/// The stiffness numbers of `ir`'s cell system (`None` without states).
pub fn estimate(ir: &ModelIr) -> Option<Stiffness> {
    let m = ir.states.len();
    if m == 0 {
        return None;
    }
    let method = ir.numerics.cell_method;
    let mut worst = Worst::default();
    let (mut start_radius, mut pilot_radius) = (0.0f64, 0.0f64);
    let mut pilot_end = ir.time.end;
    for ty in 0..ir.cell_types.len().max(1) {
        for c in [0.0, 1.0] {
            let sample = Sample { ty, c };
            let mut cell = OneCell { ir, sample };
            let mut y = start(ir, sample);
            let ev = eigenvalues(m, &cell.jacobian_at(0.0, &y));
            start_radius = start_radius.max(radius(&ev));
            worst.see(method, &ev);
            // The pilot: one cell alone, its surroundings held, integrated to the end of the
            // run with the stiff method (which never blows up on decaying modes).
            let mut a = Adaptive::new(Tolerances {
                absolute: 1e-8,
                relative: 1e-6,
            });
            let step = ir.time.end / PILOT_POINTS as f64;
            for k in 0..PILOT_POINTS {
                let (t0, t1) = (k as f64 * step, (k + 1) as f64 * step);
                if a.integrate(&mut cell, t0, t1, &mut y).is_err() {
                    pilot_end = pilot_end.min(t0);
                    break;
                }
                let ev = eigenvalues(m, &cell.jacobian_at(t1, &y));
                pilot_radius = pilot_radius.max(radius(&ev));
                worst.see(method, &ev);
            }
        }
    }
    Some(Stiffness {
        start: start_radius,
        pilot: pilot_radius.max(start_radius),
        pilot_end,
        max_cell_dt: worst.h,
        limiting: worst.mode,
        method,
        cell_dt: ir.numerics.cell_dt,
    })
}

fn radius(ev: &[(f64, f64)]) -> f64 {
    ev.iter().map(|(re, im)| re.hypot(*im)).fold(0.0, f64::max)
}

/// The smallest largest-stable-step over the modes seen, and its mode.
#[derive(Default)]
struct Worst {
    h: Option<f64>,
    mode: Option<(f64, f64)>,
}

impl Worst {
    fn see(&mut self, method: CellMethod, ev: &[(f64, f64)]) {
        for &(re, im) in ev {
            if let Some(h) = method.largest_stable_step(re, im)
                && self.h.is_none_or(|w| h < w)
            {
                self.h = Some(h);
                self.mode = Some((re, im));
            }
        }
    }
}
