//! What the caller asks for (the options), and why a picture could not be made.

use std::io;
use std::path::PathBuf;

use crate::io::vtk_read::ReadError;

/// How cells are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CellStyle {
    /// Outlined over a grid field (so the field stays visible), filled without one.
    #[default]
    Auto,
    /// Filled with their colour, with a thin dark outline.
    Fill,
    /// Only their outline, drawn thick in their colour over a dark halo.
    Outline,
}

/// Which part of the plane a picture shows when no explicit window is given.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Zoom {
    /// The grid's extent and the cells' (the whole domain of a run).
    #[default]
    Domain,
    /// The tissue's bounding box with a margin of a tenth of its larger side, within the grid
    /// (the whole domain when there are no cells).
    Tissue,
}

/// What to draw and how.
#[derive(Debug, Clone, PartialEq)]
pub struct RenderOptions {
    /// The grid field of the heat map; `None`: the first `Float64` scalar field (the first
    /// species, as a run writes them).
    pub field: Option<String>,
    /// The per-cell field that colours the cells; `None` or `"type"`: the cell type, with the
    /// qualitative palette.
    pub cells_by: Option<String>,
    pub style: CellStyle,
    /// The largest picture, in pixels: the picture is cut to the plot's aspect ratio, so one
    /// side is this size and the other at most (sizes of text scale with this box).
    pub width: u32,
    pub height: u32,
    /// Fixed colour-bar ranges; `None`: from the data.
    pub field_range: Option<(f64, f64)>,
    pub cells_range: Option<(f64, f64)>,
    /// The window shown, `[x0, x1, y0, y1]`; `None`: what `zoom` says (widened to equal
    /// aspect ratio either way).
    pub domain: Option<[f64; 4]>,
    pub zoom: Zoom,
    /// [`render_folder`](super::render_folder): the same colour ranges and domain for all frames (comparable
    /// pictures, a steady movie) instead of each frame's own.
    pub same_scales_for_all_frames: bool,
    /// The names of the cell types, by type index, for the legend (the index where missing).
    pub type_names: Vec<String>,
    /// The colours of the cell types, by type index, as the model names them (`None` or
    /// missing: the palette's colour, [`type_colour`](super::type_colour)).
    pub type_colours: Vec<Option<[u8; 3]>>,
    /// The model's name, first in the title (the title is the name, the field shown and the
    /// time).
    pub title: Option<String>,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            field: None,
            cells_by: None,
            style: CellStyle::Auto,
            width: 1200,
            height: 1000,
            field_range: None,
            cells_range: None,
            domain: None,
            zoom: Zoom::Domain,
            same_scales_for_all_frames: true,
            type_names: Vec::new(),
            type_colours: Vec::new(),
            title: None,
        }
    }
}

/// Whether a field belongs to the grid or to the cells.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FieldKind {
    Grid,
    Cell,
}

impl std::fmt::Display for FieldKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            FieldKind::Grid => "grid",
            FieldKind::Cell => "cell",
        })
    }
}

/// Why a picture could not be made.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    #[error("no frames to render in {}: {reason}", dir.display())]
    NoFrames { dir: PathBuf, reason: String },
    #[error("{}", unknown_field_message(*kind, name, available))]
    UnknownField {
        kind: FieldKind,
        name: String,
        /// The fields there are (empty: the run wrote no grid, or no cells).
        available: Vec<String>,
    },
    #[error(transparent)]
    Read(#[from] ReadError),
    #[error("cannot write pictures to the folder {}: {source}", path.display())]
    Unwritable { path: PathBuf, source: io::Error },
    #[error("cannot write the picture {}: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
    #[error("cannot draw the picture {}: {msg}", path.display())]
    Draw { path: PathBuf, msg: String },
    #[error("cannot make the movie {}: {msg}", path.display())]
    Movie { path: PathBuf, msg: String },
    #[error("cannot render: {0}")]
    Invalid(String),
}

fn unknown_field_message(kind: FieldKind, name: &str, available: &[String]) -> String {
    if available.is_empty() {
        let what = match kind {
            FieldKind::Grid => "the run wrote no grid (its model has no species)",
            FieldKind::Cell => "the run wrote no cells",
        };
        format!("there is no {kind} field {name:?}: {what}")
    } else {
        format!(
            "there is no {kind} field {name:?}; the {kind} fields are: {}",
            available.join(", ")
        )
    }
}

pub(super) fn check_options(opts: &RenderOptions) -> Result<(), RenderError> {
    if opts.width < 400 || opts.height < 300 || opts.width > 10_000 || opts.height > 10_000 {
        return Err(RenderError::Invalid(format!(
            "the picture size {} x {} is outside 400 x 300 to 10000 x 10000 pixels",
            opts.width, opts.height
        )));
    }
    if let Some(d) = opts.domain
        && !(d.iter().all(|v| v.is_finite()) && d[0] < d[1] && d[2] < d[3])
    {
        return Err(RenderError::Invalid(format!(
            "the domain x {} to {}, y {} to {} is not two increasing pairs of numbers",
            d[0], d[1], d[2], d[3]
        )));
    }
    for (what, r) in [("field", opts.field_range), ("cells", opts.cells_range)] {
        if let Some((lo, hi)) = r
            && !(lo.is_finite() && hi.is_finite() && lo < hi)
        {
            return Err(RenderError::Invalid(format!(
                "the {what} colour range {lo} to {hi} is not an increasing pair of numbers"
            )));
        }
    }
    Ok(())
}
