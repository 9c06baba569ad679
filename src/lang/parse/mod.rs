//! Text to syntax tree, with pest. A syntax error becomes one [`Diagnostic`] at the place
//! where the parser got furthest, naming what it expected there in words.
//!
//! `tree` builds the syntax tree; `error`, `words` and `hints` turn a failure into words;
//! `misplaced` catches the slips the grammar lets through or reports far away.

mod error;
mod grammar;
mod hints;
mod limits;
mod misplaced;
mod scan;
mod tree;
mod words;

pub use grammar::BLOCK_KEYWORDS;

use super::ast::*;
use super::diagnostics::Diagnostic;
use error::syntax_error;
use grammar::{PmParser, Rule};
use misplaced::{keyword_in_expression, misplaced_if, misplaced_model, unclosed_block};
use pest::Parser;
use tree::{first, ident, item};

pub use limits::{MAX_DEPTH, MAX_NESTING, MAX_TOKENS};
/// Bound on the parser's work per byte of text, so that no input can make it run for long.
const CALLS_PER_BYTE: usize = 50;
/// The least bound on the parser's work, for short files.
const MIN_CALLS: usize = 20_000_000;

pub fn parse(source: &str) -> Result<Model, Diagnostic> {
    // Windows editors start UTF-8 files with a byte order mark: three bytes of spaces in its
    // place keep every span where it was.
    let spaced;
    let source = match source.strip_prefix('\u{feff}') {
        Some(rest) => {
            spaced = format!("   {rest}");
            spaced.as_str()
        }
        None => source,
    };
    if let Some(excess) = limits::first_excess(source) {
        return Err(limits::excess_error(excess));
    }
    let calls = MIN_CALLS.max(CALLS_PER_BYTE.saturating_mul(source.len()));
    pest::set_call_limit(std::num::NonZeroUsize::new(calls));
    // Also track the literal tokens tried at the furthest position (`else`, `}`, ...), so
    // that a syntax error can name them.
    pest::set_error_detail(true);
    let mut pairs = PmParser::parse(Rule::file, source).map_err(|e| {
        if let Some(d) = out_of_work(&e, source, calls) {
            return d;
        }
        let d = syntax_error(&e, source, 0);
        let at = d.primary.as_ref().map_or(0, |l| l.span.start);
        unclosed_block(source, at).unwrap_or(d)
    })?;
    let file = pairs.next().expect("pest returns the file rule");
    if let Some(d) = keyword_in_expression(file.clone(), source) {
        return Err(d);
    }
    if let Some(d) = misplaced_if(file.clone(), source) {
        return Err(d);
    }
    let mut model = Model {
        name: None,
        items: Vec::new(),
    };
    tree::reset_too_deep();
    for pair in file.into_inner() {
        match pair.as_rule() {
            Rule::model_decl => model.name = Some(ident(first(pair))),
            Rule::EOI => {}
            Rule::stray => {
                if let Some(d) = misplaced_model(&pair) {
                    return Err(d);
                }
                model.items.push(item(pair))
            }
            _ => model.items.push(item(pair)),
        }
    }
    if let Some((depth, at)) = tree::too_deep() {
        return Err(Diagnostic::error(
            "pm::too-deep",
            format!("an expression nested {depth} deep, more than the {MAX_DEPTH} allowed"),
        )
        .at(at, format!("level {} is here", MAX_DEPTH + 1))
        .help(
            "each operator, call or `if` adds a level (a sum of 1,000 terms is 1,000 deep): \
             split the expression into `param`s, or sum fewer terms in one expression",
        ));
    }
    Ok(model)
}

/// pest's "call limit reached", said as what it is: the parser's bound on its work.
fn out_of_work(e: &pest::error::Error<Rule>, source: &str, calls: usize) -> Option<Diagnostic> {
    let pest::error::ErrorVariant::CustomError { message } = &e.variant else {
        return None;
    };
    if !message.contains("call limit") {
        return None;
    }
    let at = match e.location {
        pest::error::InputLocation::Pos(p) | pest::error::InputLocation::Span((p, _)) => p,
    }
    .min(source.len());
    Some(
        Diagnostic::error(
            "pm::too-large",
            format!(
                "the parser stopped after {calls} steps, its bound for a text of {} bytes \
                 ({CALLS_PER_BYTE} per byte, at least {MIN_CALLS})",
                source.len()
            ),
        )
        .at(Span::new(at, at), "it had read this far")
        .help(
            "the bound keeps a pathological text from running for long; a model that needs \
             more is most likely generated with deeply ambiguous nesting: simplify it",
        ),
    )
}
