//! Declarations, before any value: the blocks that may appear once, and the names the model
//! declares (cell types, species, kinetic coefficients here; params and cell attributes with
//! their values), each checked against the built-in names and the others.

use super::names::{
    BUILTIN_CELL_ATTRS, DEFAULT_CELL_ATTRS, DEFAULT_CELL_TYPE, FUNCTIONS, RESERVED,
};
use super::state::{Checker, NameKind, err, suggest};
use crate::lang::ast::{self, Ident, ItemKind, Span};
use crate::lang::parse;
use std::collections::HashMap;

impl Checker<'_> {
    /// Reports the blocks given twice, and unknown blocks (keeping the name that one seems to
    /// declare, so that its uses are not reported again).
    pub(super) fn blocks_once(&mut self, m: &ast::Model) {
        // Blocks that may appear once.
        let mut seen: HashMap<&'static str, Span> = HashMap::new();
        for item in &m.items {
            let key = match &item.kind {
                ItemKind::Time(_) => "time",
                ItemKind::Domain { .. } => "domain",
                ItemKind::Tissue(_) => "tissue",
                ItemKind::CellTypes(_) => "cell types",
                ItemKind::Cells(_) => "cells",
                ItemKind::Rules(_) => "rules",
                ItemKind::Contact(_) => "contact",
                ItemKind::Mechanics(_) => "mechanics",
                ItemKind::Numerics(_) => "numerics",
                ItemKind::Output { .. } => "output",
                ItemKind::Unknown(id) => {
                    let d = err("pm::unknown-block", format!("unknown block `{}`", id.name))
                        .at(id.span, "not a block of the language")
                        .help_opt(suggest(&id.name, parse::BLOCK_KEYWORDS, "the blocks are"));
                    self.report(d);
                    // `specie c1 { ... }`: `c1` is meant to be declared; do not report each
                    // of its uses too.
                    let rest = self.source.get(id.span.end..item.span.end).unwrap_or("");
                    let rest = rest.trim_start();
                    let n = rest
                        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                        .unwrap_or(rest.len());
                    if n > 0 && !rest.starts_with(|c: char| c.is_ascii_digit()) {
                        self.shadowed.push(rest[..n].to_string());
                    }
                    continue;
                }
                _ => continue,
            };
            if let Some(first) = seen.get(key) {
                let first = *first;
                self.report(
                    err(
                        "pm::duplicate-block",
                        format!("the `{key}` block is given twice"),
                    )
                    .at(item.head, "given again here")
                    .also(first, "first given here")
                    .help(format!("merge the two `{key}` blocks into one")),
                );
            } else {
                seen.insert(key, item.head);
            }
        }
    }

    pub(super) fn declare(&mut self, id: &Ident, kind: NameKind) -> bool {
        // The built-in attributes that a `cells` line may redefine are cell attributes of
        // every model: they clash like the model's own.
        if DEFAULT_CELL_ATTRS.contains(&id.name.as_str()) && !matches!(kind, NameKind::CellAttr(_))
        {
            self.report(
                err(
                    "pm::reserved-name",
                    format!(
                        "`{}` is a built-in cell attribute and cannot be declared",
                        id.name
                    ),
                )
                .at(id.span, format!("every cell has `cell.{}`", id.name))
                .help("choose another name"),
            );
            return false;
        }
        if RESERVED.contains(&id.name.as_str()) || FUNCTIONS.contains(&id.name.as_str()) {
            self.report(
                err(
                    "pm::reserved-name",
                    format!("`{}` is a built-in name and cannot be declared", id.name),
                )
                .at(id.span, "reserved")
                .help("choose another name"),
            );
            return false;
        }
        if let Some((_, first)) = self.names.get(&id.name) {
            let first = *first;
            self.report(
                err("pm::duplicate-name", format!("`{}` is declared twice", id.name))
                    .at(id.span, "declared again here")
                    .also(first, "first declared here")
                    .help("each param, species, coefficient, cell type, attribute and state needs its own name"),
            );
            return false;
        }
        self.names.insert(id.name.clone(), (kind, id.span));
        true
    }

    /// Declares the `cell types`; true when there are none, and the model has one implicit
    /// type.
    pub(super) fn declare_cell_types(&mut self, item: Option<&ast::Item>) -> bool {
        if let Some(item) = item
            && let ItemKind::CellTypes(ids) = &item.kind
        {
            for d in ids {
                let i = self.cell_types.len();
                if self.declare(&d.name, NameKind::CellType(i)) {
                    self.cell_types.push(d.name.name.clone());
                    let colour = d.colour.as_ref().and_then(|c| self.colour(c));
                    self.cell_type_colours.push(colour);
                }
            }
            if ids.is_empty() {
                self.report(
                        err("pm::empty", "`cell types` lists no type")
                            .at(item.span, "empty")
                            .help("name the types, e.g. `cell types { founder, growing }`, or leave the block out"),
                    );
            }
        }
        let implicit_type = self.cell_types.is_empty();
        if implicit_type {
            self.cell_types.push(DEFAULT_CELL_TYPE.into());
            self.cell_type_colours.push(None);
        }
        implicit_type
    }

    /// A cell type's colour, `"#rrggbb"` or `"#rgb"`.
    fn colour(&mut self, (text, span): &(String, Span)) -> Option<[u8; 3]> {
        let c = crate::text::parse_colour(text);
        if c.is_none() {
            self.report(
                err("pm::bad-value", format!("\"{text}\" is not a colour"))
                    .at(*span, "expected \"#rrggbb\"")
                    .help("write a colour as a hex RGB triple, e.g. `blue: \"#1f77b4\"`, or leave it out for the colour-blind-safe palette"),
            );
        }
        c
    }

    /// Declares the species, the kinetic coefficients and the cell states.
    pub(super) fn declare_species_and_kinetics(&mut self, m: &ast::Model) {
        for item in &m.items {
            match &item.kind {
                ItemKind::Species { name, .. } => {
                    let i = self.species_names.len();
                    if self.declare(name, NameKind::Species(i)) {
                        self.species_names.push(name.name.clone());
                    }
                }
                ItemKind::Kinetic { name, .. } => {
                    let i = self.kinetic_names.len();
                    if self.declare(name, NameKind::Kinetic(i)) {
                        self.kinetic_names.push(name.name.clone());
                    }
                }
                ItemKind::State { name, .. } => {
                    if BUILTIN_CELL_ATTRS.contains(&name.name.as_str()) {
                        self.report(
                            err(
                                "pm::reserved-name",
                                format!(
                                    "`{}` is an attribute every cell has and cannot be a state",
                                    name.name
                                ),
                            )
                            .at(name.span, "a built-in cell attribute")
                            .help("choose another name"),
                        );
                        continue;
                    }
                    let i = self.state_names.len();
                    if self.declare(name, NameKind::State(i)) {
                        self.state_names.push(name.name.clone());
                    }
                }
                _ => {}
            }
        }
    }

    /// Names the implicit type (`cell.type == default`), unless the model declares `default`
    /// itself.
    pub(super) fn name_implicit_type(&mut self) {
        if !self.names.contains_key(DEFAULT_CELL_TYPE) {
            self.names.insert(
                DEFAULT_CELL_TYPE.into(),
                (NameKind::CellType(0), Span::default()),
            );
        }
    }
}
