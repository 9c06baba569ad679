//! The right-hand panel: the colour bars of the grid field and of a per-cell field (each as
//! tall as the plot, its two ends labelled), and the legend of the cell types.

use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use super::colours::{COLOURS, ColourMap, cell_type_colour, rgb};
use super::layout::{
    DrawResult, FrameLayout, LEGEND_HEAD, LEGEND_ROW, MARGIN, Metrics, Panel, Root,
};
use super::options::RenderOptions;
use super::plan::{CellColour, Plan};
use super::text::{FONT, TickFormat, end_label, ticks};

/// The panel right of the plot: the colour bars, then the type legend.
pub(super) fn draw_panel(
    root: &Root,
    m: &Metrics,
    plan: &Plan,
    panel: Panel,
    lay: &FrameLayout,
    opts: &RenderOptions,
) -> DrawResult {
    let mut x = lay.left + lay.w + m.px(36.0);
    // The bar spans the plot's rows: its frame lies on the plot's top and bottom rows.
    let (bar_top, bar_h) = (lay.top, lay.h - 1);
    if panel.field_bar
        && let Some((name, _)) = &plan.field
    {
        colour_bar(
            root,
            m,
            x,
            bar_top,
            bar_h,
            ColourMap::Viridis,
            plan.field_range,
            name,
        )?;
        x += m.px(175.0);
    }
    if panel.cells_bar
        && let CellColour::Field(name, _, range) = &plan.colour_by
    {
        colour_bar(root, m, x, bar_top, bar_h, ColourMap::Plasma, *range, name)?;
        x += m.px(175.0);
    }
    if panel.legend
        && let CellColour::Type(Some(types)) = &plan.colour_by
    {
        let top = lay.top;
        let rows = (lay.height as i32 - m.px(MARGIN) - top - m.px(LEGEND_HEAD)) / m.px(LEGEND_ROW);
        legend(root, m, x, top, types, opts, rows.max(1) as usize)?;
    }
    Ok(())
}

/// A vertical colour bar at column `x`, rows `top..top + h`: the map's 256 colours, its two
/// ends and the ticks between them that leave room for the end labels, with values to its
/// right, and the field's name beside them.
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
    let row = |v: f64| top + h - ((v - lo) / (hi - lo) * h as f64).round() as i32;
    // The ends first; a tick closer to an end than a label's height would overlap it.
    let gap = m.px(36.0);
    let mut labels = vec![(top + h, end_label(&f, lo)), (top, end_label(&f, hi))];
    labels.extend(
        t.iter()
            .map(|&v| (row(v), f.fmt(v)))
            .filter(|(y, _)| (y - top).abs() >= gap && (y - top - h).abs() >= gap),
    );
    let mut widest = 0;
    for (y, label) in labels {
        root.draw(&PathElement::new(
            vec![(x + bw, y), (x + bw + m.px(7.0), y)],
            BLACK.stroke_width(m.px(2.0).max(1) as u32),
        ))?;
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
    opts: &RenderOptions,
    rows: usize,
) -> DrawResult {
    let names = &opts.type_names;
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
    let row = m.px(LEGEND_ROW);
    let sw = m.px(24.0);
    // The last row says how many more there are, when they do not all fit.
    let max_rows = if present.len() > rows { rows - 1 } else { rows };
    for (k, &t) in present.iter().take(max_rows).enumerate() {
        let y = top + m.px(LEGEND_HEAD) + k as i32 * row;
        root.draw(&Rectangle::new(
            [(x, y), (x + sw, y + sw)],
            rgb(cell_type_colour(t, &opts.type_colours)).filled(),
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
        let y = top + m.px(LEGEND_HEAD) + max_rows as i32 * row;
        root.draw(&Text::new(
            format!("+{} more", present.len() - max_rows),
            (x, y),
            font.pos(Pos::new(HPos::Left, VPos::Top)),
        ))?;
    }
    Ok(())
}
