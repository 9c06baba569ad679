//! The cells: filled polygons with a thin outline, or thick outlines over a halo (dark or
//! light, whichever contrasts more with the outline's colour), each drawn half a halo inside
//! its own cell.

use plotters::prelude::*;

use super::colours::{ColourMap, cell_type_colour, halo_for, rgb};
use super::layout::{Chart, DrawResult};
use super::options::CellStyle;
use super::plan::{CellColour, Plan};
use crate::io::vtk_read::CellsFrame;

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

pub(super) fn draw_cells(
    chart: &mut Chart,
    c: &CellsFrame,
    plan: &Plan,
    pixels_per_unit: f64,
) -> DrawResult {
    let colour_of = |p: usize| -> [u8; 3] {
        match &plan.colour_by {
            CellColour::Type(None) => cell_type_colour(0, plan.type_colours),
            CellColour::Type(Some(t)) => {
                cell_type_colour(t.get(p).copied().unwrap_or(0), plan.type_colours)
            }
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
            chart.draw_series(polys.iter().map(|(pts, col)| {
                PathElement::new(closed(pts), rgb(halo_for(*col)).stroke_width(HALO_WIDTH))
            }))?;
            chart.draw_series(polys.iter().map(|(pts, col)| {
                PathElement::new(closed(pts), rgb(*col).stroke_width(OUTLINE_WIDTH))
            }))?;
        }
    }
    Ok(())
}
