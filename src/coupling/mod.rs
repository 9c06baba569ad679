//! Coupling between the tissue and the grid (physics.md section 6): scatter (each node's
//! parent cell and the values it carries), the velocity field, gather (per-cell means).
//!
//! The grid is plain geometry ([`GridGeometry`]: node (i, j) at (x0 + i dx, y0 + j dy), index
//! j * nx + i) and fields are `&[f64]` slices in that order, so this module does not depend on
//! the grid solver. A [`Coupling`] keeps the parent array and the scratch between steps:
//!
//! 1. [`Coupling::scatter`] finds every node's parent cell by scanline rasterisation, with
//!    exactly the even-odd result of [`crate::geometry::point_in_polygon`] and the
//!    lowest cell index where cells overlap ([`scatter`]);
//! 2. [`Coupling::fill`] / [`fill`] write per-node values from per-cell values, and
//!    [`Coupling::velocity`] the advection velocity ([`velocity`]);
//! 3. [`Coupling::gather`] averages a field and its gradient over each cell ([`gather`]).
//!
//! The rules and where they differ from the seed's program are in `docs/coupling.md`.

mod error;
pub mod gather;
mod grid;
pub mod scatter;
mod state;
pub mod velocity;

pub use error::CouplingError;
pub use gather::{interpolate, node_gradient};
pub use grid::{GridGeometry, NO_PARENT};
pub use scatter::fill;
pub use state::Coupling;
pub use velocity::Exterior;
