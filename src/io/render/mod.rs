//! Slide-ready PNG pictures of a run's frames: the grid field as a heat map (viridis) with a
//! colour bar, the cells on top (filled or outlined, coloured by type with a legend or by a
//! per-cell field with its own colour bar, plasma), the time, and axes in the domain's
//! coordinates at equal aspect ratio.
//!
//! [`render_folder`] draws every frame that a run folder's `cells.pvd` and `grid.pvd` list;
//! [`render_frame`] draws one. The text uses DejaVu Sans, built into the binary, so the
//! pictures look the same on every machine. PNGs are written to a temporary file and renamed,
//! so a viewer never sees half a picture.
//!
//! The colour maps are linear interpolations (in sRGB) of the eleven evenly spaced published
//! samples of matplotlib's viridis and plasma, quantised to 256 colours; the colour bar shows
//! exactly the 256 colours the picture uses. The cell-type palette is Okabe and Ito's
//! colour-blind-safe qualitative palette (grey in place of its black).

mod cells;
mod colours;
mod folder;
mod frame;
mod heat_map;
mod layout;
mod options;
mod panel;
mod plan;
mod png;
mod text;

pub use colours::{COLOURS, ColourMap, type_colour};
pub use folder::{FrameFiles, list_frames, render_folder, steady_options};
pub use frame::{frame_layout, render_frame};
pub use layout::FrameLayout;
pub use options::{CellStyle, FieldKind, RenderError, RenderOptions};
pub use png::write_png;
pub use text::format_time;
