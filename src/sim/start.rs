//! What `check` and `run` find about a model before it runs, over the tissue it starts
//! from: its cells as the engine makes them (attributes drawn with the run's seed), the
//! summary with its verdicts, and the errors and warnings only those cells show.

use super::cells::Layout;
use super::engine::initial_tissue;
use crate::ir::model::ModelIr;
use crate::lang::diagnostics::Diagnostic;
use crate::mechanics::random::Streams;
use crate::report::{self, StartCell, StartingCells};

/// A starting tissue that needs more memory than this is not made for the numbers of
/// `check`: its cells are stood in for by one at the attributes' means.
pub const MAX_START_BYTES: f64 = 256.0 * 1024.0 * 1024.0;

/// The cells a run of `ir` with this seed starts from, as the engine makes them (before the
/// first step), or stand-ins at the means for a tissue too large to make here or one that
/// cannot be read.
pub fn starting_cells(ir: &ModelIr, seed: u64) -> StartingCells {
    if report::memory_needed(ir).tissue > MAX_START_BYTES {
        return StartingCells::at_means(ir);
    }
    let Ok(mut t) = initial_tissue(ir) else {
        return StartingCells::at_means(ir);
    };
    let layout = Layout::new(ir, &[]);
    layout.install(ir, &mut t, &Streams::new(seed));
    let cells = (0..t.cell_count())
        .map(|p| StartCell {
            area: t.area(p),
            perimeter: t.perimeter(p),
            target_area: t.target_area[p],
            centroid: t.centroid(p),
            phase: f64::from(t.phase[p]),
            attrs: layout.attr.iter().map(|&c| t.columns[c][p]).collect(),
            kinetics: layout
                .kinetic
                .iter()
                .map(|c| c.map(|c| t.columns[c][p]))
                .collect(),
        })
        .collect();
    StartingCells {
        cells,
        origin: report::Origin::Drawn { seed },
    }
}

/// What `check` (and `run`, before it starts) says about a checked model.
#[derive(Debug, Clone)]
pub struct Assessment {
    /// The summary `check` prints on standard output.
    pub summary: String,
    /// Whether the explicit schemes are stable at the model's time steps.
    pub stable: bool,
    /// Errors only the starting cells show (a diffusivity negative in one).
    pub errors: Vec<Diagnostic>,
    /// Warnings: a very large run, pointwise diffusion where D varies, central advection at a
    /// high cell Peclet number.
    pub warnings: Vec<String>,
}

impl Assessment {
    /// Whether the model may run: no error, and stable.
    pub fn ok(&self) -> bool {
        self.errors.is_empty() && self.stable
    }

    /// The summary's lines that make it unstable.
    pub fn unstable_lines(&self) -> impl Iterator<Item = &str> {
        self.summary
            .lines()
            .filter(|l| l.contains("UNSTABLE"))
            .map(str::trim)
    }
}

/// The summary, the verdicts, the errors and the warnings of `ir` over its starting cells
/// (drawn with `seed`).
pub fn assess(ir: &ModelIr, source: &str, display_path: &str, seed: u64) -> Assessment {
    let start = starting_cells(ir, seed);
    let (summary, stable) = report::summary_over(ir, source, display_path, &start);
    Assessment {
        summary,
        stable,
        errors: report::coefficient_errors(ir, &start),
        warnings: report::warnings(ir, &start),
    }
}
