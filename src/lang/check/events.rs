//! `event` blocks: a time or a condition, and the actions it triggers.

use super::state::{Checker, Scope, err, suggest};
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind, Span};
use crate::lang::diagnostics::Diagnostic;
use crate::text::short;
use std::collections::HashMap;

impl Checker<'_> {
    pub(super) fn events(&mut self, m: &ast::Model, time: Option<&Time>) -> Vec<Event> {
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
                    ast::Action::SetState { state, value, .. } => {
                        let Some(i) = self.state_names.iter().position(|n| *n == state.name) else {
                            let refs: Vec<&str> =
                                self.state_names.iter().map(String::as_str).collect();
                            let d = err(
                                "pm::unknown-name",
                                format!(
                                    "`set cell.{}` needs a state, and `{}` is not one",
                                    state.name, state.name
                                ),
                            )
                            .at(state.span, "not a state")
                            .help_opt(
                                suggest(&state.name, &refs, "the states are").or(Some(
                                    "declare it with `state NAME { ... }`; attributes drawn at birth cannot be set".into(),
                                )),
                            );
                            self.report(d);
                            continue;
                        };
                        let v = self.scalar(value, Scope::Cell);
                        acts.push(Action::SetState {
                            state: i as u32,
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
}
