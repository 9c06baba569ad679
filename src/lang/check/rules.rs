//! The `rules` block (per-cell rules) and the `contact` block (per pair of cells in contact).

use super::state::{Checker, Scope, Val, err};
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind};

impl Checker<'_> {
    pub(super) fn cell_rules(&mut self, item: Option<&ast::Item>) -> Vec<(CellRuleKind, Rule)> {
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

    pub(super) fn pair_rules(&mut self, item: Option<&ast::Item>) -> Vec<(PairRuleKind, Rule)> {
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
}
