//! Coupling between the tissue and the grid (physics.md section 6): scatter (each node's
//! parent cell and the values it carries), the velocity field, gather (per-cell means).
