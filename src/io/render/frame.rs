//! One frame: the heat map, the cells, the axes, the title and the panel, drawn into an RGB
//! buffer and written as a PNG.

use std::path::Path;

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::cells::draw_cells;
use super::heat_map::draw_heat_map;
use super::layout::{
    BOTTOM_LABELS, Chart, DrawResult, FrameLayout, LEFT_LABELS, MARGIN, Metrics, Panel, Root,
    layout,
};
use super::options::{RenderError, RenderOptions, check_options};
use super::panel::draw_panel;
use super::plan::{CellColour, Plan, panel_of, plan};
use super::png::write_png;
use super::text::{FONT, TickFormat, register_font, ticks, title};
use crate::io::vtk_read::{CellsFrame, GridFrame};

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

fn draw_err(path: &Path) -> impl Fn(String) -> RenderError + '_ {
    move |msg| RenderError::Draw {
        path: path.to_path_buf(),
        msg,
    }
}

/// A drawn picture: its size and its RGB pixels, row by row from the top.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Picture {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
}

/// Draws one frame to `path` (PNG). `time` is written in the title. Either the cells or the
/// grid may be missing (a run without species, or without mechanics).
pub fn render_frame(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
    time: f64,
    path: &Path,
) -> Result<(), RenderError> {
    let p = draw_frame(cells, grid, opts, time, path)?;
    write_png(path, &p.rgb, p.width, p.height)
}

/// Draws one frame into memory; `name` is the picture's name in errors.
pub fn draw_frame(
    cells: Option<&CellsFrame>,
    grid: Option<&GridFrame>,
    opts: &RenderOptions,
    time: f64,
    name: &Path,
) -> Result<Picture, RenderError> {
    check_options(opts)?;
    register_font()?;
    let plan = plan(cells, grid, opts)?;
    let panel = panel_of(&plan, cells, opts);
    let lay = layout(cells, grid, opts, panel);
    let (w, h) = (lay.width, lay.height);
    let mut buf = vec![255u8; 3 * w as usize * h as usize];
    if let Some(g) = grid {
        draw_heat_map(&mut buf, w, g, &plan, &lay)?;
    }
    let title = frame_title(opts, &plan, time);
    draw_rest(&mut buf, cells, &plan, panel, &lay, opts, &title, name)?;
    Ok(Picture {
        width: w,
        height: h,
        rgb: buf,
    })
}

/// The title: the model's name, the field shown (and the per-cell field that colours the
/// cells), and the time.
fn frame_title(opts: &RenderOptions, plan: &Plan, time: f64) -> String {
    let field = plan.field.as_ref().map(|(n, _)| *n);
    let cells_by = match &plan.colour_by {
        CellColour::Field(n, _, _) => Some(*n),
        CellColour::Type(_) => None,
    };
    title(opts.title.as_deref(), field, cells_by, time)
}

/// Everything on top of the heat map, in this order: the cells, the white margins that clip
/// them, the axes, the title and the panel.
#[allow(clippy::too_many_arguments)]
fn draw_rest(
    buf: &mut [u8],
    cells: Option<&CellsFrame>,
    plan: &Plan,
    panel: Panel,
    lay: &FrameLayout,
    opts: &RenderOptions,
    title: &str,
    path: &Path,
) -> Result<(), RenderError> {
    let fail = draw_err(path);
    let e = |e: DrawingAreaErrorKind<_>| fail(e.to_string());
    let m = Metrics::of(opts);
    let root = BitMapBackend::with_buffer(buf, (lay.width, lay.height)).into_drawing_area();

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

    if let Some(c) = cells {
        draw_cells(&mut chart, c, plan, lay.scale().0).map_err(e)?;
    }
    clip_to_plot(&root, lay).map_err(e)?;
    draw_axes(&mut chart, &root, lay, &m).map_err(e)?;
    draw_title(&root, lay, &m, title).map_err(e)?;
    draw_panel(&root, &m, plan, panel, lay, opts).map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

/// Whatever was drawn outside the plot (cells beyond a fixed domain) goes.
fn clip_to_plot(root: &Root, lay: &FrameLayout) -> DrawResult {
    let (pw, ph) = (lay.width as i32, lay.height as i32);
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
            ))?;
        }
    }
    Ok(())
}

/// The axes with their ticks and names, and a frame around the plot.
fn draw_axes(chart: &mut Chart, root: &Root, lay: &FrameLayout, m: &Metrics) -> DrawResult {
    let label_font = (FONT, m.font(24.0)).into_font().color(&BLACK);
    let desc_font = (FONT, m.font(28.0)).into_font().color(&BLACK);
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
        .label_style(label_font)
        .axis_desc_style(desc_font)
        .set_all_tick_mark_size(m.px(8.0))
        .axis_style(BLACK.stroke_width(m.px(2.0).max(1) as u32))
        .x_desc(xf.label("x"))
        .y_desc(yf.label("y"))
        .draw()?;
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
}

/// The title, above the plot's left corner; in a smaller font if it would not fit the
/// picture's width.
fn draw_title(root: &Root, lay: &FrameLayout, m: &Metrics, title: &str) -> DrawResult {
    let room = lay.width as i32 - lay.left - m.px(MARGIN);
    let mut size = m.font(32.0);
    loop {
        let font = (FONT, size).into_font().color(&BLACK);
        let (tw, _) = root.estimate_text_size(title, &font)?;
        if tw as i32 <= room || size <= 10.0 {
            break;
        }
        size = (size * 0.9).max(10.0);
    }
    root.draw(&Text::new(
        title.to_string(),
        (lay.left, lay.top - m.px(14.0)),
        (FONT, size)
            .into_font()
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Bottom)),
    ))
}
