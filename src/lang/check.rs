//! The checker: resolves every name in its scope, infers types, folds constants, validates
//! values, and lowers the syntax tree to the typed [`ModelIr`]. It reports every problem it
//! finds (not just the first) and never panics, whatever the input.

use super::ast::{self, Expr, ExprKind, Ident, ItemKind, Setting, Span};
use super::diagnostics::{self, Diagnostic};
use super::parse;
use crate::io::off;
use crate::ir::expr::{Arena, BinOp, CellAttr, CellRef, Handle, Input, Ty, UnOp};
use crate::ir::model::*;
use crate::text::{digits, plural, short};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// What the checker is told besides the model text.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--set NAME=VALUE`: replaces a param's defining expression.
    pub overrides: Vec<(String, f64)>,
}

/// A checked model, or every error found. Warnings come either way.
pub struct Checked {
    pub ir: Option<ModelIr>,
    pub diagnostics: Vec<Diagnostic>,
    /// Wall time of parsing and of checking (name resolution, typing, lowering).
    pub parse_time: std::time::Duration,
    pub check_time: std::time::Duration,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Reads and checks a model file.
pub fn check_file(path: &Path, opts: &Options) -> Result<(String, Checked), Diagnostic> {
    let source = crate::io::read_input_text(path).map_err(|e| {
        let help = if e.kind() == std::io::ErrorKind::InvalidData {
            "the file is not UTF-8 text: save it as UTF-8 (a byte index counts from 0)"
        } else {
            "check the path; model files usually end in `.pm`"
        };
        Diagnostic::error(
            "pm::io",
            format!(
                "cannot read model file `{}`: {}",
                path.display(),
                io_reason(&e)
            ),
        )
        .help(help)
    })?;
    let checked = check_source(&source, path, opts);
    Ok((source, checked))
}

pub fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// Checks model text; `file` locates the files it loads (relative to its folder).
pub fn check_source(source: &str, file: &Path, opts: &Options) -> Checked {
    let start = std::time::Instant::now();
    let parsed = parse::parse(source);
    let parse_time = start.elapsed();
    let ast = match parsed {
        Ok(ast) => ast,
        Err(d) => {
            return Checked {
                ir: None,
                diagnostics: vec![d],
                parse_time,
                check_time: std::time::Duration::ZERO,
            };
        }
    };
    let start = std::time::Instant::now();
    let mut cx = Checker::new(file, opts, source);
    let ir = cx.model(&ast);
    // Whole-model problems (a missing block) point at the model's first line.
    let head = ast.name.as_ref().map_or_else(
        || Span::new(0, source.find('\n').unwrap_or(source.len())),
        |n| n.span,
    );
    for d in &mut cx.diags {
        if d.primary.is_none() && d.code != "pm::unknown-param" && d.code != "pm::bad-value" {
            d.primary = Some(super::diagnostics::Label {
                span: head,
                text: "in this model".into(),
            });
        }
    }
    let has_errors = cx.diags.iter().any(Diagnostic::is_error);
    Checked {
        ir: if has_errors { None } else { ir },
        diagnostics: cx.diags,
        parse_time,
        check_time: start.elapsed(),
    }
}

/// Where an expression is evaluated, which decides the names it may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scope {
    /// Folded at check time: params, numbers, `pi`.
    Const,
    /// A grid node during the run (reactions).
    Node,
    /// A grid node at t = 0 (initial conditions).
    Initial,
    /// A point on the domain's edge (boundary values).
    Boundary,
    /// A cell's own attributes, no concentrations (kinetic and diffusivity values inside).
    CellAttrs,
    /// A cell, with its averaged concentrations and gradients (rules, removal conditions).
    Cell,
    /// A pair of cells in contact, `a` and `b`.
    Pair,
    /// The whole simulation (event conditions and `set` values).
    Global,
}

impl Scope {
    fn describe(self) -> &'static str {
        match self {
            Scope::Const => "a constant (a value fixed before the run starts)",
            Scope::Node => "a reaction (evaluated at each grid node)",
            Scope::Initial => "an initial condition (evaluated at each grid node at t = 0)",
            Scope::Boundary => "a boundary value (evaluated along the domain's edge)",
            Scope::CellAttrs => "a cell coefficient (evaluated per cell from its attributes)",
            Scope::Cell => "a cell rule (evaluated per cell)",
            Scope::Pair => "a contact rule (evaluated per pair of cells `a`, `b`)",
            Scope::Global => "an event (evaluated once per step for the whole tissue)",
        }
    }
}

/// A typed value during lowering. Vectors are two scalars; cell types are their index.
#[derive(Debug, Clone, Copy)]
enum Val {
    F(Handle),
    V(Handle, Handle),
    B(Handle),
    T(Handle),
    /// Already reported: suppresses follow-on errors.
    Err,
}

impl Val {
    fn kind(&self) -> &'static str {
        match self {
            Val::F(_) => "a number",
            Val::V(..) => "a vector",
            Val::B(_) => "a condition (true or false)",
            Val::T(_) => "a cell type",
            Val::Err => "an invalid value",
        }
    }
}

/// The mechanics settings that must be positive, not just zero or more, and why.
const MECHANICS_POSITIVE: &[(&str, &str)] = &[
    (
        "shape_factor",
        "the contractility's target perimeter divides by sqrt(4 pi A0 / C)",
    ),
    (
        "edge_thickness",
        "edges repel within this distance, so with 0 cells pass through each other",
    ),
    (
        "softening_zone",
        "the adhesion's softening force divides by it (kh sh / ss)",
    ),
    (
        "max_edge_length",
        "remeshing splits every edge longer than this",
    ),
    (
        "min_edge_length",
        "remeshing merges edges shorter than this, which keeps an edge from shrinking to zero length, where line tension and contractility divide by the length",
    ),
];

/// The attributes every model has, which a `cells` line may redefine (in this order first
/// among the model's cell attributes).
const DEFAULT_CELL_ATTRS: &[&str] = &["growth_rate", "max_area"];

/// The name of the one cell type of a model without `cell types`.
pub const DEFAULT_CELL_TYPE: &str = "default";

/// The per-cell attributes every cell has, besides those of the `cells` block.
const BUILTIN_CELL_ATTRS: &[&str] = &[
    "area",
    "perimeter",
    "type",
    "index",
    "age",
    "centroid",
    "phase",
    "target_area",
];

const FUNCTIONS: &[&str] = &[
    "exp", "log", "sqrt", "sin", "cos", "tanh", "abs", "floor", "pow", "min", "max", "hill",
    "norm", "dot", "vec", "grad",
];

const RESERVED: &[&str] = &[
    "x",
    "y",
    "t",
    "pi",
    "inside",
    "cell",
    "true",
    "false",
    "cell_count",
];

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum NameKind {
    Param(usize),
    Species(usize),
    Kinetic(usize),
    CellType(usize),
    CellAttr(usize),
}

struct Checker<'a> {
    file: &'a Path,
    opts: &'a Options,
    source: &'a str,
    /// Where "the model has no `time` block" points: the model's name, or the file's start.
    model_span: Span,
    /// Names that an unknown block seems to declare (`specie c1 { ... }`): already reported
    /// with the block, so their uses are not reported again as unknown.
    shadowed: Vec<String>,
    /// The keys that the last `settings` call suggested for unknown ones (`ends` -> `end`):
    /// a missing `end` is then not reported again.
    suggested: Vec<String>,
    diags: Vec<Diagnostic>,
    arena: Arena,
    names: HashMap<String, (NameKind, Span)>,
    params: Vec<Param>,
    /// Params defined so far (params may only use earlier ones).
    params_ready: usize,
    species_names: Vec<String>,
    kinetic_names: Vec<String>,
    /// The value of each kinetic coefficient that is the same inside and outside cells.
    kinetic_uniform: Vec<Option<f64>>,
    /// Per kinetic coefficient given by an expression: that expression (cell scope), which a
    /// cell rule reading the coefficient evaluates in place (no step's lag behind the cell).
    kinetic_expr: Vec<Option<Handle>>,
    cell_types: Vec<String>,
    cell_attr_names: Vec<String>,
    /// How many lowered subexpressions have folded to a constant that is not finite: a value
    /// built from one that is already counted is not reported again.
    nonfinite: usize,
    /// Above 0 while lowering a part that a constant condition leaves unused.
    dead: usize,
}

fn err(code: &'static str, msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code, msg)
}

/// The closest candidate to a likely typo; a candidate that differs only in case wins (`k`
/// for `K`), since short names are otherwise all "close" to each other.
fn did_you_mean<'c>(name: &str, candidates: impl IntoIterator<Item = &'c str>) -> Option<&'c str> {
    let candidates: Vec<&str> = candidates.into_iter().collect();
    if let Some(c) = candidates
        .iter()
        .find(|c| **c != name && c.eq_ignore_ascii_case(name))
    {
        return Some(c);
    }
    diagnostics::did_you_mean(name, candidates.iter().copied())
}

/// A "did you mean" hint, or the list of what is allowed when nothing is close.
fn suggest(name: &str, candidates: &[&str], what: &str) -> Option<String> {
    match did_you_mean(name, candidates.iter().copied()) {
        Some(c) => Some(format!("did you mean `{c}`?")),
        None => diagnostics::suggest(name, candidates, what),
    }
}

/// A grid spacing close to `h` that divides `width` into a whole number of cells and is short
/// to write (0.3125 rather than 0.30303...), with that number of cells.
fn nice_spacing(width: f64, h: f64) -> (f64, u64) {
    let n = (width / h).round().clamp(1.0, 1e12) as u64;
    // Short when it has at most four significant digits.
    let short_enough = |cells: u64| {
        let g = width / cells as f64;
        let shortened: f64 = format!("{g:.3e}").parse().unwrap_or(f64::NAN);
        ((shortened - g).abs() <= 1e-12 * g.abs()).then_some((g, cells))
    };
    // The nearest cell counts first, a bounded search either side.
    for d in 0..=n.min(1000) {
        let below = n.checked_sub(d).filter(|&c| c >= 1).and_then(short_enough);
        let above = short_enough(n + d);
        match (below, above) {
            (Some(x), Some(y)) => {
                return if (x.0 - h).abs() <= (y.0 - h).abs() {
                    x
                } else {
                    y
                };
            }
            (Some(x), None) | (None, Some(x)) => return x,
            (None, None) => {}
        }
    }
    (width / n as f64, n)
}

/// The most vertices a generated tissue may start with (60 B each and more in the mechanics'
/// buffers: some 10 GB).
const MAX_VERTICES: f64 = 1e8;

/// An optional centre coordinate of a generated tissue (an argument not given is NaN): 0 by
/// default.
fn centre(v: f64) -> f64 {
    if v.is_nan() { 0.0 } else { v }
}

/// The divisor of `n` nearest to `d` (the smaller on a tie), searched a bounded distance
/// either side; `n` itself when `d` exceeds it, 1 when nothing is near.
fn nearest_divisor(n: u64, d: u64) -> u64 {
    if d >= n {
        return n.max(1);
    }
    for k in 0..=100_000u64 {
        if let Some(lo) = d
            .checked_sub(k)
            .filter(|&lo| lo >= 1 && n.is_multiple_of(lo))
        {
            return lo;
        }
        let hi = d + k;
        if hi <= n && n.is_multiple_of(hi) {
            return hi;
        }
    }
    1
}

impl<'a> Checker<'a> {
    fn new(file: &'a Path, opts: &'a Options, source: &'a str) -> Self {
        Checker {
            file,
            opts,
            source,
            model_span: Span::new(0, 0),
            shadowed: Vec::new(),
            suggested: Vec::new(),
            diags: Vec::new(),
            arena: Arena::new(),
            names: HashMap::new(),
            params: Vec::new(),
            params_ready: 0,
            species_names: Vec::new(),
            kinetic_names: Vec::new(),
            kinetic_uniform: Vec::new(),
            kinetic_expr: Vec::new(),
            cell_types: Vec::new(),
            cell_attr_names: Vec::new(),
            nonfinite: 0,
            dead: 0,
        }
    }

    fn report(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// The source text of a span, with its parentheses and outer spaces taken off.
    fn text(&self, span: Span) -> &'a str {
        let t = self.source.get(span.start..span.end).unwrap_or("").trim();
        match t.strip_prefix('(').and_then(|t| t.strip_suffix(')')) {
            Some(inner) if !inner.contains([')', '(']) => inner.trim(),
            _ => t,
        }
    }

    // ---- declarations -------------------------------------------------------------------

    fn declare(&mut self, id: &Ident, kind: NameKind) -> bool {
        // The built-in attributes that a `cells` line may redefine are cell attributes of
        // every model: they clash like the model's own.
        if DEFAULT_CELL_ATTRS.contains(&id.name.as_str()) && !matches!(kind, NameKind::CellAttr(_))
        {
            self.report(
                err(
                    "pm::reserved-name",
                    format!(
                        "`{}` is a built-in cell attribute and cannot be declared",
                        id.name
                    ),
                )
                .at(id.span, format!("every cell has `cell.{}`", id.name))
                .help("choose another name"),
            );
            return false;
        }
        if RESERVED.contains(&id.name.as_str()) || FUNCTIONS.contains(&id.name.as_str()) {
            self.report(
                err(
                    "pm::reserved-name",
                    format!("`{}` is a built-in name and cannot be declared", id.name),
                )
                .at(id.span, "reserved")
                .help("choose another name"),
            );
            return false;
        }
        if let Some((_, first)) = self.names.get(&id.name) {
            let first = *first;
            self.report(
                err("pm::duplicate-name", format!("`{}` is declared twice", id.name))
                    .at(id.span, "declared again here")
                    .also(first, "first declared here")
                    .help("every param, species, kinetic coefficient, cell type and cell attribute needs its own name"),
            );
            return false;
        }
        self.names.insert(id.name.clone(), (kind, id.span));
        true
    }

    fn model(&mut self, m: &ast::Model) -> Option<ModelIr> {
        if let Some(n) = &m.name {
            self.model_span = n.span;
        }
        let name = m.name.as_ref().map(|n| n.name.clone()).unwrap_or_else(|| {
            self.file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "model".into())
        });

        // Blocks that may appear once.
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        for item in &m.items {
            let key = match &item.kind {
                ItemKind::Time(_) => "time",
                ItemKind::Domain { .. } => "domain",
                ItemKind::Tissue(_) => "tissue",
                ItemKind::CellTypes(_) => "cell types",
                ItemKind::Cells(_) => "cells",
                ItemKind::Rules(_) => "rules",
                ItemKind::Contact(_) => "contact",
                ItemKind::Mechanics(_) => "mechanics",
                ItemKind::Numerics(_) => "numerics",
                ItemKind::Output { .. } => "output",
                ItemKind::Unknown(id) => {
                    let d = err("pm::unknown-block", format!("unknown block `{}`", id.name))
                        .at(id.span, "not a block of the language")
                        .help_opt(suggest(&id.name, parse::BLOCK_KEYWORDS, "the blocks are"));
                    self.report(d);
                    // `specie c1 { ... }`: `c1` is meant to be declared; do not report each
                    // of its uses too.
                    let rest = self.source.get(id.span.end..item.span.end).unwrap_or("");
                    let rest = rest.trim_start();
                    let n = rest
                        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .unwrap_or(rest.len());
                    if n > 0 && !rest.starts_with(|c: char| c.is_ascii_digit()) {
                        self.shadowed.push(rest[..n].to_string());
                    }
                    continue;
                }
                _ => continue,
            };
            if let Some(first) = seen.get(key) {
                let first = *first;
                self.report(
                    err(
                        "pm::duplicate-block",
                        format!("the `{key}` block is given twice"),
                    )
                    .at(item.head, "given again here")
                    .also(first, "first given here")
                    .help(format!("merge the two `{key}` blocks into one")),
                );
            } else {
                seen.insert(key, item.head);
            }
        }
        let find = |pred: &dyn Fn(&ItemKind) -> bool| m.items.iter().find(|i| pred(&i.kind));

        // Names first, so that every later expression can refer to any of them.
        if let Some(item) = find(&|k| matches!(k, ItemKind::CellTypes(_)))
            && let ItemKind::CellTypes(ids) = &item.kind
        {
            for id in ids {
                let i = self.cell_types.len();
                if self.declare(id, NameKind::CellType(i)) {
                    self.cell_types.push(id.name.clone());
                }
            }
            if ids.is_empty() {
                self.report(
                        err("pm::empty", "`cell types` lists no type")
                            .at(item.span, "empty")
                            .help("name the types, e.g. `cell types { founder, growing }`, or leave the block out"),
                    );
            }
        }
        let implicit_type = self.cell_types.is_empty();
        if implicit_type {
            self.cell_types.push(DEFAULT_CELL_TYPE.into());
        }
        let mutable = self.mutable_params(m);
        for item in &m.items {
            if let ItemKind::Param { name, .. } = &item.kind {
                let i = self.params.len();
                if self.declare(name, NameKind::Param(i)) {
                    self.params.push(Param {
                        name: name.name.clone(),
                        value: f64::NAN,
                        mutable: mutable.contains(&name.name),
                        span: name.span,
                    });
                }
            }
        }
        self.cell_attr_names = DEFAULT_CELL_ATTRS.iter().map(|s| s.to_string()).collect();
        let mut cell_attrs = vec![
            CellAttrDef {
                name: "growth_rate".into(),
                init: CellValue::Sampled(Distribution::LogNormal {
                    mean: 1.0,
                    cv: 0.3,
                    max: None,
                }),
            },
            CellAttrDef {
                name: "max_area".into(),
                init: CellValue::Sampled(Distribution::LogNormal {
                    mean: std::f64::consts::PI,
                    cv: 0.1,
                    max: None,
                }),
            },
        ];
        let mut attr_given: HashMap<String, Span> = HashMap::new();
        // Distributions are evaluated once the params are known.
        let mut attr_defs: Vec<(usize, &ast::AttrDef)> = Vec::new();
        if let Some(item) = find(&|k| matches!(k, ItemKind::Cells(_)))
            && let ItemKind::Cells(defs) = &item.kind
        {
            for def in defs {
                if BUILTIN_CELL_ATTRS.contains(&def.name.name.as_str()) {
                    self.report(
                        err(
                            "pm::reserved-name",
                            format!("`{}` is a built-in cell attribute", def.name.name),
                        )
                        .at(def.name.span, "computed by the engine, cannot be set here")
                        .help("choose another name for your attribute"),
                    );
                    continue;
                }
                if let Some(first) = attr_given.get(&def.name.name) {
                    let first = *first;
                    self.report(
                        err(
                            "pm::duplicate-name",
                            format!("cell attribute `{}` is defined twice", def.name.name),
                        )
                        .at(def.name.span, "defined again here")
                        .also(first, "first defined here"),
                    );
                    continue;
                }
                attr_given.insert(def.name.name.clone(), def.name.span);
                let idx = match self
                    .cell_attr_names
                    .iter()
                    .position(|n| *n == def.name.name)
                {
                    Some(i) => i,
                    None => {
                        let i = self.cell_attr_names.len();
                        if !self.declare(&def.name, NameKind::CellAttr(i)) {
                            continue;
                        }
                        self.cell_attr_names.push(def.name.name.clone());
                        cell_attrs.push(CellAttrDef {
                            name: def.name.name.clone(),
                            init: CellValue::Sampled(Distribution::Constant(0.0)),
                        });
                        i
                    }
                };
                attr_defs.push((idx, def));
            }
        }
        for item in &m.items {
            match &item.kind {
                ItemKind::Species { name, .. } => {
                    let i = self.species_names.len();
                    if self.declare(name, NameKind::Species(i)) {
                        self.species_names.push(name.name.clone());
                    }
                }
                ItemKind::Kinetic { name, .. } => {
                    let i = self.kinetic_names.len();
                    if self.declare(name, NameKind::Kinetic(i)) {
                        self.kinetic_names.push(name.name.clone());
                    }
                }
                _ => {}
            }
        }
        // The implicit type can be named (`cell.type == default`), unless the model declares
        // `default` itself.
        if implicit_type && !self.names.contains_key(DEFAULT_CELL_TYPE) {
            self.names.insert(
                DEFAULT_CELL_TYPE.into(),
                (NameKind::CellType(0), Span::default()),
            );
        }

        // Params, in order, with `--set` overrides.
        self.check_overrides();
        for item in &m.items {
            if let ItemKind::Param { name, value } = &item.kind {
                let Some(i) = self.params.iter().position(|p| p.name == name.name) else {
                    continue;
                };
                if self.params[i].span != name.span {
                    continue; // a duplicate, already reported
                }
                // The definition is checked even when `--set` replaces its value: a mistake
                // in it is still a mistake in the model.
                self.params_ready = i;
                let before = self.diags.len();
                let defined = self
                    .const_expr(value, &format!("the param `{}`", name.name))
                    .unwrap_or(f64::NAN);
                let set = self
                    .opts
                    .overrides
                    .iter()
                    .rev()
                    .find(|(n, _)| *n == name.name);
                if let Some((n, v)) = set {
                    for d in &mut self.diags[before..] {
                        if d.is_error() {
                            d.secondary.push(diagnostics::Label {
                                span: name.span,
                                text: format!(
                                    "`--set {n}={v}` replaces its value, but its definition must still be valid"
                                ),
                            });
                        }
                    }
                }
                self.params[i].value = set.map_or(defined, |&(_, v)| v);
                self.params_ready = i + 1;
            }
        }
        self.params_ready = self.params.len();
        for (idx, def) in attr_defs {
            cell_attrs[idx].init = CellValue::Sampled(self.attr_value(def, false));
        }

        let time = self.time(
            find(&|k| matches!(k, ItemKind::Time(_))),
            find(&|k| matches!(k, ItemKind::Output { .. })),
        );
        let domain = self.domain(find(&|k| matches!(k, ItemKind::Domain { .. })));
        let tissue = self.tissue(find(&|k| matches!(k, ItemKind::Tissue(_))), domain.as_ref());
        let mechanics = self.mechanics(find(&|k| matches!(k, ItemKind::Mechanics(_))));
        if let (Some(t), Some(item)) = (&tissue, find(&|k| matches!(k, ItemKind::Tissue(_)))) {
            self.tissue_size(t, &mechanics, item.span);
        }
        let numerics = self.numerics(find(&|k| matches!(k, ItemKind::Numerics(_))), time.as_ref());

        // Kinetic coefficients first: a uniform one is a number wherever it is used.
        let mut kinetics = Vec::new();
        let mut declared = std::collections::HashSet::new();
        for item in &m.items {
            if let ItemKind::Kinetic { name, value } = &item.kind
                && self.kinetic_names.contains(&name.name)
                && declared.insert(name.name.clone())
            {
                let (inside, outside) = self.region_value(value, false, name);
                let k = Coefficient {
                    name: name.name.clone(),
                    inside,
                    outside,
                    span: item.span,
                };
                self.kinetic_uniform
                    .push(k.is_uniform().then_some(k.outside));
                self.kinetic_expr.push(match k.inside {
                    CellValue::Expr(h) => Some(h),
                    CellValue::Sampled(_) => None,
                });
                kinetics.push(k);
            }
        }
        let mut species = Vec::new();
        let mut declared = std::collections::HashSet::new();
        for item in &m.items {
            if let ItemKind::Species { name, items } = &item.kind
                && self.species_names.contains(&name.name)
                && declared.insert(name.name.clone())
                && let Some(s) = self.species(name, items, item.span)
            {
                species.push(s);
            }
        }

        let cell_rules = self.cell_rules(find(&|k| matches!(k, ItemKind::Rules(_))));
        let pair_rules = self.pair_rules(find(&|k| matches!(k, ItemKind::Contact(_))));
        let events = self.events(m, time.as_ref());
        let output = self.output(find(&|k| matches!(k, ItemKind::Output { .. })));

        Some(ModelIr {
            name,
            file: self.file.to_path_buf(),
            arena: std::mem::take(&mut self.arena),
            params: self.params.clone(),
            time: time?,
            domain: domain?,
            tissue: tissue?,
            cell_types: self.cell_types.clone(),
            cell_attrs,
            kinetics,
            species,
            cell_rules,
            pair_rules,
            mechanics,
            numerics: numerics?,
            events,
            output,
        })
    }

    fn mutable_params(&self, m: &ast::Model) -> Vec<String> {
        let mut v = Vec::new();
        for item in &m.items {
            if let ItemKind::Event { actions, .. } = &item.kind {
                for a in actions {
                    if let ast::Action::Set { param, .. } = a {
                        v.push(param.name.clone());
                    }
                }
            }
        }
        v
    }

    fn check_overrides(&mut self) {
        let names: Vec<String> = self.params.iter().map(|p| p.name.clone()).collect();
        for (n, v) in &self.opts.overrides {
            if !names.contains(n) {
                let refs: Vec<&str> = names.iter().map(String::as_str).collect();
                let help = match suggest(n, &refs, "the params of this model are") {
                    Some(h) => h,
                    None if refs.is_empty() => {
                        "this model declares no `param`; add `param NAME = value` to make a value settable".into()
                    }
                    None => "only `param` values can be set from the command line".into(),
                };
                self.report(
                    err(
                        "pm::unknown-param",
                        format!("--set {n}={v}: this model has no param `{n}`"),
                    )
                    .help(help),
                );
            } else if !v.is_finite() {
                self.report(err(
                    "pm::bad-value",
                    format!("--set {n}={v}: the value must be a finite number"),
                ));
            }
        }
    }

    // ---- settings blocks ----------------------------------------------------------------

    /// Checks a block's keys against the allowed ones; reports unknown and repeated keys.
    fn settings<'s>(
        &mut self,
        settings: &'s [Setting],
        allowed: &[&str],
        block: &str,
    ) -> HashMap<String, &'s Setting> {
        self.settings_also(settings, allowed, &[], block)
    }

    /// As [`Self::settings`]; `also` are further keys of the block that the grammar reads
    /// apart (`diffusivity`, `boundary` in a species), offered as suggestions.
    fn settings_also<'s>(
        &mut self,
        settings: &'s [Setting],
        allowed: &[&str],
        also: &[&str],
        block: &str,
    ) -> HashMap<String, &'s Setting> {
        let mut map: HashMap<String, &Setting> = HashMap::new();
        self.suggested.clear();
        let mut all: Vec<&str> = allowed.to_vec();
        all.extend_from_slice(also);
        for s in settings {
            if !allowed.contains(&s.key.name.as_str()) {
                if let Some(c) = did_you_mean(&s.key.name, all.iter().copied()) {
                    self.suggested.push(c.to_string());
                }
                let d = err(
                    "pm::unknown-setting",
                    format!("`{}` is not a setting of `{block}`", s.key.name),
                )
                .at(s.key.span, "unknown setting")
                .help_opt(suggest(
                    &s.key.name,
                    &all,
                    &format!("the settings of `{block}` are"),
                ));
                self.report(d);
                continue;
            }
            if let Some(first) = map.get(&s.key.name) {
                let first = first.key.span;
                self.report(
                    err(
                        "pm::duplicate-setting",
                        format!("`{}` is given twice in `{block}`", s.key.name),
                    )
                    .at(s.key.span, "given again here")
                    .also(first, "first given here")
                    .help("keep one of them"),
                );
                continue;
            }
            map.insert(s.key.name.clone(), s);
        }
        map
    }

    fn const_setting(&mut self, s: Option<&&Setting>) -> Option<(f64, Span)> {
        let s = s?;
        let v = self.const_expr(&s.value, &format!("`{}`", s.key.name))?;
        Some((v, s.value.span))
    }

    fn positive(&mut self, v: Option<(f64, Span)>, what: &str, hint: &str) -> Option<f64> {
        let (v, span) = v?;
        if v > 0.0 {
            Some(v)
        } else {
            let d = err(
                "pm::out-of-range",
                format!("{what} must be positive, but it is {}", short(v)),
            )
            .at(span, "not positive")
            .help(hint.to_string());
            let d = self.with_param_origin(d, span);
            self.report(d);
            None
        }
    }

    /// When the value at `span` is a param's name, adds where that param got its value: its
    /// definition, or the `--set` that replaced it.
    fn with_param_origin(&self, d: Diagnostic, span: Span) -> Diagnostic {
        let text = self.text(span);
        let Some(p) = self.params.iter().find(|p| p.name == text) else {
            return d;
        };
        match self.opts.overrides.iter().rev().find(|(n, _)| *n == p.name) {
            Some((n, v)) => {
                let help = d.help.clone().unwrap_or_default();
                d.help(format!("{help} (`{n}` is {v} from `--set {n}={v}`)"))
            }
            None => d.also(
                p.span,
                format!("`{}` is set to {} here", p.name, short(p.value)),
            ),
        }
    }

    fn whole(&mut self, v: Option<(f64, Span)>, what: &str) -> Option<u64> {
        let (v, span) = v?;
        if v >= 1.0 && v.fract() == 0.0 && v < 1e15 {
            Some(v as u64)
        } else {
            self.report(
                err(
                    "pm::out-of-range",
                    format!("{what} must be a whole number of at least 1, but it is {v}"),
                )
                .at(span, "not a positive whole number"),
            );
            None
        }
    }

    fn time(&mut self, item: Option<&ast::Item>, output: Option<&ast::Item>) -> Option<Time> {
        let Some(item) = item else {
            self.report(
                err("pm::missing-block", "the model has no `time` block")
                    .at(self.model_span, "this model has no `time` block")
                    .help("add e.g. `time { dt = 1e-4; end = 10; frames = 100 }`"),
            );
            return None;
        };
        let ItemKind::Time(settings) = &item.kind else {
            return None;
        };
        let s = self.settings(settings, &["dt", "end", "steps", "frames"], "time");
        let suggested = std::mem::take(&mut self.suggested);
        let dt = self.const_setting(s.get("dt"));
        if s.get("dt").is_none() && !suggested.iter().any(|k| k == "dt") {
            self.report(
                err(
                    "pm::missing-setting",
                    "`time` does not set the time step `dt`",
                )
                .at(item.head, "in this block")
                .help("add e.g. `dt = 1e-4`"),
            );
        }
        let dt = self.positive(
            dt,
            "the time step `dt`",
            "use a small positive time step, e.g. `dt = 1e-4`",
        )?;
        let end = self.const_setting(s.get("end"));
        let steps_v = self.const_setting(s.get("steps"));
        let steps = match (end, steps_v) {
            (Some(_), Some(_)) => {
                self.report(
                    err("pm::conflict", "`time` sets both `end` and `steps`")
                        .at(s["steps"].key.span, "the number of steps")
                        .also(s["end"].key.span, "the end time")
                        .help("give either the end time or the number of steps"),
                );
                return None;
            }
            (Some((e, span)), None) => {
                if e <= 0.0 || !e.is_finite() {
                    let d = err(
                        "pm::out-of-range",
                        format!("the end time must be positive, but it is {}", short(e)),
                    )
                    .at(span, "not positive")
                    .help("simulations run forward from t = 0, e.g. `end = 10`");
                    let d = self.with_param_origin(d, span);
                    self.report(d);
                    return None;
                }
                let n = e / dt;
                let r = n.round();
                if (n - r).abs() > 1e-6 * r.max(1.0) || r < 1.0 {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!(
                                "the end time {} is not a whole number of time steps dt = {}: it is {}",
                                short(e),
                                short(dt),
                                plural(digits(n, 8), "step")
                            ),
                        )
                        .at(span, "not a multiple of dt")
                        .help(format!(
                            "use `end = {}` or `steps = {}`",
                            short(r.max(1.0) * dt),
                            r.max(1.0)
                        )),
                    );
                    return None;
                }
                if r > 1e15 {
                    self.report(
                        err("pm::out-of-range", format!("{r} time steps are too many"))
                            .at(span, "here"),
                    );
                    return None;
                }
                r as u64
            }
            (None, Some(_)) => self.whole(steps_v, "`steps`")?,
            (None, None) => {
                if suggested.iter().any(|k| k == "end" || k == "steps") {
                    return None;
                }
                self.report(
                    err(
                        "pm::missing-setting",
                        "`time` gives neither `end` nor `steps`",
                    )
                    .at(item.head, "in this block")
                    .help("add e.g. `end = 10`"),
                );
                return None;
            }
        };
        let frames = s.get("frames").and_then(|_| {
            let v = self.const_setting(s.get("frames"));
            self.whole(v, "`frames`")
                .map(|f| (f, s["frames"].value.span))
        });
        let every = output.and_then(|o| match &o.kind {
            ItemKind::Output { settings, .. } => settings.iter().find(|s| s.key.name == "every"),
            _ => None,
        });
        let every = every.and_then(|e| {
            let v = self
                .const_expr(&e.value, "`every`")
                .map(|v| (v, e.value.span));
            self.whole(v, "`every`").map(|n| (n, e.value.span))
        });
        let (frames, every) = match (frames, every) {
            (Some((f, fspan)), Some((e, espan))) => {
                if f.checked_mul(e) != Some(steps) {
                    self.report(
                        err(
                            "pm::conflict",
                            format!(
                                "{} every {} do not make the {} of the run",
                                plural(f, "frame"),
                                plural(e, "step"),
                                plural(steps, "step")
                            ),
                        )
                        .at(fspan, "frames")
                        .also(espan, "every")
                        .help("give only one of `time.frames` and `output.every`, or make frames x every = steps"),
                    );
                    return None;
                }
                (f, e)
            }
            (Some((f, span)), None) => {
                if steps % f != 0 {
                    self.report(
                        err(
                            "pm::conflict",
                            format!(
                                "{} cannot be split into {f} equal frames",
                                plural(steps, "step")
                            ),
                        )
                        .at(span, "frames")
                        .help("choose a number of frames that divides the number of steps"),
                    );
                    return None;
                }
                (f, steps / f)
            }
            (None, Some((e, span))) => {
                if !steps.is_multiple_of(e) {
                    // The divisor of `steps` nearest to `e` (below it first), for the hint.
                    let near = nearest_divisor(steps, e);
                    let why = if e > steps {
                        format!(
                            "`every = {e}` is more than the {} of the run",
                            plural(steps, "step")
                        )
                    } else {
                        format!(
                            "`every = {e}` does not divide the {} of the run",
                            plural(steps, "step")
                        )
                    };
                    self.report(
                        err("pm::conflict", why)
                            .at(span, "steps between frames")
                            .help(format!(
                                "choose a number of steps between frames that divides the number of steps, e.g. `every = {near}` ({}), or give `time.frames` instead",
                                plural(steps / near, "frame")
                            )),
                    );
                    return None;
                }
                (steps / e, e)
            }
            (None, None) => {
                let f = if steps % 100 == 0 { 100 } else { 1 };
                (f, steps / f)
            }
        };
        Some(Time {
            dt,
            end: steps as f64 * dt,
            steps,
            frames,
            every,
        })
    }

    fn domain(&mut self, item: Option<&ast::Item>) -> Option<Domain> {
        let Some(item) = item else {
            self.report(
                err("pm::missing-block", "the model has no `domain` block")
                    .at(self.model_span, "this model has no `domain` block")
                    .help("add e.g. `domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }`"),
            );
            return None;
        };
        let ItemKind::Domain { ranges, settings } = &item.kind else {
            return None;
        };
        let mut xr = None;
        let mut yr = None;
        for r in ranges {
            let slot = match r.key.name.as_str() {
                "x" => &mut xr,
                "y" => &mut yr,
                other => {
                    let d = err(
                        "pm::unknown-setting",
                        format!("`{other}` is not a range of `domain`"),
                    )
                    .at(r.key.span, "unknown range")
                    .help("the domain has the ranges `x = lo .. hi` and `y = lo .. hi`");
                    self.report(d);
                    continue;
                }
            };
            if slot.is_some() {
                self.report(
                    err(
                        "pm::duplicate-setting",
                        format!("the `{}` range is given twice", r.key.name),
                    )
                    .at(r.key.span, "given again here"),
                );
                continue;
            }
            *slot = Some(r);
        }
        let s = self.settings(settings, &["dx", "dy"], "domain");
        let suggested = std::mem::take(&mut self.suggested);
        let range =
            |cx: &mut Self, r: Option<&ast::RangeSetting>, axis: &str| -> Option<(f64, f64)> {
                let Some(r) = r else {
                    cx.report(
                        err(
                            "pm::missing-setting",
                            format!("`domain` does not give the {axis} range"),
                        )
                        .at(item.head, "in this block")
                        .help(format!("add e.g. `{axis} = -15 .. 15`")),
                    );
                    return None;
                };
                let lo = cx.const_expr(&r.lo, "a domain bound");
                let hi = cx.const_expr(&r.hi, "a domain bound");
                let (lo, hi) = (lo?, hi?);
                if hi <= lo {
                    cx.report(
                        err(
                            "pm::out-of-range",
                            format!("the {axis} range {lo} .. {hi} is empty"),
                        )
                        .at(r.span, "the upper bound must exceed the lower")
                        .help(format!(
                            "write it as `{axis} = {} .. {}`",
                            lo.min(hi),
                            lo.max(hi).max(lo.min(hi) + 1.0)
                        )),
                    );
                    return None;
                }
                Some((lo, hi))
            };
        let x = range(self, xr, "x");
        let y = range(self, yr, "y");
        if s.get("dx").is_none() && !suggested.iter().any(|k| k == "dx") {
            self.report(
                err(
                    "pm::missing-setting",
                    "`domain` does not set the grid spacing `dx`",
                )
                .at(item.head, "in this block")
                .help("add e.g. `dx = 0.3`"),
            );
        }
        let dxv = self.const_setting(s.get("dx"));
        let dx = self.positive(
            dxv,
            "the grid spacing `dx`",
            "use a positive spacing, e.g. `dx = 0.3`",
        );
        let dy = match s.get("dy") {
            Some(_) => {
                let v = self.const_setting(s.get("dy"));
                self.positive(
                    v,
                    "the grid spacing `dy`",
                    "use a positive spacing, or leave `dy` out to use `dx`",
                )
            }
            None => dx,
        };
        let (x, y, dx, dy) = (x?, y?, dx?, dy?);
        let dy_given = s.contains_key("dy");
        let count = |cx: &mut Self,
                     (lo, hi): (f64, f64),
                     h: f64,
                     axis: &str,
                     name: &str,
                     span: Span|
         -> Option<usize> {
            let w = hi - lo;
            let n = w / h;
            let r = n.round();
            if (n - r).abs() > 1e-6 * r.max(1.0) || r < 1.0 {
                let (good, cells) = nice_spacing(w, h);
                let shared = if axis == "height" && !dy_given {
                    " (`dy` is `dx` when not given)"
                } else {
                    ""
                };
                let (is, it) = if axis.contains(" and ") {
                    ("are", "each is")
                } else {
                    ("is", "it is")
                };
                cx.report(
                    err(
                        "pm::out-of-range",
                        format!(
                            "the domain's {axis} {} {is} not a whole number of grid spacings {name} = {}{shared}: {it} {}",
                            short(w),
                            short(h),
                            plural(digits(n, 6), "spacing")
                        ),
                    )
                    .at(span, "does not divide the domain")
                    .help(format!(
                        "use e.g. `{name} = {}` ({}), or change the domain",
                        short(good),
                        plural(cells, "spacing")
                    )),
                );
                return None;
            }
            Some(r as usize + 1)
        };
        let dx_span = s.get("dx").map(|s| s.value.span).unwrap_or(item.head);
        let dy_span = s.get("dy").map(|s| s.value.span).unwrap_or(dx_span);
        // Without `dy`, a width and a height that dx fails alike are one mistake, reported once
        // for both.
        let same = !dy_given && ((x.1 - x.0) - (y.1 - y.0)).abs() <= 1e-12 * (x.1 - x.0).abs();
        let x_axis = if same { "width and height" } else { "width" };
        let nx = count(self, x, dx, x_axis, "dx", dx_span);
        let ny = if nx.is_none() && same {
            None
        } else {
            count(
                self,
                y,
                dy,
                "height",
                if dy_given { "dy" } else { "dx" },
                dy_span,
            )
        };
        let (Some(nx), Some(ny)) = (nx, ny) else {
            return None;
        };
        if (nx as f64) * (ny as f64) > 1e9 {
            self.report(
                err(
                    "pm::out-of-range",
                    format!("the grid of {nx} x {ny} nodes is too large"),
                )
                .at(dx_span, "too fine")
                .help("use a coarser spacing"),
            );
            return None;
        }
        Some(Domain {
            x0: x.0,
            x1: x.1,
            y0: y.0,
            y1: y.1,
            dx,
            dy,
            nx,
            ny,
        })
    }

    fn tissue(&mut self, item: Option<&ast::Item>, domain: Option<&Domain>) -> Option<Tissue> {
        let Some(item) = item else {
            return Some(Tissue::None);
        };
        let ItemKind::Tissue(source) = &item.kind else {
            return None;
        };
        let Some(source) = source else {
            self.report(
                err("pm::missing-setting", "the `tissue` block is empty")
                    .at(item.span, "empty")
                    .help("write `load \"file.off\"`, `circle(radius: 1, vertices: 40)`, `hexagonal(rows: 4, cols: 4, size: 1)` or `none`"),
            );
            return None;
        };
        match source {
            ast::TissueSource::None(_) => Some(Tissue::None),
            ast::TissueSource::Load { path, span } => {
                let base = self.file.parent().unwrap_or(Path::new(""));
                let full: PathBuf = base.join(path);
                match off::read_off(&full) {
                    Ok((t, warnings)) => {
                        for w in warnings {
                            self.report(
                                Diagnostic::warning(
                                    "pm::tissue-file",
                                    format!("{}:{}: {}", full.display(), w.line, w.message),
                                )
                                .at(*span, "in this file"),
                            );
                        }
                        if let Some(d) = domain {
                            let out =
                                t.x.iter().zip(&t.y).position(|(&x, &y)| {
                                    x < d.x0 || x > d.x1 || y < d.y0 || y > d.y1
                                });
                            if let Some(i) = out {
                                self.report(
                                    err(
                                        "pm::tissue-outside",
                                        format!(
                                            "the tissue in `{}` reaches outside the domain: vertex ({}, {}) is not in {} .. {} x {} .. {}",
                                            path, t.x[i], t.y[i], d.x0, d.x1, d.y0, d.y1
                                        ),
                                    )
                                    .at(*span, "this tissue")
                                    .help("enlarge the domain or move the tissue"),
                                );
                                return None;
                            }
                        }
                        Some(Tissue::Load {
                            path: full,
                            cells: t.cell_count(),
                            vertices: t.vertex_count(),
                        })
                    }
                    Err(e) if e.line == 0 => {
                        // The file cannot be read at all: say so in the model's terms, with
                        // the folder the path was resolved against (the reader knows only the
                        // path it was given).
                        let folder = if base.as_os_str().is_empty() {
                            "(the current folder)".to_string()
                        } else {
                            format!("`{}`", base.display())
                        };
                        let d = if !full.exists() {
                            err(
                                "pm::tissue-file",
                                format!("the tissue file `{path}` does not exist"),
                            )
                            .at(*span, "no such file")
                            .help(format!(
                                "looked for `{}`: the path is relative to the model file's folder {folder}",
                                full.display()
                            ))
                        } else {
                            let reason = e.message.rsplit(": ").next().unwrap_or(&e.message);
                            err(
                                "pm::tissue-file",
                                format!("cannot read the tissue file `{path}`: {reason}"),
                            )
                            .at(*span, "cannot be read")
                            .help_opt(e.help.clone())
                        };
                        self.report(d);
                        None
                    }
                    Err(e) => {
                        let d = err("pm::tissue-file", e.to_string())
                            .at(*span, "this file is invalid")
                            .help_opt(e.help.clone());
                        self.report(d);
                        None
                    }
                }
            }
            ast::TissueSource::Generator(call) => {
                let gens = ["circle", "hexagonal"];
                match call.name.name.as_str() {
                    "circle" => {
                        let a = self.const_args(call, &["radius", "vertices", "x", "y"], 2)?;
                        let radius = self.positive(
                            Some(a[0]),
                            "the circle's radius",
                            "e.g. `circle(radius: 1, vertices: 40)`",
                        );
                        let n = self.whole(Some(a[1]), "the circle's vertex count");
                        let (radius, n) = (radius?, n?);
                        if n < 3 {
                            self.report(
                                err("pm::out-of-range", "a circle needs at least 3 vertices")
                                    .at(a[1].1, "too few")
                                    .help("e.g. `circle(radius: 1, vertices: 40)`"),
                            );
                            return None;
                        }
                        let (x, y) = (centre(a[2].0), centre(a[3].0));
                        // The vertices lie on the circle: its bounding box is the centre
                        // plus or minus the radius.
                        let extent = [x - radius, x + radius, y - radius, y + radius];
                        let what = format!("the circle of radius {}", short(radius));
                        self.generated_inside(domain, extent, &what, (x, y), call.span)?;
                        Some(Tissue::Circle {
                            radius,
                            vertices: n as usize,
                            x,
                            y,
                        })
                    }
                    "hexagonal" => {
                        let a = self.const_args(call, &["rows", "cols", "size", "x", "y"], 3)?;
                        let rows = self.whole(Some(a[0]), "`rows`");
                        let cols = self.whole(Some(a[1]), "`cols`");
                        let size = self.positive(
                            Some(a[2]),
                            "the cell size",
                            "the size is the hexagon's circumradius, e.g. `size: 1`",
                        );
                        let (rows, cols, size) = (rows? as usize, cols? as usize, size?);
                        let (x, y) = (centre(a[3].0), centre(a[4].0));
                        // The sheet's outline as the engine generates it (the hexagons
                        // touching, gap 0: the cells shrunk by the edge thickness lie inside).
                        let extent =
                            crate::mechanics::Tissue::hexagonal_extent(rows, cols, size, x, y, 0.0);
                        let what = format!(
                            "the hexagonal sheet of {rows} x {cols} cells of size {}",
                            short(size)
                        );
                        self.generated_inside(domain, extent, &what, (x, y), call.span)?;
                        Some(Tissue::Hexagonal {
                            rows,
                            cols,
                            size,
                            x,
                            y,
                        })
                    }
                    other => {
                        let d = err(
                            "pm::unknown-name",
                            format!("unknown tissue generator `{other}`"),
                        )
                        .at(call.name.span, "not a generator")
                        .help_opt(suggest(
                            other,
                            &gens,
                            "the generators are",
                        ));
                        self.report(d);
                        None
                    }
                }
            }
        }
    }

    /// Refuses a tissue that remeshing would fill with more vertices than a run can hold:
    /// every edge is cut to at most max_edge_length before the first step.
    fn tissue_size(&mut self, t: &Tissue, m: &Mechanics, span: Span) {
        let lmax = m.get("max_edge_length");
        let vertices = match *t {
            Tissue::None | Tissue::Load { .. } => return,
            Tissue::Circle {
                radius, vertices, ..
            } => (vertices as f64).max(2.0 * std::f64::consts::PI * radius / lmax),
            Tissue::Hexagonal {
                rows, cols, size, ..
            } => rows as f64 * cols as f64 * (6.0f64).max(6.0 * size / lmax),
        };
        if vertices > MAX_VERTICES {
            self.report(
                err(
                    "pm::out-of-range",
                    format!(
                        "this tissue would have about {} vertices once its edges are cut to max_edge_length = {}, more than the {MAX_VERTICES:e} a run can hold",
                        crate::text::sig3(vertices),
                        short(lmax)
                    ),
                )
                .at(span, "here")
                .help("use fewer or smaller cells, or a longer `max_edge_length` in `mechanics`"),
            );
        }
    }

    /// Whether a generated tissue's bounding box `[x0, x1, y0, y1]` lies in the domain (its
    /// edges included, as for a loaded tissue); reports it if not.
    fn generated_inside(
        &mut self,
        domain: Option<&Domain>,
        [x0, x1, y0, y1]: [f64; 4],
        what: &str,
        (cx, cy): (f64, f64),
        span: Span,
    ) -> Option<()> {
        let Some(d) = domain else {
            return Some(());
        };
        let tol = 1e-9 * (d.x1 - d.x0).max(d.y1 - d.y0);
        if x0 >= d.x0 - tol && x1 <= d.x1 + tol && y0 >= d.y0 - tol && y1 <= d.y1 + tol {
            return Some(());
        }
        let fits = x1 - x0 <= d.x1 - d.x0 && y1 - y0 <= d.y1 - d.y0;
        let help = if fits {
            format!(
                "move it with the centre arguments `x:` and `y:` (e.g. `x: {}, y: {}`, the middle of the domain), make it smaller, or enlarge the domain",
                short((d.x0 + d.x1) / 2.0),
                short((d.y0 + d.y1) / 2.0)
            )
        } else {
            "make it smaller or enlarge the domain: it is larger than the domain".to_string()
        };
        self.report(
            err(
                "pm::tissue-outside",
                format!(
                    "{what} centred at ({}, {}) reaches outside the domain: it spans {} .. {} x {} .. {}, and the domain is {} .. {} x {} .. {}",
                    short(cx),
                    short(cy),
                    digits(x0, 4),
                    digits(x1, 4),
                    digits(y0, 4),
                    digits(y1, 4),
                    short(d.x0),
                    short(d.x1),
                    short(d.y0),
                    short(d.y1)
                ),
            )
            .at(span, "this tissue")
            .help(help),
        );
        None
    }

    /// Constant arguments by name or position; all `n` are required.
    fn const_args(
        &mut self,
        call: &ast::Call,
        names: &[&str],
        required: usize,
    ) -> Option<Vec<(f64, Span)>> {
        let vals = self.call_args(call, names)?;
        let mut out = Vec::new();
        for (i, v) in vals.into_iter().enumerate() {
            match v {
                Some(arg) => {
                    let x = self.const_expr(&arg.value, &format!("`{}`", names[i]))?;
                    out.push((x, arg.value.span));
                }
                None if i < required => {
                    self.report(
                        err(
                            "pm::missing-argument",
                            format!("`{}` needs the argument `{}`", call.name.name, names[i]),
                        )
                        .at(call.span, "incomplete")
                        .help(format!(
                            "the arguments of `{}` are: {}",
                            call.name.name,
                            names.join(", ")
                        )),
                    );
                    return None;
                }
                None => out.push((f64::NAN, call.span)),
            }
        }
        Some(out)
    }

    /// Matches a call's arguments (named or positional) to `names`.
    fn call_args<'c>(
        &mut self,
        call: &'c ast::Call,
        names: &[&str],
    ) -> Option<Vec<Option<&'c ast::Arg>>> {
        let mut slots: Vec<Option<&ast::Arg>> = vec![None; names.len()];
        let mut ok = true;
        for (pos, arg) in call.args.iter().enumerate() {
            let i = match &arg.name {
                Some(n) => match names.iter().position(|k| *k == n.name) {
                    Some(i) => i,
                    None => {
                        let d = err(
                            "pm::unknown-argument",
                            format!("`{}` has no argument `{}`", call.name.name, n.name),
                        )
                        .at(n.span, "unknown argument")
                        .help_opt(suggest(
                            &n.name,
                            names,
                            &format!("the arguments of `{}` are", call.name.name),
                        ));
                        self.report(d);
                        ok = false;
                        continue;
                    }
                },
                None => {
                    if pos >= names.len() {
                        self.report(
                            err(
                                "pm::too-many-arguments",
                                format!(
                                    "`{}` takes at most {} arguments",
                                    call.name.name,
                                    names.len()
                                ),
                            )
                            .at(arg.span, "one too many")
                            .help(format!(
                                "the arguments of `{}` are: {}",
                                call.name.name,
                                names.join(", ")
                            )),
                        );
                        ok = false;
                        continue;
                    }
                    pos
                }
            };
            if slots[i].is_some() {
                self.report(
                    err(
                        "pm::duplicate-argument",
                        format!("the argument `{}` is given twice", names[i]),
                    )
                    .at(arg.span, "again"),
                );
                ok = false;
                continue;
            }
            slots[i] = Some(arg);
        }
        ok.then_some(slots)
    }

    fn mechanics(&mut self, item: Option<&ast::Item>) -> Mechanics {
        let mut values: Vec<(&'static str, f64)> =
            MECHANICS.iter().map(|&(n, v, _, _)| (n, v)).collect();
        let Some(ast::Item {
            kind: ItemKind::Mechanics(settings),
            ..
        }) = item
        else {
            return Mechanics { values };
        };
        let names: Vec<&str> = MECHANICS.iter().map(|m| m.0).collect();
        let mut seen: HashMap<&str, Span> = HashMap::new();
        let mut wall_given = false;
        for s in settings {
            let Some(idx) = names.iter().position(|n| *n == s.key.name) else {
                let alias = MECHANICS.iter().find(|m| m.2 == s.key.name);
                let help = match alias {
                    Some(m) => Some(format!("the {} ({}) is written `{}`", m.3, m.2, m.0)),
                    None => suggest(&s.key.name, &names, "the mechanics settings are"),
                };
                self.report(
                    err(
                        "pm::unknown-setting",
                        format!("`{}` is not a setting of `mechanics`", s.key.name),
                    )
                    .at(s.key.span, "unknown setting")
                    .help_opt(help),
                );
                continue;
            };
            if let Some(first) = seen.get(names[idx]) {
                let first = *first;
                self.report(
                    err(
                        "pm::duplicate-setting",
                        format!("`{}` is given twice in `mechanics`", s.key.name),
                    )
                    .at(s.key.span, "given again here")
                    .also(first, "first given here"),
                );
                continue;
            }
            seen.insert(names[idx], s.key.span);
            if let Some(v) = self.const_expr(&s.value, &format!("`{}`", s.key.name)) {
                let why_positive = MECHANICS_POSITIVE
                    .iter()
                    .find(|p| p.0 == names[idx])
                    .map(|p| p.1);
                if let Some(why) = why_positive.filter(|_| v <= 0.0) {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!("`{}` must be positive, but it is {}", s.key.name, short(v)),
                        )
                        .at(s.value.span, "not positive")
                        .help(format!("{why}; the default is {}", MECHANICS[idx].1)),
                    );
                    continue;
                }
                if v < 0.0 {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!(
                                "`{}` must be zero or positive, but it is {}",
                                s.key.name,
                                short(v)
                            ),
                        )
                        .at(s.value.span, "negative")
                        .help(format!("the default is {}", MECHANICS[idx].1)),
                    );
                    continue;
                }
                values[idx].1 = v;
                wall_given |= names[idx] == "wall_stiffness";
            }
        }
        // Walls default to the repulsion stiffness (physics.md: kd = kr).
        if !wall_given {
            let kr = values
                .iter()
                .find(|v| v.0 == "repulsion_stiffness")
                .unwrap()
                .1;
            values
                .iter_mut()
                .find(|v| v.0 == "wall_stiffness")
                .unwrap()
                .1 = kr;
        }
        let get = |n: &str| values.iter().find(|v| v.0 == n).unwrap().1;
        if get("min_edge_length") * 2.0 > get("max_edge_length") && get("max_edge_length") > 0.0 {
            let span = seen
                .get("min_edge_length")
                .or(seen.get("max_edge_length"))
                .copied()
                .unwrap_or_default();
            self.report(
                err(
                    "pm::out-of-range",
                    format!(
                        "min_edge_length {} must be at most half of max_edge_length {}: remeshing would split and merge the same edges",
                        short(get("min_edge_length")),
                        short(get("max_edge_length"))
                    ),
                )
                .at(span, "here"),
            );
        }
        Mechanics { values }
    }

    fn enum_setting<T: Copy>(
        &mut self,
        s: Option<&&Setting>,
        choices: &[(&str, T)],
        default: T,
    ) -> T {
        let Some(s) = s else { return default };
        let names: Vec<&str> = choices.iter().map(|c| c.0).collect();
        if let ExprKind::Name(id) = &s.value.kind
            && let Some(&(_, v)) = choices.iter().find(|c| c.0 == id.name)
        {
            return v;
        }
        let shown = match &s.value.kind {
            ExprKind::Name(id) => format!("`{}`", id.name),
            _ => "this value".into(),
        };
        let key = &s.key.name;
        let help = match &s.value.kind {
            ExprKind::Name(id) => suggest(&id.name, &names, "allowed"),
            _ => None,
        }
        .map(|h| {
            if h.starts_with("did") {
                format!("{h} (allowed: {})", names.join(", "))
            } else {
                h
            }
        })
        .unwrap_or_else(|| format!("allowed: {}", names.join(", ")));
        self.report(
            err(
                "pm::bad-choice",
                format!("{shown} is not a choice for `{key}`"),
            )
            .at(s.value.span, "not allowed here")
            .help(help),
        );
        default
    }

    fn numerics(&mut self, item: Option<&ast::Item>, time: Option<&Time>) -> Option<Numerics> {
        let empty = Vec::new();
        let settings = match item {
            Some(ast::Item {
                kind: ItemKind::Numerics(s),
                ..
            }) => s,
            _ => &empty,
        };
        let s = self.settings(
            settings,
            &[
                "diffusion",
                "diffusion_form",
                "advection",
                "reaction",
                "chemistry_dt",
                "substep",
                "velocity_outside",
                "idw_radius",
            ],
            "numerics",
        );
        let diffusion = self.enum_setting(
            s.get("diffusion"),
            DiffusionScheme::CHOICES,
            DiffusionScheme::Explicit,
        );
        let diffusion_form = self.enum_setting(
            s.get("diffusion_form"),
            DiffusionForm::CHOICES,
            DiffusionForm::Conservative,
        );
        let advection = self.enum_setting(
            s.get("advection"),
            AdvectionScheme::CHOICES,
            AdvectionScheme::VanLeer,
        );
        let reaction = self.enum_setting(
            s.get("reaction"),
            ReactionScheme::CHOICES,
            ReactionScheme::Explicit,
        );
        let substep = self.enum_setting(
            s.get("substep"),
            &[
                ("on", true),
                ("off", false),
                ("true", true),
                ("false", false),
            ],
            false,
        );
        let velocity_outside = self.enum_setting(
            s.get("velocity_outside"),
            VelocityOutside::CHOICES,
            VelocityOutside::Idw,
        );
        let idw_radius = match s.get("idw_radius") {
            Some(_) => {
                let v = self.const_setting(s.get("idw_radius"));
                Some(self.positive(
                    v,
                    "`idw_radius`",
                    "a cutoff radius in length units, e.g. `idw_radius = 7`",
                )?)
            }
            None => None,
        };
        let dt = time?.dt;
        let chemistry_dt = match s.get("chemistry_dt") {
            Some(set) => {
                let v = self.const_setting(Some(set));
                let c = self.positive(v, "`chemistry_dt`", "e.g. `chemistry_dt = 1e-3`")?;
                let ratio = if c >= dt { c / dt } else { dt / c };
                if (ratio - ratio.round()).abs() > 1e-9 * ratio {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!("chemistry_dt = {c} is neither a whole multiple nor a whole fraction of dt = {dt}"),
                        )
                        .at(set.value.span, "here")
                        .help(format!(
                            "the chemistry steps N times per mechanics step or once every N steps: e.g. `chemistry_dt = {}` or `{}`",
                            dt * ratio.round().max(1.0),
                            dt / ratio.round().max(1.0)
                        )),
                    );
                    return None;
                }
                let n = ratio.round();
                let max = crate::chemistry::stability::MAX_SUBSTEPS as f64;
                if c < dt && n > max {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!(
                                "chemistry_dt = {} would take {} chemistry steps per mechanics step, more than the {max} allowed",
                                short(c),
                                short(n)
                            ),
                        )
                        .at(set.value.span, "here")
                        .help(format!(
                            "make the mechanics' dt smaller instead, or use a chemistry_dt of at least {}",
                            short(dt / max)
                        )),
                    );
                    return None;
                }
                // Frames must show the chemistry at their own time, not at its last step
                // before: the chemistry's interval must divide the frames'.
                let t = time?;
                if c > dt && (n > t.every as f64 || t.every % n as u64 != 0) {
                    self.report(
                        err(
                            "pm::conflict",
                            format!(
                                "chemistry_dt = {} (once every {} steps) does not divide the time between frames, {} steps of dt = {}: frames would show the chemistry of an earlier time",
                                short(c),
                                short(n),
                                t.every,
                                short(dt)
                            ),
                        )
                        .at(set.value.span, "here")
                        .help(format!(
                            "use a chemistry_dt whose number of steps divides {}, e.g. `chemistry_dt = {}`",
                            t.every,
                            short(dt * crate::ir::model::largest_divisor_at_most(t.every, n as u64) as f64)
                        )),
                    );
                    return None;
                }
                c
            }
            None => dt,
        };
        Some(Numerics {
            diffusion,
            diffusion_form,
            advection,
            reaction,
            chemistry_dt,
            substep,
            velocity_outside,
            idw_radius,
        })
    }

    fn output(&mut self, item: Option<&ast::Item>) -> Output {
        let mut out = Output {
            cells: vec!["area".into(), "type".into()],
            grid: self.species_names.clone(),
        };
        let Some(ast::Item {
            kind: ItemKind::Output { settings, lists },
            ..
        }) = item
        else {
            return out;
        };
        let _ = self.settings(settings, &["every"], "output");
        let mut cell_fields: Vec<String> = [
            "area",
            "perimeter",
            "type",
            "index",
            "age",
            "phase",
            "target_area",
            "neighbours",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        cell_fields.extend(self.cell_attr_names.iter().cloned());
        cell_fields.extend(self.species_names.iter().cloned());
        cell_fields.extend(self.kinetic_names.iter().cloned());
        let mut grid_fields: Vec<String> = self.species_names.clone();
        grid_fields.extend(self.kinetic_names.iter().cloned());
        grid_fields.extend(
            ["parent", "inside", "velocity"]
                .iter()
                .map(|s| s.to_string()),
        );
        for s in self.species_names.clone() {
            grid_fields.push(format!("diffusivity_{s}"));
            grid_fields.push(format!("grad_{s}"));
        }
        let mut seen_list: HashMap<String, Span> = HashMap::new();
        for l in lists {
            let allowed = match l.key.name.as_str() {
                "cells" => &cell_fields,
                "grid" => &grid_fields,
                other => {
                    let d = err(
                        "pm::unknown-setting",
                        format!("`{other}` is not a setting of `output`"),
                    )
                    .at(l.key.span, "unknown setting")
                    .help_opt(suggest(
                        other,
                        &["cells", "grid", "every"],
                        "the settings of `output` are",
                    ));
                    self.report(d);
                    continue;
                }
            };
            if let Some(first) = seen_list.get(&l.key.name) {
                let first = *first;
                self.report(
                    err(
                        "pm::duplicate-setting",
                        format!("`{}` is given twice in `output`", l.key.name),
                    )
                    .at(l.key.span, "given again here")
                    .also(first, "first given here"),
                );
                continue;
            }
            seen_list.insert(l.key.name.clone(), l.key.span);
            let refs: Vec<&str> = allowed.iter().map(String::as_str).collect();
            let mut fields = Vec::new();
            for f in &l.items {
                if refs.contains(&f.name.as_str()) {
                    if !fields.contains(&f.name) {
                        fields.push(f.name.clone());
                    }
                } else if !self.shadowed.contains(&f.name) {
                    let d = err(
                        "pm::unknown-name",
                        format!("`{}` is not a {} output field", f.name, l.key.name),
                    )
                    .at(f.span, "unknown field")
                    .help_opt(suggest(&f.name, &refs, "the fields are"));
                    self.report(d);
                }
            }
            if l.key.name == "cells" {
                out.cells = fields;
            } else {
                out.grid = fields;
            }
        }
        out
    }

    // ---- cells, kinetics, species ---------------------------------------------------------

    /// A sampled attribute's distribution (or an assigned constant).
    fn attr_value(&mut self, def: &ast::AttrDef, diffusivity: bool) -> Distribution {
        match &def.value {
            ast::AttrValue::Assigned(e) => {
                Distribution::Constant(self.const_expr(e, "a cell attribute").unwrap_or(0.0))
            }
            ast::AttrValue::Sampled(call) => self
                .distribution(call, diffusivity)
                .unwrap_or(Distribution::Constant(0.0)),
        }
    }

    fn distribution(&mut self, call: &ast::Call, diffusivity: bool) -> Option<Distribution> {
        let dists = ["lognormal", "normal", "uniform", "constant"];
        let bad = |cx: &mut Self, span: Span, msg: String, help: &str| {
            cx.report(
                err("pm::out-of-range", msg)
                    .at(span, "here")
                    .help(help.to_string()),
            );
        };
        match call.name.name.as_str() {
            "lognormal" => {
                let a = self.const_args(call, &["mean", "cv", "max"], 2)?;
                let (mean, cv) = (a[0].0, a[1].0);
                if mean <= 0.0 {
                    bad(
                        self,
                        a[0].1,
                        format!("a lognormal's mean must be positive, but it is {mean}"),
                        "lognormal values are positive; use `normal` for signed values",
                    );
                    return None;
                }
                if cv < 0.0 {
                    bad(
                        self,
                        a[1].1,
                        format!(
                            "the coefficient of variation must not be negative, but it is {cv}"
                        ),
                        "cv = standard deviation / mean, e.g. `cv: 0.3`",
                    );
                    return None;
                }
                // sigma^2 = ln(1 + cv^2) must be a number to draw from.
                if !(1.0 + cv * cv).ln().is_finite() {
                    bad(
                        self,
                        a[1].1,
                        format!(
                            "the coefficient of variation {} is too large to draw from: \
                             sigma^2 = ln(1 + cv^2) overflows",
                            short(cv)
                        ),
                        "cv = standard deviation / mean; values above 10 already put almost \
                         every draw near zero",
                    );
                    return None;
                }
                let max = if a[2].0.is_nan() {
                    diffusivity.then_some(2.0 * mean)
                } else {
                    Some(a[2].0)
                };
                if let Some(m) = max
                    && m < mean
                {
                    bad(
                        self,
                        a[2].1,
                        format!(
                            "the cap max = {m} is below the mean {mean}: most draws would be rejected"
                        ),
                        "use a cap above the mean, e.g. twice the mean",
                    );
                    return None;
                }
                Some(Distribution::LogNormal { mean, cv, max })
            }
            "normal" => {
                let a = self.const_args(call, &["mean", "sd", "min", "max"], 2)?;
                let (mean, sd) = (a[0].0, a[1].0);
                if sd < 0.0 {
                    bad(
                        self,
                        a[1].1,
                        format!("the standard deviation must not be negative, but it is {sd}"),
                        "e.g. `sd: 0.1`",
                    );
                    return None;
                }
                let min = (!a[2].0.is_nan()).then_some(a[2].0);
                let max = (!a[3].0.is_nan()).then_some(a[3].0);
                match (min, max) {
                    (Some(lo), Some(hi)) if lo >= hi || mean < lo || mean > hi => {
                        bad(
                            self,
                            call.span,
                            format!(
                                "the bounds {} .. {} must be increasing and contain the mean {}",
                                short(lo),
                                short(hi),
                                short(mean)
                            ),
                            "widen the bounds",
                        );
                        return None;
                    }
                    // One bound: draws beyond it are redrawn, so the mean must be on the kept
                    // side (or most draws, possibly all, would be rejected).
                    (Some(lo), None) if mean < lo => {
                        bad(
                            self,
                            a[2].1,
                            format!(
                                "the lower bound min = {} is above the mean {}: most draws would be rejected",
                                short(lo),
                                short(mean)
                            ),
                            "use a lower bound at or below the mean",
                        );
                        return None;
                    }
                    (None, Some(hi)) if mean > hi => {
                        bad(
                            self,
                            a[3].1,
                            format!(
                                "the upper bound max = {} is below the mean {}: most draws would be rejected",
                                short(hi),
                                short(mean)
                            ),
                            "use an upper bound at or above the mean",
                        );
                        return None;
                    }
                    // Two bounds around the mean: draws outside are redrawn, so a window
                    // much narrower than sd would take ever more draws (and with a window
                    // of 1e-300 sd, forever). Half-widths of at least sd / 1000 keep at
                    // least about 1 draw in 2,500.
                    (Some(lo), Some(hi)) if (mean - lo).max(hi - mean) < 1e-3 * sd => {
                        bad(
                            self,
                            call.span,
                            format!(
                                "the bounds {} .. {} are too narrow for sd = {}: almost every \
                                 draw would be rejected",
                                short(lo),
                                short(hi),
                                short(sd)
                            ),
                            "use a smaller sd, or bounds at least sd / 1000 from the mean",
                        );
                        return None;
                    }
                    _ => {}
                }
                if diffusivity && min.is_none_or(|m| m < 0.0) {
                    bad(
                        self,
                        call.span,
                        "a normal diffusivity can be drawn negative".into(),
                        "add a lower bound `min: 0`, or use `lognormal`",
                    );
                    return None;
                }
                Some(Distribution::Normal { mean, sd, min, max })
            }
            "uniform" => {
                let a = self.const_args(call, &["min", "max"], 2)?;
                if a[0].0 > a[1].0 {
                    bad(
                        self,
                        call.span,
                        format!(
                            "uniform(min: {}, max: {}) has min above max",
                            a[0].0, a[1].0
                        ),
                        "swap the bounds",
                    );
                    return None;
                }
                if diffusivity && a[0].0 < 0.0 {
                    bad(
                        self,
                        a[0].1,
                        "a diffusivity cannot be negative".into(),
                        "use `min: 0` or above",
                    );
                    return None;
                }
                Some(Distribution::Uniform {
                    min: a[0].0,
                    max: a[1].0,
                })
            }
            "constant" => {
                let a = self.const_args(call, &["value"], 1)?;
                if diffusivity && a[0].0 < 0.0 {
                    bad(
                        self,
                        a[0].1,
                        format!(
                            "a diffusivity cannot be negative, but this is {}",
                            short(a[0].0)
                        ),
                        "a diffusivity is zero or positive",
                    );
                    return None;
                }
                Some(Distribution::Constant(a[0].0))
            }
            other => {
                let d = err(
                    "pm::unknown-name",
                    format!("unknown distribution `{other}`"),
                )
                .at(call.name.span, "not a distribution")
                .help_opt(suggest(other, &dists, "the distributions are"));
                self.report(d);
                None
            }
        }
    }

    /// `= value` or `{ inside ...; outside = ... }`: the inside value and the background.
    fn region_value(
        &mut self,
        v: &ast::RegionValue,
        diffusivity: bool,
        owner: &Ident,
    ) -> (CellValue, f64) {
        let what = if diffusivity {
            "diffusivity"
        } else {
            "kinetic coefficient"
        };
        let check_d = |cx: &mut Self, v: f64, span: Span| {
            if diffusivity && v < 0.0 {
                cx.report(
                    err(
                        "pm::out-of-range",
                        format!("the diffusivity of `{}` is negative ({v})", owner.name),
                    )
                    .at(span, "negative")
                    .help("a diffusivity is zero or positive"),
                );
            }
        };
        match v {
            ast::RegionValue::Uniform(e) => {
                if self.is_constant(e) {
                    let x = self.const_expr(e, &format!("a {what}")).unwrap_or(0.0);
                    check_d(self, x, e.span);
                    (CellValue::Sampled(Distribution::Constant(x)), x)
                } else {
                    let text = self.text(e.span);
                    self.report(
                        err("pm::not-constant", format!("a {what} given as one value must be a constant"))
                            .at(e.span, "varies")
                            .help(format!("give the value inside cells and a constant background apart: `{{ inside = {text}; outside = 0 }}`")),
                    );
                    (CellValue::Sampled(Distribution::Constant(0.0)), 0.0)
                }
            }
            ast::RegionValue::Regions(defs, span) => {
                let mut inside = None;
                let mut outside = None;
                for d in defs {
                    let slot_is_inside = match d.name.name.as_str() {
                        "inside" => true,
                        "outside" => false,
                        other => {
                            let hint = match did_you_mean(other, ["inside", "outside"]) {
                                Some(c) => format!("did you mean `{c}`? A coefficient has the regions `inside` (cells) and `outside` (background)"),
                                None => "a coefficient has the regions `inside` (cells) and `outside` (background)".into(),
                            };
                            let dd =
                                err("pm::unknown-setting", format!("`{other}` is not a region"))
                                    .at(d.name.span, "unknown region")
                                    .help(hint);
                            self.report(dd);
                            continue;
                        }
                    };
                    let slot_given = if slot_is_inside {
                        inside.is_some()
                    } else {
                        outside.is_some()
                    };
                    if slot_given {
                        self.report(
                            err(
                                "pm::duplicate-setting",
                                format!("`{}` is given twice", d.name.name),
                            )
                            .at(d.name.span, "given again here"),
                        );
                        continue;
                    }
                    if slot_is_inside {
                        let v = match &d.value {
                            ast::AttrValue::Sampled(call) => CellValue::Sampled(
                                self.distribution(call, diffusivity)
                                    .unwrap_or(Distribution::Constant(0.0)),
                            ),
                            ast::AttrValue::Assigned(e) => {
                                if self.is_constant(e) {
                                    let x = self.const_expr(e, &format!("a {what}")).unwrap_or(0.0);
                                    check_d(self, x, e.span);
                                    CellValue::Sampled(Distribution::Constant(x))
                                } else {
                                    let h = self.scalar(e, Scope::CellAttrs);
                                    CellValue::Expr(h)
                                }
                            }
                        };
                        inside = Some(v);
                    } else {
                        match &d.value {
                            ast::AttrValue::Assigned(e) => {
                                let x = self.const_expr(e, "a background value").unwrap_or(0.0);
                                check_d(self, x, e.span);
                                outside = Some(x);
                            }
                            ast::AttrValue::Sampled(_) => {
                                self.report(
                                    err(
                                        "pm::not-constant",
                                        "the background value `outside` cannot be random",
                                    )
                                    .at(d.span, "sampled")
                                    .help("write `outside = <number>`"),
                                );
                                outside = Some(0.0);
                            }
                        }
                    }
                }
                let inside = inside.unwrap_or_else(|| {
                    self.report(
                        err(
                            "pm::missing-setting",
                            format!("the {what} of `{}` has no `inside` value", owner.name),
                        )
                        .at(*span, "in these braces")
                        .help("add e.g. `inside = 1`"),
                    );
                    CellValue::Sampled(Distribution::Constant(0.0))
                });
                let outside = match outside {
                    Some(o) => o,
                    None if diffusivity => {
                        self.report(
                            err("pm::missing-setting", format!("the diffusivity of `{}` has no `outside` value", owner.name))
                                .at(*span, "in these braces")
                                .help("add the background diffusivity outside cells, e.g. `outside = 32` (or 0 to keep the species in the tissue)"),
                        );
                        0.0
                    }
                    None => 0.0,
                };
                (inside, outside)
            }
        }
    }

    fn species(&mut self, name: &Ident, items: &[ast::SpeciesItem], span: Span) -> Option<Species> {
        let mut diffusivity = None;
        let mut boundaries = [
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
            Boundary::ZeroFlux,
        ];
        let mut boundary_seen: [Option<Span>; 4] = [None; 4];
        let mut settings = Vec::new();
        for item in items {
            match item {
                ast::SpeciesItem::Diffusivity(v, span) => {
                    if diffusivity.is_some() {
                        self.report(
                            err(
                                "pm::duplicate-setting",
                                format!("the diffusivity of `{}` is given twice", name.name),
                            )
                            .at(*span, "given again here"),
                        );
                        continue;
                    }
                    diffusivity = Some(self.region_value(v, true, name));
                }
                ast::SpeciesItem::Boundary {
                    side,
                    condition,
                    span,
                } => {
                    let sides: Vec<usize> = match side.name.as_str() {
                        "west" => vec![0],
                        "east" => vec![1],
                        "south" => vec![2],
                        "north" => vec![3],
                        "all" => vec![0, 1, 2, 3],
                        other => {
                            let d = err(
                                "pm::unknown-name",
                                format!("`{other}` is not a side of the domain"),
                            )
                            .at(side.span, "unknown side")
                            .help_opt(suggest(
                                other,
                                &["west", "east", "south", "north", "all"],
                                "the sides are",
                            ));
                            self.report(d);
                            continue;
                        }
                    };
                    let Some(b) = self.boundary(condition) else {
                        continue;
                    };
                    for s in sides {
                        if let Some(first) = boundary_seen[s] {
                            self.report(
                                err(
                                    "pm::duplicate-setting",
                                    format!(
                                        "the {} boundary of `{}` is given twice",
                                        Side::ALL[s].name(),
                                        name.name
                                    ),
                                )
                                .at(*span, "given again here")
                                .also(first, "first given here"),
                            );
                            continue;
                        }
                        boundary_seen[s] = Some(*span);
                        boundaries[s] = b.clone();
                    }
                }
                ast::SpeciesItem::Setting(s) => settings.push(s.clone()),
            }
        }
        let s = self.settings_also(
            &settings,
            &["anisotropy", "initial", "advection", "reaction"],
            &["diffusivity", "boundary"],
            "species",
        );
        let anisotropy = match s.get("anisotropy") {
            Some(set) => {
                let v = self.const_expr(&set.value, "the anisotropy")?;
                if v < 0.0 {
                    self.report(
                        err(
                            "pm::out-of-range",
                            format!("the anisotropy must not be negative, but it is {v}"),
                        )
                        .at(set.value.span, "negative")
                        .help("anisotropy scales the diffusivity along y: 1 is isotropic"),
                    );
                    return None;
                }
                v
            }
            None => 1.0,
        };
        let initial = match s.get("initial") {
            Some(set) => self.scalar(&set.value, Scope::Initial),
            None => self.arena.constant(0.0),
        };
        let advection = self.enum_setting(
            s.get("advection"),
            &[
                ("on", true),
                ("off", false),
                ("true", true),
                ("false", false),
            ],
            false,
        );
        let (reaction, reaction_span) = match s.get("reaction") {
            Some(set) => (self.scalar(&set.value, Scope::Node), Some(set.value.span)),
            None => (self.arena.constant(0.0), None),
        };
        let (inside, outside) =
            diffusivity.unwrap_or((CellValue::Sampled(Distribution::Constant(0.0)), 0.0));
        Some(Species {
            name: name.name.clone(),
            diffusivity: Coefficient {
                name: format!("diffusivity_{}", name.name),
                inside,
                outside,
                span,
            },
            anisotropy,
            boundaries,
            initial,
            advection,
            reaction,
            reaction_span,
            span,
        })
    }

    fn boundary(&mut self, call: &ast::Call) -> Option<Boundary> {
        let kinds = ["dirichlet", "neumann", "zero_flux"];
        match call.name.name.as_str() {
            "dirichlet" | "neumann" => {
                let slots = self.call_args(call, &["value"])?;
                let Some(arg) = slots[0] else {
                    self.report(
                        err(
                            "pm::missing-argument",
                            format!("`{}` needs a value", call.name.name),
                        )
                        .at(call.span, "no value")
                        .help(format!("e.g. `{}(1)`", call.name.name)),
                    );
                    return None;
                };
                let h = self.scalar(&arg.value, Scope::Boundary);
                Some(if call.name.name == "dirichlet" {
                    Boundary::Dirichlet(h)
                } else {
                    Boundary::Neumann(h)
                })
            }
            "zero_flux" => {
                if !call.args.is_empty() {
                    self.report(
                        err("pm::too-many-arguments", "`zero_flux()` takes no arguments")
                            .at(call.span, "here"),
                    );
                }
                Some(Boundary::ZeroFlux)
            }
            other => {
                let d = err(
                    "pm::unknown-name",
                    format!("unknown boundary condition `{other}`"),
                )
                .at(call.name.span, "not a boundary condition")
                .help_opt(suggest(other, &kinds, "the boundary conditions are"));
                self.report(d);
                None
            }
        }
    }

    // ---- rules and events -------------------------------------------------------------------

    fn cell_rules(&mut self, item: Option<&ast::Item>) -> Vec<(CellRuleKind, Rule)> {
        let Some(ast::Item {
            kind: ItemKind::Rules(settings),
            ..
        }) = item
        else {
            return Vec::new();
        };
        let names: Vec<&str> = CellRuleKind::ALL.iter().map(|k| k.name()).collect();
        let s = self.settings(settings, &names, "rules");
        let mut out = Vec::new();
        for kind in CellRuleKind::ALL {
            let Some(set) = s.get(kind.name()) else {
                continue;
            };
            let v = self.lower(&set.value, Scope::Cell);
            let span = set.value.span;
            let rule = match (kind, v) {
                (_, Val::Err) => continue,
                (CellRuleKind::Acceleration, Val::V(x, y)) => Rule {
                    x,
                    y: Some(y),
                    span,
                },
                (CellRuleKind::Type, Val::T(h)) => Rule {
                    x: h,
                    y: None,
                    span,
                },
                (CellRuleKind::Acceleration | CellRuleKind::Type, _)
                | (_, Val::V(..) | Val::T(_)) => {
                    let (expected, help) = match kind {
                        CellRuleKind::Acceleration => (
                            "a vector",
                            "expected a vector, e.g. `500 * grad(c2)` or `vec(1, 0)`",
                        ),
                        CellRuleKind::Type => (
                            "a cell type",
                            "expected a cell type, e.g. `if c1 < 0.01 { differentiated } else { cell.type }`",
                        ),
                        _ => match v {
                            Val::V(..) => (
                                "a number",
                                "take a component (`.x`, `.y`) or the length `norm(...)` of the vector",
                            ),
                            _ => (
                                "a number",
                                "a cell type is a label; to turn it into a number compare it, e.g. `(cell.type == founder) * 2`",
                            ),
                        },
                    };
                    self.report(
                        err(
                            "pm::type-mismatch",
                            format!(
                                "the rule `{}` must be {expected}, but this is {}",
                                kind.name(),
                                v.kind()
                            ),
                        )
                        .at(span, v.kind())
                        .help(help),
                    );
                    continue;
                }
                (_, v) => {
                    let h = self.to_f64(v, span);
                    Rule {
                        x: h,
                        y: None,
                        span,
                    }
                }
            };
            out.push((kind, rule));
        }
        out
    }

    fn pair_rules(&mut self, item: Option<&ast::Item>) -> Vec<(PairRuleKind, Rule)> {
        let Some(ast::Item {
            kind: ItemKind::Contact(settings),
            ..
        }) = item
        else {
            return Vec::new();
        };
        let names: Vec<&str> = PairRuleKind::ALL.iter().map(|k| k.name()).collect();
        let s = self.settings(settings, &names, "contact");
        let mut out = Vec::new();
        for kind in PairRuleKind::ALL {
            let Some(set) = s.get(kind.name()) else {
                continue;
            };
            let h = self.scalar(&set.value, Scope::Pair);
            out.push((
                kind,
                Rule {
                    x: h,
                    y: None,
                    span: set.value.span,
                },
            ));
        }
        out
    }

    fn events(&mut self, m: &ast::Model, time: Option<&Time>) -> Vec<Event> {
        let mut out = Vec::new();
        let mut names: HashMap<String, Span> = HashMap::new();
        for item in &m.items {
            let ItemKind::Event {
                name,
                trigger,
                actions,
            } = &item.kind
            else {
                continue;
            };
            // A second event of the same name is reported, and still checked, so that the
            // mistakes inside it show too.
            let duplicate = names.get(&name.name).copied();
            if let Some(first) = duplicate {
                self.report(
                    err(
                        "pm::duplicate-name",
                        format!("two events are called `{}`", name.name),
                    )
                    .at(name.span, "again here")
                    .also(first, "first here")
                    .help("give each event its own name"),
                );
            } else {
                names.insert(name.name.clone(), name.span);
            }
            // A wrong trigger is reported; the actions are checked all the same.
            let trigger = match trigger {
                ast::Trigger::At(e) => match self.const_expr(e, "an event time") {
                    None => None,
                    Some(at) if at < 0.0 => {
                        self.report(
                            err(
                                "pm::out-of-range",
                                format!(
                                    "event `{}` is at a negative time {}",
                                    name.name,
                                    short(at)
                                ),
                            )
                            .at(e.span, "before the start")
                            .help("simulations start at t = 0"),
                        );
                        None
                    }
                    Some(at) => {
                        if let Some(t) = time
                            && at > t.end
                        {
                            self.report(
                                Diagnostic::warning(
                                    "pm::never",
                                    format!(
                                        "event `{}` at t = {} is after the end of the run (t = {})",
                                        name.name,
                                        short(at),
                                        short(t.end)
                                    ),
                                )
                                .at(e.span, "never reached"),
                            );
                        }
                        Some(Trigger::At(at))
                    }
                },
                ast::Trigger::When(e) => Some(Trigger::When(self.condition(e, Scope::Global))),
            };
            let mut acts = Vec::new();
            for a in actions {
                match a {
                    ast::Action::Remove { condition, .. } => {
                        let c = condition.as_ref().map(|c| self.condition(c, Scope::Cell));
                        acts.push(Action::Remove(c));
                    }
                    ast::Action::Set { param, value, .. } => {
                        let Some(i) = self.params.iter().position(|p| p.name == param.name) else {
                            if self.shadowed.contains(&param.name) {
                                continue;
                            }
                            let refs: Vec<&str> =
                                self.params.iter().map(|p| p.name.as_str()).collect();
                            let d = err(
                                "pm::unknown-name",
                                format!("`set` needs a param, and `{}` is not one", param.name),
                            )
                            .at(param.span, "not a param")
                            .help_opt(
                                suggest(&param.name, &refs, "the params are")
                                    .or(Some("declare it with `param NAME = value`".into())),
                            );
                            self.report(d);
                            continue;
                        };
                        let v = self.scalar(value, Scope::Global);
                        acts.push(Action::Set {
                            param: i as u32,
                            value: v,
                        });
                    }
                }
            }
            if let (None, Some(trigger)) = (duplicate, trigger) {
                out.push(Event {
                    name: name.name.clone(),
                    trigger,
                    actions: acts,
                    span: item.span,
                });
            }
        }
        out
    }

    // ---- expressions --------------------------------------------------------------------

    /// Whether an expression uses only numbers, constant params and `pi`.
    fn is_constant(&self, e: &Expr) -> bool {
        match &e.kind {
            ExprKind::Number(_) => true,
            ExprKind::Name(id) => {
                id.name == "pi"
                    || matches!(self.names.get(&id.name), Some((NameKind::Param(i), _)) if !self.params[*i].mutable)
            }
            ExprKind::Member(..) => false,
            ExprKind::Call(c) => {
                c.name.name != "grad" && c.args.iter().all(|a| self.is_constant(&a.value))
            }
            ExprKind::Unary(_, a) => self.is_constant(a),
            ExprKind::Binary(_, a, b) => self.is_constant(a) && self.is_constant(b),
            ExprKind::If(c, a, b) => {
                self.is_constant(c) && self.is_constant(a) && self.is_constant(b)
            }
        }
    }

    /// Evaluates a constant expression (folded through the arena).
    fn const_expr(&mut self, e: &Expr, what: &str) -> Option<f64> {
        let before = self.diags.len();
        let h = match self.lower(e, Scope::Const) {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            Val::Err => return None,
            v => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("{what} must be a number, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind()),
                );
                return None;
            }
        };
        if self.diags.len() > before {
            return None;
        }
        match self.arena.as_const(h) {
            Some(v) if v.is_finite() => Some(v),
            // Reported where it arose, or made of a param whose definition failed.
            Some(_) if self.diags.iter().any(Diagnostic::is_error) => None,
            Some(v) => {
                self.report(
                    err("pm::not-finite", format!("{what} evaluates to {v}"))
                        .at(e.span, "not a finite number")
                        .help("check for overflow, log of zero, or 0/0"),
                );
                None
            }
            None => {
                self.report(
                    err("pm::not-constant", format!("{what} must be a constant"))
                        .at(e.span, "not known before the run")
                        .help("use numbers, params and `pi` only"),
                );
                None
            }
        }
    }

    fn scalar(&mut self, e: &Expr, scope: Scope) -> Handle {
        let v = self.lower(e, scope);
        match v {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            Val::Err => self.arena.constant(0.0),
            v => {
                let hint = match v {
                    Val::V(..) => "take a component (`.x`, `.y`), `norm(v)` or `dot(u, v)`",
                    _ => "compare cell types with `==`, e.g. `cell.type == founder`",
                };
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("expected a number, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind())
                    .help(hint),
                );
                self.arena.constant(0.0)
            }
        }
    }

    fn condition(&mut self, e: &Expr, scope: Scope) -> Handle {
        let example = match scope {
            Scope::Global => "write a comparison, e.g. `cell_count > 50` or `t > 2`",
            _ => "write a comparison, e.g. `c1 < 0.01`",
        };
        match self.lower(e, scope) {
            Val::B(h) => h,
            Val::Err => self.arena.boolean(false),
            v => {
                self.report(
                    err(
                        "pm::type-mismatch",
                        format!("expected a condition, but this is {}", v.kind()),
                    )
                    .at(e.span, v.kind())
                    .help(example),
                );
                self.arena.boolean(false)
            }
        }
    }

    fn to_f64(&mut self, v: Val, _span: Span) -> Handle {
        match v {
            Val::F(h) => h,
            Val::B(h) => self.arena.unary(UnOp::BoolToF64, h),
            _ => self.arena.constant(0.0),
        }
    }

    fn scope_error(&mut self, span: Span, what: &str, scope: Scope, hint: &str) -> Val {
        self.report(
            err(
                "pm::wrong-scope",
                format!("{what} is not available in {}", scope.describe()),
            )
            .at(span, "not available here")
            .help(hint.to_string()),
        );
        Val::Err
    }

    fn name(&mut self, id: &Ident, scope: Scope) -> Val {
        let n = id.name.as_str();
        let a = &mut self.arena;
        match n {
            "pi" => return Val::F(a.constant(std::f64::consts::PI)),
            "true" => return Val::B(a.boolean(true)),
            "false" => return Val::B(a.boolean(false)),
            "t" => {
                return match scope {
                    Scope::Const => self.scope_error(
                        id.span,
                        "the time `t`",
                        scope,
                        "constants are fixed before the run starts",
                    ),
                    Scope::Initial => self.scope_error(
                        id.span,
                        "the time `t`",
                        scope,
                        "initial conditions are at t = 0",
                    ),
                    _ => Val::F(a.input(Input::Time)),
                };
            }
            "x" | "y" => {
                return match scope {
                    Scope::Node | Scope::Initial | Scope::Boundary => {
                        Val::F(a.input(if n == "x" { Input::X } else { Input::Y }))
                    }
                    Scope::Cell | Scope::CellAttrs | Scope::Pair => self.scope_error(
                        id.span,
                        &format!("the grid position `{n}`"),
                        scope,
                        &format!("a cell's position is `cell.centroid.{n}`"),
                    ),
                    _ => self.scope_error(
                        id.span,
                        &format!("the position `{n}`"),
                        scope,
                        "positions exist at grid nodes",
                    ),
                };
            }
            "inside" => {
                return match scope {
                    Scope::Node | Scope::Initial => Val::B(a.input(Input::Inside)),
                    _ => self.scope_error(
                        id.span,
                        "`inside`",
                        scope,
                        "`inside` tells whether a grid node lies in a cell",
                    ),
                };
            }
            "cell_count" => {
                return match scope {
                    Scope::Global | Scope::Cell => Val::F(a.input(Input::CellCount)),
                    _ => self.scope_error(
                        id.span,
                        "`cell_count`",
                        scope,
                        "the cell count is known in events and cell rules",
                    ),
                };
            }
            // `a` and `b` are the contact pair only where no declaration of that name exists.
            "cell" | "a" | "b" if n == "cell" || !self.names.contains_key(n) => {
                let hint = if n == "cell" {
                    "use one of its attributes, e.g. `cell.area` or `cell.type`"
                } else {
                    "use one of its attributes, e.g. `a.type`"
                };
                self.report(
                    err("pm::type-mismatch", format!("`{n}` is a cell, not a value"))
                        .at(id.span, "a cell")
                        .help(hint),
                );
                return Val::Err;
            }
            _ => {}
        }
        match self.names.get(n).map(|x| x.0) {
            Some(NameKind::Param(i)) => {
                if i >= self.params_ready {
                    self.report(
                        err(
                            "pm::used-before-defined",
                            format!("param `{n}` is used before its definition"),
                        )
                        .at(id.span, "not yet defined")
                        .also(self.params[i].span, "defined here")
                        .help(
                            "params may use only the params above them: move this one further down",
                        ),
                    );
                    return Val::Err;
                }
                let p = &self.params[i];
                if p.mutable {
                    if scope == Scope::Const {
                        self.report(
                            err("pm::not-constant", format!("param `{n}` is changed by an event, so it is not a constant here"))
                                .at(id.span, "changes while running")
                                .help("use a param that no event sets"),
                        );
                        return Val::Err;
                    }
                    Val::F(self.arena.input(Input::Param(i as u32)))
                } else {
                    Val::F(self.arena.constant(p.value))
                }
            }
            Some(NameKind::CellType(i)) => Val::T(self.arena.constant(i as f64)),
            Some(NameKind::Species(i)) => match scope {
                Scope::Node => Val::F(self.arena.input(Input::Species(i as u32))),
                Scope::Cell => Val::F(
                    self.arena
                        .input(Input::Cell(CellRef::This, CellAttr::Species(i as u32))),
                ),
                Scope::Pair => self.scope_error(
                    id.span,
                    &format!("the species `{n}`"),
                    scope,
                    &format!("write `a.{n}` or `b.{n}`"),
                ),
                _ => self.scope_error(
                    id.span,
                    &format!("the species `{n}`"),
                    scope,
                    "concentrations are read in reactions (per node) and cell rules (per cell)",
                ),
            },
            Some(NameKind::Kinetic(i))
                if matches!(scope, Scope::Node | Scope::Cell)
                    && self.kinetic_uniform.get(i).copied().flatten().is_some() =>
            {
                Val::F(self.arena.constant(self.kinetic_uniform[i].unwrap()))
            }
            Some(NameKind::Kinetic(i))
                if scope == Scope::Cell
                    && self.kinetic_expr.get(i).copied().flatten().is_some() =>
            {
                Val::F(self.kinetic_expr[i].unwrap())
            }
            Some(NameKind::Kinetic(i)) => match scope {
                Scope::Node => Val::F(self.arena.input(Input::Kinetic(i as u32))),
                Scope::Cell => Val::F(
                    self.arena
                        .input(Input::Cell(CellRef::This, CellAttr::Kinetic(i as u32))),
                ),
                Scope::Pair => self.scope_error(
                    id.span,
                    &format!("the kinetic coefficient `{n}`"),
                    scope,
                    &format!("write `a.{n}` or `b.{n}`"),
                ),
                _ => self.scope_error(
                    id.span,
                    &format!("the kinetic coefficient `{n}`"),
                    scope,
                    "kinetic coefficients are read in reactions and cell rules",
                ),
            },
            Some(NameKind::CellAttr(_)) => {
                self.report(
                    err("pm::unknown-name", format!("`{n}` is a cell attribute"))
                        .at(id.span, "needs its cell")
                        .help(format!("write `cell.{n}`")),
                );
                Val::Err
            }
            None if self.shadowed.iter().any(|s| s == n) => Val::Err,
            None if self.cell_attr_names.iter().any(|a| a == n)
                || BUILTIN_CELL_ATTRS.contains(&n) =>
            {
                let who = if scope == Scope::Pair { "a" } else { "cell" };
                self.report(
                    err("pm::unknown-name", format!("`{n}` is a cell attribute"))
                        .at(id.span, "needs its cell")
                        .help(format!("write `{who}.{n}`")),
                );
                Val::Err
            }
            None => {
                let mut cands: Vec<&str> = self.names.keys().map(String::as_str).collect();
                cands.extend(["pi", "t", "x", "y", "inside", "true", "false", "cell_count"]);
                cands.sort_unstable();
                let help = match did_you_mean(n, cands.iter().copied()) {
                    Some(c) => {
                        let what = match self.names.get(c).map(|x| x.0) {
                            Some(NameKind::Species(_)) => "species ",
                            Some(NameKind::Kinetic(_)) => "kinetic coefficient ",
                            Some(NameKind::Param(_)) => "param ",
                            Some(NameKind::CellType(_)) => "cell type ",
                            _ => "",
                        };
                        Some(format!("did you mean the {what}`{c}`?"))
                    }
                    None if FUNCTIONS.contains(&n) => {
                        Some(format!("`{n}` is a function: call it as `{n}(...)`"))
                    }
                    None => Some(
                        "declare it first (`param`, `species`, `kinetic`, or in `cell types`)"
                            .into(),
                    ),
                };
                self.report(
                    err("pm::unknown-name", format!("unknown name `{n}`"))
                        .at(id.span, "not declared")
                        .help_opt(help),
                );
                Val::Err
            }
        }
    }

    fn cell_attr(&mut self, who: CellRef, field: &Ident, scope: Scope) -> Val {
        let f = field.name.as_str();
        let a = &mut self.arena;
        let mut get = |attr| a.input(Input::Cell(who, attr));

        match f {
            "area" => Val::F(get(CellAttr::Area)),
            "perimeter" => Val::F(get(CellAttr::Perimeter)),
            "type" => Val::T(get(CellAttr::Type)),
            "index" => Val::F(get(CellAttr::Index)),
            "age" => Val::F(get(CellAttr::Age)),
            "phase" => Val::F(get(CellAttr::Phase)),
            "target_area" => Val::F(get(CellAttr::TargetArea)),
            "centroid" => Val::V(get(CellAttr::CentroidX), get(CellAttr::CentroidY)),
            _ => {
                if let Some(i) = self.cell_attr_names.iter().position(|n| n == f) {
                    Val::F(self.arena.input(Input::Cell(who, CellAttr::Attr(i as u32))))
                } else if who != CellRef::This && self.species_names.iter().any(|n| n == f) {
                    let i = self.species_names.iter().position(|n| n == f).unwrap();
                    Val::F(
                        self.arena
                            .input(Input::Cell(who, CellAttr::Species(i as u32))),
                    )
                } else if who != CellRef::This && self.kinetic_names.iter().any(|n| n == f) {
                    let i = self.kinetic_names.iter().position(|n| n == f).unwrap();
                    match self.kinetic_uniform.get(i).copied().flatten() {
                        Some(v) => Val::F(self.arena.constant(v)),
                        None => Val::F(
                            self.arena
                                .input(Input::Cell(who, CellAttr::Kinetic(i as u32))),
                        ),
                    }
                } else {
                    let mut cands: Vec<&str> = BUILTIN_CELL_ATTRS.to_vec();
                    cands.extend(self.cell_attr_names.iter().map(String::as_str));
                    let owner = match who {
                        CellRef::This => "cell",
                        CellRef::A => "a",
                        CellRef::B => "b",
                    };
                    let mut help = suggest(f, &cands, "the cell attributes are");
                    let species = self.species_names.iter().any(|n| n == f);
                    let kinetic = self.kinetic_names.iter().any(|n| n == f);
                    if who == CellRef::This && (species || kinetic) {
                        // Where `f` alone is available, say what it is there.
                        let what = if species {
                            "species"
                        } else {
                            "kinetic coefficient"
                        };
                        help = Some(match scope {
                            Scope::Cell => format!(
                                "`{f}` is a {what}: in a cell rule, write `{f}` alone, it is the cell's own value"
                            ),
                            Scope::Node if species => format!(
                                "`{f}` is a species: in a reaction, `{f}` alone is its concentration at the grid node"
                            ),
                            Scope::Node => format!(
                                "`{f}` is a kinetic coefficient: in a reaction, `{f}` alone is its value at the grid node (the value of the cell there, or `outside`)"
                            ),
                            _ => format!(
                                "`{f}` is a {what}, not a cell attribute, and {} cannot read it",
                                scope.describe()
                            ),
                        });
                    }
                    self.report(
                        err("pm::unknown-name", format!("cells have no attribute `{f}`"))
                            .at(field.span, format!("not an attribute of `{owner}`"))
                            .help_opt(help),
                    );
                    return Val::Err;
                }
            }
        }
    }

    /// Lowers an expression, and reports a constant that folding made infinite or NaN from
    /// finite values, at the innermost operation the model wrote that did it (`log(0)`), once.
    fn lower(&mut self, e: &Expr, scope: Scope) -> Val {
        let seen = self.nonfinite;
        let v = self.lower_node(e, scope);
        let value = |cx: &Self, h: Handle| cx.arena.as_const(h).filter(|x| !x.is_finite());
        let bad = match v {
            Val::F(h) => value(self, h),
            Val::V(x, y) => value(self, x).or_else(|| value(self, y)),
            _ => None,
        };
        let Some(x) = bad else {
            return v;
        };
        self.nonfinite += 1;
        let operation = matches!(
            e.kind,
            ExprKind::Unary(..) | ExprKind::Binary(..) | ExprKind::Call(_)
        );
        if !operation || seen != self.nonfinite - 1 || self.dead > 0 {
            // A name whose value failed (already reported), a value made of one that is
            // reported inside, or a branch that a constant condition leaves unused.
            return v;
        }
        let text = self.text(e.span);
        let shown = if text.len() <= 40 && !text.contains('\n') {
            format!("`{text}`")
        } else {
            "this expression".to_string()
        };
        let what = if x.is_nan() {
            "NaN (not a number)".to_string()
        } else {
            format!("{x}")
        };
        let mut help = nonfinite_help(e, x);
        if scope != Scope::Const {
            help.push_str(" (this part is computed before the run, from numbers and params)");
        }
        self.report(
            err("pm::not-finite", format!("{shown} is {what}"))
                .at(e.span, "not a finite number")
                .help(help),
        );
        Val::Err
    }

    /// Lowers `e`; when `dead`, as a part that a constant condition leaves unused, where a
    /// non-finite constant or a division by zero is no mistake (`if P > 0 { 1 / P } else { 0 }`).
    fn lower_maybe_dead(&mut self, e: &Expr, scope: Scope, dead: bool) -> Val {
        if !dead {
            return self.lower(e, scope);
        }
        let seen = self.nonfinite;
        self.dead += 1;
        let v = self.lower(e, scope);
        self.dead -= 1;
        self.nonfinite = seen;
        v
    }

    fn lower_node(&mut self, e: &Expr, scope: Scope) -> Val {
        match &e.kind {
            ExprKind::Number(v) => {
                if !v.is_finite() {
                    self.report(
                        err("pm::not-finite", "this number is too large")
                            .at(e.span, "overflows")
                            .help("the largest number is about 1.8e308"),
                    );
                    return Val::Err;
                }
                Val::F(self.arena.constant(*v))
            }
            ExprKind::Name(id) => self.name(id, scope),
            ExprKind::Member(base, field) => {
                if let ExprKind::Name(id) = &base.kind {
                    let who = match id.name.as_str() {
                        "cell" => Some(CellRef::This),
                        "a" if scope == Scope::Pair || !self.names.contains_key("a") => {
                            Some(CellRef::A)
                        }
                        "b" if scope == Scope::Pair || !self.names.contains_key("b") => {
                            Some(CellRef::B)
                        }
                        _ => None,
                    };
                    if let Some(who) = who {
                        let ok = match who {
                            CellRef::This => matches!(
                                scope,
                                Scope::Node | Scope::Initial | Scope::CellAttrs | Scope::Cell
                            ),
                            _ => scope == Scope::Pair,
                        };
                        if !ok {
                            let hint = match (who, scope) {
                                (CellRef::This, Scope::Pair) => {
                                    "contact rules see the two cells as `a` and `b`"
                                }
                                (_, Scope::Cell) => "cell rules see their cell as `cell`",
                                _ => {
                                    "cell attributes are read in reactions, cell coefficients, rules and contact rules"
                                }
                            };
                            return self.scope_error(
                                base.span,
                                &format!("`{}`", id.name),
                                scope,
                                hint,
                            );
                        }
                        return self.cell_attr(who, field, scope);
                    }
                }
                match (self.lower(base, scope), field.name.as_str()) {
                    (Val::Err, _) => Val::Err,
                    (Val::V(x, _), "x") => Val::F(x),
                    (Val::V(_, y), "y") => Val::F(y),
                    (Val::V(..), f) => {
                        self.report(
                            err(
                                "pm::unknown-name",
                                format!("vectors have no component `{f}`"),
                            )
                            .at(field.span, "unknown component")
                            .help("the components are `.x` and `.y`"),
                        );
                        Val::Err
                    }
                    (v, f) => {
                        self.report(
                            err(
                                "pm::type-mismatch",
                                format!(
                                    "`.{f}` needs a vector or a cell, but this is {}",
                                    v.kind()
                                ),
                            )
                            .at(base.span, v.kind()),
                        );
                        Val::Err
                    }
                }
            }
            ExprKind::Unary(op, a) => {
                let v = self.lower(a, scope);
                match (op, v) {
                    (_, Val::Err) => Val::Err,
                    (ast::UnOp::Neg, Val::F(h)) => Val::F(self.arena.unary(UnOp::Neg, h)),
                    (ast::UnOp::Neg, Val::B(h)) => {
                        let f = self.arena.unary(UnOp::BoolToF64, h);
                        Val::F(self.arena.unary(UnOp::Neg, f))
                    }
                    (ast::UnOp::Neg, Val::V(x, y)) => Val::V(
                        self.arena.unary(UnOp::Neg, x),
                        self.arena.unary(UnOp::Neg, y),
                    ),
                    (ast::UnOp::Not, Val::B(h)) => Val::B(self.arena.unary(UnOp::Not, h)),
                    (ast::UnOp::Not, v) => {
                        self.report(
                            err(
                                "pm::type-mismatch",
                                format!("`!` needs a condition, but this is {}", v.kind()),
                            )
                            .at(a.span, v.kind())
                            .help(format!(
                                "for a number, compare it: `{} == 0`",
                                self.text(a.span)
                            )),
                        );
                        Val::Err
                    }
                    (ast::UnOp::Neg, v) => {
                        self.report(
                            err("pm::type-mismatch", format!("cannot negate {}", v.kind()))
                                .at(a.span, v.kind()),
                        );
                        Val::Err
                    }
                }
            }
            ExprKind::Binary(op, a, b) => {
                let va = self.lower(a, scope);
                // `false && b`, `true || b`: the constant decides, and `b` does not matter.
                let decided = match (op, va) {
                    (ast::BinOp::And, Val::B(h)) => self.arena.as_bool(h) == Some(false),
                    (ast::BinOp::Or, Val::B(h)) => self.arena.as_bool(h) == Some(true),
                    _ => false,
                };
                let vb = self.lower_maybe_dead(b, scope, decided);
                self.binary(*op, va, vb, a, b)
            }
            ExprKind::If(c, a, b) => {
                let vc = self.lower(c, scope);
                // A constant condition leaves one branch unused.
                let chosen = match vc {
                    Val::B(h) => self.arena.as_bool(h),
                    _ => None,
                };
                let va = self.lower_maybe_dead(a, scope, chosen == Some(false));
                let vb = self.lower_maybe_dead(b, scope, chosen == Some(true));
                let cond = match vc {
                    Val::B(h) => h,
                    Val::Err => return Val::Err,
                    v => {
                        self.report(
                            err(
                                "pm::type-mismatch",
                                format!(
                                    "the condition of `if` must be true or false, but this is {}",
                                    v.kind()
                                ),
                            )
                            .at(c.span, v.kind())
                            .help("write a comparison, e.g. `if c1 > 0.5 { ... }`"),
                        );
                        return Val::Err;
                    }
                };
                match (va, vb) {
                    (Val::Err, _) | (_, Val::Err) => Val::Err,
                    (Val::F(x), Val::F(y)) => Val::F(self.arena.select(cond, x, y)),
                    (Val::B(x), Val::B(y)) => Val::B(self.arena.select(cond, x, y)),
                    (Val::F(_) | Val::B(_), Val::F(_) | Val::B(_)) => {
                        let x = self.to_f64(va, a.span);
                        let y = self.to_f64(vb, b.span);
                        Val::F(self.arena.select(cond, x, y))
                    }
                    (Val::T(x), Val::T(y)) => Val::T(self.arena.select(cond, x, y)),
                    (Val::V(x1, y1), Val::V(x2, y2)) => Val::V(
                        self.arena.select(cond, x1, x2),
                        self.arena.select(cond, y1, y2),
                    ),
                    (va, vb) => {
                        self.report(
                            err(
                                "pm::type-mismatch",
                                format!(
                                    "the branches of `if` differ: {} and {}",
                                    va.kind(),
                                    vb.kind()
                                ),
                            )
                            .at(b.span, vb.kind())
                            .also(a.span, va.kind())
                            .help("both branches must give the same kind of value"),
                        );
                        Val::Err
                    }
                }
            }
            ExprKind::Call(call) => self.call(call, scope),
        }
    }

    fn binary(&mut self, op: ast::BinOp, va: Val, vb: Val, a: &Expr, b: &Expr) -> Val {
        use ast::BinOp as A;
        if matches!(va, Val::Err) || matches!(vb, Val::Err) {
            return Val::Err;
        }
        let sym = op.symbol();
        // Points at the operand that does not fit (`left` or the right one), names the kind
        // of both, and says what would.
        let mismatch = |cx: &mut Self, left: bool, help: &str| {
            let (bad, bad_v, other, other_v) = if left {
                (a.span, va, b.span, vb)
            } else {
                (b.span, vb, a.span, va)
            };
            cx.report(
                err(
                    "pm::type-mismatch",
                    format!("`{sym}` cannot combine {} and {}", va.kind(), vb.kind()),
                )
                .at(bad, bad_v.kind())
                .also(other, other_v.kind())
                .help(help.to_string()),
            );
            Val::Err
        };
        let is_b = |v: Val| matches!(v, Val::B(_));
        let is_t = |v: Val| matches!(v, Val::T(_));
        let is_v = |v: Val| matches!(v, Val::V(..));
        let is_f = |v: Val| matches!(v, Val::F(_));
        // Booleans count as 0 and 1 in arithmetic, so `(cell.type == founder) * k` works.
        let num = |cx: &mut Self, v: Val| -> Option<Handle> {
            match v {
                Val::F(h) => Some(h),
                Val::B(h) => Some(cx.arena.unary(UnOp::BoolToF64, h)),
                _ => None,
            }
        };
        match op {
            A::Or | A::And => match (va, vb) {
                (Val::B(x), Val::B(y)) => {
                    let o = if op == A::Or { BinOp::Or } else { BinOp::And };
                    Val::B(self.arena.binary(o, x, y))
                }
                _ => mismatch(
                    self,
                    !is_b(va),
                    &format!(
                        "`{sym}` joins conditions; for a number, compare it, e.g. `c1 > 0.5 {sym} ...`"
                    ),
                ),
            },
            A::Eq | A::Ne => {
                let o = if op == A::Eq { BinOp::Eq } else { BinOp::Ne };
                match (va, vb) {
                    (Val::T(x), Val::T(y)) => Val::B(self.arena.binary(o, x, y)),
                    (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                        self,
                        !is_t(va),
                        "a cell type compares only with another cell type, e.g. `cell.type == founder`",
                    ),
                    (Val::V(..), _) | (_, Val::V(..)) => mismatch(
                        self,
                        is_v(va),
                        "compare vector components or norms, e.g. `norm(v) == 0`",
                    ),
                    _ => {
                        let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                        Val::B(self.arena.binary(o, x, y))
                    }
                }
            }
            A::Lt | A::Le | A::Gt | A::Ge => match (va, vb) {
                (Val::F(x), Val::F(y)) => {
                    let o = match op {
                        A::Lt => BinOp::Lt,
                        A::Le => BinOp::Le,
                        A::Gt => BinOp::Gt,
                        _ => BinOp::Ge,
                    };
                    Val::B(self.arena.binary(o, x, y))
                }
                _ => {
                    let help = if is_v(va) || is_v(vb) {
                        "ordering comparisons need two numbers: compare a component or the length, e.g. `norm(v) < 1`".to_string()
                    } else if is_t(va) || is_t(vb) {
                        "cell types have no order: compare them with `==` or `!=`".to_string()
                    } else {
                        format!(
                            "`{sym}` orders two numbers, and true and false have no order (a condition counts as 1 or 0 only in arithmetic, `==` and `!=`): compare the numbers themselves, or join conditions with `&&` or `||`"
                        )
                    };
                    mismatch(self, !is_f(va), &help)
                }
            },
            A::Add | A::Sub => {
                let o = if op == A::Add { BinOp::Add } else { BinOp::Sub };
                match (va, vb) {
                    (Val::V(x1, y1), Val::V(x2, y2)) => {
                        Val::V(self.arena.binary(o, x1, x2), self.arena.binary(o, y1, y2))
                    }
                    (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                        self,
                        is_t(va),
                        "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                    ),
                    (Val::V(..), _) | (_, Val::V(..)) => mismatch(
                        self,
                        is_v(va),
                        "a vector adds only to a vector: take a component (`.x`, `.y`) or the length `norm(...)` of the vector",
                    ),
                    _ => {
                        let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                        Val::F(self.arena.binary(o, x, y))
                    }
                }
            }
            A::Mul => match (va, vb) {
                (Val::T(_), _) | (_, Val::T(_)) => mismatch(
                    self,
                    is_t(va),
                    "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                ),
                (Val::V(..), Val::V(..)) => {
                    mismatch(self, false, "for the scalar product write `dot(u, v)`")
                }
                (Val::V(x, y), s) | (s, Val::V(x, y)) => {
                    let s = num(self, s).unwrap();
                    Val::V(
                        self.arena.binary(BinOp::Mul, s, x),
                        self.arena.binary(BinOp::Mul, s, y),
                    )
                }
                _ => {
                    let (x, y) = (num(self, va).unwrap(), num(self, vb).unwrap());
                    Val::F(self.arena.binary(BinOp::Mul, x, y))
                }
            },
            A::Div => {
                if is_t(va) {
                    return mismatch(
                        self,
                        true,
                        "a cell type is a label, not a number; compare it, e.g. `(cell.type == founder) * k`",
                    );
                }
                let d = match vb {
                    Val::F(_) | Val::B(_) => num(self, vb).unwrap(),
                    _ => {
                        return mismatch(
                            self,
                            false,
                            "divide by a number; for a vector take a component or `norm(...)`",
                        );
                    }
                };
                if self.arena.as_const(d) == Some(0.0) && self.dead == 0 {
                    let help = if matches!(b.kind, ExprKind::Number(_)) {
                        "divide by a number other than 0, or remove the division".to_string()
                    } else if let ExprKind::Name(id) = &b.kind {
                        format!(
                            "the param `{}` is 0: divide by a param that is not",
                            id.name
                        )
                    } else {
                        let text = self.text(b.span);
                        format!("`{text}` is 0 with the values of the params it uses; check them")
                    };
                    self.report(
                        err("pm::division-by-zero", "division by zero")
                            .at(b.span, "this is zero")
                            .help(help),
                    );
                    return Val::Err;
                }
                match va {
                    Val::V(x, y) => Val::V(
                        self.arena.binary(BinOp::Div, x, d),
                        self.arena.binary(BinOp::Div, y, d),
                    ),
                    _ => {
                        let x = num(self, va).unwrap();
                        Val::F(self.arena.binary(BinOp::Div, x, d))
                    }
                }
            }
            A::Pow => {
                let (Some(x), Some(y)) = (num(self, va), num(self, vb)) else {
                    let left = num(self, va).is_none();
                    return mismatch(
                        self,
                        left,
                        "`^` raises a number to a number; for a vector's length write `norm(v)`",
                    );
                };
                Val::F(self.power(x, y))
            }
        }
    }

    /// `hill(x, K, n)` = x^n / (K^n + x^n); with a small whole constant n the powers are
    /// products, as for `^`.
    fn hill(&mut self, x: Handle, k: Handle, n: Handle) -> Handle {
        match self.arena.as_const(n) {
            Some(v) if v.fract() == 0.0 && v.abs() <= 4.0 => {
                let xn = self.power(x, n);
                let kn = self.power(k, n);
                let den = self.arena.binary(BinOp::Add, kn, xn);
                self.arena.binary(BinOp::Div, xn, den)
            }
            _ => self.arena.hill(x, k, n),
        }
    }

    /// `x ^ n`: small whole exponents become products (exact, and as cheap as it gets).
    fn power(&mut self, x: Handle, y: Handle) -> Handle {
        let a = &mut self.arena;
        match a.as_const(y) {
            Some(n) if n.fract() == 0.0 && n.abs() <= 4.0 => {
                let k = n.abs() as u32;
                let p = match k {
                    0 => return a.constant(1.0),
                    1 => x,
                    2 => a.binary(BinOp::Mul, x, x),
                    3 => {
                        let sq = a.binary(BinOp::Mul, x, x);
                        a.binary(BinOp::Mul, sq, x)
                    }
                    _ => {
                        let sq = a.binary(BinOp::Mul, x, x);
                        a.binary(BinOp::Mul, sq, sq)
                    }
                };
                if n < 0.0 {
                    let one = a.constant(1.0);
                    a.binary(BinOp::Div, one, p)
                } else {
                    p
                }
            }
            _ => a.binary(BinOp::Pow, x, y),
        }
    }

    fn call(&mut self, call: &ast::Call, scope: Scope) -> Val {
        let f = call.name.name.as_str();
        if let Some(a) = call.args.iter().find(|a| a.name.is_some())
            && FUNCTIONS.contains(&f)
        {
            self.report(
                err(
                    "pm::unknown-argument",
                    format!("`{f}` takes its arguments by position"),
                )
                .at(a.span, "named argument")
                .help(format!("write `{f}(...)` without names")),
            );
            return Val::Err;
        }
        let arity = |n: usize| -> (usize, usize) { (n, n) };
        let (lo, hi) = match f {
            "exp" | "log" | "sqrt" | "sin" | "cos" | "tanh" | "abs" | "floor" | "norm" | "grad" => {
                arity(1)
            }
            "pow" | "dot" | "vec" => arity(2),
            "min" | "max" => (2, usize::MAX),
            "hill" => arity(3),
            "lognormal" | "normal" | "uniform" | "constant" => {
                self.report(
                    err("pm::misplaced", format!("`{f}(...)` is a distribution, drawn once per cell"))
                        .at(call.span, "not an expression")
                        .help(format!("sample it with `~`, e.g. `growth_rate ~ {f}(...)` in `cells` or `inside ~ {f}(...)` in a coefficient")),
                );
                return Val::Err;
            }
            "dirichlet" | "neumann" | "zero_flux" => {
                self.report(
                    err(
                        "pm::misplaced",
                        format!("`{f}(...)` is a boundary condition"),
                    )
                    .at(call.span, "not an expression")
                    .help(format!(
                        "write it as `boundary west = {f}(...)` in a species"
                    )),
                );
                return Val::Err;
            }
            _ => {
                let d = err("pm::unknown-function", format!("unknown function `{f}`"))
                    .at(call.name.span, "not a function")
                    .help_opt(suggest(f, FUNCTIONS, "the functions are"));
                self.report(d);
                return Val::Err;
            }
        };
        let n = call.args.len();
        if n < lo || n > hi {
            let want = if lo == hi {
                format!("{lo}")
            } else {
                format!("at least {lo}")
            };
            self.report(
                err(
                    "pm::wrong-arity",
                    format!(
                        "`{f}` takes {want} argument{}, but {n} {} given",
                        if lo == 1 && hi == 1 { "" } else { "s" },
                        if n == 1 { "is" } else { "are" }
                    ),
                )
                .at(call.span, "here")
                .help(signature(f)),
            );
            return Val::Err;
        }
        if f == "grad" {
            let arg = &call.args[0].value;
            let ExprKind::Name(id) = &arg.kind else {
                self.report(
                    err("pm::type-mismatch", "`grad` takes the name of a species")
                        .at(arg.span, "not a species name")
                        .help("e.g. `grad(c1)`"),
                );
                return Val::Err;
            };
            let Some(i) = self.species_names.iter().position(|s| *s == id.name) else {
                if self.shadowed.contains(&id.name) {
                    return Val::Err;
                }
                let refs: Vec<&str> = self.species_names.iter().map(String::as_str).collect();
                let d = err(
                    "pm::unknown-name",
                    format!("`grad` needs a species, and `{}` is not one", id.name),
                )
                .at(id.span, "not a species")
                .help_opt(suggest(&id.name, &refs, "the species are"));
                self.report(d);
                return Val::Err;
            };
            if scope != Scope::Cell {
                let hint = if scope == Scope::Node {
                    "reactions see the concentration at each grid node; gradients are cell averages, read in `rules`"
                } else {
                    "gradients are cell averages, read in `rules`"
                };
                return self.scope_error(
                    call.span,
                    &format!("the cell-averaged gradient `grad({})`", id.name),
                    scope,
                    hint,
                );
            }
            let x = self
                .arena
                .input(Input::Cell(CellRef::This, CellAttr::GradX(i as u32)));
            let y = self
                .arena
                .input(Input::Cell(CellRef::This, CellAttr::GradY(i as u32)));
            return Val::V(x, y);
        }
        let vals: Vec<Val> = call
            .args
            .iter()
            .map(|a| self.lower(&a.value, scope))
            .collect();
        if vals.iter().any(|v| matches!(v, Val::Err)) {
            return Val::Err;
        }
        let vectors = matches!(f, "norm" | "dot");
        let mut hs = Vec::new();
        for (v, arg) in vals.iter().zip(&call.args) {
            match (vectors, v) {
                (true, Val::V(..)) => {}
                (false, Val::F(h)) => hs.push(*h),
                (false, Val::B(h)) => hs.push(self.arena.unary(UnOp::BoolToF64, *h)),
                (want_vec, v) => {
                    self.report(
                        err(
                            "pm::type-mismatch",
                            format!(
                                "`{f}` expects {}, but this is {}",
                                if want_vec { "a vector" } else { "a number" },
                                v.kind()
                            ),
                        )
                        .at(arg.value.span, v.kind())
                        .help(signature(f)),
                    );
                    return Val::Err;
                }
            }
        }
        let a = &mut self.arena;
        let un = |a: &mut Arena, op| Val::F(a.unary(op, hs[0]));
        match f {
            "exp" => un(a, UnOp::Exp),
            "log" => un(a, UnOp::Log),
            "sqrt" => un(a, UnOp::Sqrt),
            "sin" => un(a, UnOp::Sin),
            "cos" => un(a, UnOp::Cos),
            "tanh" => un(a, UnOp::Tanh),
            "abs" => un(a, UnOp::Abs),
            "floor" => un(a, UnOp::Floor),
            "pow" => Val::F(self.power(hs[0], hs[1])),
            "min" | "max" => {
                let op = if f == "min" { BinOp::Min } else { BinOp::Max };
                let mut acc = hs[0];
                for &h in &hs[1..] {
                    acc = a.binary(op, acc, h);
                }
                Val::F(acc)
            }
            "hill" => Val::F(self.hill(hs[0], hs[1], hs[2])),
            "vec" => Val::V(hs[0], hs[1]),
            "norm" => {
                let Val::V(x, y) = vals[0] else {
                    unreachable!()
                };
                let xx = a.binary(BinOp::Mul, x, x);
                let yy = a.binary(BinOp::Mul, y, y);
                let s = a.binary(BinOp::Add, xx, yy);
                Val::F(a.unary(UnOp::Sqrt, s))
            }
            "dot" => {
                let (Val::V(x1, y1), Val::V(x2, y2)) = (vals[0], vals[1]) else {
                    unreachable!()
                };
                let xx = a.binary(BinOp::Mul, x1, x2);
                let yy = a.binary(BinOp::Mul, y1, y2);
                Val::F(a.binary(BinOp::Add, xx, yy))
            }
            _ => Val::Err,
        }
    }
}

/// Why an operation gives the non-finite `x`, and what to check.
fn nonfinite_help(e: &Expr, x: f64) -> String {
    match &e.kind {
        ExprKind::Call(c) if c.name.name == "log" => {
            "`log` of 0 is -inf and of a negative number NaN: check its argument".into()
        }
        ExprKind::Call(c) if c.name.name == "sqrt" => {
            "`sqrt` of a negative number is NaN: check its argument".into()
        }
        ExprKind::Call(c) if c.name.name == "pow" && x.is_nan() => {
            "a negative number to a fractional power is NaN".into()
        }
        ExprKind::Binary(ast::BinOp::Pow, ..) if x.is_nan() => {
            "a negative number to a fractional power is NaN".into()
        }
        _ if x.is_infinite() => {
            "the result is beyond the largest number (about 1.8e308), or a power of 0 with a negative exponent".into()
        }
        _ => "it has no value (as 0/0, inf - inf or 0 * inf): check the values it uses".into(),
    }
}

fn signature(f: &str) -> String {
    match f {
        "pow" => "`pow(base, exponent)` takes two numbers".into(),
        "min" | "max" => format!("`{f}(a, b, ...)` takes two or more numbers"),
        "hill" => "`hill(x, K, n)` = x^n / (K^n + x^n) takes three numbers".into(),
        "norm" => "`norm(v)` takes one vector".into(),
        "dot" => "`dot(u, v)` takes two vectors".into(),
        "vec" => "`vec(x, y)` takes two numbers".into(),
        "grad" => "`grad(species)` takes a species name, in a cell rule".into(),
        _ => format!("`{f}(x)` takes one number"),
    }
}

/// Resolved type of a handle, for callers outside the checker.
pub fn handle_ty(arena: &Arena, h: Handle) -> Ty {
    arena.ty(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEAD: &str =
        "time { dt = 0.001; end = 1 }\ndomain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\n";

    fn check_with(body: &str, overrides: &[(&str, f64)]) -> Checked {
        let src = format!("{HEAD}{body}\n");
        let opts = Options {
            overrides: overrides.iter().map(|&(n, v)| (n.to_string(), v)).collect(),
        };
        check_source(&src, Path::new("test.pm"), &opts)
    }

    fn check(body: &str) -> Checked {
        check_with(body, &[])
    }

    fn messages(c: &Checked) -> String {
        c.diagnostics
            .iter()
            .filter(|d| d.is_error())
            .map(|d| {
                format!(
                    "{}: {} ({})",
                    d.code,
                    d.message,
                    d.help.clone().unwrap_or_default()
                )
            })
            .collect::<Vec<_>>()
            .join("\n")
    }

    fn ok(body: &str) -> ModelIr {
        let c = check(body);
        assert!(!c.has_errors(), "{body}\n{}", messages(&c));
        c.ir.expect("a valid model has an IR")
    }

    fn fails(body: &str, code: &str, needle: &str) {
        let c = check(body);
        let text = messages(&c);
        assert!(c.has_errors(), "{body}: accepted");
        assert!(
            c.diagnostics
                .iter()
                .any(|d| d.code == code && format!("{} {:?}", d.message, d.help).contains(needle)),
            "{body}: no {code} with `{needle}` in\n{text}"
        );
    }

    #[test]
    fn the_implicit_cell_type_is_default_and_can_be_named() {
        let ir = ok("tissue { circle(radius: 1, vertices: 20) }\n\
                     species c { diffusivity = 1; reaction = (cell.type == default) * 2 }\n\
                     rules { type = if cell.area > 10 { default } else { cell.type } }");
        assert_eq!(ir.cell_types, vec!["default".to_string()]);
        // A model's own `default` wins over the implicit type's name.
        let ir = ok("param default = 3\nspecies c { diffusivity = 1; reaction = default }");
        assert_eq!(ir.params[0].value, 3.0);
        // With `cell types`, `default` is just another name.
        ok("cell types { default, other }\nrules { type = if t > 0.5 { other } else { default } }");
        fails(
            "cell types { a1 }\nrules { type = default }",
            "pm::unknown-name",
            "default",
        );
    }

    #[test]
    fn builtin_cell_attributes_are_declared_names() {
        fails("param growth_rate = 1", "pm::reserved-name", "growth_rate");
        fails("kinetic max_area = 1", "pm::reserved-name", "max_area");
        fails(
            "cell types { growth_rate }",
            "pm::reserved-name",
            "growth_rate",
        );
        // Redefining them in `cells` is what `cells` is for.
        ok("cells { growth_rate = 2; max_area ~ uniform(3, 4) }");
    }

    #[test]
    fn an_if_may_end_an_expression_but_is_parenthesised_in_the_middle() {
        ok("rules { growth_rate = 1 + if t > 0.5 { 1 } else { 2 } }");
        ok("rules { growth_rate = 2 * -if t > 0.5 { 1 } else { 2 } }");
        ok("rules { growth_rate = (if t > 0.5 { 1 } else { 2 }) * 2 }");
        ok("rules { acceleration = vec((if t > 0.5 { vec(1, 2) } else { vec(3, 4) }).y, 0) }");
        ok("rules { growth_rate = if t > 0.5 { 1 } else if t > 0.2 { 2 } else { 3 } }");
        ok("event e when (if t > 0.5 { true } else { false }) { remove cells }");
        fails(
            "rules { growth_rate = if t > 0.5 { 1 } else { 2 } + 1 }",
            "pm::syntax",
            "parentheses",
        );
        fails(
            "rules { growth_rate = 1 + if t > 0.5 { 1 } else { 2 } * 2 }",
            "pm::syntax",
            "parentheses",
        );
        fails(
            "event e at if pi > 3 { 1 } else { 2 } { remove cells }",
            "pm::syntax",
            "time of an event",
        );
        fails(
            "rules { growth_rate = if if t > 1 { true } else { false } { 1 } else { 2 } }",
            "pm::syntax",
            "condition of an `if`",
        );
    }

    #[test]
    fn a_semicolon_may_follow_every_top_level_item() {
        let src = "model m;\nparam T = 1;\ntime { dt = 0.001; end = T };\n\
                   domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 };\n\
                   tissue { circle(radius: 1, vertices: 20) };\ncell types { a1, b1 };\n\
                   cells { motility = 1 };\nkinetic k = 1;\nkinetic q { inside = 1 };\n\
                   species c { diffusivity = 1 };\nrules { growth_rate = 1 };\n\
                   contact { adhesion = 1 };\nmechanics { damping = 10 };\n\
                   numerics { diffusion = lod };\nevent e at 0.5 { remove cells };\n\
                   output { every = 100 };\n";
        let c = check_source(src, Path::new("m.pm"), &Options::default());
        assert!(!c.has_errors(), "{}", messages(&c));
        let c = check_source(
            "model m;;\ntime { dt = 1; end = 1 }",
            Path::new("m.pm"),
            &Options::default(),
        );
        assert!(c.has_errors(), "two `;` in a row are still a syntax error");
    }

    #[test]
    fn output_every_alone_divides_the_steps() {
        let ir = ok("output { every = 250 }");
        assert_eq!((ir.time.frames, ir.time.every), (4, 250));
        fails("output { every = 300 }", "pm::conflict", "every = 250");
        fails("output { every = 2000 }", "pm::conflict", "more than");
    }

    #[test]
    fn a_diffusivity_is_never_negative() {
        ok("species c { diffusivity { inside ~ constant(0); outside = 0 } }");
        for d in [
            "diffusivity = -1",
            "diffusivity { inside = -1; outside = 1 }",
            "diffusivity { inside ~ constant(-1); outside = 1 }",
            "diffusivity { inside ~ constant(value: -2 * pi); outside = 1 }",
            "diffusivity { inside ~ uniform(-1, 1); outside = 1 }",
            "diffusivity { inside = 1; outside = -1 }",
        ] {
            fails(
                &format!("species c {{ {d} }}"),
                "pm::out-of-range",
                "negative",
            );
        }
    }

    #[test]
    fn non_finite_constants_are_reported_where_they_arise() {
        fails(
            "species c { diffusivity = 1; reaction = c * log(0) }",
            "pm::not-finite",
            "`log(0)` is -inf",
        );
        fails(
            "species c { diffusivity = 1; reaction = c * sqrt(-1) }",
            "pm::not-finite",
            "`sqrt(-1)` is NaN",
        );
        fails(
            "species c { diffusivity = 1; initial = x * (1e308 * 10) }",
            "pm::not-finite",
            "is inf",
        );
        fails(
            "param P = 0\nrules { growth_rate = P ^ -1 }",
            "pm::not-finite",
            "inf",
        );
        // Only once, at the innermost part: not again for what is made of it.
        let c = check("param K = 2 * log(0) + 1");
        let n = c.diagnostics.iter().filter(|d| d.is_error()).count();
        assert_eq!(n, 1, "{}", messages(&c));
        // A part that a constant condition leaves unused is no mistake.
        ok("param P = 0\nspecies c { diffusivity = 1; reaction = if P > 0 { log(P) } else { 0 } }");
        ok("param P = 0\nrules { growth_rate = if P != 0 { 1 / P } else { 1 } }");
        ok("param P = 0\nevent e when P > 0 && log(P) > 1 { remove cells }");
        // Run-time values are not folded, so `log(c)` is no mistake.
        ok("species c { diffusivity = 1; reaction = log(c) }");
    }

    #[test]
    fn set_still_checks_the_definition() {
        let c = check_with("param T = foo", &[("T", 2.0)]);
        assert!(c.has_errors());
        assert!(
            messages(&c).contains("unknown name `foo`"),
            "{}",
            messages(&c)
        );
        let c = check_with("param T = 1\nparam U = 2 * T", &[("T", 5.0)]);
        assert!(!c.has_errors(), "{}", messages(&c));
        let ir = c.ir.unwrap();
        assert_eq!((ir.params[0].value, ir.params[1].value), (5.0, 10.0));
    }

    #[test]
    fn generated_tissues_are_checked_against_the_domain() {
        let ir = ok("tissue { circle(radius: 1, vertices: 20, x: 3, y: -4) }");
        assert_eq!(
            ir.tissue,
            Tissue::Circle {
                radius: 1.0,
                vertices: 20,
                x: 3.0,
                y: -4.0
            }
        );
        ok("tissue { circle(radius: 5, vertices: 20) }");
        fails(
            "tissue { circle(radius: 1, vertices: 20, y: 4.5) }",
            "pm::tissue-outside",
            "x: 0, y: 0",
        );
        fails(
            "tissue { circle(radius: 6, vertices: 20) }",
            "pm::tissue-outside",
            "larger",
        );
        // 5 x 5 hexagons of size 1: x +- 5.5 sqrt(3) / 2 = 4.76, y +- 16 / 4 = 4.
        let ir = ok("tissue { hexagonal(rows: 5, cols: 5, size: 1) }");
        assert!(matches!(
            ir.tissue,
            Tissue::Hexagonal {
                rows: 5,
                cols: 5,
                x: 0.0,
                y: 0.0,
                ..
            }
        ));
        ok("tissue { hexagonal(rows: 2, cols: 2, size: 1, x: 2.5, y: -3) }");
        fails(
            "tissue { hexagonal(rows: 7, cols: 5, size: 1) }",
            "pm::tissue-outside",
            "sheet",
        );
        fails(
            "tissue { hexagonal(rows: 2, cols: 2, size: 1, x: 4) }",
            "pm::tissue-outside",
            "centred at (4, 0)",
        );
    }

    #[test]
    fn mechanics_lengths_and_the_shape_factor_must_be_positive() {
        for name in [
            "edge_thickness",
            "softening_zone",
            "max_edge_length",
            "min_edge_length",
            "shape_factor",
        ] {
            fails(
                &format!("mechanics {{ {name} = 0 }}"),
                "pm::out-of-range",
                "positive",
            );
        }
        // Zero is a valid value of the others.
        ok("mechanics { hardening_zone = 0; damping = 0; min_area = 0; adhesion = 0 }");
        // A close typo gets a did-you-mean, although there are many settings.
        fails(
            "mechanics { edge_thicknes = 1 }",
            "pm::unknown-setting",
            "edge_thickness",
        );
        fails(
            "mechanics { dampign = 1 }",
            "pm::unknown-setting",
            "damping",
        );
        // Nothing close: the 12 closest of the many settings are listed.
        fails(
            "mechanics { stiff = 1 }",
            "pm::unknown-setting",
            "12 closest",
        );
    }

    #[test]
    fn a_normal_with_one_bound_has_its_mean_on_the_kept_side() {
        ok("cells { motility ~ normal(mean: 1, sd: 0.3, min: 0) }");
        ok("cells { motility ~ normal(mean: 1, sd: 0.3, max: 1) }");
        fails(
            "cells { motility ~ normal(mean: 1, sd: 0.3, min: 2) }",
            "pm::out-of-range",
            "above the mean",
        );
        fails(
            "cells { motility ~ normal(1, 0.3, max: 0.5) }",
            "pm::out-of-range",
            "below the mean",
        );
    }

    #[test]
    fn a_duplicate_event_is_checked_too() {
        let c = check("param K = 1\nevent e at 0.1 { set K = 2 }\nevent e at -1 { set K = nope }");
        let text = messages(&c);
        for needle in ["two events", "negative time", "unknown name `nope`"] {
            assert!(text.contains(needle), "no `{needle}` in\n{text}");
        }
    }

    #[test]
    fn hints_fit_the_scope() {
        fails(
            "species c1 { diffusivity = 1; reaction = cell.c1 }",
            "pm::unknown-name",
            "in a reaction, `c1` alone is its concentration",
        );
        fails(
            "species c1 { diffusivity = 1 }\nrules { growth_rate = cell.c1 }",
            "pm::unknown-name",
            "in a cell rule, write `c1` alone",
        );
        fails(
            "species c1 { diffusivity = 1 }\nrules { growth_rate = (c1 > 1) < (t > 1) }",
            "pm::type-mismatch",
            "have no order",
        );
    }

    #[test]
    fn spans_leave_out_trailing_comments() {
        let src = format!(
            "{HEAD}kinetic k {{ inside = cell.area }}   // per cell\nkinetic q = 1 /* one */\n"
        );
        let c = check_source(&src, Path::new("m.pm"), &Options::default());
        assert!(!c.has_errors(), "{}", messages(&c));
        let ir = c.ir.unwrap();
        let text = |s: Span| &src[s.start..s.end];
        assert_eq!(
            text(ir.kinetics[0].span),
            "kinetic k { inside = cell.area }"
        );
        assert_eq!(text(ir.kinetics[1].span), "kinetic q = 1");
    }

    #[test]
    fn the_ir_dump_shows_the_idw_radius() {
        let ir = ok("numerics { idw_radius = 7 }");
        assert!(crate::ir::dump::dump(&ir).contains("idw_radius=7.0"));
        let ir = ok("");
        assert!(crate::ir::dump::dump(&ir).contains("idw_radius=default"));
    }

    #[test]
    fn numbers_are_shown_short_and_counted_in_words() {
        assert_eq!(short(3.0 * 0.3), "0.9");
        assert_eq!(short(0.8999999999999999), "0.9");
        assert_eq!(short(1000.2500000000001), "1000.25");
        assert_eq!(short(1234567.8901), "1234567.8901");
        assert_eq!(short(1e-4), "0.0001");
        assert_eq!(short(-2.5), "-2.5");
        assert_eq!(plural(1, "frame"), "1 frame");
        assert_eq!(plural(3, "frame"), "3 frames");
        assert_eq!(plural("33.3", "spacing"), "33.3 spacings");
        assert_eq!(nearest_divisor(1000, 300), 250);
        assert_eq!(nearest_divisor(1000, 3000), 1000);
        assert_eq!(nearest_divisor(7, 3), 1);
        // The end hint shows the multiple of dt in short.
        let c = check_source(
            "time { dt = 0.3; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\n",
            Path::new("m.pm"),
            &Options::default(),
        );
        assert!(
            messages(&c).contains("use `end = 0.9` or `steps = 3`"),
            "{}",
            messages(&c)
        );
        let c = check_source(
            "time { dt = 0.3; steps = 3 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\nevent e at 2 { remove cells }\n",
            Path::new("m.pm"),
            &Options::default(),
        );
        let warning = &c.diagnostics[0].message;
        assert!(warning.contains("(t = 0.9)"), "{warning}");
    }
}
