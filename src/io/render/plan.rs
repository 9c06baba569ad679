//! What a frame shows, resolved from the options and the data: the grid field and its range,
//! how the cells are coloured, how they are drawn, and what the right-hand panel holds.

use super::layout::Panel;
use super::options::{CellStyle, FieldKind, RenderError, RenderOptions};
use crate::io::vtk_read::{ArrayValues, CellsFrame, DataArray, GridFrame};

/// The resolved choices for one frame.
pub(super) struct Plan<'a> {
    pub(super) field: Option<(&'a str, Vec<f64>)>,
    pub(super) field_range: (f64, f64),
    pub(super) colour_by: CellColour<'a>,
    /// The colours the model chose for its cell types.
    pub(super) type_colours: &'a [Option<[u8; 3]>],
    pub(super) style: CellStyle,
}

pub(super) enum CellColour<'a> {
    /// Type per cell (`None`: the file has no type array, all cells type 0).
    Type(Option<Vec<i64>>),
    Field(&'a str, Vec<f64>, (f64, f64)),
}

fn names(arrays: &[DataArray]) -> Vec<String> {
    arrays.iter().map(|a| a.name.clone()).collect()
}

/// The grid field the options ask for, as one scalar per node.
pub(super) fn grid_field<'a>(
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
            .find(|a| a.components == 1 && matches!(a.values, ArrayValues::F64(_)))
            .or_else(|| g.fields.first()),
    };
    Ok(array.map(|a| (a.name.as_str(), a.scalars())))
}

/// How the options colour the cells: by type, or by a per-cell field's values.
pub(super) fn cell_values<'a>(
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
pub(super) fn finite_range(v: &[f64]) -> Option<(f64, f64)> {
    let mut r: Option<(f64, f64)> = None;
    for &x in v.iter().filter(|x| x.is_finite()) {
        r = Some(match r {
            None => (x, x),
            Some((lo, hi)) => (lo.min(x), hi.max(x)),
        });
    }
    r
}

pub(super) fn merge_range(a: Option<(f64, f64)>, b: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match (a, b) {
        (Some(a), Some(b)) => Some((a.0.min(b.0), a.1.max(b.1))),
        (a, None) => a,
        (None, b) => b,
    }
}

/// A usable colour-bar range: a constant field gets a small range around its value.
pub(super) fn bar_range(r: Option<(f64, f64)>) -> (f64, f64) {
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

pub(super) fn plan<'a>(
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
        type_colours: &opts.type_colours,
        style,
    })
}

pub(super) fn panel_of(plan: &Plan, cells: Option<&CellsFrame>, opts: &RenderOptions) -> Panel {
    let has_cells = cells.is_some_and(|c| c.cell_count() > 0);
    // The rows the legend may need: every named type (the same in every frame of a run), or
    // the types present.
    let present = match &plan.colour_by {
        CellColour::Type(Some(t)) => {
            let mut t = t.clone();
            t.sort_unstable();
            t.dedup();
            t.len()
        }
        _ => 0,
    };
    Panel {
        field_bar: plan.field.is_some(),
        cells_bar: has_cells && matches!(plan.colour_by, CellColour::Field(..)),
        legend: has_cells && matches!(plan.colour_by, CellColour::Type(Some(_))),
        legend_rows: opts.type_names.len().max(present),
        label_chars: opts
            .type_names
            .iter()
            .map(|n| n.chars().count())
            .max()
            .unwrap_or(0),
    }
}
