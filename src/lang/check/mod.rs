//! The checker: resolves every name in its scope, infers types, folds constants, validates
//! values, and lowers the syntax tree to the typed [`ModelIr`]. It reports every problem it
//! finds (not just the first) and never panics, whatever the input.
//!
//! Each file adds the methods of one concern to the `Checker` of `state.rs`: the blocks
//! (`time_domain`, `tissue`, `cells` with `kinetic`, `species` with `numerics`, `rules` with
//! `contact`, `events`, `output`, `mechanics`), the declarations (`declare`, `params`), the
//! values of settings and distributions (`settings`, `distributions`), and the lowering of
//! expressions (`expr`, `names`, `ops`, `calls`, `fold`). `Checker::model` below runs the
//! passes in order. The files import only from `state.rs` and `names.rs`, never from this
//! one (the tests aside); a new block is a new file.

mod calls;
mod cells;
mod declare;
mod distributions;
mod events;
mod expr;
mod fold;
mod mechanics;
mod names;
mod ops;
mod output;
mod params;
mod rules;
mod settings;
mod species;
mod state;
mod states;
pub mod suggest;
mod time_domain;
mod tissue;

#[cfg(test)]
mod tests;

pub use names::DEFAULT_CELL_TYPE;

use super::ast::{self, ItemKind, Span};
use super::diagnostics::{self, Diagnostic};
use super::parse;
use crate::ir::expr::{Arena, Handle, Ty};
use crate::ir::model::*;
use state::Checker;
use std::path::Path;

/// What the checker is told besides the model text.
#[derive(Debug, Clone, Default)]
pub struct Options {
    /// `--set NAME=VALUE`: replaces a param's defining expression.
    pub overrides: Vec<(String, f64)>,
}

/// A checked model, or every error found. Warnings come either way.
pub struct Checked {
    pub ir: Option<ModelIr>,
    pub diagnostics: Vec<Diagnostic>,
    /// Wall time of parsing and of checking (name resolution, typing, lowering).
    pub parse_time: std::time::Duration,
    pub check_time: std::time::Duration,
}

impl Checked {
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(Diagnostic::is_error)
    }
}

/// Reads and checks a model file. A file that is not UTF-8 is checked no further: its one
/// error points at the first byte that is not, in the text read with that byte replaced.
pub fn check_file(path: &Path, opts: &Options) -> Result<(String, Checked), Diagnostic> {
    let bytes = crate::io::read_input(path).map_err(|e| {
        Diagnostic::error(
            "pm::io",
            format!(
                "cannot read model file `{}`: {}",
                path.display(),
                io_reason(&e)
            ),
        )
        .help("check the path; model files usually end in `.pm`")
    })?;
    Ok(check_bytes(bytes, path, opts))
}

/// Checks the bytes of a model file. Text that is not UTF-8 is checked no further: its one
/// error points at the first byte that is not, in the text read with that byte replaced
/// (which is returned with it).
pub fn check_bytes(bytes: Vec<u8>, path: &Path, opts: &Options) -> (String, Checked) {
    match String::from_utf8(bytes) {
        Ok(source) => {
            let checked = check_source(&source, path, opts);
            (source, checked)
        }
        Err(e) => {
            let at = e.utf8_error().valid_up_to();
            let bad = e.as_bytes()[at];
            let source = String::from_utf8_lossy(e.as_bytes()).into_owned();
            let d = Diagnostic::error(
                "pm::io",
                format!(
                    "the model file `{}` is not UTF-8 text: the byte 0x{bad:02x} here is not UTF-8",
                    path.display()
                ),
            )
            .at(Span::new(at, at + '\u{fffd}'.len_utf8()), "not UTF-8")
            .help(
                "save the file as UTF-8 (most editors offer it under \"Save as\" or \"Encoding\")",
            );
            let checked = Checked {
                ir: None,
                diagnostics: vec![d],
                parse_time: std::time::Duration::ZERO,
                check_time: std::time::Duration::ZERO,
            };
            (source, checked)
        }
    }
}

pub fn io_reason(e: &std::io::Error) -> String {
    match e.kind() {
        std::io::ErrorKind::NotFound => "no such file".into(),
        std::io::ErrorKind::PermissionDenied => "permission denied".into(),
        _ => e.to_string(),
    }
}

/// Checks model text; `file` locates the files it loads (relative to its folder).
pub fn check_source(source: &str, file: &Path, opts: &Options) -> Checked {
    let start = std::time::Instant::now();
    let parsed = parse::parse(source);
    let parse_time = start.elapsed();
    let ast = match parsed {
        Ok(ast) => ast,
        Err(d) => {
            return Checked {
                ir: None,
                diagnostics: vec![d],
                parse_time,
                check_time: std::time::Duration::ZERO,
            };
        }
    };
    let start = std::time::Instant::now();
    let mut cx = Checker::new(file, &opts.overrides, source);
    let ir = cx.model(&ast);
    // Whole-model problems (a missing block) point at the model's first line.
    let head = ast.name.as_ref().map_or_else(
        || Span::new(0, source.find('\n').unwrap_or(source.len())),
        |n| n.span,
    );
    for d in &mut cx.diags {
        if d.primary.is_none() && d.code != "pm::unknown-param" && d.code != "pm::bad-value" {
            d.primary = Some(diagnostics::Label {
                span: head,
                text: "in this model".into(),
            });
        }
    }
    // In the order of the text, as a reader fixes them (`--set` problems, which have no
    // place, first); the checker's own order is that of its passes.
    cx.diags
        .sort_by_key(|d| d.primary.as_ref().map_or((0, 0), |l| (1, l.span.start)));
    let has_errors = cx.diags.iter().any(Diagnostic::is_error);
    Checked {
        ir: if has_errors { None } else { ir },
        diagnostics: cx.diags,
        parse_time,
        check_time: start.elapsed(),
    }
}

/// Resolved type of a handle, for callers outside the checker.
pub fn handle_ty(arena: &Arena, h: Handle) -> Ty {
    arena.ty(h)
}

impl Checker<'_> {
    /// The passes, in order: the blocks that may appear once; every declared name, so that
    /// any expression can refer to any of them; the params, in order; then each block once
    /// what it depends on is known.
    fn model(&mut self, m: &ast::Model) -> Option<ModelIr> {
        if let Some(n) = &m.name {
            self.model_span = n.span;
        }
        let name = m.name.as_ref().map(|n| n.name.clone()).unwrap_or_else(|| {
            self.file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_else(|| "model".into())
        });
        self.blocks_once(m);
        let find = |pred: &dyn Fn(&ItemKind) -> bool| m.items.iter().find(|i| pred(&i.kind));

        // Names first, so that every later expression can refer to any of them.
        let implicit_type = self.declare_cell_types(find(&|k| matches!(k, ItemKind::CellTypes(_))));
        self.declare_params(m);
        let (mut cell_attrs, attr_defs) =
            self.declare_cell_attrs(find(&|k| matches!(k, ItemKind::Cells(_))));
        self.declare_species_and_kinetics(m);
        if implicit_type {
            self.name_implicit_type();
        }

        // Params, in order, with `--set` overrides.
        self.check_overrides();
        self.define_params(m);
        for (idx, def) in attr_defs {
            cell_attrs[idx].init = CellValue::Sampled(self.attr_value(def, false));
        }

        let time = self.time(
            find(&|k| matches!(k, ItemKind::Time(_))),
            find(&|k| matches!(k, ItemKind::Output { .. })),
        );
        let domain = self.domain(find(&|k| matches!(k, ItemKind::Domain { .. })));
        let tissue = self.tissue(find(&|k| matches!(k, ItemKind::Tissue(_))), domain.as_ref());
        let mechanics = self.mechanics(find(&|k| matches!(k, ItemKind::Mechanics(_))));
        if let (Some(t), Some(item)) = (&tissue, find(&|k| matches!(k, ItemKind::Tissue(_)))) {
            self.tissue_size(t, &mechanics, item.span);
        }
        let numerics = self.numerics(find(&|k| matches!(k, ItemKind::Numerics(_))), time.as_ref());

        // Kinetic coefficients first: a uniform one is a number wherever it is used.
        let kinetics = self.kinetics(m);
        let species = self.species_blocks(m);
        let (states, cell_jacobian) = self.states(m);

        let cell_rules = self.cell_rules(find(&|k| matches!(k, ItemKind::Rules(_))));
        let pair_rules = self.pair_rules(find(&|k| matches!(k, ItemKind::Contact(_))));
        let events = self.events(m, time.as_ref());
        let output = self.output(find(&|k| matches!(k, ItemKind::Output { .. })));

        Some(ModelIr {
            name,
            file: self.file.to_path_buf(),
            arena: std::mem::take(&mut self.arena),
            params: self.params.clone(),
            time: time?,
            domain: domain?,
            tissue: tissue?,
            cell_types: self.cell_types.clone(),
            cell_type_colours: self.cell_type_colours.clone(),
            cell_attrs,
            kinetics,
            species,
            states,
            cell_jacobian,
            cell_rules,
            pair_rules,
            mechanics,
            numerics: numerics?,
            events,
            output,
        })
    }
}
