//! The cells a run starts from, as `check` sees them: each starting cell's geometry and
//! drawn attributes, over which the coefficients and rules given by expressions are
//! evaluated (the engine makes them: `sim::start`).

use crate::ir::expr::{CellAttr, Handle, Input};
use crate::ir::model::*;
use crate::jit::interp;

/// One starting cell, as its cell-scope expressions read it.
#[derive(Debug, Clone, PartialEq)]
pub struct StartCell {
    pub area: f64,
    pub perimeter: f64,
    pub target_area: f64,
    pub centroid: (f64, f64),
    pub phase: f64,
    /// Per cell attribute (`ir.cell_attrs`): its value in this cell.
    pub attrs: Vec<f64>,
    /// Per kinetic coefficient: its value drawn for this cell (`None` when it is not drawn).
    pub kinetics: Vec<Option<f64>>,
}

/// Where the starting cells come from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Origin {
    /// The tissue the run starts from, its attributes drawn with this seed.
    Drawn { seed: u64 },
    /// Not made (too large, or not asked for): one round cell of area pi with every
    /// attribute at its mean.
    Means,
}

/// The starting cells.
#[derive(Debug, Clone, PartialEq)]
pub struct StartingCells {
    pub cells: Vec<StartCell>,
    pub origin: Origin,
}

/// The most starting cells an expression is evaluated over; of a larger tissue, an evenly
/// spread sample of this many.
pub const EVALUATED_CELLS: usize = 20_000;

/// The values of a cell expression over the starting cells.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    pub min: f64,
    /// The cell (its index) and the cell type where it is smallest.
    pub min_at: (usize, usize),
    pub max: f64,
    pub mean: f64,
}

impl StartingCells {
    /// Stand-ins for a tissue that is not made: one round cell of area pi with every
    /// attribute at its mean (none without a tissue).
    pub fn at_means(ir: &ModelIr) -> Self {
        let cells = if matches!(ir.tissue, Tissue::None) {
            Vec::new()
        } else {
            let pi = std::f64::consts::PI;
            vec![StartCell {
                area: pi,
                perimeter: 2.0 * pi,
                target_area: pi,
                centroid: (0.0, 0.0),
                phase: 0.0,
                attrs: ir
                    .cell_attrs
                    .iter()
                    .map(|a| match &a.init {
                        CellValue::Sampled(d) => d.mean(),
                        CellValue::Expr(_) => 0.0,
                    })
                    .collect(),
                kinetics: ir
                    .kinetics
                    .iter()
                    .map(|k| match &k.inside {
                        CellValue::Sampled(d) if !k.is_uniform() => Some(d.mean()),
                        _ => None,
                    })
                    .collect(),
            }]
        };
        StartingCells {
            cells,
            origin: Origin::Means,
        }
    }

    /// The cells to evaluate over, with their indices: all, or an evenly spread sample.
    pub fn sample(&self) -> impl Iterator<Item = (usize, &StartCell)> {
        let step = self.cells.len().div_ceil(EVALUATED_CELLS).max(1);
        self.cells.iter().enumerate().step_by(step)
    }

    /// How `check` says where the values come from.
    pub fn words(&self) -> String {
        match self.origin {
            Origin::Drawn { seed } => {
                let n = self.cells.len();
                let sampled = if n > EVALUATED_CELLS {
                    format!(" (a sample of {EVALUATED_CELLS})")
                } else {
                    String::new()
                };
                format!(
                    "over the {n} starting cell{}{sampled}, drawn with seed {seed}",
                    if n == 1 { "" } else { "s" }
                )
            }
            Origin::Means => {
                "for a round cell of area pi with the attributes at their means".into()
            }
        }
    }

    /// The range of a cell-scope expression over the starting cells, for every cell type
    /// (the `type` rule may give any) and the gathered concentrations at 0 and 1 with no
    /// gradient; `None` without cells.
    pub fn extent(&self, ir: &ModelIr, h: Handle) -> Option<Extent> {
        let mut out: Option<Extent> = None;
        let mut sum = 0.0;
        let mut count = 0usize;
        let types = ir.cell_types.len().max(1);
        for (p, cell) in self.sample() {
            for ty in 0..types {
                for c in [0.0, 1.0] {
                    let env = |i: Input| self.input(ir, cell, p, ty, c, i);
                    let v = interp::eval(&ir.arena, h, &env).f64();
                    sum += v;
                    count += 1;
                    let e = out.get_or_insert(Extent {
                        min: v,
                        min_at: (p, ty),
                        max: v,
                        mean: v,
                    });
                    if v < e.min || v.is_nan() {
                        (e.min, e.min_at) = (v, (p, ty));
                    }
                    e.max = e.max.max(v);
                }
            }
        }
        out.map(|e| Extent {
            mean: sum / count as f64,
            ..e
        })
    }

    /// The value of input `i` in `cell` (index `p`) of type `ty`, with the gathered
    /// concentrations at `c` and no gradient, at t = 0.
    pub fn input(
        &self,
        ir: &ModelIr,
        cell: &StartCell,
        p: usize,
        ty: usize,
        c: f64,
        i: Input,
    ) -> f64 {
        match i {
            Input::Cell(_, a) => match a {
                CellAttr::Area => cell.area,
                CellAttr::Perimeter => cell.perimeter,
                CellAttr::TargetArea => cell.target_area,
                CellAttr::Type => ty as f64,
                CellAttr::Index => p as f64,
                CellAttr::Age => 0.0,
                CellAttr::CentroidX => cell.centroid.0,
                CellAttr::CentroidY => cell.centroid.1,
                CellAttr::Phase => cell.phase,
                CellAttr::Attr(k) => cell.attrs.get(k as usize).copied().unwrap_or(0.0),
                CellAttr::Kinetic(k) => cell
                    .kinetics
                    .get(k as usize)
                    .copied()
                    .flatten()
                    .unwrap_or_else(|| ir.kinetics[k as usize].outside),
                CellAttr::Species(_) => c,
                CellAttr::GradX(_) | CellAttr::GradY(_) => 0.0,
                // A state at its initial value: a draw's mean, an expression of the cell.
                CellAttr::State(k) => match &ir.states[k as usize].initial {
                    CellValue::Sampled(d) => d.mean(),
                    CellValue::Expr(h) => {
                        let env = |i: Input| self.input(ir, cell, p, ty, c, i);
                        interp::eval(&ir.arena, *h, &env).f64()
                    }
                },
            },
            Input::Param(k) => ir.params[k as usize].value,
            Input::CellCount => self.cells.len() as f64,
            Input::Species(_) => c,
            Input::Inside => 1.0,
            _ => 0.0,
        }
    }
}
