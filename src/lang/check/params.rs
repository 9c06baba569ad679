//! `param` lines: declared with the other names, overridden by `--set`, and evaluated in
//! order (a param may use only those above it).

use super::state::{Checker, NameKind, err, suggest};
use crate::ir::model::Param;
use crate::lang::ast::{self, ItemKind};
use crate::lang::diagnostics;

impl Checker<'_> {
    /// Declares every param; those that an event's `set` changes are mutable.
    pub(super) fn declare_params(&mut self, m: &ast::Model) {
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
    }

    pub(super) fn mutable_params(&self, m: &ast::Model) -> Vec<String> {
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

    pub(super) fn check_overrides(&mut self) {
        let names: Vec<String> = self.params.iter().map(|p| p.name.clone()).collect();
        for (n, v) in self.overrides {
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

    /// Evaluates the params in order, each replaced by its `--set` if there is one.
    pub(super) fn define_params(&mut self, m: &ast::Model) {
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
                let set = self.overrides.iter().rev().find(|(n, _)| *n == name.name);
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
    }
}
