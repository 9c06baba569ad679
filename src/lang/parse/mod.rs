//! Text to syntax tree, with pest. A syntax error becomes one [`Diagnostic`] at the place
//! where the parser got furthest, naming what it expected there in words.
//!
//! `tree` builds the syntax tree; `error`, `words` and `hints` turn a failure into words;
//! `misplaced` catches the slips the grammar lets through or reports far away.

mod error;
mod grammar;
mod hints;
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

/// Deeper nesting than this is refused before parsing, so that no input can exhaust the stack.
const MAX_NESTING: usize = 64;
/// The deepest expression the later stages (checker, lowering, code generation, interpreter)
/// walk: they recurse, and chains of a few thousand operators overflow a thread's stack.
pub const MAX_DEPTH: usize = 1000;
/// Bound on the parser's work, so that no input can make it run for long.
const CALL_LIMIT: usize = 20_000_000;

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
    check_nesting(source)?;
    pest::set_call_limit(std::num::NonZeroUsize::new(CALL_LIMIT));
    // Also track the literal tokens tried at the furthest position (`else`, `}`, ...), so
    // that a syntax error can name them.
    pest::set_error_detail(true);
    let mut pairs = PmParser::parse(Rule::file, source).map_err(|e| {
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
    tree::reset_deepest();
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
    let (depth, span) = tree::deepest();
    if depth > MAX_DEPTH {
        return Err(Diagnostic::error(
            "pm::syntax",
            format!("an expression nested {depth} deep, more than the {MAX_DEPTH} allowed"),
        )
        .at(Span::new(span.start, span.start + 1), "this expression")
        .help(
            "each operator, call or `if` adds a level: split the expression into `param`s, or \
             sum fewer terms in one expression",
        ));
    }
    Ok(model)
}

fn check_nesting(source: &str) -> Result<(), Diagnostic> {
    let mut depth = 0usize;
    for (i, b) in source.bytes().enumerate() {
        match b {
            b'(' | b'{' | b'[' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(Diagnostic::error(
                        "pm::syntax",
                        format!("brackets nested more than {MAX_NESTING} deep"),
                    )
                    .at(Span::new(i, i + 1), "too deep")
                    .help("split the expression with a `param` or simplify it"));
                }
            }
            b')' | b'}' | b']' => depth = depth.saturating_sub(1),
            _ => {}
        }
    }
    Ok(())
}
