//! What `polymorph check` tells a modeller: the model at a glance (`summary`), the
//! stability numbers of the chemistry (`chemistry`) and of the mechanics (`mechanics`) with
//! their verdicts, the cell states' stiffness (`states`), what the run will need in memory (`memory`), all evaluated over the cells
//! the run starts from (`start`).

mod chemistry;
mod mechanics;
mod memory;
mod notes;
mod start;
mod states;
mod summary;

pub use chemistry::{
    CoefficientRange, DECAY_LIMIT, DIFFUSION_LIMIT, PECLET_CENTRAL, SpeciesStability,
    coefficient_errors, coefficient_range, coefficient_range_over, species_bounds, stability,
    stability_over,
};
pub use mechanics::{mechanics_bounds, stiffnesses};
pub use memory::{
    BYTES_PER_FRAME, BYTES_PER_VERTEX, Memory, fmt_bytes, memory_needed, size_warnings,
};
pub use notes::{has_shrinking_cells, removal_note};
pub use start::{EVALUATED_CELLS, Extent, Origin, StartCell, StartingCells};
pub use summary::{summary, summary_over, warnings};
