//! The `mechanics` block: the constants of the cell mechanics, each with its default.

use super::state::{Checker, err, suggest};
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind, Span};
use crate::text::short;
use std::collections::HashMap;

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

impl Checker<'_> {
    pub(super) fn mechanics(&mut self, item: Option<&ast::Item>) -> Mechanics {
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
}
