//! What a run will need in memory, from the checked model alone: the grid's arrays, the
//! tissue once remeshed (its outline cut to edges of at most `max_edge_length`), and what
//! the run keeps per frame. `check` prints it; a run can refuse to start beyond the memory
//! it has ([`memory_needed`]).

use crate::ir::model::*;
use std::fmt::Write;

/// Bytes per grid node besides the species: its coordinates (2 f64).
const NODE_BASE: usize = 16;
/// Bytes per grid node per species: the concentration, the next step's and the reaction's
/// source (3 f64), and the kernel's output while it is evaluated (1 f64).
const NODE_PER_SPECIES: usize = 32;
/// Bytes per vertex the mechanics keeps: position, velocity and rest length in the tissue
/// (5 f64), the forces (2 f64), the contact cell list's sorted copies and indices (some
/// 20 f64), and the remeshing's copy of a cell being cut (measured: about 270 B per vertex
/// on a circle of 10^6 vertices).
pub const BYTES_PER_VERTEX: usize = 280;
/// Bytes per cell: its columns (target area, type, ids, birth time, offsets) and the
/// per-cell values of the kernels, besides the model's attributes (8 B each).
const CELL_BASE: usize = 128;
/// Bytes the run keeps per frame written: its summary row and its entries in the `.pvd`
/// indexes, which are rewritten whole at every frame.
pub const BYTES_PER_FRAME: usize = 200;

/// What a run will need, in bytes, and what it is made of.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Memory {
    /// The grid's arrays (0 without species).
    pub grid: f64,
    /// Vertices and cells of the tissue once remeshed, before the first step.
    pub vertices: f64,
    pub cells: f64,
    /// The tissue's bytes at the start (remeshed).
    pub tissue: f64,
    /// The summary rows and frame indexes the run keeps until it ends.
    pub frames: f64,
}

impl Memory {
    /// Everything at once: the least a run needs (the tissue grows as cells divide).
    pub fn total(&self) -> f64 {
        self.grid + self.tissue + self.frames
    }
}

/// The bytes one grid node takes for this model.
fn bytes_per_node(ir: &ModelIr) -> usize {
    let ns = ir.species.len();
    if ns == 0 {
        return 0;
    }
    let mut arrays = 0;
    arrays += ir
        .species
        .iter()
        .filter(|s| !s.diffusivity.is_uniform())
        .count();
    arrays += ir.kinetics.iter().filter(|k| !k.is_uniform()).count();
    if ir.numerics.reaction == ReactionScheme::Exponential {
        arrays += ns;
    }
    if ir.species.iter().any(|s| s.advection) {
        // The velocity at the nodes.
        arrays += 2;
    }
    if !matches!(ir.tissue, Tissue::None) {
        // Which cell covers each node (u32) and whether a node is inside one.
        arrays += 1;
    }
    NODE_BASE + NODE_PER_SPECIES * ns + 8 * arrays + 4
}

/// What a run of `ir` will need in memory at least: the grid, the remeshed starting tissue
/// and its frames. A run may refuse to start when [`Memory::total`] exceeds the memory it
/// has.
pub fn memory_needed(ir: &ModelIr) -> Memory {
    let nodes = ir.domain.nodes() as f64;
    let grid = nodes * bytes_per_node(ir) as f64;
    let lmax = ir.mechanics.get("max_edge_length");
    let vertices = ir.tissue.remeshed_vertices(lmax);
    let cells = ir.tissue.cells() as f64;
    let per_cell = CELL_BASE + 8 * (ir.cell_attrs.len() + ir.kinetics.len() + 3 * ir.species.len());
    let tissue = vertices * BYTES_PER_VERTEX as f64 + cells * per_cell as f64;
    Memory {
        grid,
        vertices,
        cells,
        tissue,
        frames: ir.time.frames as f64 * BYTES_PER_FRAME as f64,
    }
}

/// `12.3 MiB`.
pub fn fmt_bytes(b: f64) -> String {
    const UNITS: [&str; 5] = ["KiB", "MiB", "GiB", "TiB", "PiB"];
    if b < 1024.0 {
        return format!("{b:.0} B");
    }
    let mut v = b / 1024.0;
    let mut unit = 0;
    while v >= 1024.0 && unit + 1 < UNITS.len() {
        v /= 1024.0;
        unit += 1;
    }
    format!("{v:.1} {}", UNITS[unit])
}

/// The `memory` line.
pub(super) fn write_memory(o: &mut String, ir: &ModelIr) {
    let m = memory_needed(ir);
    let mut parts = Vec::new();
    if m.grid > 0.0 {
        parts.push(format!("grid {}", fmt_bytes(m.grid)));
    }
    if m.cells > 0.0 {
        parts.push(format!(
            "tissue {} for {} vertices once remeshed to edges of at most {}",
            fmt_bytes(m.tissue),
            crate::text::sig3(m.vertices),
            ir.mechanics.get("max_edge_length")
        ));
    }
    if m.frames >= 1024.0 * 1024.0 {
        parts.push(format!("frames {}", fmt_bytes(m.frames)));
    }
    let _ = write!(
        o,
        "memory     about {} at the start ({})",
        fmt_bytes(m.total()),
        if parts.is_empty() {
            "nothing large".to_string()
        } else {
            parts.join(", ")
        }
    );
    if m.cells > 0.0 {
        let _ = write!(
            o,
            ", plus {BYTES_PER_VERTEX} B per vertex as the tissue grows"
        );
    }
    o.push('\n');
}

/// Warnings about a run's size that `check` prints on stderr: more frames or vertices than
/// a run is likely meant to have.
pub fn size_warnings(ir: &ModelIr) -> Vec<String> {
    let mut out = Vec::new();
    let m = memory_needed(ir);
    let frames = ir.time.frames;
    if frames > MANY_FRAMES {
        out.push(format!(
            "{frames} frames: each writes a file per output (cells, grid) and rewrites the run's indexes, and the run keeps about {} of summary rows in memory; {} frames or fewer are usually enough (`frames = ...` in `time`)",
            fmt_bytes(m.frames),
            MANY_FRAMES
        ));
    }
    if m.vertices > MANY_VERTICES {
        out.push(format!(
            "the tissue starts with about {} vertices once remeshed ({} in memory): every step computes forces and contacts for each; check `vertices`, the tissue's size and `max_edge_length`",
            crate::text::sig3(m.vertices),
            fmt_bytes(m.tissue)
        ));
    }
    out
}

/// More frames than this draw a warning.
pub const MANY_FRAMES: u64 = 100_000;
/// More vertices than this at the start draw a warning.
pub const MANY_VERTICES: f64 = 1e6;
