//! The coupling's state between steps and its operations, in the order a step calls them.

use super::error::CouplingError;
use super::grid::{GridGeometry, NO_PARENT};
use super::velocity::Exterior;
use super::{gather, scatter, velocity};
use crate::mechanics::Tissue;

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
        scatter::fill(&self.parent, per_cell, outside, out)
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
