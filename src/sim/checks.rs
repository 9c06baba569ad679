//! The engine's checks of the tissue that a step left: numbers that are not finite, a vertex
//! flung out of the domain or moved further in one step than the mechanics can follow, an
//! edge that blew up, a cell that collapsed, and (as a frame is written) an outline that
//! crosses itself. Each failure names the cell and vertex; the engine adds the step and time.

use super::error::{Failure, StepAdvice, VertexQuantity};
use crate::ir::model::Domain;
use crate::mechanics::stability::{Stiffnesses, step_bounds};
use crate::mechanics::step::Collapse;
use crate::mechanics::{MechParams, Tissue};
use rayon::prelude::*;

/// An edge this many times lmax after a step is a blow-up: remeshing keeps every edge below
/// lmax, so it means a vertex jumped, and remeshing it would insert vertices without end.
pub const BLOWN_UP_EDGE: f64 = 100.0;

/// The furthest a vertex may move in one step, in units of lmax: the contact search and the
/// remeshing resolve the tissue on that scale (the bundled models move about 0.02 lmax).
pub const MAX_STEP: f64 = 1.0;

/// The cell and the vertex's place in it of vertex `v`.
fn owner(t: &Tissue, v: usize) -> (usize, usize) {
    let p = t.offsets.partition_point(|&o| o <= v) - 1;
    (p, v - t.offsets[p])
}

/// The tissue after a step of `dt`: every vertex finite, within a domain's width (height) of
/// the domain, moved at most [`MAX_STEP`] lmax, and no edge over [`BLOWN_UP_EDGE`] lmax.
pub fn tissue(t: &Tissue, params: &MechParams, d: &Domain, dt: f64) -> Result<(), Failure> {
    let bad = |a: &[f64]| a.iter().position(|v| !v.is_finite());
    for (quantity, a) in [
        (VertexQuantity::X, &t.x),
        (VertexQuantity::Y, &t.y),
        (VertexQuantity::VelocityX, &t.vx),
        (VertexQuantity::VelocityY, &t.vy),
    ] {
        if let Some(v) = bad(a) {
            let (cell, vertex) = owner(t, v);
            return Err(Failure::Vertex {
                quantity,
                cell,
                vertex,
                birth_id: t.birth_id[cell],
                value: a[v],
            });
        }
    }
    let (w, h) = (d.x1 - d.x0, d.y1 - d.y0);
    for (a, from, to, axis, margin) in [(&t.x, d.x0, d.x1, 'x', w), (&t.y, d.y0, d.y1, 'y', h)] {
        if let Some(v) = a.iter().position(|&c| c < from - margin || c > to + margin) {
            let (cell, vertex) = owner(t, v);
            return Err(Failure::Outside {
                cell,
                vertex,
                birth_id: t.birth_id[cell],
                axis,
                value: a[v],
                from,
                to,
            });
        }
    }
    // Semi-implicit Euler moves each vertex by dt times its new velocity.
    let limit = MAX_STEP * params.lmax;
    let reach = limit / dt;
    if let Some(v) = (0..t.vertex_count()).find(|&v| t.vx[v].hypot(t.vy[v]) > reach) {
        let (cell, vertex) = owner(t, v);
        return Err(Failure::Jump {
            cell,
            vertex,
            birth_id: t.birth_id[cell],
            distance: dt * t.vx[v].hypot(t.vy[v]),
            limit,
        });
    }
    let edge = BLOWN_UP_EDGE * params.lmax;
    if let Some((_, p, i)) = t.longest_edge().filter(|&(l2, _, _)| l2 > edge * edge) {
        let r = t.range(p);
        let (a, b) = (
            r.start + i,
            if i + 1 == r.len() {
                r.start
            } else {
                r.start + i + 1
            },
        );
        return Err(Failure::Edge {
            cell: p,
            vertex: i,
            birth_id: t.birth_id[p],
            // Not the squared length, which may overflow.
            length: (t.x[b] - t.x[a]).hypot(t.y[b] - t.y[a]),
            limit: BLOWN_UP_EDGE,
        });
    }
    Ok(())
}

/// Every cell's outline a simple polygon (what a tissue file must hold): the first cell
/// that is not, with what is wrong.
pub fn shapes(t: &Tissue) -> Result<(), Failure> {
    let bad = (0..t.cell_count())
        .into_par_iter()
        .with_min_len(64)
        .find_first(|&p| {
            let r = t.range(p);
            crate::io::off::check_polygon(&t.x[r.clone()], &t.y[r]).is_err()
        });
    match bad {
        None => Ok(()),
        Some(p) => {
            let r = t.range(p);
            let defect =
                crate::io::off::check_polygon(&t.x[r.clone()], &t.y[r]).expect_err("just found");
            Err(Failure::Shape {
                cell: p,
                birth_id: t.birth_id[p],
                defect,
            })
        }
    }
}

/// The stiffnesses of the cell that collapsed, in the model's words, as the step saw them.
#[derive(Debug, Clone, Copy)]
pub struct CellStiffness {
    pub area_stiffness: f64,
    pub contractility: f64,
    pub line_tension: f64,
    pub bending_stiffness: f64,
}

/// The failure of a cell that collapsed in a step of `dt`, with the force that limits that
/// step most: the bounds `check` gives ([`step_bounds`]), for this cell's stiffnesses and the
/// perimeter of a circle of its area, and 2 / damping for the damping alone.
pub fn collapse(c: &Collapse, k: &CellStiffness, params: &MechParams, dt: f64) -> Failure {
    let stiffnesses = Stiffnesses {
        area: k.area_stiffness,
        contractility: k.contractility,
        line_tension: k.line_tension,
        bending: k.bending_stiffness,
        adhesion: 0.0,
        perimeter: 2.0 * (std::f64::consts::PI * c.before.max(0.0)).sqrt(),
    };
    let value = |setting: &str| match setting {
        "area_stiffness" => k.area_stiffness,
        "line_tension" => k.line_tension,
        "contractility" => k.contractility,
        "bending_stiffness" => k.bending_stiffness,
        "wall_stiffness" => params.kd,
        _ => params.kr,
    };
    let (mut term, mut value_of_term, mut dt_limit) = ("damping", params.cv, 2.0 / params.cv.abs());
    for b in step_bounds(params, &stiffnesses) {
        if b.term != "all together" && b.dt_max < dt_limit {
            (term, value_of_term, dt_limit) = (b.setting, value(b.setting), b.dt_max);
        }
    }
    let value = value_of_term;
    Failure::Collapse {
        cell: c.cell,
        birth_id: c.birth_id,
        before: c.before,
        after: c.after,
        advice: StepAdvice {
            term,
            value,
            dt_limit,
            dt,
        },
    }
}
