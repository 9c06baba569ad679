//! What every block of settings shares: known and repeated keys, constant values, positive
//! and whole numbers, choices, and the arguments of a call by name or position.

use super::state::{Checker, did_you_mean, err, suggest};
use crate::lang::ast::{self, ExprKind, Setting, Span};
use crate::lang::diagnostics::Diagnostic;
use crate::text::short;
use std::collections::HashMap;

impl Checker<'_> {
    /// Checks a block's keys against the allowed ones; reports unknown and repeated keys.
    pub(super) fn settings<'s>(
        &mut self,
        settings: &'s [Setting],
        allowed: &[&str],
        block: &str,
    ) -> HashMap<String, &'s Setting> {
        self.settings_also(settings, allowed, &[], block)
    }

    /// As [`Self::settings`]; `also` are further keys of the block that the grammar reads
    /// apart (`diffusivity`, `boundary` in a species), offered as suggestions.
    pub(super) fn settings_also<'s>(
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

    pub(super) fn const_setting(&mut self, s: Option<&&Setting>) -> Option<(f64, Span)> {
        let s = s?;
        let v = self.const_expr(&s.value, &format!("`{}`", s.key.name))?;
        Some((v, s.value.span))
    }

    pub(super) fn positive(
        &mut self,
        v: Option<(f64, Span)>,
        what: &str,
        hint: &str,
    ) -> Option<f64> {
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
    pub(super) fn with_param_origin(&self, d: Diagnostic, span: Span) -> Diagnostic {
        let text = self.text(span);
        let Some(p) = self.params.iter().find(|p| p.name == text) else {
            return d;
        };
        match self.overrides.iter().rev().find(|(n, _)| *n == p.name) {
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

    pub(super) fn whole(&mut self, v: Option<(f64, Span)>, what: &str) -> Option<u64> {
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

    /// Constant arguments by name or position; all `n` are required.
    pub(super) fn const_args(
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
    pub(super) fn call_args<'c>(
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

    pub(super) fn enum_setting<T: Copy>(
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
}
