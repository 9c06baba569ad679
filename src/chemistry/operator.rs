//! The diffusion operator node by node, boundaries included: the general (slow) path used on
//! the grid's edges and by the implicit sweeps.
//!
//! At node p, L c = w (c_W - c) + e (c_E - c) + s (c_S - c) + n (c_N - c) + src_x + src_y.
//! Conservative form: w = D_{i-1/2} / dx^2 with the harmonic mean of the two nodes'
//! diffusivities on each face (alpha D / dy^2 on y faces). Pointwise form: every face carries
//! the node's own D. A Neumann or zero-flux edge mirrors the inner neighbour
//! (c_ghost = c_inner + 2 h g, the ghost face as the inner face), so the inner coefficient
//! doubles and src = 2 h g times it.

use super::grid::{Grid, NodeValues};
use super::inputs::{BoundaryCondition, SpeciesInputs};
use crate::ir::model::{DiffusionForm, Side};

/// Harmonic mean of two diffusivities; zero if either is zero (an impermeable face).
#[inline(always)]
pub(crate) fn harmonic(a: f64, b: f64) -> f64 {
    let s = a + b;
    let h = 2.0 * a * b / s;
    if s > 0.0 { h } else { 0.0 }
}

pub(crate) struct Operator<'a> {
    pub grid: Grid,
    pub d: NodeValues<'a>,
    pub alpha: f64,
    pub conservative: bool,
    pub bc: [BoundaryCondition<'a>; 4],
}

/// Coefficients of one direction at one node: lower neighbour, upper neighbour, source.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Line {
    pub lo: f64,
    pub up: f64,
    pub src: f64,
}

fn neumann(bc: BoundaryCondition, k: usize) -> f64 {
    match bc {
        BoundaryCondition::Neumann(g) => g[k],
        _ => 0.0,
    }
}

impl<'a> Operator<'a> {
    pub fn new(grid: &Grid, sp: &SpeciesInputs<'a>, form: DiffusionForm) -> Operator<'a> {
        Operator {
            grid: *grid,
            d: sp.diffusivity,
            alpha: sp.anisotropy,
            conservative: form == DiffusionForm::Conservative,
            bc: sp.boundaries,
        }
    }

    /// Diffusivity of the face between node p and its neighbour q, as seen from p.
    #[inline(always)]
    fn face(&self, p: usize, q: usize) -> f64 {
        match self.d {
            NodeValues::Uniform(v) => v,
            NodeValues::PerNode(d) => {
                if self.conservative {
                    harmonic(d[p], d[q])
                } else {
                    d[p]
                }
            }
        }
    }

    #[inline]
    pub fn x(&self, i: usize, j: usize) -> Line {
        let g = &self.grid;
        let p = j * g.nx + i;
        let k = 1.0 / (g.dx * g.dx);
        if i == 0 {
            let f = 2.0 * k * self.face(p, p + 1);
            Line {
                lo: 0.0,
                up: f,
                src: f * g.dx * neumann(self.bc[Side::West as usize], j),
            }
        } else if i == g.nx - 1 {
            let f = 2.0 * k * self.face(p, p - 1);
            Line {
                lo: f,
                up: 0.0,
                src: f * g.dx * neumann(self.bc[Side::East as usize], j),
            }
        } else {
            Line {
                lo: k * self.face(p, p - 1),
                up: k * self.face(p, p + 1),
                src: 0.0,
            }
        }
    }

    #[inline]
    pub fn y(&self, i: usize, j: usize) -> Line {
        let g = &self.grid;
        let p = j * g.nx + i;
        let k = self.alpha / (g.dy * g.dy);
        if j == 0 {
            let f = 2.0 * k * self.face(p, p + g.nx);
            Line {
                lo: 0.0,
                up: f,
                src: f * g.dy * neumann(self.bc[Side::South as usize], i),
            }
        } else if j == g.ny - 1 {
            let f = 2.0 * k * self.face(p, p - g.nx);
            Line {
                lo: f,
                up: 0.0,
                src: f * g.dy * neumann(self.bc[Side::North as usize], i),
            }
        } else {
            Line {
                lo: k * self.face(p, p - g.nx),
                up: k * self.face(p, p + g.nx),
                src: 0.0,
            }
        }
    }

    /// Lx c at node (i, j).
    #[inline]
    pub fn apply_x(&self, c: &[f64], i: usize, j: usize) -> f64 {
        let g = &self.grid;
        let p = j * g.nx + i;
        let l = self.x(i, j);
        let cw = if i > 0 { c[p - 1] } else { 0.0 };
        let ce = if i + 1 < g.nx { c[p + 1] } else { 0.0 };
        l.lo * (cw - c[p]) + l.up * (ce - c[p]) + l.src
    }

    /// Ly c at node (i, j).
    #[inline]
    pub fn apply_y(&self, c: &[f64], i: usize, j: usize) -> f64 {
        let g = &self.grid;
        let p = j * g.nx + i;
        let l = self.y(i, j);
        let cs = if j > 0 { c[p - g.nx] } else { 0.0 };
        let cn = if j + 1 < g.ny { c[p + g.nx] } else { 0.0 };
        l.lo * (cs - c[p]) + l.up * (cn - c[p]) + l.src
    }

    /// Ly at the nodes of column `i` of a field whose column `i` holds `col` (south to
    /// north), as [`Operator::apply_y`] computes it.
    pub fn line_y(&self, i: usize, col: &[f64]) -> Vec<f64> {
        let ny = self.grid.ny;
        (0..ny)
            .map(|j| {
                let l = self.y(i, j);
                let cs = if j > 0 { col[j - 1] } else { 0.0 };
                let cn = if j + 1 < ny { col[j + 1] } else { 0.0 };
                l.lo * (cs - col[j]) + l.up * (cn - col[j]) + l.src
            })
            .collect()
    }
}

/// Sets the nodes of every Dirichlet side to their values (corners: the later side in
/// west, east, south, north order wins).
pub(crate) fn impose_dirichlet(g: &Grid, sp: &SpeciesInputs, c: &mut [f64]) {
    for side in Side::ALL {
        if let BoundaryCondition::Dirichlet(v) = sp.boundary(side) {
            match side {
                Side::West => (0..g.ny).for_each(|j| c[j * g.nx] = v[j]),
                Side::East => (0..g.ny).for_each(|j| c[j * g.nx + g.nx - 1] = v[j]),
                Side::South => c[..g.nx].copy_from_slice(v),
                Side::North => c[(g.ny - 1) * g.nx..].copy_from_slice(v),
            }
        }
    }
}
