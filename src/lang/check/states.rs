//! `state` blocks: per-cell quantities with a time derivative (gene networks, clocks,
//! memory), their initial values, what daughters get, and the fluxes they exchange with the
//! grid; and the Jacobian of the whole system, which the stiff integrator and `check` use.

use super::state::{Checker, Scope, err, suggest};
use crate::ir::deriv::derivative_or_zero;
use crate::ir::expr::{BinOp, CellAttr, CellRef, Handle, Input};
use crate::ir::model::*;
use crate::lang::ast::{self, AttrValue, ItemKind, Setting, StateItem};
use std::collections::HashMap;

const SETTINGS: &[&str] = &["initial", "rate", "division"];

impl Checker<'_> {
    /// Every `state` block, in order, and the system's Jacobian.
    pub(super) fn states(&mut self, m: &ast::Model) -> (Vec<CellState>, CellJacobian) {
        let mut states = Vec::new();
        for item in &m.items {
            if let ItemKind::State { name, items } = &item.kind
                && self.state_names.get(states.len()) == Some(&name.name)
            {
                let s = self.state(name, items, item.span);
                states.push(s);
            }
        }
        let jacobian = self.cell_jacobian(&states);
        (states, jacobian)
    }

    fn state(&mut self, name: &ast::Ident, items: &[StateItem], span: ast::Span) -> CellState {
        let mut given: HashMap<&str, &ast::AttrDef> = HashMap::new();
        let mut exchanges: Vec<Exchange> = Vec::new();
        let mut exchanged: HashMap<u32, ast::Span> = HashMap::new();
        for it in items {
            match it {
                StateItem::Setting(def) => {
                    let key = def.name.name.as_str();
                    if !SETTINGS.contains(&key) {
                        let d = err(
                            "pm::unknown-setting",
                            format!("`{key}` is not a setting of a state"),
                        )
                        .at(def.name.span, "unknown setting")
                        .help_opt(suggest(
                            key,
                            &["initial", "rate", "division", "exchange"],
                            "the settings of a state are",
                        ));
                        self.report(d);
                    } else if let Some(first) = given.get(key) {
                        let first = first.name.span;
                        self.report(
                            err(
                                "pm::duplicate-setting",
                                format!("`{key}` is given twice in state `{}`", name.name),
                            )
                            .at(def.name.span, "given again here")
                            .also(first, "first given here")
                            .help("keep one of them"),
                        );
                    } else {
                        given.insert(key, def);
                    }
                }
                StateItem::Exchange {
                    species,
                    flux,
                    span,
                } => {
                    let Some(s) = self.species_names.iter().position(|n| *n == species.name) else {
                        let refs: Vec<&str> =
                            self.species_names.iter().map(String::as_str).collect();
                        let help = suggest(&species.name, &refs, "the species are").or(Some(
                            "a state exchanges amount with a declared species".into(),
                        ));
                        self.report(
                            err(
                                "pm::unknown-name",
                                format!(
                                    "`exchange` needs a species, and `{}` is not one",
                                    species.name
                                ),
                            )
                            .at(species.span, "not a species")
                            .help_opt(help),
                        );
                        continue;
                    };
                    let s = s as u32;
                    if let Some(first) = exchanged.get(&s) {
                        let first = *first;
                        self.report(
                            err(
                                "pm::duplicate-setting",
                                format!(
                                    "state `{}` exchanges with `{}` twice",
                                    name.name, species.name
                                ),
                            )
                            .at(species.span, "again here")
                            .also(first, "first here")
                            .help("add the two fluxes into one `exchange` line"),
                        );
                        continue;
                    }
                    exchanged.insert(s, species.span);
                    let flux = self.scalar(flux, Scope::Cell);
                    exchanges.push(Exchange {
                        species: s,
                        flux,
                        span: *span,
                    });
                }
            }
        }
        let initial = match given.get("initial") {
            Some(def) => self.state_initial(def),
            None => CellValue::Sampled(Distribution::Constant(0.0)),
        };
        let rate = match given.get("rate") {
            Some(def) => match &def.value {
                AttrValue::Assigned(e) => self.scalar(e, Scope::Cell),
                AttrValue::Sampled(call) => {
                    self.report(
                        err("pm::misplaced", "a rate is an expression, not a draw")
                            .at(call.span, "a distribution")
                            .help(format!(
                                "write `rate = ...`, the time derivative of `{}`",
                                name.name
                            )),
                    );
                    self.arena.constant(0.0)
                }
            },
            None => self.arena.constant(0.0),
        };
        let division = match given.get("division") {
            Some(def) => match &def.value {
                AttrValue::Assigned(e) => {
                    let s = Setting {
                        key: def.name.clone(),
                        value: e.clone(),
                        span: def.span,
                    };
                    self.enum_setting(Some(&&s), Division::CHOICES, Division::Copy)
                }
                AttrValue::Sampled(call) => {
                    self.report(
                        err(
                            "pm::bad-choice",
                            "`division` is `copy` or `split`, not a draw",
                        )
                        .at(call.span, "a distribution")
                        .help("allowed: copy, split"),
                    );
                    Division::Copy
                }
            },
            None => Division::Copy,
        };
        let net_rate = self.net_rate(rate, division, &exchanges);
        CellState {
            name: name.name.clone(),
            initial,
            rate,
            net_rate,
            division,
            exchanges,
            span,
        }
    }

    /// `initial = constant`, `initial ~ distribution`, or an expression of the cell's
    /// attributes (not of states, which have no value yet).
    fn state_initial(&mut self, def: &ast::AttrDef) -> CellValue {
        match &def.value {
            AttrValue::Sampled(call) => CellValue::Sampled(
                self.distribution(call, false)
                    .unwrap_or(Distribution::Constant(0.0)),
            ),
            AttrValue::Assigned(e) if self.is_constant(e) => CellValue::Sampled(
                Distribution::Constant(self.const_expr(e, "an initial value").unwrap_or(0.0)),
            ),
            AttrValue::Assigned(e) => {
                self.no_states = true;
                let h = self.scalar(e, Scope::CellAttrs);
                self.no_states = false;
                CellValue::Expr(h)
            }
        }
    }

    /// What the integrator follows: the rate less the exchanged fluxes, per unit area for a
    /// concentration (its amount is the value times the area).
    fn net_rate(&mut self, rate: Handle, division: Division, exchanges: &[Exchange]) -> Handle {
        let a = &mut self.arena;
        let mut net = rate;
        for e in exchanges {
            let out = match division {
                Division::Split => e.flux,
                Division::Copy => {
                    let area = a.input(Input::Cell(CellRef::This, CellAttr::Area));
                    a.binary(BinOp::Div, e.flux, area)
                }
            };
            net = a.binary(BinOp::Sub, net, out);
        }
        net
    }

    /// d (net rates, then fluxes) / d (states, t), lowered into the arena.
    fn cell_jacobian(&mut self, states: &[CellState]) -> CellJacobian {
        let rows: Vec<Handle> = states
            .iter()
            .map(|s| s.net_rate)
            .chain(
                states
                    .iter()
                    .flat_map(|s| s.exchanges.iter().map(|e| e.flux)),
            )
            .collect();
        let mut d_states = Vec::with_capacity(rows.len() * states.len());
        let mut d_time = Vec::with_capacity(rows.len());
        for &r in &rows {
            for j in 0..states.len() {
                let var = Input::Cell(CellRef::This, CellAttr::State(j as u32));
                d_states.push(derivative_or_zero(&mut self.arena, r, var));
            }
            d_time.push(derivative_or_zero(&mut self.arena, r, Input::Time));
        }
        CellJacobian { d_states, d_time }
    }
}
