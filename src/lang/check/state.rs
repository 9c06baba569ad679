//! The checker's state, and the small types and helpers that every pass shares.

use crate::ir::expr::{Arena, Handle};
use crate::ir::model::Param;
use crate::lang::ast::Span;
use crate::lang::diagnostics::{self, Diagnostic};
use std::collections::HashMap;
use std::path::Path;

/// Where an expression is evaluated, which decides the names it may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Scope {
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
    pub(super) fn describe(self) -> &'static str {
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
pub(super) enum Val {
    F(Handle),
    V(Handle, Handle),
    B(Handle),
    T(Handle),
    /// Already reported: suppresses follow-on errors.
    Err,
}

impl Val {
    pub(super) fn kind(&self) -> &'static str {
        match self {
            Val::F(_) => "a number",
            Val::V(..) => "a vector",
            Val::B(_) => "a condition (true or false)",
            Val::T(_) => "a cell type",
            Val::Err => "an invalid value",
        }
    }
}

/// What a declared name is, with its index among its kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum NameKind {
    Param(usize),
    Species(usize),
    Kinetic(usize),
    CellType(usize),
    CellAttr(usize),
    State(usize),
}

/// One model's check: the names declared so far, the arena the expressions are lowered
/// into, and every diagnostic.
pub(super) struct Checker<'a> {
    pub(super) file: &'a Path,
    /// `--set NAME=VALUE` from the command line.
    pub(super) overrides: &'a [(String, f64)],
    pub(super) source: &'a str,
    /// Where "the model has no `time` block" points: the model's name, or the file's start.
    pub(super) model_span: Span,
    /// Names that an unknown block seems to declare (`specie c1 { ... }`): already reported
    /// with the block, so their uses are not reported again as unknown.
    pub(super) shadowed: Vec<String>,
    /// The keys that the last `settings` call suggested for unknown ones (`ends` -> `end`):
    /// a missing `end` is then not reported again.
    pub(super) suggested: Vec<String>,
    pub(super) diags: Vec<Diagnostic>,
    pub(super) arena: Arena,
    pub(super) names: HashMap<String, (NameKind, Span)>,
    pub(super) params: Vec<Param>,
    /// Params defined so far (params may only use earlier ones).
    pub(super) params_ready: usize,
    pub(super) species_names: Vec<String>,
    pub(super) kinetic_names: Vec<String>,
    /// The value of each kinetic coefficient that is the same inside and outside cells.
    pub(super) kinetic_uniform: Vec<Option<f64>>,
    /// Per kinetic coefficient given by an expression: that expression (cell scope), which a
    /// cell rule reading the coefficient evaluates in place (no step's lag behind the cell).
    pub(super) kinetic_expr: Vec<Option<Handle>>,
    pub(super) cell_types: Vec<String>,
    /// The colour each cell type names for pictures (`None`: the palette's).
    pub(super) cell_type_colours: Vec<Option<[u8; 3]>>,
    pub(super) cell_attr_names: Vec<String>,
    pub(super) state_names: Vec<String>,
    /// While lowering a state's initial value: states have no value yet.
    pub(super) no_states: bool,
    /// How many lowered subexpressions have folded to a constant that is not finite: a value
    /// built from one that is already counted is not reported again.
    pub(super) nonfinite: usize,
    /// Above 0 while lowering a part that a constant condition leaves unused.
    pub(super) dead: usize,
}

pub(super) fn err(code: &'static str, msg: impl Into<String>) -> Diagnostic {
    Diagnostic::error(code, msg)
}

/// The closest candidate to a likely typo; a candidate that differs only in case wins (`k`
/// for `K`), since short names are otherwise all "close" to each other.
pub(super) fn did_you_mean<'c>(
    name: &str,
    candidates: impl IntoIterator<Item = &'c str>,
) -> Option<&'c str> {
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
pub(super) fn suggest(name: &str, candidates: &[&str], what: &str) -> Option<String> {
    match did_you_mean(name, candidates.iter().copied()) {
        Some(c) => Some(format!("did you mean `{c}`?")),
        None => diagnostics::suggest(name, candidates, what),
    }
}

impl<'a> Checker<'a> {
    pub(super) fn new(file: &'a Path, overrides: &'a [(String, f64)], source: &'a str) -> Self {
        Checker {
            file,
            overrides,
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
            cell_type_colours: Vec::new(),
            cell_attr_names: Vec::new(),
            state_names: Vec::new(),
            no_states: false,
            nonfinite: 0,
            dead: 0,
        }
    }

    pub(super) fn report(&mut self, d: Diagnostic) {
        self.diags.push(d);
    }

    /// The source text of a span, with its parentheses and outer spaces taken off.
    pub(super) fn text(&self, span: Span) -> &'a str {
        let t = self.source.get(span.start..span.end).unwrap_or("").trim();
        match t.strip_prefix('(').and_then(|t| t.strip_suffix(')')) {
            Some(inner) if !inner.contains([')', '(']) => inner.trim(),
            _ => t,
        }
    }
}
