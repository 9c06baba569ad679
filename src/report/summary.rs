//! What `polymorph check` prints: the model at a glance, the stability numbers of the
//! chemistry and the mechanics with their verdicts, and what the run will need in memory.

use super::chemistry::{PECLET_CENTRAL, SpeciesStability, stability_over, write_stability};
use super::mechanics::write_mechanics;
use super::memory::{size_warnings, write_memory};
use super::start::StartingCells;
use crate::ir::expr::{CellAttr, Input};
use crate::ir::model::*;
use crate::lang::ast::Span;
use crate::text::{plural, short, sig3};
use std::fmt::Write;

/// The width `check` wraps a long rule or expression to, after its label.
const WRAP: usize = 88;

fn coef_text(c: &Coefficient, source: &str) -> String {
    match &c.inside {
        CellValue::Sampled(Distribution::Constant(v)) if *v == c.outside => format!("{v}"),
        CellValue::Sampled(d) => format!("inside {d}, outside {}", c.outside),
        CellValue::Expr(_) => format!(
            "inside by expression, outside {} ({})",
            c.outside,
            text(source, c.span)
        ),
    }
}

/// The source text of a span on one line, spaces collapsed.
fn text(source: &str, span: Span) -> String {
    source
        .get(span.start..span.end)
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ")
}

/// `head` then `body`, wrapped at spaces to lines of about [`WRAP`] characters, each
/// continuation indented under the body's start.
fn wrapped(head: &str, body: &str) -> String {
    let indent = " ".repeat(head.chars().count());
    let mut out = String::from(head);
    let mut line = 0;
    for (i, word) in body.split(' ').enumerate() {
        let n = word.chars().count();
        if i > 0 && line + 1 + n > WRAP {
            out.push('\n');
            out.push_str(&indent);
            line = 0;
        } else if i > 0 {
            out.push(' ');
            line += 1;
        }
        out.push_str(word);
        line += n;
    }
    out.push('\n');
    out
}

/// The summary `polymorph check` prints, and whether the model is stable, with the
/// coefficients and rules given by expressions evaluated for a round cell with the
/// attributes at their means ([`summary_over`] evaluates them over the starting tissue).
pub fn summary(ir: &ModelIr, source: &str, display_path: &str) -> (String, bool) {
    summary_over(ir, source, display_path, &StartingCells::at_means(ir))
}

/// The summary `polymorph check` prints, and whether the model is stable (its chemistry and
/// its mechanics), with what expressions give evaluated over `start`.
pub fn summary_over(
    ir: &ModelIr,
    source: &str,
    display_path: &str,
    start: &StartingCells,
) -> (String, bool) {
    let mut o = String::new();
    write_setup(&mut o, ir, display_path);
    for k in &ir.kinetics {
        o.push_str(&wrapped(
            &format!("kinetic    {}: ", k.name),
            &coef_text(k, source),
        ));
    }
    let stab = stability_over(ir, start);
    for s in &ir.species {
        write_species(&mut o, ir, s, source);
    }
    write_rules_and_output(&mut o, ir, source);
    let mut stable = write_stability(&mut o, ir, &stab, start);
    write_peclet(&mut o, ir, &stab, start);
    if !matches!(ir.tissue, Tissue::None) {
        stable &= write_mechanics(&mut o, ir, start);
    }
    stable &= super::states::write_cell_dynamics(&mut o, ir);
    write_memory(&mut o, ir);
    (o, stable)
}

/// What `check` warns about besides the checker's diagnostics: a run larger than it is
/// likely meant to be, pointwise diffusion where D varies in space, and central advection
/// at a cell Peclet number above 2.
pub fn warnings(ir: &ModelIr, start: &StartingCells) -> Vec<String> {
    let mut out = size_warnings(ir);
    let varies = ir.species.iter().find(|s| !s.diffusivity.is_uniform());
    if let (DiffusionForm::Pointwise, Some(s)) = (ir.numerics.diffusion_form, varies) {
        out.push(format!(
            "`diffusion_form = pointwise` with a diffusivity that varies in space (`{}`): D times the Laplacian does not conserve the species' amount across a jump in D; `diffusion_form = conservative` (the default) does",
            s.name
        ));
    }
    if ir.numerics.advection == AdvectionScheme::Central {
        let stab = stability_over(ir, start);
        for (s, st) in ir.species.iter().zip(&stab) {
            let pe = peclet(ir, st, start);
            if s.advection && pe.number > PECLET_CENTRAL {
                out.push(format!(
                    "`{}` is advected with `advection = central` at a cell Peclet number of about {} (above {PECLET_CENTRAL}): the central scheme makes new minima and maxima there; `advection = van_leer` or `upwind` do not",
                    s.name,
                    sig3(pe.number)
                ));
            }
        }
    }
    out
}

/// A species' estimated cell Peclet number and the speed it is made of.
struct Peclet {
    number: f64,
    speed: f64,
}

/// The cell Peclet number |v| dx / D (dx the coarser spacing, D the smallest over the
/// domain) at the speed the model implies ([`speed_estimate`]).
fn peclet(ir: &ModelIr, st: &SpeciesStability, start: &StartingCells) -> Peclet {
    let speed = speed_estimate(ir, start);
    let h = ir.domain.dx.max(ir.domain.dy);
    let d = st.d_typical.min(st.d_max);
    let number = if speed == 0.0 {
        0.0
    } else if d > 0.0 {
        speed * h / d
    } else {
        f64::INFINITY
    };
    Peclet { number, speed }
}

/// The speed the tissue is likely to move at: the terminal speed |a| / cv of a cell pushed
/// by the `acceleration` rule against the viscous damping (the rule evaluated over the
/// starting cells, every cell type, concentrations 0 and 1 and each gradient component
/// 0 or +-1/dx, the steepest a unit step in concentration can be on the grid), or the
/// speed alpha / L at which a growing cell's edge moves (area growth rate alpha over the
/// perimeter L), whichever is larger.
fn speed_estimate(ir: &ModelIr, start: &StartingCells) -> f64 {
    let cv = ir.mechanics.get("damping");
    let g = 1.0 / ir.domain.dx.min(ir.domain.dy);
    let mut speed: f64 = 0.0;
    if let Some(r) = ir.cell_rule(CellRuleKind::Acceleration) {
        let types = ir.cell_types.len().max(1);
        for (p, cell) in start.sample().take(1000) {
            for ty in 0..types {
                for (gx, gy) in [(0.0, 0.0), (g, 0.0), (0.0, g), (-g, 0.0), (0.0, -g)] {
                    for c in [0.0, 1.0] {
                        let env = |i: Input| match i {
                            Input::Cell(_, CellAttr::GradX(_)) => gx,
                            Input::Cell(_, CellAttr::GradY(_)) => gy,
                            other => start.input(ir, cell, p, ty, c, other),
                        };
                        let ax = crate::jit::interp::eval(&ir.arena, r.x, &env).f64();
                        let ay =
                            r.y.map_or(0.0, |y| crate::jit::interp::eval(&ir.arena, y, &env).f64());
                        let a = ax.hypot(ay);
                        if a.is_finite() && cv > 0.0 {
                            speed = speed.max(a / cv);
                        }
                    }
                }
            }
        }
    }
    let growth = match ir.cell_rule(CellRuleKind::GrowthRate) {
        Some(r) => start
            .extent(ir, r.x)
            .map_or(0.0, |e| e.max.abs().max(e.min.abs())),
        None => match &ir.cell_attrs[0].init {
            CellValue::Sampled(d) => d.upper().0.abs(),
            CellValue::Expr(_) => 0.0,
        },
    };
    let perimeter = start
        .cells
        .iter()
        .map(|c| c.perimeter)
        .fold(f64::INFINITY, f64::min);
    if perimeter.is_finite() && perimeter > 0.0 {
        speed = speed.max(growth / perimeter);
    }
    speed
}

/// The `advection` line per advected species: its cell Peclet number and how the speed is
/// estimated.
fn write_peclet(o: &mut String, ir: &ModelIr, stab: &[SpeciesStability], start: &StartingCells) {
    for (s, st) in ir.species.iter().zip(stab) {
        if !s.advection {
            continue;
        }
        let pe = peclet(ir, st, start);
        let verdict = if ir.numerics.advection != AdvectionScheme::Central {
            format!(
                "`{}` does not oscillate at any",
                ir.numerics.advection.word()
            )
        } else if pe.number > PECLET_CENTRAL {
            format!("above {PECLET_CENTRAL}: `central` oscillates (warning)")
        } else {
            format!("at most {PECLET_CENTRAL}: `central` keeps the extrema")
        };
        let _ = writeln!(
            o,
            "  {:<10} cell Peclet number |v| dx / D = {} at |v| = {} (the terminal speed of the acceleration rule against the damping, or a growing cell's edge); {verdict}",
            s.name,
            sig3(pe.number),
            sig3(pe.speed)
        );
    }
}

/// The model, its params, time, grid, tissue, cell types and cell attributes.
fn write_setup(o: &mut String, ir: &ModelIr, display_path: &str) {
    let _ = writeln!(o, "model      {} ({display_path})", ir.name);
    if !ir.params.is_empty() {
        let ps: Vec<String> = ir
            .params
            .iter()
            .map(|p| {
                format!(
                    "{} = {}{}",
                    p.name,
                    p.value,
                    if p.mutable { " (set by an event)" } else { "" }
                )
            })
            .collect();
        let _ = writeln!(o, "params     {}", ps.join(", "));
    }
    let t = &ir.time;
    let _ = writeln!(
        o,
        "time       dt = {}, end = {}: {}, {} (every {})",
        t.dt,
        short(t.end),
        plural(t.steps, "step"),
        plural(t.frames, "frame"),
        plural(t.every, "step")
    );
    let d = &ir.domain;
    let spacing = if d.dx == d.dy {
        format!("dx = dy = {}", d.dx)
    } else {
        format!("dx = {}, dy = {}", d.dx, d.dy)
    };
    let _ = writeln!(
        o,
        "grid       x {} .. {}, y {} .. {}, {spacing}: {} x {} = {} grid nodes",
        d.x0,
        d.x1,
        d.y0,
        d.y1,
        d.nx,
        d.ny,
        d.nodes()
    );
    let tissue = match &ir.tissue {
        Tissue::None => "none (reaction-diffusion only)".to_string(),
        Tissue::Load {
            path,
            cells,
            vertices,
        } => format!(
            "{}: {cells} cell{}, {vertices} vertices",
            path.display(),
            if *cells == 1 { "" } else { "s" }
        ),
        Tissue::Circle {
            radius,
            vertices,
            x,
            y,
        } => format!(
            "circle of radius {radius} centred at ({}, {}), {vertices} vertices",
            short(*x),
            short(*y)
        ),
        Tissue::Hexagonal {
            rows,
            cols,
            size,
            x,
            y,
        } => format!(
            "hexagonal sheet {rows} x {cols} of size {size} centred at ({}, {}): {} cells",
            short(*x),
            short(*y),
            rows * cols
        ),
    };
    let _ = writeln!(o, "tissue     {tissue}");
    if matches!(ir.tissue, Tissue::None) {
        // No cells: their types and attributes do not matter.
        return;
    }
    let _ = writeln!(o, "cell types {}", ir.cell_type_labels().join(", "));
    let attrs: Vec<String> = ir
        .cell_attrs
        .iter()
        .map(|a| match &a.init {
            CellValue::Sampled(d) => format!("{} ~ {d}", a.name),
            CellValue::Expr(_) => format!("{} = expression", a.name),
        })
        .collect();
    o.push_str(&wrapped("cells      ", &attrs.join("; ")));
}

/// One species: its coefficients, boundaries and reaction.
fn write_species(o: &mut String, ir: &ModelIr, s: &Species, source: &str) {
    let _ = writeln!(o, "species    {}", s.name);
    o.push_str(&wrapped(
        "  diffusivity  ",
        &coef_text(&s.diffusivity, source),
    ));
    if s.anisotropy != 1.0 {
        let _ = writeln!(o, "  anisotropy   {}", s.anisotropy);
    }
    let bounds: Vec<String> = Side::ALL
        .iter()
        .zip(&s.boundaries)
        .filter(|(_, b)| **b != Boundary::ZeroFlux)
        .map(|(side, b)| match b {
            Boundary::Dirichlet(h) => match ir.arena.as_const(*h) {
                Some(v) => format!("{} dirichlet({v})", side.name()),
                None => format!("{} dirichlet(expression)", side.name()),
            },
            Boundary::Neumann(h) => match ir.arena.as_const(*h) {
                Some(v) => format!("{} neumann({v})", side.name()),
                None => format!("{} neumann(expression)", side.name()),
            },
            Boundary::ZeroFlux => unreachable!(),
        })
        .collect();
    let set = bounds.len();
    let shown = if set == 0 {
        "zero flux on all sides".to_string()
    } else if set == Side::ALL.len() && s.boundaries.iter().all(|b| *b == s.boundaries[0]) {
        // One condition on every side (`boundary all = ...`).
        let first = &bounds[0];
        format!(
            "{} on all sides",
            &first[first.find(' ').map_or(0, |i| i + 1)..]
        )
    } else if set == Side::ALL.len() {
        bounds.join(", ")
    } else {
        format!("{}; zero flux elsewhere", bounds.join(", "))
    };
    let _ = writeln!(o, "  boundaries   {shown}");
    if s.advection {
        let _ = writeln!(o, "  advection    on");
    }
    match s.reaction_span {
        Some(sp) => o.push_str(&wrapped("  reaction     ", &text(source, sp))),
        None => {
            let _ = writeln!(o, "  reaction     none");
        }
    }
}

/// The rules, contact rules, events and output fields.
fn write_rules_and_output(o: &mut String, ir: &ModelIr, source: &str) {
    for (k, r) in &ir.cell_rules {
        o.push_str(&wrapped(
            &format!("rule       {} = ", k.name()),
            &text(source, r.span),
        ));
    }
    for (k, r) in &ir.pair_rules {
        o.push_str(&wrapped(
            &format!("contact    {} = ", k.name()),
            &text(source, r.span),
        ));
    }
    for e in &ir.events {
        let when = match e.trigger {
            Trigger::At(t) => format!("at t = {t}"),
            Trigger::When(_) => "when its condition first holds".into(),
        };
        let _ = writeln!(
            o,
            "event      {} {when}: {} action{}",
            e.name,
            e.actions.len(),
            if e.actions.len() == 1 { "" } else { "s" }
        );
    }

    let fields = |list: &[String]| {
        if list.is_empty() {
            "none".to_string()
        } else {
            list.join(", ")
        }
    };
    let grid_fields = format!("grid: {}", fields(&ir.output.grid));
    let _ = if matches!(ir.tissue, Tissue::None) {
        writeln!(o, "output     {grid_fields}")
    } else {
        writeln!(
            o,
            "output     cells: {}; {grid_fields}",
            fields(&ir.output.cells)
        )
    };
}
