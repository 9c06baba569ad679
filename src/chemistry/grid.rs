//! The node lattice and coefficients over it.

use super::error::{ChemistryError, InputError};
use crate::ir::model::{Domain, Side};

/// The node lattice. Nodes lie on the domain edges: x runs from x0 to x0 + (nx - 1) dx.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub nx: usize,
    pub ny: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

impl Grid {
    pub fn new(
        nx: usize,
        ny: usize,
        x0: f64,
        y0: f64,
        dx: f64,
        dy: f64,
    ) -> Result<Grid, ChemistryError> {
        if nx < 3 || ny < 3 {
            return Err(InputError::GridTooSmall { nx, ny }.into());
        }
        for (name, h) in [("dx", dx), ("dy", dy)] {
            if !(h > 0.0 && h.is_finite()) {
                return Err(InputError::Spacing { name, value: h }.into());
            }
        }
        if !(x0.is_finite() && y0.is_finite()) {
            return Err(InputError::Origin { x0, y0 }.into());
        }
        Ok(Grid {
            nx,
            ny,
            x0,
            y0,
            dx,
            dy,
        })
    }

    /// The grid of a checked model's domain.
    pub fn from_domain(d: &Domain) -> Result<Grid, ChemistryError> {
        Grid::new(d.nx, d.ny, d.x0, d.y0, d.dx, d.dy)
    }

    pub fn nodes(&self) -> usize {
        self.nx * self.ny
    }

    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }

    pub fn x(&self, i: usize) -> f64 {
        self.x0 + i as f64 * self.dx
    }

    pub fn y(&self, j: usize) -> f64 {
        self.y0 + j as f64 * self.dy
    }

    /// Area of node (i, j)'s control volume: dx dy inside, half on an edge, a quarter in a
    /// corner. The conservative scheme conserves the sum of c times these weights.
    pub fn node_area(&self, i: usize, j: usize) -> f64 {
        let wx = if i == 0 || i == self.nx - 1 { 0.5 } else { 1.0 };
        let wy = if j == 0 || j == self.ny - 1 { 0.5 } else { 1.0 };
        wx * wy * self.dx * self.dy
    }

    /// Number of nodes along a side (ny for west and east, nx for south and north).
    pub fn side_len(&self, side: Side) -> usize {
        match side {
            Side::West | Side::East => self.ny,
            Side::South | Side::North => self.nx,
        }
    }
}

/// A coefficient over the grid: one number, or one value per node (index j * nx + i).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum NodeValues<'a> {
    Uniform(f64),
    PerNode(&'a [f64]),
}

impl NodeValues<'_> {
    #[inline(always)]
    pub fn at(&self, p: usize) -> f64 {
        match self {
            NodeValues::Uniform(v) => *v,
            NodeValues::PerNode(a) => a[p],
        }
    }

    /// The largest value (for the stability guard).
    pub fn max(&self) -> f64 {
        match self {
            NodeValues::Uniform(v) => *v,
            NodeValues::PerNode(a) => max_of(a),
        }
    }
}

/// The largest value of `a` (NaN ignored; -inf if empty). Eight running maxima instead of one
/// chain, so that the loop vectorises; max is exact, so the grouping does not change the result.
pub fn max_of(a: &[f64]) -> f64 {
    let mut m = [f64::NEG_INFINITY; 8];
    let chunks = a.chunks_exact(8);
    let rest = chunks.remainder();
    for c in chunks {
        for k in 0..8 {
            m[k] = m[k].max(c[k]);
        }
    }
    m.into_iter()
        .chain(rest.iter().copied())
        .fold(f64::NEG_INFINITY, f64::max)
}
