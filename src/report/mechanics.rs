//! The mechanics' lines of `check`: the constants the model changes, and the largest stable
//! time step of each stiffness (`mechanics::stability`) against the model's dt.

use super::start::StartingCells;
use crate::ir::expr::{CellAttr, CellRef, Handle, Input};
use crate::ir::model::*;
use crate::jit::interp;
use crate::mechanics::MechParams;
use crate::mechanics::stability::{StepBound, Stiffnesses, step_bounds};
use crate::text::sig3;
use std::fmt::Write;

/// The most starting cells a contact rule is evaluated over (for every pair of cell types).
const PAIR_CELLS: usize = 200;

/// The largest value of a contact rule over pairs of starting cells of every two types.
fn pair_max(ir: &ModelIr, start: &StartingCells, h: Handle) -> f64 {
    let types = ir.cell_types.len().max(1);
    let mut hi = f64::NEG_INFINITY;
    for (p, cell) in start.sample().take(PAIR_CELLS) {
        for ta in 0..types {
            for tb in 0..types {
                let env = |i: Input| match i {
                    Input::Cell(CellRef::A, CellAttr::Type) => ta as f64,
                    Input::Cell(CellRef::B, CellAttr::Type) => tb as f64,
                    other => start.input(ir, cell, p, ta, 0.0, other),
                };
                hi = hi.max(interp::eval(&ir.arena, h, &env).f64());
            }
        }
    }
    hi
}

/// The stiffnesses the step bounds need: each the largest a starting cell has (its rule's
/// value, or the constant), and the longest perimeter a cell reaches before it divides.
pub fn stiffnesses(ir: &ModelIr, start: &StartingCells) -> Stiffnesses {
    let largest = |kind: CellRuleKind| match ir.cell_rule(kind) {
        Some(r) => start
            .extent(ir, r.x)
            .map_or(ir.mechanics.get(kind.name()), |e| e.max),
        None => ir.mechanics.get(kind.name()),
    };
    let adhesion = match ir
        .pair_rules
        .iter()
        .find(|(k, _)| *k == PairRuleKind::Adhesion)
    {
        Some((_, r)) => pair_max(ir, start, r.x),
        None => ir.mechanics.get("adhesion"),
    };
    let started = start.cells.iter().map(|c| c.perimeter).fold(0.0, f64::max);
    // A round cell at the largest area it can reach before dividing.
    let max_area = match (ir.cell_rule(CellRuleKind::MaxArea), &ir.cell_attrs[1].init) {
        (Some(r), _) => start.extent(ir, r.x).map_or(f64::INFINITY, |e| e.max),
        (None, CellValue::Sampled(d)) => d.upper().0,
        (None, CellValue::Expr(_)) => f64::INFINITY,
    };
    let divided = if max_area.is_finite() {
        2.0 * (std::f64::consts::PI * max_area).sqrt()
    } else {
        0.0
    };
    Stiffnesses {
        area: largest(CellRuleKind::AreaStiffness),
        contractility: largest(CellRuleKind::Contractility),
        line_tension: largest(CellRuleKind::LineTension),
        bending: largest(CellRuleKind::BendingStiffness),
        adhesion: adhesion.max(0.0),
        perimeter: started.max(divided),
    }
}

/// The stiffness bounds of the model's mechanics.
pub fn mechanics_bounds(ir: &ModelIr, start: &StartingCells) -> Vec<StepBound> {
    let mp = MechParams::from_model(&ir.mechanics);
    step_bounds(&mp, &stiffnesses(ir, start))
}

/// The mechanics constants the model changes and the stable steps; whether dt is within
/// every bound.
pub(super) fn write_mechanics(o: &mut String, ir: &ModelIr, start: &StartingCells) -> bool {
    // The constants the model changes; wall_stiffness defaults to repulsion_stiffness.
    let kr = ir.mechanics.get("repulsion_stiffness");
    let changed: Vec<String> = MECHANICS
        .iter()
        .filter_map(|&(name, default, _, _)| {
            let v = ir.mechanics.get(name);
            let default = if name == "wall_stiffness" {
                kr
            } else {
                default
            };
            (v != default).then(|| format!("{name} = {v}"))
        })
        .collect();
    let _ = writeln!(
        o,
        "mechanics  {}",
        if changed.is_empty() {
            "every constant at its default (language.md §3.12)".to_string()
        } else {
            format!(
                "{}; every other constant at its default",
                changed.join(", ")
            )
        }
    );
    let bounds = mechanics_bounds(ir, start);
    let dt = ir.time.dt;
    let shown: Vec<String> = bounds
        .iter()
        .map(|b| format!("{} {}", b.term, sig3(b.dt_max)))
        .collect();
    let worst = bounds.iter().min_by(|a, b| a.dt_max.total_cmp(&b.dt_max));
    let ok = worst.is_none_or(|b| dt <= b.dt_max);
    let rules = CellRuleKind::ALL[4..]
        .iter()
        .any(|&k| ir.cell_rule(k).is_some())
        || !ir.pair_rules.is_empty();
    let _ = writeln!(
        o,
        "mechanics  largest stable dt (semi-implicit Euler, physics.md §4): {}{}; dt = {}: {}",
        if shown.is_empty() {
            "no stiff term".into()
        } else {
            shown.join(", ")
        },
        if rules {
            format!(" (rules {})", start.words())
        } else {
            String::new()
        },
        dt,
        match worst {
            Some(b) if !ok => format!(
                "UNSTABLE: use dt <= {}, or lower `{}` (the stiffest term)",
                sig3(b.dt_max),
                b.setting
            ),
            _ => "ok".into(),
        }
    );
    ok
}
