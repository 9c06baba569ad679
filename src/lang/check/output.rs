//! The `output` block: the fields written per cell and per grid node.

use super::state::{Checker, err, suggest};
use crate::ir::model::*;
use crate::lang::ast::{self, ItemKind, Span};
use std::collections::HashMap;

impl Checker<'_> {
    pub(super) fn output(&mut self, item: Option<&ast::Item>) -> Output {
        let mut default_cells: Vec<String> = vec!["area".into(), "type".into()];
        default_cells.extend(self.state_names.iter().cloned());
        let mut out = Output {
            cells: default_cells,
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
        cell_fields.extend(self.state_names.iter().cloned());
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
}
