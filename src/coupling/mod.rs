//! Coupling between the tissue and the grid (physics.md section 6): scatter (each node's
//! parent cell and the values it carries), the velocity field, gather (per-cell means).
//!
//! The grid is plain geometry ([`GridGeometry`]: node (i, j) at (x0 + i dx, y0 + j dy), index
//! j * nx + i) and fields are `&[f64]` slices in that order, so this module does not depend on
//! the grid solver. A [`Coupling`] keeps the parent array and the scratch between steps:
//!
//! 1. [`Coupling::scatter`] finds every node's parent cell by scanline rasterisation, with
//!    exactly the even-odd result of [`crate::mechanics::tissue::point_in_polygon`] and the
//!    lowest cell index where cells overlap ([`scatter`]);
//! 2. [`Coupling::fill`] / [`fill`] write per-node values from per-cell values, and
//!    [`Coupling::velocity`] the advection velocity ([`velocity`]);
//! 3. [`Coupling::gather`] averages a field and its gradient over each cell ([`gather`]).
//!
//! The rules and where they differ from the seed's program are in `docs/coupling.md`.

pub mod gather;
pub mod scatter;
pub mod velocity;

pub use gather::{interpolate, node_gradient};
pub use scatter::fill;
pub use velocity::Exterior;

use crate::mechanics::Tissue;

/// The parent of a node that lies in no cell.
pub const NO_PARENT: u32 = u32::MAX;

/// A uniform grid as geometry only: `nx` x `ny` nodes, node (i, j) at
/// (x0 + i dx, y0 + j dy), stored at index j * nx + i (x fastest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    pub nx: usize,
    pub ny: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

impl GridGeometry {
    /// A checked grid: at least 2 x 2 nodes (gradients need two nodes per axis), finite origin,
    /// positive finite spacings, fewer than 2^32 nodes (node indices are kept as `u32`).
    pub fn new(
        nx: usize,
        ny: usize,
        x0: f64,
        y0: f64,
        dx: f64,
        dy: f64,
    ) -> Result<Self, CouplingError> {
        let g = GridGeometry {
            nx,
            ny,
            x0,
            y0,
            dx,
            dy,
        };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<(), CouplingError> {
        if self.nx < 2 || self.ny < 2 {
            return Err(CouplingError::GridTooSmall {
                nx: self.nx,
                ny: self.ny,
            });
        }
        if self
            .nx
            .checked_mul(self.ny)
            .is_none_or(|n| n > u32::MAX as usize)
        {
            return Err(CouplingError::GridTooLarge {
                nx: self.nx,
                ny: self.ny,
            });
        }
        if !(self.x0.is_finite() && self.y0.is_finite()) {
            return Err(CouplingError::BadOrigin {
                x0: self.x0,
                y0: self.y0,
            });
        }
        if !(self.dx.is_finite() && self.dx > 0.0 && self.dy.is_finite() && self.dy > 0.0) {
            return Err(CouplingError::BadSpacing {
                dx: self.dx,
                dy: self.dy,
            });
        }
        Ok(())
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }
    /// x of column i. Every node position in this module is computed by this expression, so
    /// that the rasteriser and a brute-force even-odd test see the same numbers.
    #[inline]
    pub fn node_x(&self, i: usize) -> f64 {
        self.x0 + i as f64 * self.dx
    }
    #[inline]
    pub fn node_y(&self, j: usize) -> f64 {
        self.y0 + j as f64 * self.dy
    }
    /// The first column i (0..=nx) with node_x(i) >= x; nx if none.
    #[inline]
    pub fn first_col_at_or_after(&self, x: f64) -> usize {
        first_at_or_after(x, self.x0, self.dx, self.nx)
    }
    /// The first row j (0..=ny) with node_y(j) >= y; ny if none.
    #[inline]
    pub fn first_row_at_or_after(&self, y: f64) -> usize {
        first_at_or_after(y, self.y0, self.dy, self.ny)
    }
}

/// Smallest k in 0..=n with k == n or origin + k spacing >= v. The scaled offset only
/// guesses k; the guess is checked against the exact node coordinates (non-decreasing in k)
/// and corrected by one step, or by a binary search where rounding put it farther off, so
/// the answer agrees with comparing v to every node. (Plain `while` corrections get
/// vectorised by the compiler into a block search that costs ten times more here.)
#[inline]
fn first_at_or_after(v: f64, origin: f64, spacing: f64, n: usize) -> usize {
    // k <= n < 2^32 (checked grids): the u32 conversion is one instruction and exact.
    let at = |k: usize| origin + (k as u32) as f64 * spacing;
    let t = (v - origin) * (1.0 / spacing);
    let k = if t >= n as f64 {
        n
    } else if t > 0.0 {
        t as usize
    } else {
        0
    };
    // Smallest m in lo..=hi with at(m) >= v, given that hi is such an m (or hi == n).
    let search = |mut lo: usize, mut hi: usize| {
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if at(mid) >= v {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    };
    if k > 0 && at(k - 1) >= v {
        if k == 1 || at(k - 2) < v {
            return k - 1;
        }
        return search(0, k - 2);
    }
    if k < n && at(k) < v {
        if k + 1 == n || at(k + 1) >= v {
            return k + 1;
        }
        return search(k + 2, n);
    }
    k
}

/// What the coupling refuses, with what was wrong.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CouplingError {
    #[error("the grid needs at least 2 x 2 nodes, got {nx} x {ny}")]
    GridTooSmall { nx: usize, ny: usize },
    #[error("a grid of {nx} x {ny} nodes is too large (at most 2^32 - 1 nodes)")]
    GridTooLarge { nx: usize, ny: usize },
    #[error("the grid origin ({x0}, {y0}) is not finite")]
    BadOrigin { x0: f64, y0: f64 },
    #[error("the grid spacings must be positive and finite, got dx = {dx}, dy = {dy}")]
    BadSpacing { dx: f64, dy: f64 },
    #[error("the tissue's arrays disagree: {what}")]
    BadTissue { what: String },
    #[error("cell {cell} has {vertices} vertices; a cell needs at least 3")]
    TooFewVertices { cell: usize, vertices: usize },
    #[error("vertex {vertex} (cell {cell}) has a non-finite position ({x}, {y})")]
    NonFiniteVertex {
        vertex: usize,
        cell: usize,
        x: f64,
        y: f64,
    },
    #[error("too many cells for the parent array: {cells} (at most 2^32 - 2)")]
    TooManyCells { cells: usize },
    #[error("{what}: expected {expected} values, got {got}")]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("node {node} has parent {parent}, but only {cells} per-cell values were given")]
    BadParent {
        node: usize,
        parent: u32,
        cells: usize,
    },
    #[error(
        "the last scatter saw {scattered} cells but the tissue has {cells}: scatter the tissue \
         again after cells are added or removed"
    )]
    StaleScatter { scattered: usize, cells: usize },
    #[error(
        "no scatter has run yet: scatter the tissue before filling, gathering or interpolating"
    )]
    NotScattered,
    #[error("the velocity cutoff radius must be positive and finite, got {0}")]
    BadCutoff(f64),
}

/// The coupling's state between steps: the grid, each node's parent cell, and the scratch of
/// the scatter, the velocity field and the gather.
#[derive(Debug, Clone)]
pub struct Coupling {
    geom: GridGeometry,
    /// Per node: the index of the cell that contains it, or [`NO_PARENT`].
    parent: Vec<u32>,
    /// Cell count at the last scatter (`None` before the first).
    scattered_cells: Option<usize>,
    scatter: scatter::Scratch,
    /// Each cell's nodes as row runs, in node order; rebuilt after a scatter when needed.
    runs: gather::Runs,
    runs_valid: bool,
    velocity: velocity::Scratch,
}

impl Coupling {
    /// A coupling for this grid; every node starts with no parent.
    pub fn new(geom: GridGeometry) -> Result<Self, CouplingError> {
        geom.validate()?;
        Ok(Coupling {
            geom,
            parent: vec![NO_PARENT; geom.len()],
            scattered_cells: None,
            scatter: scatter::Scratch::new(geom),
            runs: gather::Runs::default(),
            runs_valid: false,
            velocity: velocity::Scratch::default(),
        })
    }

    pub fn geometry(&self) -> &GridGeometry {
        &self.geom
    }

    /// Per node (index j * nx + i): the cell that contains it, or [`NO_PARENT`].
    pub fn parent(&self) -> &[u32] {
        &self.parent
    }

    /// Finds every node's parent cell in `tissue` (see [`scatter`]). The result depends only
    /// on the tissue's current polygons, so it is right after any change to the cells
    /// (division, removal, reordering) without a separate remapping step.
    pub fn scatter(&mut self, tissue: &Tissue) -> Result<(), CouplingError> {
        // Mark the state unusable first: a failed scatter must not leave old parents that
        // look valid for the new tissue.
        self.scattered_cells = None;
        self.runs_valid = false;
        scatter::scatter(&self.geom, tissue, &mut self.parent, &mut self.scatter)?;
        self.scattered_cells = Some(tissue.cell_count());
        Ok(())
    }

    /// Per node: `per_cell[parent]`, or `outside` where no cell contains the node.
    pub fn fill(
        &self,
        per_cell: &[f64],
        outside: f64,
        out: &mut [f64],
    ) -> Result<(), CouplingError> {
        let cells = self.require_scatter()?;
        if per_cell.len() != cells {
            return Err(CouplingError::Length {
                what: "per-cell values",
                expected: cells,
                got: per_cell.len(),
            });
        }
        fill(&self.parent, per_cell, outside, out)
    }

    /// Per node: 1 inside a cell, 0 outside.
    pub fn fill_inside(&self, out: &mut [f64]) -> Result<(), CouplingError> {
        self.require_scatter()?;
        scatter::fill_inside(&self.parent, out)
    }

    /// The advection velocity at every node (see [`velocity`]) from the tissue's vertex
    /// velocities and the parents of the last scatter.
    pub fn velocity(
        &mut self,
        tissue: &Tissue,
        exterior: Exterior,
        vx: &mut [f64],
        vy: &mut [f64],
    ) -> Result<(), CouplingError> {
        self.require_same_cells(tissue)?;
        velocity::velocity(
            &self.geom,
            tissue,
            &self.parent,
            exterior,
            vx,
            vy,
            &mut self.velocity,
        )
    }

    /// Each cell's mean of `field` over its nodes into `mean` and, if asked, of the field's
    /// gradient into `grad = (grad_x, grad_y)`; cells with no node get the bilinear
    /// interpolation at their centroid (see [`gather`]).
    pub fn gather(
        &mut self,
        tissue: &Tissue,
        field: &[f64],
        mean: &mut [f64],
        grad: Option<(&mut [f64], &mut [f64])>,
    ) -> Result<(), CouplingError> {
        let cells = self.require_same_cells(tissue)?;
        if !self.runs_valid {
            self.runs.build(&self.geom, &self.parent, cells);
            self.runs_valid = true;
        }
        gather::gather(&self.geom, tissue, &self.runs, field, mean, grad)
    }

    /// Number of grid nodes inside cell `p` at the last scatter (`None` before a scatter or
    /// for a cell index out of range).
    pub fn node_count(&mut self, p: usize) -> Option<usize> {
        let cells = self.scattered_cells?;
        if p >= cells {
            return None;
        }
        if !self.runs_valid {
            self.runs.build(&self.geom, &self.parent, cells);
            self.runs_valid = true;
        }
        Some(self.runs.node_count(p))
    }

    fn require_scatter(&self) -> Result<usize, CouplingError> {
        self.scattered_cells.ok_or(CouplingError::NotScattered)
    }

    fn require_same_cells(&self, tissue: &Tissue) -> Result<usize, CouplingError> {
        match self.scattered_cells {
            Some(n) if n == tissue.cell_count() => Ok(n),
            Some(n) => Err(CouplingError::StaleScatter {
                scattered: n,
                cells: tissue.cell_count(),
            }),
            None => Err(CouplingError::NotScattered),
        }
    }
}
