//! Where things lie in the picture: the plot's box at equal aspect ratio, the margins for the
//! labels, the right-hand panel, the picture's size cut to fit them, and the drawing surfaces
//! they are drawn on.

use plotters::coord::Shift;
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;

use super::options::{RenderOptions, Zoom};
use crate::io::vtk_read::{CellsFrame, GridFrame};

/// The surfaces drawn on: the chart whose plotting area is the plot's box, the whole
/// picture, and what drawing on either returns.
pub(super) type Chart<'a, 'b> =
    ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>;
pub(super) type Root<'a> = DrawingArea<BitMapBackend<'a>, Shift>;
pub(super) type DrawResult =
    Result<(), DrawingAreaErrorKind<<BitMapBackend<'static> as DrawingBackend>::ErrorType>>;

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

/// Sizes in pixels at the default 1200 x 1000, scaled with the largest picture the options
/// allow (not with the picture cut from it, so that a wide domain's text is not tiny).
pub(super) struct Metrics {
    pub(super) s: f64,
}

impl Metrics {
    pub(super) fn of(opts: &RenderOptions) -> Metrics {
        Metrics {
            s: (f64::from(opts.width) / 1200.0).min(f64::from(opts.height) / 1000.0),
        }
    }
    pub(super) fn px(&self, v: f64) -> i32 {
        (v * self.s).round() as i32
    }
    pub(super) fn font(&self, v: f64) -> f64 {
        (v * self.s).max(8.0)
    }
}

/// What the right-hand panel holds.
#[derive(Clone, Copy)]
pub(super) struct Panel {
    pub(super) field_bar: bool,
    pub(super) cells_bar: bool,
    pub(super) legend: bool,
    /// The rows the legend may need (one per type).
    pub(super) legend_rows: usize,
    /// The longest type label, in characters (the legend is widened to fit it).
    pub(super) label_chars: usize,
}

/// The legend's rows: its heading, then one row per type.
pub(super) const LEGEND_HEAD: f64 = 42.0;
pub(super) const LEGEND_ROW: f64 = 36.0;
/// A legend of more types than this ends with "+N more" rather than make the picture taller.
const LEGEND_MAX_ROWS: usize = 10;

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

    /// The picture height the legend needs, from the plot's top.
    fn height(&self, m: &Metrics) -> i32 {
        if !self.legend {
            return 0;
        }
        let rows = self.legend_rows.clamp(1, LEGEND_MAX_ROWS) as f64;
        m.px(LEGEND_HEAD + LEGEND_ROW * rows + MARGIN)
    }
}

pub(super) const LEFT_LABELS: f64 = 105.0;
pub(super) const BOTTOM_LABELS: f64 = 75.0;
pub(super) const MARGIN: f64 = 24.0;
pub(super) const TOP: f64 = 70.0;

pub(super) fn bbox_union(a: Option<[f64; 4]>, b: Option<[f64; 4]>) -> Option<[f64; 4]> {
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

/// The window a frame shows by itself: with [`Zoom::Domain`] the grid's nodes and the cells,
/// or the cells with a margin of 4% without a grid; with [`Zoom::Tissue`] the cells with a
/// margin of a tenth of their larger side. A degenerate extent is widened.
pub(super) fn data_domain(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    zoom: Zoom,
) -> [f64; 4] {
    let cb = cells.and_then(cells_bbox);
    if zoom == Zoom::Tissue
        && let Some(b) = cb
    {
        let pad = 0.1 * (b[1] - b[0]).max(b[3] - b[2]);
        let mut z = [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad];
        // The margin stops at the grid's edge: beyond it there is nothing to show.
        if let Some(g) = grid.and_then(grid_bbox) {
            z = [
                z[0].max(g[0]),
                z[1].min(g[1]),
                z[2].max(g[2]),
                z[3].min(g[3]),
            ];
            z = [
                z[0].min(b[0]),
                z[1].max(b[1]),
                z[2].min(b[2]),
                z[3].max(b[3]),
            ];
        }
        return widened(z);
    }
    let gb = grid.and_then(grid_bbox);
    // Without a grid, a margin of 4% around the cells; with one, its nodes' span.
    let cb = cb.map(|b| {
        if gb.is_some() {
            return b;
        }
        let pad = 0.04 * (b[1] - b[0]).max(b[3] - b[2]);
        [b[0] - pad, b[1] + pad, b[2] - pad, b[3] + pad]
    });
    widened(bbox_union(gb, cb).unwrap_or([0.0, 1.0, 0.0, 1.0]))
}

/// A degenerate extent (one node, one point) gets a unit's or 10% width.
fn widened(mut b: [f64; 4]) -> [f64; 4] {
    for (lo, hi) in [(0, 1), (2, 3)] {
        if b[hi] - b[lo] <= 1e-12 * b[lo].abs().max(b[hi].abs()).max(1e-300) {
            let half = 0.05 * b[lo].abs().max(10.0);
            b[lo] -= half;
            b[hi] += half;
        }
    }
    b
}

/// Where the plot lies: as large as the largest picture allows at equal scales, and the
/// picture cut to fit it (and the legend's rows), so that a wide domain gives a wide picture.
pub(super) fn layout(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
    panel: Panel,
) -> FrameLayout {
    let m = Metrics::of(opts);
    let b = opts
        .domain
        .unwrap_or_else(|| data_domain(cells, grid, opts.zoom));
    let left = m.px(MARGIN + LEFT_LABELS);
    let right = m.px(MARGIN) + panel.width(&m);
    let above = m.px(TOP);
    let below = m.px(MARGIN + BOTTOM_LABELS);
    let aw = f64::from((opts.width as i32 - left - right).max(2) - 1);
    let ah = f64::from((opts.height as i32 - above - below).max(2) - 1);
    let (dx, dy) = (b[1] - b[0], b[3] - b[2]);
    let scale = (aw / dx).min(ah / dy);
    let pw = (dx * scale).round() as i32 + 1;
    let ph = (dy * scale).round() as i32 + 1;
    let width = left + pw + right;
    let height = (above + ph + below).max(above + panel.height(&m));
    let top = above + (height - above - ph - below).max(0) / 2;
    // Exact equal scales: widen the shorter side's range to the rounded pixel size.
    let x1 = b[0] + f64::from(pw - 1) / scale;
    let y1 = b[2] + f64::from(ph - 1) / scale;
    let (xc, yc) = ((b[0] + b[1]) / 2.0, (b[2] + b[3]) / 2.0);
    let (hx, hy) = ((x1 - b[0]) / 2.0, (y1 - b[2]) / 2.0);
    FrameLayout {
        width: width as u32,
        height: height as u32,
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
