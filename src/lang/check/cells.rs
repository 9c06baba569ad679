//! The `cells` block's attributes and the `kinetic` coefficients: values per cell inside the
//! tissue, a constant background outside it.

use super::names::{BUILTIN_CELL_ATTRS, DEFAULT_CELL_ATTRS};
use super::state::{Checker, NameKind, Scope, did_you_mean, err};
use crate::ir::model::*;
use crate::lang::ast::{self, Ident, ItemKind, Span};
use std::collections::HashMap;

impl Checker<'_> {
    /// Declares the `cells` block's attributes after the default ones; returns the model's
    /// cell attributes and the definitions whose distributions wait for the params.
    pub(super) fn declare_cell_attrs<'m>(
        &mut self,
        item: Option<&'m ast::Item>,
    ) -> (Vec<CellAttrDef>, Vec<(usize, &'m ast::AttrDef)>) {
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
        if let Some(item) = item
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
        (cell_attrs, attr_defs)
    }

    /// The kinetic coefficients, in order.
    pub(super) fn kinetics(&mut self, m: &ast::Model) -> Vec<Coefficient> {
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
        kinetics
    }

    /// `= value` or `{ inside ...; outside = ... }`: the inside value and the background.
    pub(super) fn region_value(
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
}
