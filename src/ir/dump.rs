//! A stable, readable text form of the checked model: what snapshot tests compare and what
//! `polymorph check --ir` prints. Expressions are shown as numbered SSA lines over the live
//! nodes of the arena, so shared subexpressions appear once.

use super::expr::{Arena, CellAttr, CellRef, Handle, Input, Node};
use super::model::*;
use std::fmt::Write;

pub fn input_name(ir: &ModelIr, i: Input) -> String {
    let sp = |k: u32| {
        ir.species
            .get(k as usize)
            .map_or(format!("species{k}"), |s| s.name.clone())
    };
    let kn = |k: u32| {
        ir.kinetics
            .get(k as usize)
            .map_or(format!("kinetic{k}"), |s| s.name.clone())
    };
    match i {
        Input::Time => "t".into(),
        Input::X => "x".into(),
        Input::Y => "y".into(),
        Input::Inside => "inside".into(),
        Input::Param(k) => format!("param.{}", ir.params[k as usize].name),
        Input::Species(k) => format!("node.{}", sp(k)),
        Input::Kinetic(k) => format!("node.{}", kn(k)),
        Input::CellCount => "cell_count".into(),
        Input::Cell(who, attr) => {
            let owner = match who {
                CellRef::This => "cell",
                CellRef::A => "a",
                CellRef::B => "b",
            };
            let a = match attr {
                CellAttr::Area => "area".into(),
                CellAttr::Perimeter => "perimeter".into(),
                CellAttr::Type => "type".into(),
                CellAttr::Index => "index".into(),
                CellAttr::Age => "age".into(),
                CellAttr::CentroidX => "centroid.x".into(),
                CellAttr::CentroidY => "centroid.y".into(),
                CellAttr::Phase => "phase".into(),
                CellAttr::TargetArea => "target_area".into(),
                CellAttr::Attr(k) => ir.cell_attrs[k as usize].name.clone(),
                CellAttr::Kinetic(k) => kn(k),
                CellAttr::Species(k) => sp(k),
                CellAttr::GradX(k) => format!("grad({}).x", sp(k)),
                CellAttr::GradY(k) => format!("grad({}).y", sp(k)),
                CellAttr::State(k) => ir
                    .states
                    .get(k as usize)
                    .map_or(format!("state{k}"), |s| s.name.clone()),
            };
            format!("{owner}.{a}")
        }
    }
}

/// `%n = op ...` lines for the live nodes of `roots`, then `name = %n` for each root.
pub fn expressions(ir: &ModelIr, roots: &[(String, Handle)]) -> String {
    let arena: &Arena = &ir.arena;
    let hs: Vec<Handle> = roots.iter().map(|r| r.1).collect();
    let live = arena.live(&hs);
    let mut num = std::collections::HashMap::new();
    let mut out = String::new();
    let r = |num: &std::collections::HashMap<Handle, usize>, h: Handle| format!("%{}", num[&h]);
    for (i, &h) in live.iter().enumerate() {
        num.insert(h, i);
        let text = match arena.node(h) {
            Node::Const(bits) => format!("const {:?}", f64::from_bits(bits)),
            Node::Bool(b) => format!("const {b}"),
            Node::Input(inp) => format!("input {}", input_name(ir, inp)),
            Node::Unary(op, a) => format!("{} {}", op.name(), r(&num, a)),
            Node::Binary(op, a, b) => format!("{} {} {}", op.name(), r(&num, a), r(&num, b)),
            Node::Select(c, a, b) => format!("select {} {} {}", r(&num, c), r(&num, a), r(&num, b)),
            Node::Hill(a, b, c) => format!("hill {} {} {}", r(&num, a), r(&num, b), r(&num, c)),
        };
        let _ = writeln!(out, "    %{i} = {text}");
    }
    for (name, h) in roots {
        let _ = writeln!(out, "    {name} = {}", r(&num, *h));
    }
    out
}

fn cell_value(ir: &ModelIr, v: &CellValue) -> String {
    match v {
        CellValue::Sampled(d) => d.to_string(),
        CellValue::Expr(h) => format!("expr\n{}", expressions(ir, &[("value".into(), *h)])),
    }
}

pub fn dump(ir: &ModelIr) -> String {
    let mut o = String::new();
    dump_setup(&mut o, ir);
    for s in &ir.species {
        dump_species(&mut o, ir, s);
    }
    for s in &ir.states {
        dump_state(&mut o, ir, s);
    }
    dump_rules(&mut o, ir);
    dump_constants(&mut o, ir);
    for e in &ir.events {
        dump_event(&mut o, ir, e);
    }
    let _ = writeln!(
        o,
        "output cells=[{}] grid=[{}]",
        ir.output.cells.join(", "),
        ir.output.grid.join(", ")
    );
    o
}

/// The model, its params, time, domain, tissue, cell types, cell attributes and kinetics.
fn dump_setup(o: &mut String, ir: &ModelIr) {
    let _ = writeln!(o, "model {}", ir.name);
    for p in &ir.params {
        let _ = writeln!(
            o,
            "param {} = {:?}{}",
            p.name,
            p.value,
            if p.mutable { " (mutable)" } else { "" }
        );
    }
    let t = &ir.time;
    let _ = writeln!(
        o,
        "time dt={:?} end={:?} steps={} frames={} every={}",
        t.dt, t.end, t.steps, t.frames, t.every
    );
    let d = &ir.domain;
    let _ = writeln!(
        o,
        "domain x={:?}..{:?} y={:?}..{:?} dx={:?} dy={:?} grid={}x{}",
        d.x0, d.x1, d.y0, d.y1, d.dx, d.dy, d.nx, d.ny
    );
    let tissue = match &ir.tissue {
        Tissue::None => "none".to_string(),
        Tissue::Load {
            path,
            cells,
            vertices,
        } => format!(
            "load {} ({cells} cells, {vertices} vertices)",
            path.file_name()
                .map(|f| f.to_string_lossy().into_owned())
                .unwrap_or_default()
        ),
        Tissue::Circle {
            radius,
            vertices,
            x,
            y,
        } => {
            format!("circle radius={radius:?} vertices={vertices} centre=({x:?}, {y:?})")
        }
        Tissue::Hexagonal {
            rows,
            cols,
            size,
            x,
            y,
        } => {
            format!("hexagonal rows={rows} cols={cols} size={size:?} centre=({x:?}, {y:?})")
        }
    };
    let _ = writeln!(o, "tissue {tissue}");
    let _ = writeln!(o, "cell types {}", ir.cell_type_labels().join(", "));
    for a in &ir.cell_attrs {
        let _ = writeln!(o, "cell attr {} ~ {}", a.name, cell_value(ir, &a.init));
    }
    for k in &ir.kinetics {
        let _ = writeln!(
            o,
            "kinetic {}: inside {}; outside {:?}",
            k.name,
            cell_value(ir, &k.inside),
            k.outside
        );
    }
}

/// One species: its diffusivity, boundaries, initial value and reaction.
fn dump_species(o: &mut String, ir: &ModelIr, s: &Species) {
    let _ = writeln!(o, "species {}", s.name);
    let _ = writeln!(
        o,
        "  diffusivity: inside {}; outside {:?}",
        cell_value(ir, &s.diffusivity.inside),
        s.diffusivity.outside
    );
    let _ = writeln!(
        o,
        "  anisotropy {:?}; advection {}",
        s.anisotropy,
        if s.advection { "on" } else { "off" }
    );
    for (side, b) in Side::ALL.iter().zip(&s.boundaries) {
        match b {
            Boundary::ZeroFlux => {}
            Boundary::Dirichlet(h) => {
                let _ = write!(
                    o,
                    "  boundary {} dirichlet\n{}",
                    side.name(),
                    expressions(ir, &[("value".into(), *h)])
                );
            }
            Boundary::Neumann(h) => {
                let _ = write!(
                    o,
                    "  boundary {} neumann\n{}",
                    side.name(),
                    expressions(ir, &[("value".into(), *h)])
                );
            }
        }
    }
    let _ = write!(
        o,
        "  initial\n{}",
        expressions(ir, &[("initial".into(), s.initial)])
    );
    let _ = write!(
        o,
        "  reaction\n{}",
        expressions(ir, &[("reaction".into(), s.reaction)])
    );
}

/// One cell state: its initial value, what daughters get, its rate and its exchanges (the net
/// rate the integrator follows is the rate less the exchanged fluxes).
fn dump_state(o: &mut String, ir: &ModelIr, s: &CellState) {
    let _ = writeln!(o, "state {}", s.name);
    let _ = writeln!(o, "  initial {}", cell_value(ir, &s.initial));
    let _ = writeln!(o, "  division {}", s.division.word());
    let mut roots = vec![("rate".to_string(), s.rate)];
    for e in &s.exchanges {
        roots.push((
            format!("exchange {}", ir.species[e.species as usize].name),
            e.flux,
        ));
    }
    roots.push(("net_rate".into(), s.net_rate));
    let _ = write!(o, "  rate\n{}", expressions(ir, &roots));
}

/// The cell rules and contact rules, each block's expressions together.
fn dump_rules(o: &mut String, ir: &ModelIr) {
    if !ir.cell_rules.is_empty() {
        let mut roots = Vec::new();
        for (k, r) in &ir.cell_rules {
            match r.y {
                Some(y) => {
                    roots.push((format!("{}.x", k.name()), r.x));
                    roots.push((format!("{}.y", k.name()), y));
                }
                None => roots.push((k.name().to_string(), r.x)),
            }
        }
        let _ = write!(o, "rules\n{}", expressions(ir, &roots));
    }
    if !ir.pair_rules.is_empty() {
        let roots: Vec<(String, Handle)> = ir
            .pair_rules
            .iter()
            .map(|(k, r)| (k.name().to_string(), r.x))
            .collect();
        let _ = write!(o, "contact\n{}", expressions(ir, &roots));
    }
}

/// The mechanics constants that differ from their defaults, and the numerics.
fn dump_constants(o: &mut String, ir: &ModelIr) {
    let defaults: Vec<String> = ir
        .mechanics
        .values
        .iter()
        .zip(MECHANICS)
        .filter(|((n, v), m)| {
            *v != m.1 && !(*n == "wall_stiffness" && *v == ir.mechanics.get("repulsion_stiffness"))
        })
        .map(|((n, v), _)| format!("{n}={v:?}"))
        .collect();
    let _ = writeln!(
        o,
        "mechanics {}",
        if defaults.is_empty() {
            "defaults".into()
        } else {
            defaults.join(" ")
        }
    );
    let n = &ir.numerics;
    let _ = writeln!(
        o,
        "numerics diffusion={} diffusion_form={} advection={} reaction={} chemistry_dt={:?} substep={} velocity_outside={} idw_radius={}",
        n.diffusion.word(),
        n.diffusion_form.word(),
        n.advection.word(),
        n.reaction.word(),
        n.chemistry_dt,
        if n.substep { "on" } else { "off" },
        n.velocity_outside.word(),
        n.idw_radius
            .map_or_else(|| "default".to_string(), |r| format!("{r:?}"))
    );
    if !ir.states.is_empty() {
        let _ = writeln!(
            o,
            "cell numerics cell_method={} cell_dt={:?}",
            n.cell_method.word(),
            n.cell_dt
        );
    }
}

/// One event: its trigger and its actions.
fn dump_event(o: &mut String, ir: &ModelIr, e: &Event) {
    match &e.trigger {
        Trigger::At(t) => {
            let _ = writeln!(o, "event {} at {t:?}", e.name);
        }
        Trigger::When(h) => {
            let _ = write!(
                o,
                "event {} when\n{}",
                e.name,
                expressions(ir, &[("condition".into(), *h)])
            );
        }
    }
    for a in &e.actions {
        match a {
            Action::Remove(None) => {
                let _ = writeln!(o, "  remove all cells");
            }
            Action::Remove(Some(h)) => {
                let _ = write!(
                    o,
                    "  remove cells where\n{}",
                    expressions(ir, &[("condition".into(), *h)])
                );
            }
            Action::Set { param, value } => {
                let _ = write!(
                    o,
                    "  set {}\n{}",
                    ir.params[*param as usize].name,
                    expressions(ir, &[("value".into(), *value)])
                );
            }
            Action::SetState { state, value } => {
                let _ = write!(
                    o,
                    "  set cell.{}\n{}",
                    ir.states[*state as usize].name,
                    expressions(ir, &[("value".into(), *value)])
                );
            }
        }
    }
}
