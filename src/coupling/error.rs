//! What the coupling refuses.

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
