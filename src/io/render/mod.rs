//! Slide-ready PNG pictures of a run's frames: the grid field as a heat map (viridis) with a
//! colour bar as tall as the plot, the cells on top (filled or outlined, coloured by type with
//! a legend or by a per-cell field with its own colour bar, plasma), a title (the model, the
//! field, the time), and axes in the domain's coordinates at equal aspect ratio. The picture
//! is cut to the plot's aspect ratio: a wide domain gives a wide picture.
//!
//! [`render_folder`] draws every frame that a run folder's `cells.pvd` and `grid.pvd` list,
//! [`render_first_and_last`] the two a run ends with, [`render_frame`] one, and
//! [`render_movie`] all of them as one animated PNG or MP4. The text uses DejaVu Sans, built
//! into the binary, so the pictures look the same on every machine, and the same input gives
//! the same bytes. Files are written to a temporary file and renamed, so a viewer never sees
//! half a picture.
//!
//! The colour maps are linear interpolations (in sRGB) of the eleven evenly spaced published
//! samples of matplotlib's viridis and plasma, quantised to 256 colours; the colour bar shows
//! exactly the 256 colours the picture uses. The cell-type palette is Okabe and Ito's
//! colour-blind-safe qualitative palette (grey in place of its black), unless the model names
//! a type's colour; an outline is drawn over a dark or a light halo, whichever contrasts more
//! with its colour, so that it shows over any part of the heat map.

mod cells;
mod colours;
mod folder;
mod frame;
mod heat_map;
mod layout;
mod movie;
mod options;
mod panel;
mod plan;
mod png;
mod text;

pub use colours::{
    COLOURS, ColourMap, DARK_HALO, LIGHT_HALO, cell_type_colour, contrast, halo_for, type_colour,
};
pub use folder::{FrameFiles, list_frames, render_first_and_last, render_folder, steady_options};
pub use frame::{Picture, draw_frame, frame_layout, render_frame};
pub use layout::FrameLayout;
pub use movie::{Movie, MovieFormat, render_movie};
pub use options::{CellStyle, FieldKind, RenderError, RenderOptions, Zoom};
pub use png::write_png;
pub use text::{format_time, title};
