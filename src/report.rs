//! What `polymorph check` tells a modeller: the model at a glance, the explicit scheme's
//! stability numbers per species with a verdict, and a memory estimate.

use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::ir::model::*;
use crate::jit::interp;
use crate::text::{plural, short, sig3};
use std::fmt::Write;

/// One species' explicit-scheme numbers.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeciesStability {
    pub species: String,
    /// Diffusion number D dt (1/dx^2 + alpha/dy^2) at the typical D (background or mean).
    pub diffusion_typical: f64,
    pub d_typical: f64,
    /// The same at the largest D the model can produce.
    pub diffusion_max: f64,
    pub d_max: f64,
    /// Whether `d_max` is a hard bound (a cap or a constant) or a one-in-a-million quantile.
    pub d_max_bounded: bool,
    /// Largest linear decay rate -dR/dc found, and rate times dt.
    pub decay_rate: f64,
    pub decay_number: f64,
    pub diffusion_ok: bool,
    pub decay_ok: bool,
}

// The limits and the numbers are the grid solver's (one definition for `check` and the run).
pub use crate::chemistry::stability::{DECAY_LIMIT, DIFFUSION_LIMIT};
use crate::chemistry::stability::{SpeciesBounds, diffusion_number};

/// The (typical, largest, bounded) values a coefficient can take in the run.
pub fn coefficient_range(ir: &ModelIr, c: &Coefficient) -> (f64, f64, bool) {
    match &c.inside {
        CellValue::Sampled(d) => {
            let (hi, bounded) = d.upper();
            let typical = if matches!(ir.tissue, Tissue::None) {
                c.outside
            } else {
                d.mean().max(c.outside)
            };
            (typical, hi.max(c.outside), bounded)
        }
        CellValue::Expr(h) => {
            // Evaluate for every cell type with the attributes at their means.
            let mut hi = c.outside;
            for ty in 0..ir.cell_types.len() {
                let env = |i: Input| cell_input_at_mean(ir, i, ty);
                hi = hi.max(interp::eval(&ir.arena, *h, &env).f64());
            }
            (hi, hi, false)
        }
    }
}

fn cell_input_at_mean(ir: &ModelIr, i: Input, ty: usize) -> f64 {
    match i {
        Input::Cell(_, CellAttr::Type) => ty as f64,
        Input::Cell(_, CellAttr::Attr(k)) => match &ir.cell_attrs[k as usize].init {
            CellValue::Sampled(d) => d.mean(),
            CellValue::Expr(_) => 0.0,
        },
        Input::Cell(_, CellAttr::Area | CellAttr::TargetArea) => std::f64::consts::PI,
        Input::Cell(_, CellAttr::Perimeter) => 2.0 * std::f64::consts::PI,
        Input::Param(k) => ir.params[k as usize].value,
        _ => 0.0,
    }
}

pub fn stability(ir: &ModelIr) -> Vec<SpeciesStability> {
    let d = &ir.domain;
    let dt = ir.numerics.chemistry_dt;
    let mut out = Vec::new();
    for (si, s) in ir.species.iter().enumerate() {
        let (dtyp, dmax, bounded) = coefficient_range(ir, &s.diffusivity);
        // The number per unit D.
        let factor = diffusion_number(d.dx, d.dy, 1.0, s.anisotropy, dt);
        // Largest decay rate over the places a reaction can be evaluated: inside and outside,
        // every cell type, kinetic coefficients at their largest values, concentrations 0 and 1.
        let mut rate: f64 = 0.0;
        for inside in [false, true] {
            for ty in 0..ir.cell_types.len() {
                for c in [0.0, 1.0] {
                    let env = |i: Input| -> f64 {
                        match i {
                            Input::Inside => f64::from(u8::from(inside)),
                            Input::Species(_) => c,
                            Input::Kinetic(k) => {
                                let kc = &ir.kinetics[k as usize];
                                if inside {
                                    coefficient_range(ir, kc).1
                                } else {
                                    kc.outside
                                }
                            }
                            Input::Cell(CellRef::This, CellAttr::Type) => {
                                if inside {
                                    ty as f64
                                } else {
                                    -1.0
                                }
                            }
                            Input::Cell(CellRef::This, CellAttr::Index) => {
                                if inside {
                                    0.0
                                } else {
                                    -1.0
                                }
                            }
                            Input::Time => 0.0,
                            other if inside => cell_input_at_mean(ir, other, ty),
                            Input::Param(k) => ir.params[k as usize].value,
                            _ => 0.0,
                        }
                    };
                    let (_, dr) =
                        interp::derivative(&ir.arena, s.reaction, Input::Species(si as u32), &env);
                    if dr.is_finite() {
                        rate = rate.max(-dr);
                    }
                }
            }
        }
        let diffusion_max = dmax * factor;
        let implicit = ir.numerics.diffusion != DiffusionScheme::Explicit;
        let exponential = ir.numerics.reaction == ReactionScheme::Exponential;
        out.push(SpeciesStability {
            species: s.name.clone(),
            diffusion_typical: dtyp * factor,
            d_typical: dtyp,
            diffusion_max,
            d_max: dmax,
            d_max_bounded: bounded,
            decay_rate: rate,
            decay_number: rate * dt,
            diffusion_ok: implicit || diffusion_max <= DIFFUSION_LIMIT,
            decay_ok: exponential || rate * dt <= DECAY_LIMIT,
        });
    }
    out
}

/// What the solver's stability guard needs per species, from the same search as `check`
/// (largest D and decay rate; the speed is only known while running, so 0 here).
pub fn species_bounds(ir: &ModelIr) -> Vec<SpeciesBounds> {
    stability(ir)
        .into_iter()
        .zip(&ir.species)
        .map(|(st, s)| SpeciesBounds {
            species: st.species,
            d_max: st.d_max,
            anisotropy: s.anisotropy,
            speed_max: 0.0,
            decay_max: st.decay_rate,
        })
        .collect()
}

/// Bytes the run needs at the start: grid arrays, tissue, per-cell state.
pub fn memory_estimate(ir: &ModelIr) -> (usize, usize, usize) {
    let nodes = ir.domain.nodes();
    let ns = ir.species.len();
    let mut arrays = 2 * ns; // concentration and the next step's
    if ns > 0 {
        arrays += ir
            .species
            .iter()
            .filter(|s| !s.diffusivity.is_uniform())
            .count();
        arrays += ir.kinetics.iter().filter(|k| !k.is_uniform()).count();
        if ir.species.iter().any(|s| s.advection) {
            arrays += 2;
        }
    }
    let grid = if ns == 0 { 0 } else { nodes * (8 * arrays + 4) };
    let (cells, vertices) = match &ir.tissue {
        Tissue::None => (0, 0),
        Tissue::Load {
            cells, vertices, ..
        } => (*cells, *vertices),
        Tissue::Circle { vertices, .. } => (1, *vertices),
        Tissue::Hexagonal { rows, cols, .. } => (rows * cols, rows * cols * 6),
    };
    // Per vertex: position, velocity, force, rest length (7 f64) and owner (u32).
    let per_vertex = 7 * 8 + 4;
    let per_cell = 8 * (16 + ir.cell_attrs.len() + ir.kinetics.len() + 3 * ns);
    (grid, vertices * per_vertex + cells * per_cell, per_vertex)
}

fn fmt_bytes(b: usize) -> String {
    if b < 1024 {
        format!("{b} B")
    } else if b < 1024 * 1024 {
        format!("{:.1} KiB", b as f64 / 1024.0)
    } else {
        format!("{:.1} MiB", b as f64 / (1024.0 * 1024.0))
    }
}

fn coef_text(ir: &ModelIr, c: &Coefficient, source: &str) -> String {
    match &c.inside {
        CellValue::Sampled(Distribution::Constant(v)) if *v == c.outside => format!("{v}"),
        CellValue::Sampled(d) => format!("inside {d}, outside {}", c.outside),
        CellValue::Expr(_) => {
            let _ = ir;
            let text = source.get(c.span.start..c.span.end).unwrap_or("").trim();
            format!(
                "inside by expression, outside {} ({})",
                c.outside,
                first_line(text)
            )
        }
    }
}

fn first_line(s: &str) -> String {
    let l = s.lines().next().unwrap_or("");
    if s.lines().count() > 1 {
        format!("{l} ...")
    } else {
        l.to_string()
    }
}

fn text(source: &str, span: crate::lang::ast::Span) -> String {
    let t = source
        .get(span.start..span.end)
        .unwrap_or("")
        .split_whitespace()
        .collect::<Vec<_>>()
        .join(" ");
    if t.len() > 90 {
        format!(
            "{}...",
            &t[..t
                .char_indices()
                .take_while(|(i, _)| *i < 87)
                .last()
                .map_or(0, |(i, c)| i + c.len_utf8())]
        )
    } else {
        t
    }
}

/// The summary `polymorph check` prints, and whether the model is stable.
pub fn summary(ir: &ModelIr, source: &str, display_path: &str) -> (String, bool) {
    let mut o = String::new();
    write_setup(&mut o, ir, display_path);
    for k in &ir.kinetics {
        let _ = writeln!(o, "kinetic    {}: {}", k.name, coef_text(ir, k, source));
    }
    for s in &ir.species {
        write_species(&mut o, ir, s, source);
    }
    write_rules_and_output(&mut o, ir, source);
    let mut stable = write_stability(&mut o, ir);
    if !matches!(ir.tissue, Tissue::None) {
        stable &= write_mechanics(&mut o, ir);
    }
    let (grid, tissue, per_vertex) = memory_estimate(ir);
    let _ = writeln!(
        o,
        "memory     about {} at the start (grid {}, tissue {}), plus {per_vertex} B per vertex as the tissue grows",
        fmt_bytes(grid + tissue),
        fmt_bytes(grid),
        fmt_bytes(tissue)
    );
    (o, stable)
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
            radius, vertices, ..
        } => {
            format!("circle of radius {radius}, {vertices} vertices")
        }
        Tissue::Hexagonal {
            rows, cols, size, ..
        } => format!(
            "hexagonal sheet {rows} x {cols} of size {size}: {} cells",
            rows * cols
        ),
    };
    let _ = writeln!(o, "tissue     {tissue}");
    let _ = writeln!(o, "cell types {}", ir.cell_type_labels().join(", "));
    let attrs: Vec<String> = ir
        .cell_attrs
        .iter()
        .map(|a| match &a.init {
            CellValue::Sampled(d) => format!("{} ~ {d}", a.name),
            CellValue::Expr(_) => format!("{} = expression", a.name),
        })
        .collect();
    let _ = writeln!(o, "cells      {}", attrs.join("; "));
}

/// One species: its coefficients, boundaries and reaction.
fn write_species(o: &mut String, ir: &ModelIr, s: &Species, source: &str) {
    let _ = writeln!(o, "species    {}", s.name);
    let _ = writeln!(
        o,
        "  diffusivity  {}",
        coef_text(ir, &s.diffusivity, source)
    );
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
    let _ = writeln!(
        o,
        "  boundaries   {}",
        if bounds.is_empty() {
            "zero flux on all sides".into()
        } else {
            format!("{}; zero flux elsewhere", bounds.join(", "))
        }
    );
    if s.advection {
        let _ = writeln!(o, "  advection    on");
    }
    match s.reaction_span {
        Some(sp) => {
            let _ = writeln!(o, "  reaction     {}", text(source, sp));
        }
        None => {
            let _ = writeln!(o, "  reaction     none");
        }
    }
}

/// The rules, contact rules, events and output fields.
fn write_rules_and_output(o: &mut String, ir: &ModelIr, source: &str) {
    for (k, r) in &ir.cell_rules {
        let _ = writeln!(o, "rule       {} = {}", k.name(), text(source, r.span));
    }
    for (k, r) in &ir.pair_rules {
        let _ = writeln!(o, "contact    {} = {}", k.name(), text(source, r.span));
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

/// The numerics and each species' stability numbers with the verdict; whether they are
/// stable (or sub-stepped).
fn write_stability(o: &mut String, ir: &ModelIr) -> bool {
    let n = &ir.numerics;
    let stab = stability(ir);
    let mut stable = true;
    if !stab.is_empty() {
        let scheme = match n.diffusion {
            DiffusionScheme::Explicit => "explicit Euler",
            DiffusionScheme::Lod => "LOD (implicit, stable for any dt)",
            DiffusionScheme::Adi => "ADI (implicit, stable for any dt)",
        };
        let words = numerics_words(ir);
        let _ = writeln!(o, "{words}");
        let _ = writeln!(o, "stability  {scheme}, chemistry dt = {}", n.chemistry_dt);
        for s in &stab {
            stable &= write_species_stability(o, n, s);
        }
        if ir.species.iter().any(|s| s.advection) {
            let _ = writeln!(
                o,
                "  advection  CFL number max|v| dt / dx depends on the tissue's motion: checked every step while running"
            );
        }
        let verdict = if stable {
            "stable".to_string()
        } else if n.substep {
            stable = true;
            "unstable at this dt, sub-stepped automatically (numerics.substep = on)".to_string()
        } else {
            "UNSTABLE: reduce dt (or numerics.chemistry_dt), or use `numerics { diffusion = lod }` / `reaction = exponential`, or allow `substep = on`".to_string()
        };
        let _ = writeln!(o, "  verdict    {verdict}");
    }
    stable
}

/// The numerics in the model's own words, so a `numerics` block's effect is visible.
fn numerics_words(ir: &ModelIr) -> String {
    let n = &ir.numerics;
    let mut words = format!(
        "numerics   diffusion = {}, diffusion_form = {}, reaction = {}, chemistry_dt = {}, substep = {}",
        n.diffusion.word(),
        n.diffusion_form.word(),
        n.reaction.word(),
        n.chemistry_dt,
        if n.substep { "on" } else { "off" }
    );
    if ir.species.iter().any(|s| s.advection) {
        let _ = write!(
            words,
            ", advection = {}, velocity_outside = {}",
            n.advection.word(),
            n.velocity_outside.word()
        );
        match (n.velocity_outside, n.idw_radius) {
            (VelocityOutside::Idw, Some(r)) => {
                let _ = write!(words, ", idw_radius = {r}");
            }
            (VelocityOutside::Idw, None) => {
                let _ = write!(
                    words,
                    ", idw_radius = {} (default: 4 sqrt(mean max_area))",
                    sig3(ir.idw_radius())
                );
            }
            _ => {}
        }
    }
    words
}

/// One species' diffusion and decay numbers against their limits; whether both hold, and
/// together too.
fn write_species_stability(o: &mut String, n: &Numerics, s: &SpeciesStability) -> bool {
    let cap = if s.d_max_bounded {
        "at the cap"
    } else {
        "at the one-in-a-million draw"
    };
    let dline = if s.d_max > s.d_typical {
        format!(
            "diffusion number D dt (1/dx^2 + alpha/dy^2) = {} at D = {}, {} {cap} D = {}",
            sig3(s.diffusion_typical),
            sig3(s.d_typical),
            sig3(s.diffusion_max),
            sig3(s.d_max)
        )
    } else {
        format!(
            "diffusion number D dt (1/dx^2 + alpha/dy^2) = {} at D = {}",
            sig3(s.diffusion_max),
            sig3(s.d_max)
        )
    };
    let limit = if n.diffusion == DiffusionScheme::Explicit {
        format!("limit {DIFFUSION_LIMIT}")
    } else {
        "no limit".into()
    };
    let _ = writeln!(
        o,
        "  {:<10} {dline}; {limit}: {}",
        s.species,
        if s.diffusion_ok { "ok" } else { "UNSTABLE" }
    );
    let dlimit = if n.reaction == ReactionScheme::Explicit {
        format!("limit {DECAY_LIMIT}")
    } else {
        "exponential update, no limit".into()
    };
    let _ = writeln!(
        o,
        "  {:<10} decay number k dt = {} (largest decay rate k = {}); {dlimit}: {}",
        "",
        sig3(s.decay_number),
        sig3(s.decay_rate),
        if s.decay_ok { "ok" } else { "UNSTABLE" }
    );
    let mut stable = s.diffusion_ok && s.decay_ok;
    // Both act in one forward-Euler update: their numbers over their limits add up
    // (chemistry::stability). Shown only when that alone breaks the step.
    if n.diffusion == DiffusionScheme::Explicit
        && n.reaction == ReactionScheme::Explicit
        && s.diffusion_ok
        && s.decay_ok
    {
        let combined = s.diffusion_max / DIFFUSION_LIMIT + s.decay_number / DECAY_LIMIT;
        if combined > 1.0 {
            let _ = writeln!(
                o,
                "  {:<10} diffusion number / {DIFFUSION_LIMIT} + decay number / \
                 {DECAY_LIMIT} = {}; limit 1: UNSTABLE",
                "",
                sig3(combined)
            );
            stable = false;
        }
    }
    stable
}

/// The mechanics constants the model changes and the contact springs' stability; whether
/// they are stable.
fn write_mechanics(o: &mut String, ir: &ModelIr) -> bool {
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
    let mp = crate::mechanics::MechParams::from_model(&ir.mechanics);
    let (number, ok) = mp.stability_number(ir.time.dt);
    let _ = writeln!(
        o,
        "mechanics  contact number 2 dt sqrt(max(kr, kd)) = {}; limit {}: {}",
        sig3(number),
        crate::mechanics::params::MECHANICS_LIMIT,
        if ok {
            "ok".to_string()
        } else {
            format!(
                "UNSTABLE: reduce dt to at most {} (the stiff contact springs need it)",
                sig3(mp.stable_dt())
            )
        }
    );
    ok
}
