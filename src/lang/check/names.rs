//! Names: the built-in ones, the model's declarations, and a cell's attributes, each in the
//! scopes where it has a value.

use super::state::{Checker, NameKind, Scope, Val, did_you_mean, err, suggest};
use crate::ir::expr::{CellAttr, CellRef, Input};
use crate::lang::ast::{Ident, Span};

/// among the model's cell attributes).
pub(super) const DEFAULT_CELL_ATTRS: &[&str] = &["growth_rate", "max_area"];

/// The name of the one cell type of a model without `cell types`.
pub const DEFAULT_CELL_TYPE: &str = "default";

/// The per-cell attributes every cell has, besides those of the `cells` block.
pub(super) const BUILTIN_CELL_ATTRS: &[&str] = &[
    "area",
    "perimeter",
    "type",
    "index",
    "age",
    "centroid",
    "phase",
    "target_area",
];

pub(super) const FUNCTIONS: &[&str] = &[
    "exp", "log", "sqrt", "sin", "cos", "tanh", "abs", "floor", "pow", "min", "max", "hill",
    "norm", "dot", "vec", "grad",
];

pub(super) const RESERVED: &[&str] = &[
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

impl Checker<'_> {
    pub(super) fn scope_error(&mut self, span: Span, what: &str, scope: Scope, hint: &str) -> Val {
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

    pub(super) fn name(&mut self, id: &Ident, scope: Scope) -> Val {
        if let Some(v) = self.builtin_name(id, scope) {
            return v;
        }
        let n = id.name.as_str();
        match self.names.get(n).map(|x| x.0) {
            Some(NameKind::Param(i)) => self.param_value(id, i, scope),
            Some(NameKind::CellType(i)) => Val::T(self.arena.constant(i as f64)),
            Some(NameKind::Species(i)) => self.species_value(id, i, scope),
            Some(NameKind::Kinetic(i)) => self.kinetic_value(id, i, scope),
            Some(NameKind::State(i)) => self.state_value(id, i, scope),
            Some(NameKind::CellAttr(_)) => {
                self.report(
                    err("pm::unknown-name", format!("`{n}` is a cell attribute"))
                        .at(id.span, "needs its cell")
                        .help(format!("write `cell.{n}`")),
                );
                Val::Err
            }
            None => self.undeclared_name(id, scope),
        }
    }

    /// The built-in names (`pi`, `t`, `x`, `inside`, `cell_count`, ...), each where it has a
    /// value; `None` for any other name.
    fn builtin_name(&mut self, id: &Ident, scope: Scope) -> Option<Val> {
        let n = id.name.as_str();
        let a = &mut self.arena;
        match n {
            "pi" => Some(Val::F(a.constant(std::f64::consts::PI))),
            "true" => Some(Val::B(a.boolean(true))),
            "false" => Some(Val::B(a.boolean(false))),
            "t" => Some(match scope {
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
            }),
            "x" | "y" => Some(match scope {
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
            }),
            "inside" => Some(match scope {
                Scope::Node | Scope::Initial => Val::B(a.input(Input::Inside)),
                _ => self.scope_error(
                    id.span,
                    "`inside`",
                    scope,
                    "`inside` tells whether a grid node lies in a cell",
                ),
            }),
            "cell_count" => Some(match scope {
                Scope::Global | Scope::Cell => Val::F(a.input(Input::CellCount)),
                _ => self.scope_error(
                    id.span,
                    "`cell_count`",
                    scope,
                    "the cell count is known in events and cell rules",
                ),
            }),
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
                Some(Val::Err)
            }
            _ => None,
        }
    }

    /// A param: its value, or an input when an event changes it.
    fn param_value(&mut self, id: &Ident, i: usize, scope: Scope) -> Val {
        let n = id.name.as_str();
        if i >= self.params_ready {
            self.report(
                err(
                    "pm::used-before-defined",
                    format!("param `{n}` is used before its definition"),
                )
                .at(id.span, "not yet defined")
                .also(self.params[i].span, "defined here")
                .help("params may use only the params above them: move this one further down"),
            );
            return Val::Err;
        }
        let p = &self.params[i];
        if p.mutable {
            if scope == Scope::Const {
                self.report(
                    err(
                        "pm::not-constant",
                        format!("param `{n}` is changed by an event, so it is not a constant here"),
                    )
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

    /// A species alone: its concentration at the node, or the cell's average.
    fn species_value(&mut self, id: &Ident, i: usize, scope: Scope) -> Val {
        let n = id.name.as_str();
        match scope {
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
        }
    }

    /// A kinetic coefficient alone: a number when it is uniform, the cell's expression in a
    /// cell rule, else its value at the node or in the cell.
    fn kinetic_value(&mut self, id: &Ident, i: usize, scope: Scope) -> Val {
        let n = id.name.as_str();
        if matches!(scope, Scope::Node | Scope::Cell)
            && self.kinetic_uniform.get(i).copied().flatten().is_some()
        {
            return Val::F(self.arena.constant(self.kinetic_uniform[i].unwrap()));
        }
        if scope == Scope::Cell && self.kinetic_expr.get(i).copied().flatten().is_some() {
            return Val::F(self.kinetic_expr[i].unwrap());
        }
        match scope {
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
        }
    }

    /// A cell state alone: the cell's own value in the cell rule scope (rules, rates,
    /// exchanges, removal conditions); elsewhere it needs its cell.
    fn state_value(&mut self, id: &Ident, i: usize, scope: Scope) -> Val {
        let n = id.name.as_str();
        match scope {
            Scope::Cell => self.state_input(CellRef::This, i, id.span),
            Scope::Pair => self.scope_error(
                id.span,
                &format!("the state `{n}`"),
                scope,
                &format!("write `a.{n}` or `b.{n}`"),
            ),
            Scope::Node | Scope::Initial | Scope::CellAttrs => self.scope_error(
                id.span,
                &format!("the state `{n}` alone"),
                scope,
                &format!("write `cell.{n}`, the value of the cell there"),
            ),
            _ => self.scope_error(
                id.span,
                &format!("the state `{n}`"),
                scope,
                "states are values of each cell: read them in cell rules, reactions and contact rules",
            ),
        }
    }

    /// The input of state `i` of cell `who`, unless states have no value where it is read
    /// (a state's own initial value).
    pub(super) fn state_input(&mut self, who: CellRef, i: usize, span: Span) -> Val {
        if self.no_states {
            let n = self.state_names[i].clone();
            self.report(
                err(
                    "pm::wrong-scope",
                    format!("the state `{n}` has no value yet in a state's initial value"),
                )
                .at(span, "not available here")
                .help("an initial value may read the cell's attributes, position and area, and params"),
            );
            return Val::Err;
        }
        Val::F(
            self.arena
                .input(Input::Cell(who, CellAttr::State(i as u32))),
        )
    }

    /// A name the model does not declare: already reported, a cell attribute without its
    /// cell, or unknown (with the closest declared name).
    fn undeclared_name(&mut self, id: &Ident, scope: Scope) -> Val {
        let n = id.name.as_str();
        if self.shadowed.iter().any(|s| s == n) {
            return Val::Err;
        }
        if self.cell_attr_names.iter().any(|a| a == n) || BUILTIN_CELL_ATTRS.contains(&n) {
            let who = if scope == Scope::Pair { "a" } else { "cell" };
            self.report(
                err("pm::unknown-name", format!("`{n}` is a cell attribute"))
                    .at(id.span, "needs its cell")
                    .help(format!("write `{who}.{n}`")),
            );
            return Val::Err;
        }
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
                    Some(NameKind::State(_)) => "state ",
                    _ => "",
                };
                Some(format!("did you mean the {what}`{c}`?"))
            }
            None if FUNCTIONS.contains(&n) => {
                Some(format!("`{n}` is a function: call it as `{n}(...)`"))
            }
            None => {
                Some("declare it first (`param`, `species`, `kinetic`, or in `cell types`)".into())
            }
        };
        self.report(
            err("pm::unknown-name", format!("unknown name `{n}`"))
                .at(id.span, "not declared")
                .help_opt(help),
        );
        Val::Err
    }

    pub(super) fn cell_attr(&mut self, who: CellRef, field: &Ident, scope: Scope) -> Val {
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
                } else if let Some(i) = self.state_names.iter().position(|n| n == f) {
                    self.state_input(who, i, field.span)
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
                    cands.extend(self.state_names.iter().map(String::as_str));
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
}
