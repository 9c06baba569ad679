//! Bounds checked on the text before pest sees it, so that no input can make the parser
//! recurse past its stack or fill memory: how deep brackets and `if` conditions nest, and
//! how many tokens the file has.

use crate::lang::ast::Span;
use crate::lang::diagnostics::Diagnostic;

/// Brackets and `if` conditions nested deeper than this are refused before parsing: the
/// parser recurses once per level, and this bound keeps it within a small thread's stack.
pub const MAX_NESTING: usize = 64;
/// The deepest expression the later stages walk recursively (the checker's lowering, and the
/// syntax tree's own drop, clone and comparison). The tree walk never builds a deeper one.
pub const MAX_DEPTH: usize = 1000;
/// The most tokens a model may have: the parser keeps some 20 entries per token, so this
/// bounds its memory (about 1 GB) before it starts.
pub const MAX_TOKENS: usize = 2_000_000;

/// What a scan found first beyond a bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Excess {
    /// Brackets and `if` conditions nested more than [`MAX_NESTING`] deep, at this token.
    Nesting(Span),
    /// More than [`MAX_TOKENS`] tokens: this one is the first beyond.
    Tokens(Span),
}

/// The first bound the text exceeds, if any. Tokens are names, numbers, strings and runs of
/// operator characters; spaces and comments are not tokens.
///
/// Each open bracket is a level of the parser's recursion, and so is each `if` whose
/// condition has not reached its `{` yet (`if if c { ... } ...` nests without a bracket); an
/// `else if` continues its chain, which the grammar reads as a repetition.
pub(super) fn first_excess(source: &str) -> Option<Excess> {
    let b = source.as_bytes();
    // Per open bracket (and the file's top level): the `if`s whose condition is still open.
    let mut levels: Vec<usize> = vec![0];
    let mut pending = 0usize;
    let mut tokens = 0usize;
    let mut after_else = false;
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        if c == b'/' && b.get(i + 1) == Some(&b'/') {
            i += b[i..]
                .iter()
                .position(|&c| c == b'\n')
                .unwrap_or(b.len() - i);
            continue;
        }
        if c == b'/' && b.get(i + 1) == Some(&b'*') {
            i += 2 + source[i + 2..]
                .find("*/")
                .map_or(b.len() - i - 2, |k| k + 2);
            continue;
        }
        let start = i;
        let mut word_is_else = false;
        match c {
            b'"' => {
                i += 1 + b[i + 1..]
                    .iter()
                    .position(|&c| c == b'"' || c == b'\n')
                    .map_or(b.len() - i - 1, |k| k + 1);
            }
            b'(' | b'[' | b'{' => {
                if c == b'{' && !after_else && levels[levels.len() - 1] > 0 {
                    // The condition of the innermost open `if` ends at its first branch.
                    *levels.last_mut().unwrap() -= 1;
                    pending -= 1;
                }
                levels.push(0);
                i += 1;
            }
            b')' | b']' | b'}' => {
                if levels.len() > 1 {
                    pending -= levels.pop().unwrap();
                }
                i += 1;
            }
            c if c.is_ascii_alphanumeric() || c == b'_' || c == b'.' => {
                i += b[i..]
                    .iter()
                    .position(|&c| !(c.is_ascii_alphanumeric() || c == b'_' || c == b'.'))
                    .unwrap_or(b.len() - i);
                let word = &source[start..i];
                if word == "if" && !after_else {
                    *levels.last_mut().unwrap() += 1;
                    pending += 1;
                }
                word_is_else = word == "else";
            }
            _ => {
                // A run of operator characters, or one other character (whole, if it is
                // not ASCII).
                let len = source[i..].chars().next().map_or(1, char::len_utf8);
                i += len;
                while i < b.len() && b"+-*/^<>=!&|~:,;".contains(&b[i]) && c.is_ascii() {
                    if b[i] == b'/' && matches!(b.get(i + 1), Some(b'/' | b'*')) {
                        break;
                    }
                    i += 1;
                }
            }
        }
        after_else = word_is_else;
        tokens += 1;
        let span = Span::new(start, i);
        if levels.len() - 1 + pending > MAX_NESTING {
            return Some(Excess::Nesting(span));
        }
        if tokens > MAX_TOKENS {
            return Some(Excess::Tokens(span));
        }
    }
    None
}

/// The diagnostic for a bound the text exceeds.
pub(super) fn excess_error(excess: Excess) -> Diagnostic {
    match excess {
        Excess::Nesting(span) => Diagnostic::error(
            "pm::too-deep",
            format!("brackets and `if` conditions nested more than {MAX_NESTING} deep"),
        )
        .at(span, format!("{} levels deep here", MAX_NESTING + 1))
        .help("split the expression with a `param` or simplify it"),
        Excess::Tokens(span) => Diagnostic::error(
            "pm::too-large",
            format!("the model has more than {MAX_TOKENS} tokens (names, numbers, operators)"),
        )
        .at(span, format!("token {} is here", MAX_TOKENS + 1))
        .help(
            "a model this large is most likely generated: split what it computes into \
             params, or generate fewer terms; comments and spaces are not counted",
        ),
    }
}
