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

use super::vtk_read::{
    CellsFrame, DataArray, GridFrame, PvdEntry, ReadError, read_pvd, read_vtp, read_vts,
};
use plotters::coord::Shift;
use plotters::coord::ranged1d::Ranged;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use rayon::prelude::*;
use std::collections::HashMap;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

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
    /// Picture size in pixels.
    pub width: u32,
    pub height: u32,
    /// Fixed colour-bar ranges; `None`: from the data.
    pub field_range: Option<(f64, f64)>,
    pub cells_range: Option<(f64, f64)>,
    /// The domain shown, `[x0, x1, y0, y1]`; `None`: the grid's extent and the cells'
    /// (widened to equal aspect ratio either way).
    pub domain: Option<[f64; 4]>,
    /// [`render_folder`]: the same colour ranges and domain for all frames (comparable
    /// pictures, a steady movie) instead of each frame's own.
    pub same_scales_for_all_frames: bool,
    /// The names of the cell types, by type index, for the legend (the index where missing).
    pub type_names: Vec<String>,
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
            same_scales_for_all_frames: true,
            type_names: Vec::new(),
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

// ---------------------------------------------------------------------------
// Colours

const VIRIDIS: [[u8; 3]; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

const PLASMA: [[u8; 3]; 11] = [
    [0x0d, 0x08, 0x87],
    [0x41, 0x04, 0x9d],
    [0x6a, 0x00, 0xa8],
    [0x8f, 0x0d, 0xa4],
    [0xb1, 0x2a, 0x90],
    [0xcc, 0x47, 0x78],
    [0xe1, 0x64, 0x62],
    [0xf2, 0x84, 0x4b],
    [0xfc, 0xa6, 0x36],
    [0xfc, 0xce, 0x25],
    [0xf0, 0xf9, 0x21],
];

/// Okabe & Ito (2008), black replaced by grey so that filled cells stay distinct from
/// their outlines.
const PALETTE: [[u8; 3]; 8] = [
    [0xe6, 0x9f, 0x00],
    [0x56, 0xb4, 0xe9],
    [0x00, 0x9e, 0x73],
    [0xf0, 0xe4, 0x42],
    [0x00, 0x72, 0xb2],
    [0xd5, 0x5e, 0x00],
    [0xcc, 0x79, 0xa7],
    [0x99, 0x99, 0x99],
];

/// Colour for values that are not finite.
const MISSING: [u8; 3] = [0x80, 0x80, 0x80];

/// Number of colours a map is quantised to (in the picture and in its colour bar).
pub const COLOURS: usize = 256;

/// A perceptual colour map, quantised to [`COLOURS`] entries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ColourMap {
    /// For the grid field.
    Viridis,
    /// For a per-cell field.
    Plasma,
}

impl ColourMap {
    fn stops(self) -> &'static [[u8; 3]; 11] {
        match self {
            ColourMap::Viridis => &VIRIDIS,
            ColourMap::Plasma => &PLASMA,
        }
    }

    /// The colour of `t` in [0, 1] (clamped; grey for NaN), as the picture shows it: the
    /// entry of the [`COLOURS`]-entry table that `t` falls in.
    pub fn colour(self, t: f64) -> [u8; 3] {
        if t.is_nan() {
            return MISSING;
        }
        let k = ((t.clamp(0.0, 1.0) * COLOURS as f64) as usize).min(COLOURS - 1);
        self.entry(k)
    }

    /// Entry `k` of the table: the map at the middle (k + 1/2) / COLOURS of the bin, except
    /// that the first and last entries are the map's ends.
    pub fn entry(self, k: usize) -> [u8; 3] {
        let t = if k == 0 {
            0.0
        } else if k >= COLOURS - 1 {
            1.0
        } else {
            (k as f64 + 0.5) / COLOURS as f64
        };
        let s = self.stops();
        let u = t * (s.len() - 1) as f64;
        let i = (u.floor() as usize).min(s.len() - 2);
        let f = u - i as f64;
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
        [
            mix(s[i][0], s[i + 1][0]),
            mix(s[i][1], s[i + 1][1]),
            mix(s[i][2], s[i + 1][2]),
        ]
    }
}

/// The palette colour of cell type `k` (the palette repeats after eight types).
pub fn type_colour(k: i64) -> [u8; 3] {
    PALETTE[k.rem_euclid(PALETTE.len() as i64) as usize]
}

fn rgb(c: [u8; 3]) -> RGBColor {
    RGBColor(c[0], c[1], c[2])
}

// ---------------------------------------------------------------------------
// Font

static FONT_BYTES: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
const FONT: &str = "sans-serif";

fn register_font() -> Result<(), RenderError> {
    static DONE: OnceLock<bool> = OnceLock::new();
    let ok = *DONE.get_or_init(|| {
        plotters::style::register_font(FONT, FontStyle::Normal, FONT_BYTES).is_ok()
    });
    if ok {
        Ok(())
    } else {
        Err(RenderError::Invalid(
            "the built-in font could not be loaded".into(),
        ))
    }
}

// ---------------------------------------------------------------------------
// Layout

/// Where the plot lies in the picture, and how domain coordinates map to pixels (exactly as
/// the axes are drawn).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrameLayout {
    /// Picture size.
    pub width: u32,
    pub height: u32,
    /// The plot's pixel box: columns `left..left + w`, rows `top..top + h`.
    pub left: i32,
    pub top: i32,
    pub w: i32,
    pub h: i32,
    /// The domain shown: x from `x0` (left edge) to `x1` (right edge), y from `y0` (bottom
    /// edge) to `y1` (top edge).
    pub x0: f64,
    pub x1: f64,
    pub y0: f64,
    pub y1: f64,
}

impl FrameLayout {
    /// The pixel (column, row) of the domain point (x, y).
    pub fn to_pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let map = |v: f64, lo: f64, hi: f64, a: i32, b: i32| {
            let t = (v - lo) / (hi - lo);
            let len = b - a;
            if len > 0 {
                a + (len as f64 * t + 1e-3).floor() as i32
            } else {
                a + (len as f64 * t - 1e-3).ceil() as i32
            }
        };
        (
            map(x, self.x0, self.x1, self.left, self.left + self.w - 1),
            map(y, self.y0, self.y1, self.top + self.h - 1, self.top),
        )
    }

    /// The domain point at the pixel (column, row).
    pub fn to_domain(&self, px: i32, py: i32) -> (f64, f64) {
        let fx = f64::from(px - self.left) / f64::from((self.w - 1).max(1));
        let fy = f64::from(self.top + self.h - 1 - py) / f64::from((self.h - 1).max(1));
        (
            self.x0 + fx * (self.x1 - self.x0),
            self.y0 + fy * (self.y1 - self.y0),
        )
    }

    /// Pixels per domain unit along x and along y (equal, up to rounding).
    pub fn scale(&self) -> (f64, f64) {
        (
            f64::from(self.w - 1) / (self.x1 - self.x0),
            f64::from(self.h - 1) / (self.y1 - self.y0),
        )
    }
}

/// Sizes in pixels at the default 1200 x 1000, scaled with the picture.
struct Metrics {
    s: f64,
}

impl Metrics {
    fn px(&self, v: f64) -> i32 {
        (v * self.s).round() as i32
    }
    fn font(&self, v: f64) -> f64 {
        (v * self.s).max(8.0)
    }
}

/// What the right-hand panel holds.
#[derive(Clone, Copy)]
struct Panel {
    field_bar: bool,
    cells_bar: bool,
    legend: bool,
    /// The longest type label, in characters (the legend is widened to fit it).
    label_chars: usize,
}

impl Panel {
    fn width(&self, m: &Metrics) -> i32 {
        let bar = m.px(175.0);
        bar * (self.field_bar as i32 + self.cells_bar as i32)
            + if self.legend {
                m.px(150.0f64.max(60.0 + 13.0 * self.label_chars as f64))
            } else {
                0
            }
    }
}

const LEFT_LABELS: f64 = 105.0;
const BOTTOM_LABELS: f64 = 75.0;
const MARGIN: f64 = 24.0;
const TOP: f64 = 70.0;

fn bbox_union(a: Option<[f64; 4]>, b: Option<[f64; 4]>) -> Option<[f64; 4]> {
    match (a, b) {
        (Some(a), Some(b)) => Some([
            a[0].min(b[0]),
            a[1].max(b[1]),
            a[2].min(b[2]),
            a[3].max(b[3]),
        ]),
        (a, None) => a,
        (None, b) => b,
    }
}

fn cells_bbox(c: &CellsFrame) -> Option<[f64; 4]> {
    let mut b: Option<[f64; 4]> = None;
    for p in 0..c.cell_count() {
        for &v in c.polygon(p) {
            let (x, y) = (c.x[v], c.y[v]);
            if x.is_finite() && y.is_finite() {
                b = bbox_union(b, Some([x, x, y, y]));
            }
        }
    }
    b
}

fn grid_bbox(g: &GridFrame) -> Option<[f64; 4]> {
    let fin = |v: &[f64]| -> Option<(f64, f64)> {
        let lo = v
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .fold(f64::INFINITY, f64::min);
        let hi = v
            .iter()
            .copied()
            .filter(|x| x.is_finite())
            .fold(f64::NEG_INFINITY, f64::max);
        (lo <= hi).then_some((lo, hi))
    };
    let (x0, x1) = fin(&g.xs)?;
    let (y0, y1) = fin(&g.ys)?;
    Some([x0, x1, y0, y1])
}

/// The domain a frame shows by itself: the grid's nodes and the cells, or the cells with a
/// margin of 4% without a grid; a degenerate extent is widened.
fn data_domain(cells: Option<&CellsFrame>, grid: Option<&GridFrame>) -> [f64; 4] {
    let cb = cells.and_then(cells_bbox);
    let gb = grid.and_then(grid_bbox);
    // Without a grid, a margin of 4% around the cells; with one, its nodes' span.
    let cb = cb.map(|b| {
        if gb.is_some() {
            return b;
        }
        let pad = 0.04 * (b[1] - b[0]).max(b[3] - b[2]);
        [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad]
    });
    let mut b = bbox_union(gb, cb).unwrap_or([0.0, 1.0, 0.0, 1.0]);
    // A degenerate extent (one node, one point) gets a unit's or 10% width.
    for (lo, hi) in [(0, 1), (2, 3)] {
        if b[hi] - b[lo] <= 1e-12 * b[lo].abs().max(b[hi].abs()).max(1e-300) {
            let half = 0.05 * b[lo].abs().max(10.0);
            b[lo] -= half;
            b[hi] += half;
        }
    }
    b
}

fn layout(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
    panel: Panel,
) -> FrameLayout {
    let m = Metrics {
        s: (f64::from(opts.width) / 1200.0).min(f64::from(opts.height) / 1000.0),
    };
    let b = opts.domain.unwrap_or_else(|| data_domain(cells, grid));
    let (w, h) = (opts.width as i32, opts.height as i32);
    let avail_x0 = m.px(MARGIN + LEFT_LABELS);
    let avail_x1 = w - m.px(MARGIN) - panel.width(&m);
    let avail_y0 = m.px(TOP);
    let avail_y1 = h - m.px(MARGIN + BOTTOM_LABELS);
    let aw = f64::from((avail_x1 - avail_x0).max(2) - 1);
    let ah = f64::from((avail_y1 - avail_y0).max(2) - 1);
    let (dx, dy) = (b[1] - b[0], b[3] - b[2]);
    let scale = (aw / dx).min(ah / dy);
    let pw = (dx * scale).round() as i32 + 1;
    let ph = (dy * scale).round() as i32 + 1;
    let left = avail_x0 + (avail_x1 - avail_x0 - pw) / 2;
    let top = avail_y0 + (avail_y1 - avail_y0 - ph) / 2;
    // Exact equal scales: widen the shorter side's range to the rounded pixel size.
    let x1 = b[0] + f64::from(pw - 1) / scale;
    let y1 = b[2] + f64::from(ph - 1) / scale;
    let (xc, yc) = ((b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0);
    let (hx, hy) = ((x1 - b[0]) / 2.0, (y1 - b[2]) / 2.0);
    FrameLayout {
        width: opts.width,
        height: opts.height,
        left,
        top,
        w: pw,
        h: ph,
        x0: xc - hx,
        x1: xc + hx,
        y0: yc - hy,
        y1: yc + hy,
    }
}

// ---------------------------------------------------------------------------
// What to draw

/// The resolved choices for one frame.
struct Plan<'a> {
    field: Option<(&'a str, Vec<f64>)>,
    field_range: (f64, f64),
    colour_by: CellColour<'a>,
    style: CellStyle,
}

enum CellColour<'a> {
    /// Type per cell (`None`: the file has no type array, all cells type 0).
    Type(Option<Vec<i64>>),
    Field(&'a str, Vec<f64>, (f64, f64)),
}

fn names(arrays: &[DataArray]) -> Vec<String> {
    arrays.iter().map(|a| a.name.clone()).collect()
}

/// The grid field the options ask for, as one scalar per node.
fn grid_field<'a>(
    grid: Option<&'a GridFrame>,
    opts: &'a RenderOptions,
) -> Result<Option<(&'a str, Vec<f64>)>, RenderError> {
    let Some(g) = grid else {
        return match &opts.field {
            Some(name) => Err(RenderError::UnknownField {
                kind: FieldKind::Grid,
                name: name.clone(),
                available: Vec::new(),
            }),
            None => Ok(None),
        };
    };
    let array = match &opts.field {
        Some(name) => Some(g.field(name).ok_or_else(|| RenderError::UnknownField {
            kind: FieldKind::Grid,
            name: name.clone(),
            available: names(&g.fields),
        })?),
        None => g
            .fields
            .iter()
            .find(|a| a.components == 1 && matches!(a.values, super::vtk_read::ArrayValues::F64(_)))
            .or_else(|| g.fields.first()),
    };
    Ok(array.map(|a| (a.name.as_str(), a.scalars())))
}

/// How the options colour the cells: by type, or by a per-cell field's values.
fn cell_values<'a>(
    cells: Option<&'a CellsFrame>,
    opts: &'a RenderOptions,
) -> Result<Option<(&'a str, Vec<f64>)>, RenderError> {
    let name = match opts.cells_by.as_deref() {
        None | Some("type") => return Ok(None),
        Some(n) => n,
    };
    let Some(c) = cells else {
        return Err(RenderError::UnknownField {
            kind: FieldKind::Cell,
            name: name.to_string(),
            available: Vec::new(),
        });
    };
    let a = c
        .cell_array(name)
        .ok_or_else(|| RenderError::UnknownField {
            kind: FieldKind::Cell,
            name: name.to_string(),
            available: names(&c.cell_data),
        })?;
    Ok(Some((a.name.as_str(), a.scalars())))
}

/// The finite min and max of `v`.
fn finite_range(v: &[f64]) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for &x in v.iter().filter(|x| x.is_finite()) {
        r = Some(match r {
            None => (x, x),
            Some((lo, hi)) => (lo.min(x), hi.max(x)),
        });
    }
    r
}

fn merge_range(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// A usable colour-bar range: a constant field gets a small range around its value.
fn bar_range(r: Option<(f64, f64)>) -> (f64, f64) {
    match r {
        None => (0.0, 1.0),
        // Differences in the last digits only (equal areas that rounding tells apart) are no
        // range to colour by either.
        Some((lo, hi))
            if hi > lo && (hi - lo).is_finite() && hi - lo > 1e-9 * lo.abs().max(hi.abs()) =>
        {
            (lo, hi)
        }
        Some((lo, _)) => {
            let half = if lo == 0.0 { 0.5 } else { 0.05 * lo.abs() };
            (lo - half, lo + half)
        }
    }
}

fn plan<'a>(
    cells: Option<&'a CellsFrame>,
    grid: Option<&'a GridFrame>,
    opts: &'a RenderOptions,
) -> Result<Plan<'a>, RenderError> {
    let field = grid_field(grid, opts)?;
    let field_range = bar_range(
        opts.field_range
            .or_else(|| field.as_ref().and_then(|(_, v)| finite_range(v))),
    );
    let colour_by = match cell_values(cells, opts)? {
        Some((name, v)) => {
            let r = bar_range(opts.cells_range.or_else(|| finite_range(&v)));
            CellColour::Field(name, v, r)
        }
        None => CellColour::Type(cells.and_then(|c| c.cell_array("type")).map(|a| {
            (0..a.tuples())
                .map(|t| a.values.get_f64(t * a.components).unwrap_or(0.0) as i64)
                .collect()
        })),
    };
    let style = match opts.style {
        CellStyle::Auto if field.is_some() => CellStyle::Outline,
        CellStyle::Auto => CellStyle::Fill,
        s => s,
    };
    Ok(Plan {
        field,
        field_range,
        colour_by,
        style,
    })
}

fn panel_of(plan: &Plan, cells: Option<&CellsFrame>, opts: &RenderOptions) -> Panel {
    let has_cells = cells.is_some_and(|c| c.cell_count() > 0);
    Panel {
        field_bar: plan.field.is_some(),
        cells_bar: has_cells && matches!(plan.colour_by, CellColour::Field(..)),
        legend: has_cells && matches!(plan.colour_by, CellColour::Type(Some(_))),
        label_chars: opts
            .type_names
            .iter()
            .map(|n| n.chars().count())
            .max()
            .unwrap_or(0),
    }
}

fn check_options(opts: &RenderOptions) -> Result<(), RenderError> {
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

/// The layout [`render_frame`] uses for these data and options: where the plot lies and
/// how domain coordinates map to pixels.
pub fn frame_layout(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
) -> Result<FrameLayout, RenderError> {
    check_options(opts)?;
    let p = plan(cells, grid, opts)?;
    Ok(layout(cells, grid, opts, panel_of(&p, cells, opts)))
}

// ---------------------------------------------------------------------------
// Number formatting

/// The key points plotters puts on an axis of `lo..hi` with at most `n` labels.
/// More if that gives fewer than two: an axis needs two labels to be read.
/// Returns the points and the label count that gives them.
fn ticks(lo: f64, hi: f64, n: usize) -> (Vec<f64>, usize) {
    let r: RangedCoordf64 = (lo..hi).into();
    let mut k = r.key_points(n);
    let mut n = n;
    while k.len() < 2 && n < 24 {
        n += 1;
        k = r.key_points(n);
    }
    (k, n)
}

/// How an axis or a colour bar writes its tick values: with `decimals` digits after the
/// point, in units of 10^`exp` (which the axis's name then says, as matplotlib does with
/// its offset text) when the values are very large or very small.
#[derive(Clone, Copy, Debug, PartialEq)]
struct TickFormat {
    decimals: usize,
    exp: i32,
}

/// `n` in superscript digits, with a real minus sign.
fn superscript(n: i32) -> String {
    const D: [char; 10] = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut s = String::new();
    if n < 0 {
        s.push('⁻');
    }
    for c in n.unsigned_abs().to_string().bytes() {
        s.push(D[(c - b'0') as usize]);
    }
    s
}

impl TickFormat {
    fn new(ticks: &[f64], lo: f64, hi: f64) -> TickFormat {
        let step = ticks
            .windows(2)
            .map(|w| w[1] - w[0])
            .fold(f64::INFINITY, f64::min);
        let step = if step.is_finite() && step > 0.0 {
            step
        } else {
            (hi - lo).abs().max(1e-300)
        };
        let mag = ticks
            .iter()
            .fold(lo.abs().max(hi.abs()), |m, t| m.max(t.abs()));
        let exp = if mag >= 1e5 || (mag < 1e-3 && mag > 0.0) {
            mag.log10().floor() as i32
        } else {
            0
        };
        let rel = step / 10f64.powi(exp);
        let mut decimals = 0;
        while decimals < 10 {
            let scaled = rel * 10f64.powi(decimals as i32);
            if (scaled - scaled.round()).abs() < 1e-6 * scaled.max(1.0) {
                break;
            }
            decimals += 1;
        }
        TickFormat { decimals, exp }
    }

    fn fmt(&self, v: f64) -> String {
        let s = format!("{:.*}", self.decimals, v / 10f64.powi(self.exp));
        // -0.0 and values that round to it.
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            "0".to_string()
        } else {
            s.replace('-', "\u{2212}")
        }
    }

    /// `name`, with the unit of the ticks when they are scaled: "x (×10⁻⁴)".
    fn label(&self, name: &str) -> String {
        if self.exp == 0 {
            name.to_string()
        } else {
            format!("{name} (×10{})", superscript(self.exp))
        }
    }
}

/// A time for the stamp: at most six significant digits, no trailing zeros.
pub fn format_time(t: f64) -> String {
    if t == 0.0 || !t.is_finite() {
        return format!("{}", if t == 0.0 { 0.0 } else { t });
    }
    let mag = t.abs().log10().floor() as i32;
    if !(-4..6).contains(&mag) {
        let s = format!("{t:.5e}");
        let (m, e) = s.split_once('e').unwrap_or((&s, "0"));
        let m = m.trim_end_matches('0').trim_end_matches('.');
        let e: i32 = e.parse().unwrap_or(0);
        return format!("{}×10{}", m.replace('-', "\u{2212}"), superscript(e));
    }
    let decimals = (5 - mag).max(0) as usize;
    let s = format!("{t:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    s.replace('-', "\u{2212}")
}

// ---------------------------------------------------------------------------
// Drawing

fn draw_err(path: &Path) -> impl Fn(String) -> RenderError + '_ {
    move |msg| RenderError::Draw {
        path: path.to_path_buf(),
        msg,
    }
}

/// Samples the grid field bilinearly at (x, y); `None` outside the nodes' span.
struct Sampler<'a> {
    xs: Vec<f64>,
    ys: Vec<f64>,
    flip_x: bool,
    flip_y: bool,
    nx: usize,
    v: &'a [f64],
}

impl<'a> Sampler<'a> {
    fn new(g: &GridFrame, v: &'a [f64]) -> Result<Sampler<'a>, String> {
        let axis = |a: &[f64], what: &str| -> Result<(Vec<f64>, bool), String> {
            let up = a.windows(2).all(|w| w[1] > w[0]);
            let down = a.windows(2).all(|w| w[1] < w[0]);
            if !(up || down) || a.iter().any(|x| !x.is_finite()) {
                return Err(format!(
                    "the grid's {what} coordinates are not finite and strictly monotonic"
                ));
            }
            let mut s = a.to_vec();
            if !up {
                s.reverse();
            }
            Ok((s, !up))
        };
        let (xs, flip_x) = axis(&g.xs, "x")?;
        let (ys, flip_y) = axis(&g.ys, "y")?;
        Ok(Sampler {
            xs,
            ys,
            flip_x,
            flip_y,
            nx: g.nx(),
            v,
        })
    }

    /// (lower index, fraction) of `t` along a sorted axis.
    fn locate(a: &[f64], t: f64) -> Option<(usize, f64)> {
        let (lo, hi) = (a[0], a[a.len() - 1]);
        if !(t >= lo && t <= hi) {
            return None;
        }
        if a.len() == 1 {
            return Some((0, 0.0));
        }
        let k = a.partition_point(|&x| x <= t).clamp(1, a.len() - 1) - 1;
        let f = ((t - a[k]) / (a[k + 1] - a[k])).clamp(0.0, 1.0);
        Some((k, f))
    }

    fn at(&self, x: f64, y: f64) -> Option<f64> {
        let (i, fx) = Self::locate(&self.xs, x)?;
        let (j, fy) = Self::locate(&self.ys, y)?;
        let ny = self.ys.len();
        let node = |i: usize, j: usize| {
            let i = i.min(self.nx - 1);
            let j = j.min(ny - 1);
            let i = if self.flip_x { self.nx - 1 - i } else { i };
            let j = if self.flip_y { ny - 1 - j } else { j };
            self.v[j * self.nx + i]
        };
        let (i1, j1) = (i + 1, j + 1);
        let mut acc = 0.0;
        let mut wsum = 0.0;
        for (ii, jj, w) in [
            (i, j, (1.0 - fx) * (1.0 - fy)),
            (i1, j, fx * (1.0 - fy)),
            (i, j1, (1.0 - fx) * fy),
            (i1, j1, fx * fy),
        ] {
            if w > 0.0 {
                let v = node(ii, jj);
                if !v.is_finite() {
                    return Some(f64::NAN);
                }
                acc += w * v;
                wsum += w;
            }
        }
        Some(if wsum > 0.0 { acc / wsum } else { node(i, j) })
    }
}

fn put(buf: &mut [u8], width: u32, px: i32, py: i32, c: [u8; 3]) {
    let k = 3 * (py as usize * width as usize + px as usize);
    buf[k..k + 3].copy_from_slice(&c);
}

/// Draws one frame to `path` (PNG). `time` is written as the stamp `t = ...`. Either the
/// cells or the grid may be missing (a run without species, or without mechanics).
pub fn render_frame(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
    time: f64,
    path: &Path,
) -> Result<(), RenderError> {
    check_options(opts)?;
    register_font()?;
    let plan = plan(cells, grid, opts)?;
    let panel = panel_of(&plan, cells, opts);
    let lay = layout(cells, grid, opts, panel);
    let (w, h) = (opts.width, opts.height);
    let mut buf = vec![255u8; 3 * w as usize * h as usize];

    // The heat map, straight into the pixels: bilinear between nodes.
    if let (Some(g), Some((_, values))) = (grid, &plan.field) {
        let sampler = Sampler::new(g, values).map_err(RenderError::Invalid)?;
        let (lo, hi) = plan.field_range;
        for py in lay.top..lay.top + lay.h {
            for px in lay.left..lay.left + lay.w {
                let (x, y) = lay.to_domain(px, py);
                if let Some(v) = sampler.at(x, y) {
                    put(
                        &mut buf,
                        w,
                        px,
                        py,
                        ColourMap::Viridis.colour((v - lo) / (hi - lo)),
                    );
                }
            }
        }
    }

    draw_rest(&mut buf, cells, &plan, panel, &lay, opts, time, path)?;
    write_png(path, &buf, w, h)
}

#[allow(clippy::too_many_arguments)]
fn draw_rest(
    buf: &mut [u8],
    cells: Option<&CellsFrame>,
    plan: &Plan,
    panel: Panel,
    lay: &FrameLayout,
    opts: &RenderOptions,
    time: f64,
    path: &Path,
) -> Result<(), RenderError> {
    let fail = draw_err(path);
    let e = |e: DrawingAreaErrorKind<_>| fail(e.to_string());
    let m = Metrics {
        s: (f64::from(opts.width) / 1200.0).min(f64::from(opts.height) / 1000.0),
    };
    let root = BitMapBackend::with_buffer(buf, (opts.width, opts.height)).into_drawing_area();
    let label_font = (FONT, m.font(24.0)).into_font().color(&BLACK);
    let desc_font = (FONT, m.font(28.0)).into_font().color(&BLACK);

    // Axes: a chart whose plotting area is exactly the layout's box.
    let (ll, bl) = (m.px(LEFT_LABELS), m.px(BOTTOM_LABELS));
    let area = root.clone().shrink(
        (lay.left - ll, lay.top),
        ((lay.w + ll) as u32, (lay.h + bl) as u32),
    );
    let mut chart = ChartBuilder::on(&area)
        .x_label_area_size(bl)
        .y_label_area_size(ll)
        .build_cartesian_2d(lay.x0..lay.x1, lay.y0..lay.y1)
        .map_err(e)?;

    // Cells.
    if let Some(c) = cells {
        draw_cells(&mut chart, c, plan, lay.scale().0).map_err(e)?;
    }
    // Clip: whatever was drawn outside the plot (cells beyond a fixed domain) goes.
    let (pw, ph) = (opts.width as i32, opts.height as i32);
    for [(x0, y0), (x1, y1)] in [
        [(0, 0), (pw, lay.top)],
        [(0, lay.top + lay.h), (pw, ph)],
        [(0, lay.top), (lay.left, lay.top + lay.h)],
        [(lay.left + lay.w, lay.top), (pw, lay.top + lay.h)],
    ] {
        if x1 > x0 && y1 > y0 {
            root.draw(&Rectangle::new(
                [(x0, y0), (x1 - 1, y1 - 1)],
                WHITE.filled(),
            ))
            .map_err(e)?;
        }
    }

    let n_x = ((lay.w as f64 / (m.s * 110.0)) as usize).clamp(2, 10);
    let n_y = ((lay.h as f64 / (m.s * 80.0)) as usize).clamp(2, 10);
    let (xt, n_x) = ticks(lay.x0, lay.x1, n_x);
    let (yt, n_y) = ticks(lay.y0, lay.y1, n_y);
    let xf = TickFormat::new(&xt, lay.x0, lay.x1);
    let yf = TickFormat::new(&yt, lay.y0, lay.y1);
    let xfmt = move |v: &f64| xf.fmt(*v);
    let yfmt = move |v: &f64| yf.fmt(*v);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_labels(n_x)
        .y_labels(n_y)
        .x_label_formatter(&xfmt)
        .y_label_formatter(&yfmt)
        .label_style(label_font.clone())
        .axis_desc_style(desc_font.clone())
        .set_all_tick_mark_size(m.px(8.0))
        .axis_style(BLACK.stroke_width(m.px(2.0).max(1) as u32))
        .x_desc(xf.label("x"))
        .y_desc(yf.label("y"))
        .draw()
        .map_err(e)?;
    // A frame around the plot.
    let (r, b) = (lay.left + lay.w - 1, lay.top + lay.h - 1);
    root.draw(&PathElement::new(
        vec![
            (lay.left, lay.top),
            (r, lay.top),
            (r, b),
            (lay.left, b),
            (lay.left, lay.top),
        ],
        BLACK.stroke_width(m.px(2.0).max(1) as u32),
    ))
    .map_err(e)?;

    // The time stamp, above the plot's left corner.
    let stamp = format!("t = {}", format_time(time));
    root.draw(&Text::new(
        stamp,
        (lay.left, lay.top - m.px(14.0)),
        (FONT, m.font(32.0))
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Bottom)),
    ))
    .map_err(e)?;

    // The right-hand panel: colour bars, then the type legend.
    let mut x = lay.left + lay.w + m.px(36.0);
    let bar_h = lay
        .h
        .max(m.px(420.0))
        .min(opts.height as i32 - m.px(TOP + MARGIN + 30.0));
    let bar_top = (lay.top + lay.h / 2 - bar_h / 2).max(m.px(TOP));
    if panel.field_bar
        && let Some((name, _)) = &plan.field
    {
        colour_bar(
            &root,
            &m,
            x,
            bar_top,
            bar_h,
            ColourMap::Viridis,
            plan.field_range,
            name,
        )
        .map_err(e)?;
        x += m.px(175.0);
    }
    if panel.cells_bar
        && let CellColour::Field(name, _, range) = &plan.colour_by
    {
        colour_bar(
            &root,
            &m,
            x,
            bar_top,
            bar_h,
            ColourMap::Plasma,
            *range,
            name,
        )
        .map_err(e)?;
        x += m.px(175.0);
    }
    if panel.legend
        && let CellColour::Type(Some(types)) = &plan.colour_by
    {
        let top = lay.top.min(bar_top);
        let rows = (opts.height as i32 - m.px(MARGIN) - top - m.px(42.0)) / m.px(36.0);
        legend(
            &root,
            &m,
            x,
            top,
            types,
            &opts.type_names,
            rows.max(1) as usize,
        )
        .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;

/// A cell's vertices and its colour.
type ColouredPolygon = (Vec<(f64, f64)>, [u8; 3]);

/// Pixel widths of an outline's dark halo and of its coloured line.
const HALO_WIDTH: u32 = 5;
const OUTLINE_WIDTH: u32 = 3;

/// The polygon moved a distance `d` inwards along its vertices' bisectors (either
/// orientation), at most half the radius of the circle of its area, so that a small cell
/// keeps its shape; corners sharper than 60 degrees move at most 2 d.
fn inset(pts: &[(f64, f64)], d: f64) -> Vec<(f64, f64)> {
    let n = pts.len();
    let twice_area: f64 = (0..n)
        .map(|i| {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum();
    if n < 3 || twice_area == 0.0 || !twice_area.is_finite() {
        return pts.to_vec();
    }
    let d = d.min(0.5 * (0.5 * twice_area.abs() / std::f64::consts::PI).sqrt());
    // The interior lies left of the edges of a counter-clockwise polygon.
    let side = twice_area.signum();
    let normal = |a: (f64, f64), b: (f64, f64)| -> Option<(f64, f64)> {
        let (ex, ey) = (b.0 - a.0, b.1 - a.1);
        let l = ex.hypot(ey);
        (l > 0.0).then(|| (-side * ey / l, side * ex / l))
    };
    (0..n)
        .map(|i| {
            let p = pts[i];
            let n1 = normal(pts[(i + n - 1) % n], p);
            let n2 = normal(p, pts[(i + 1) % n]);
            let (m, along) = match (n1, n2) {
                (Some(a), Some(b)) => {
                    let (mx, my) = (a.0 + b.0, a.1 + b.1);
                    let l = mx.hypot(my);
                    if l < 1e-9 {
                        (a, 1.0)
                    } else {
                        let m = (mx / l, my / l);
                        (m, (a.0 * m.0 + a.1 * m.1).max(0.5))
                    }
                }
                (Some(a), None) | (None, Some(a)) => (a, 1.0),
                (None, None) => return p,
            };
            (p.0 + d / along * m.0, p.1 + d / along * m.1)
        })
        .collect()
}

fn draw_cells(
    chart: &mut Chart,
    c: &CellsFrame,
    plan: &Plan,
    pixels_per_unit: f64,
) -> Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>> {
    let colour_of = |p: usize| -> [u8; 3] {
        match &plan.colour_by {
            CellColour::Type(None) => type_colour(0),
            CellColour::Type(Some(t)) => type_colour(t.get(p).copied().unwrap_or(0)),
            CellColour::Field(_, v, (lo, hi)) => {
                ColourMap::Plasma.colour((v.get(p).copied().unwrap_or(f64::NAN) - lo) / (hi - lo))
            }
        }
    };
    let polys: Vec<ColouredPolygon> = (0..c.cell_count())
        .filter_map(|p| {
            let pts: Vec<(f64, f64)> = c.polygon(p).iter().map(|&v| (c.x[v], c.y[v])).collect();
            (pts.len() >= 3 && pts.iter().all(|(x, y)| x.is_finite() && y.is_finite()))
                .then(|| (pts, colour_of(p)))
        })
        .collect();
    let closed = |pts: &[(f64, f64)]| {
        let mut v = pts.to_vec();
        v.push(pts[0]);
        v
    };
    match plan.style {
        CellStyle::Fill | CellStyle::Auto => {
            chart.draw_series(
                polys
                    .iter()
                    .map(|(pts, col)| Polygon::new(pts.clone(), rgb(*col).filled())),
            )?;
            chart.draw_series(polys.iter().map(|(pts, _)| {
                PathElement::new(closed(pts), RGBColor(30, 30, 30).stroke_width(1))
            }))?;
        }
        CellStyle::Outline => {
            // Neighbours sit about h apart, far less than a pixel: outlines drawn on the
            // edges themselves would overlap, and the cell drawn last would hide its
            // neighbours' colours. Each outline runs half a halo inside its own cell instead.
            let d = f64::from(HALO_WIDTH) / 2.0 / pixels_per_unit;
            let polys: Vec<ColouredPolygon> = polys
                .iter()
                .map(|(pts, col)| (inset(pts, d), *col))
                .collect();
            chart.draw_series(polys.iter().map(|(pts, _)| {
                PathElement::new(closed(pts), RGBColor(20, 20, 20).stroke_width(HALO_WIDTH))
            }))?;
            chart.draw_series(polys.iter().map(|(pts, col)| {
                PathElement::new(closed(pts), rgb(*col).stroke_width(OUTLINE_WIDTH))
            }))?;
        }
    }
    Ok(())
}

type Root<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

/// A vertical colour bar at column `x`, rows `top..top + h`: the map's 256 colours, ticks with
/// values to its right, and the field's name beside them.
#[allow(clippy::too_many_arguments)]
fn colour_bar(
    root: &Root,
    m: &Metrics,
    x: i32,
    top: i32,
    h: i32,
    map: ColourMap,
    (lo, hi): (f64, f64),
    name: &str,
) -> DrawResult {
    let bw = m.px(30.0);
    // The colours, bottom (lo) to top (hi), one row band per entry.
    for k in 0..COLOURS {
        let y_hi = top + h - ((k + 1) as f64 * h as f64 / COLOURS as f64).round() as i32;
        let y_lo = top + h - (k as f64 * h as f64 / COLOURS as f64).round() as i32;
        if y_lo > y_hi {
            root.draw(&Rectangle::new(
                [(x, y_hi), (x + bw, y_lo)],
                rgb(map.entry(k)).filled(),
            ))?;
        }
    }
    root.draw(&Rectangle::new(
        [(x, top), (x + bw, top + h)],
        BLACK.stroke_width(1),
    ))?;
    let n = ((h as f64 / (m.s * 70.0)) as usize).clamp(2, 10);
    let (t, _) = ticks(lo, hi, n);
    let f = TickFormat::new(&t, lo, hi);
    let font = (FONT, m.font(24.0)).into_font().color(&BLACK);
    let mut widest = 0;
    for v in &t {
        let y = top + h - ((v - lo) / (hi - lo) * h as f64).round() as i32;
        root.draw(&PathElement::new(
            vec![(x + bw, y), (x + bw + m.px(7.0), y)],
            BLACK.stroke_width(m.px(2.0).max(1) as u32),
        ))?;
        let label = f.fmt(*v);
        let (tw, _) = root.estimate_text_size(&label, &font)?;
        widest = widest.max(tw as i32);
        root.draw(&Text::new(
            label,
            (x + bw + m.px(12.0), y),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    // The name, reading upwards, right of the tick labels.
    let name_font = (FONT, m.font(28.0))
        .into_font()
        .color(&BLACK)
        .transform(FontTransform::Rotate270);
    root.draw(&Text::new(
        f.label(name),
        (x + bw + m.px(12.0) + widest + m.px(14.0), top + h / 2),
        name_font.pos(Pos::new(HPos::Center, VPos::Top)),
    ))?;
    Ok(())
}

/// Swatches for the cell types present, at column `x` from row `top`, at most `rows` rows.
fn legend(
    root: &Root,
    m: &Metrics,
    x: i32,
    top: i32,
    types: &[i64],
    names: &[String],
    rows: usize,
) -> DrawResult {
    let mut present: Vec<i64> = types.to_vec();
    present.sort_unstable();
    present.dedup();
    let font = (FONT, m.font(22.0)).into_font().color(&BLACK);
    root.draw(&Text::new(
        "cell type",
        (x, top),
        (FONT, m.font(24.0))
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Top)),
    ))?;
    let row = m.px(36.0);
    let sw = m.px(24.0);
    // The last row says how many more there are, when they do not all fit.
    let max_rows = if present.len() > rows { rows - 1 } else { rows };
    for (k, &t) in present.iter().take(max_rows).enumerate() {
        let y = top + m.px(42.0) + k as i32 * row;
        root.draw(&Rectangle::new(
            [(x, y), (x + sw, y + sw)],
            rgb(type_colour(t)).filled(),
        ))?;
        root.draw(&Rectangle::new(
            [(x, y), (x + sw, y + sw)],
            RGBColor(30, 30, 30).stroke_width(1),
        ))?;
        let label = usize::try_from(t)
            .ok()
            .and_then(|i| names.get(i))
            .cloned()
            .unwrap_or_else(|| t.to_string());
        root.draw(&Text::new(
            label,
            (x + sw + m.px(10.0), y + sw / 2),
            font.clone().pos(Pos::new(HPos::Left, VPos::Center)),
        ))?;
    }
    if present.len() > max_rows {
        let y = top + m.px(42.0) + max_rows as i32 * row;
        root.draw(&Text::new(
            format!("+{} more", present.len() - max_rows),
            (x, y),
            font.pos(Pos::new(HPos::Left, VPos::Top)),
        ))?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------
// PNG

static TEMP_COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);

/// Encodes the RGB pixels as PNG into a temporary file beside `path`, then renames it.
/// Writes an RGB picture as a PNG, through a temporary file and a rename.
pub fn write_png(path: &Path, rgb: &[u8], w: u32, h: u32) -> Result<(), RenderError> {
    let werr = |source: io::Error| RenderError::Write {
        path: path.to_path_buf(),
        source,
    };
    let name = path.file_name().ok_or_else(|| {
        werr(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path names no file",
        ))
    })?;
    let mut tmp_name = std::ffi::OsString::from(".");
    tmp_name.push(name);
    tmp_name.push(format!(
        ".{}.{}.tmp",
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed)
    ));
    let tmp = path.with_file_name(tmp_name);
    let result = (|| -> io::Result<()> {
        let file = std::fs::File::create(&tmp)?;
        let mut out = io::BufWriter::new(file);
        {
            let mut enc = png::Encoder::new(&mut out, w, h);
            enc.set_color(png::ColorType::Rgb);
            enc.set_depth(png::BitDepth::Eight);
            let mut writer = enc.write_header().map_err(io::Error::other)?;
            writer.write_image_data(rgb).map_err(io::Error::other)?;
            writer.finish().map_err(io::Error::other)?;
        }
        out.flush()?;
        drop(out);
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        werr(e)
    })
}

// ---------------------------------------------------------------------------
// Folders

/// One frame of a run: its time and its files.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFiles {
    pub time: f64,
    pub cells: Option<PathBuf>,
    pub grid: Option<PathBuf>,
}

/// The frames a run folder's `cells.pvd` and `grid.pvd` list, in time order; a cells file
/// and a grid file of the same time make one frame.
pub fn list_frames(dir: &Path) -> Result<Vec<FrameFiles>, RenderError> {
    let series = |name: &str| -> Result<Option<Vec<PvdEntry>>, RenderError> {
        let p = dir.join(name);
        if p.is_file() {
            Ok(Some(read_pvd(&p)?))
        } else {
            Ok(None)
        }
    };
    if !dir.is_dir() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: if dir.exists() {
                "it is not a folder".into()
            } else {
                "there is no such folder".into()
            },
        });
    }
    let cells = series("cells.pvd")?;
    let grid = series("grid.pvd")?;
    if cells.is_none() && grid.is_none() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: "it has neither cells.pvd nor grid.pvd (is it a run folder?)".into(),
        });
    }
    let mut frames: Vec<FrameFiles> = Vec::new();
    let mut by_time: HashMap<u64, Vec<usize>> = HashMap::new();
    for e in cells.unwrap_or_default() {
        by_time
            .entry(e.time.to_bits())
            .or_default()
            .push(frames.len());
        frames.push(FrameFiles {
            time: e.time,
            cells: Some(e.path),
            grid: None,
        });
    }
    for e in grid.unwrap_or_default() {
        let slot = by_time
            .get(&e.time.to_bits())
            .and_then(|v| v.iter().copied().find(|&k| frames[k].grid.is_none()));
        match slot {
            Some(k) => frames[k].grid = Some(e.path),
            None => frames.push(FrameFiles {
                time: e.time,
                cells: None,
                grid: Some(e.path),
            }),
        }
    }
    if frames.is_empty() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: "its .pvd files list no frames".into(),
        });
    }
    frames.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(frames)
}

fn read_frame(f: &FrameFiles) -> Result<(Option<CellsFrame>, Option<GridFrame>), RenderError> {
    let cells = f.cells.as_deref().map(read_vtp).transpose()?;
    let grid = f.grid.as_deref().map(read_vts).transpose()?;
    Ok((cells, grid))
}

/// Renders every frame of the run folder `dir` into `out` (created if need be) as
/// `frame_NNNNNN.png`, numbered from 0 in time order; returns the pictures' paths in order.
pub fn render_folder(
    dir: &Path,
    opts: &RenderOptions,
    out: &Path,
) -> Result<Vec<PathBuf>, RenderError> {
    check_options(opts)?;
    let frames = list_frames(dir)?;
    let unwritable = |source| RenderError::Unwritable {
        path: out.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(out).map_err(unwritable)?;
    let probe = out.join(format!(".polymorph-render-{}.tmp", std::process::id()));
    std::fs::write(&probe, b"").map_err(unwritable)?;
    let _ = std::fs::remove_file(&probe);

    let opts = steady_options(&frames, opts)?;
    let paths: Vec<PathBuf> = (0..frames.len())
        .map(|k| out.join(format!("frame_{k:06}.png")))
        .collect();
    let draw = |k: usize| -> Result<(), RenderError> {
        let (c, g) = read_frame(&frames[k])?;
        render_frame(c.as_ref(), g.as_ref(), &opts, frames[k].time, &paths[k])
    };
    // The first frame alone, so that a mistake shows at once; then the rest in parallel.
    draw(0)?;
    (1..frames.len()).into_par_iter().try_for_each(draw)?;
    Ok(paths)
}

/// The options [`render_folder`] draws `frames` with: when `same_scales_for_all_frames`,
/// the colour ranges and the domain that the options leave open are fixed to span all the
/// frames (this reads every frame once, and checks its field names).
pub fn steady_options(
    frames: &[FrameFiles],
    opts: &RenderOptions,
) -> Result<RenderOptions, RenderError> {
    let mut opts = opts.clone();
    if !opts.same_scales_for_all_frames || frames.len() < 2 {
        return Ok(opts);
    }
    // A first pass for the ranges and the domain; it checks every frame's field names.
    let ranges = frames
        .par_iter()
        .map(|f| -> Result<_, RenderError> {
            let (c, g) = read_frame(f)?;
            let field = grid_field(g.as_ref(), &opts)?;
            let cv = cell_values(c.as_ref(), &opts)?;
            Ok((
                field.and_then(|(_, v)| finite_range(&v)),
                cv.and_then(|(_, v)| finite_range(&v)),
                data_domain(c.as_ref(), g.as_ref()),
            ))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut domain: Option<[f64; 4]> = None;
    let (mut fr, mut cr) = (None, None);
    for (f, c, d) in ranges {
        fr = merge_range(fr, f);
        cr = merge_range(cr, c);
        domain = bbox_union(domain, Some(d));
    }
    if opts.domain.is_none() {
        opts.domain = domain;
    }
    if opts.field_range.is_none() && fr.is_some() {
        opts.field_range = Some(bar_range(fr));
    }
    if opts.cells_range.is_none() && cr.is_some() {
        opts.cells_range = Some(bar_range(cr));
    }
    Ok(opts)
}
