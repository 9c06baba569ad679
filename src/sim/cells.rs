//! Per-cell state the engine keeps in the tissue's columns (so that division copies it and
//! removal compacts it with the cell): the sampled attributes, the sampled coefficients, the
//! gathered concentrations and gradients, and the cell rules' last values.

use crate::ir::model::{CellValue, Distribution, Division, ModelIr};
use crate::mechanics::random::{self, Purpose, Streams};
use crate::mechanics::{ColumnKind, Tissue};

/// Which column holds what.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Per cell attribute (`ir.cell_attrs`).
    pub attr: Vec<usize>,
    /// Per kinetic coefficient: the column of its value inside the cell, if it is not uniform
    /// (for one given by an expression, the cell kernel's output column).
    pub kinetic: Vec<Option<usize>>,
    /// Per species: the column of its diffusivity inside the cell, if it is not uniform.
    pub diffusivity: Vec<Option<usize>>,
    /// Per species: the gathered mean concentration and gradient.
    pub conc: Vec<usize>,
    pub grad_x: Vec<usize>,
    pub grad_y: Vec<usize>,
    /// The cell kernel's outputs by name (`type`, `growth_rate`, `acceleration.x`, ...).
    pub rule: Vec<(String, usize)>,
    /// Per cell state (`ir.states`).
    pub state: Vec<usize>,
    pub count: usize,
}

/// The values drawn at a cell's birth, in a fixed order: attributes, then kinetic
/// coefficients, then diffusivities.
fn sampled(ir: &ModelIr) -> Vec<(&Distribution, Slot)> {
    let mut out = Vec::new();
    for (i, a) in ir.cell_attrs.iter().enumerate() {
        if let CellValue::Sampled(d) = &a.init {
            out.push((d, Slot::Attr(i)));
        }
    }
    for (i, k) in ir.kinetics.iter().enumerate() {
        if let CellValue::Sampled(d) = &k.inside
            && !k.is_uniform()
        {
            out.push((d, Slot::Kinetic(i)));
        }
    }
    for (i, s) in ir.species.iter().enumerate() {
        if let CellValue::Sampled(d) = &s.diffusivity.inside
            && !s.diffusivity.is_uniform()
        {
            out.push((d, Slot::Diffusivity(i)));
        }
    }
    out
}

#[derive(Debug, Clone, Copy)]
enum Slot {
    Attr(usize),
    Kinetic(usize),
    Diffusivity(usize),
}

pub fn draw(d: &Distribution, rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    match *d {
        Distribution::Constant(v) => v,
        Distribution::LogNormal { mean, cv, max } => random::lognormal(rng, mean, cv, max),
        Distribution::Normal { mean, sd, min, max } => random::normal(rng, mean, sd, min, max),
        Distribution::Uniform { min, max } => random::uniform(rng, min, max),
    }
}

impl Layout {
    pub fn new(ir: &ModelIr, rule_outputs: &[String]) -> Layout {
        let mut n = 0;
        let mut next = || {
            n += 1;
            n - 1
        };
        let attr = ir.cell_attrs.iter().map(|_| next()).collect();
        // A coefficient given by an expression is a cell kernel output: it lives in that
        // output's column (below), so that rules, contact rules and outputs read its value.
        let kinetic: Vec<Option<usize>> = ir
            .kinetics
            .iter()
            .map(|k| matches!(k.inside, CellValue::Sampled(_) if !k.is_uniform()).then(&mut next))
            .collect();
        let diffusivity: Vec<Option<usize>> = ir
            .species
            .iter()
            .map(|s| {
                let d = &s.diffusivity;
                matches!(d.inside, CellValue::Sampled(_) if !d.is_uniform()).then(&mut next)
            })
            .collect();
        let conc = ir.species.iter().map(|_| next()).collect();
        let grad_x = ir.species.iter().map(|_| next()).collect();
        let grad_y = ir.species.iter().map(|_| next()).collect();
        let rule: Vec<(String, usize)> = rule_outputs.iter().map(|r| (r.clone(), next())).collect();
        // Last, so that a model without states keeps the columns it always had.
        let state: Vec<usize> = ir.states.iter().map(|_| next()).collect();
        let column_of = |name: &str| rule.iter().find(|(n, _)| n == name).map(|(_, c)| *c);
        let kinetic = kinetic
            .into_iter()
            .zip(&ir.kinetics)
            .map(|(col, k)| match k.inside {
                CellValue::Expr(_) => column_of(&k.name),
                CellValue::Sampled(_) => col,
            })
            .collect();
        let diffusivity = diffusivity
            .into_iter()
            .zip(&ir.species)
            .map(|(col, s)| match s.diffusivity.inside {
                CellValue::Expr(_) => column_of(&s.diffusivity.name),
                CellValue::Sampled(_) => col,
            })
            .collect();
        Layout {
            attr,
            kinetic,
            diffusivity,
            conc,
            grad_x,
            grad_y,
            rule,
            state,
            count: n,
        }
    }

    pub fn rule(&self, name: &str) -> Option<usize> {
        self.rule.iter().find(|(n, _)| n == name).map(|(_, c)| *c)
    }

    /// Adds the columns to a fresh tissue and draws every cell's values, the drawn initial
    /// states included (states given by an expression are the engine's to evaluate).
    pub fn install(&self, ir: &ModelIr, t: &mut Tissue, streams: &Streams) {
        assert!(t.columns.is_empty(), "a fresh tissue");
        for _ in 0..self.count {
            t.add_column(0.0);
        }
        for (s, &col) in ir.states.iter().zip(&self.state) {
            t.column_kinds[col] = match s.division {
                Division::Copy => ColumnKind::Concentration,
                Division::Split => ColumnKind::Amount,
            };
        }
        for p in 0..t.cell_count() {
            self.draw_cell(ir, t, p, streams);
            self.draw_states(ir, t, p, streams);
        }
    }

    /// Draws cell `p`'s initial states from their distributions, from a stream of its own (a
    /// daughter's states follow its mother's, not a draw).
    fn draw_states(&self, ir: &ModelIr, t: &mut Tissue, p: usize, streams: &Streams) {
        if ir.states.is_empty() {
            return;
        }
        let mut rng = streams.rng(t.birth_id[p], Purpose::States);
        for (s, &col) in ir.states.iter().zip(&self.state) {
            if let CellValue::Sampled(d) = &s.initial {
                t.columns[col][p] = draw(d, &mut rng);
            }
        }
    }

    /// Draws cell `p`'s sampled values from its own stream.
    pub fn draw_cell(&self, ir: &ModelIr, t: &mut Tissue, p: usize, streams: &Streams) {
        let mut rng = streams.rng(t.birth_id[p], Purpose::Attributes);
        for (d, slot) in sampled(ir) {
            let col = match slot {
                Slot::Attr(i) => self.attr[i],
                Slot::Kinetic(i) => self.kinetic[i].expect("a column"),
                Slot::Diffusivity(i) => self.diffusivity[i].expect("a column"),
            };
            t.columns[col][p] = draw(d, &mut rng);
        }
    }
}
