//! Hints for the commonest syntax slips, from what the parser found and what it expected.

use super::grammar::{BLOCK_KEYWORDS, INVISIBLE};
use super::scan::{closer, line_of, open_brackets};
use super::words::{A_NAME, AN_EXPRESSION, AN_OPERATOR, Word};
use crate::lang::ast::Span;

/// A hint and a second place to point at.
type Hint = (Option<String>, Option<(Span, String)>);

/// Where and how the parser failed: the text found at `pos`, what it expected there, and
/// the brackets still open.
struct Failure<'s> {
    source: &'s str,
    pos: usize,
    found: &'s str,
    words: &'s [Word],
    /// The text before `pos`, without its trailing spaces.
    before: &'s str,
    open: Vec<(usize, char)>,
    /// Whether `found` starts with a letter, a digit or `_`.
    is_word: bool,
}

impl Failure<'_> {
    fn expects(&self, k: &str) -> bool {
        self.words
            .iter()
            .any(|w| matches!(w, Word::Kind(w) if *w == k))
    }

    fn expects_token(&self, t: &str) -> bool {
        self.words.iter().any(|w| *w == Word::Token(t.into()))
    }
}

/// A hint for the commonest slips, and a second place to point at.
pub(super) fn syntax_hint(source: &str, pos: usize, found: &str, words: &[Word]) -> Hint {
    let fail = Failure {
        source,
        pos,
        found,
        words,
        before: source[..pos].trim_end(),
        open: open_brackets(source, pos),
        is_word: found
            .chars()
            .next()
            .is_some_and(|c| c.is_alphanumeric() || c == '_'),
    };
    bracket_hint(&fail)
        .or_else(|| token_hint(&fail))
        .or_else(|| statement_hint(&fail))
        .unwrap_or((None, None))
}

/// Brackets: the file ending inside one, a closer that closes nothing, a new block
/// while one is open.
fn bracket_hint(fail: &Failure) -> Option<Hint> {
    let source = fail.source;
    let pos = fail.pos;
    let found = fail.found;
    let open = &fail.open;
    if pos >= source.len() {
        if let Some(&(at, c)) = open.first() {
            return Some((
                Some(format!(
                    "the `{c}` on line {} is never closed: add the missing `{}`",
                    line_of(source, at),
                    closer(c)
                )),
                Some((Span::new(at, at + 1), "opened here".into())),
            ));
        }
        return Some((None, None));
    }
    if found == "}" && open.is_empty() {
        return Some((Some("this `}` closes no block: remove it".into()), None));
    }
    if (found == ")" && !open.iter().any(|&(_, c)| c == '('))
        || (found == "]" && !open.iter().any(|&(_, c)| c == '['))
    {
        let opener = if found == ")" { "(" } else { "[" };
        return Some((
            Some(format!(
                "this `{found}` has no matching `{opener}`: remove it"
            )),
            None,
        ));
    }
    // A new block while a block is still open: its `}` is missing.
    let line_start = source[..pos].trim_end_matches([' ', '\t']);
    if BLOCK_KEYWORDS.contains(&found)
        && (line_start.is_empty() || line_start.ends_with('\n'))
        && let Some(&(at, _)) = open.iter().rev().find(|&&(_, c)| c == '{')
    {
        return Some((
            Some(format!(
                "`{found}` starts a new block, but the `{{` on line {} is not closed yet: add `}}` before `{found}`",
                line_of(source, at)
            )),
            Some((Span::new(at, at + 1), "this `{` is not closed".into())),
        ));
    }
    None
}

/// What the found token suggests: a keyword as a name, `=` for `==`, a missing operator
/// or separator, a character outside the language.
fn token_hint(fail: &Failure) -> Option<Hint> {
    let found = fail.found;
    let before = fail.before;
    let is_word = fail.is_word;
    if (found == "if" || found == "else") && fail.expects(A_NAME) {
        return Some((
            Some(format!(
                "`{found}` is a keyword and cannot be used as a name"
            )),
            None,
        ));
    }
    if before.ends_with('=') && fail.expects(AN_EXPRESSION) {
        return Some((
            Some("write a value after `=`, e.g. `dt = 1e-4`".into()),
            None,
        ));
    }
    if (found == "=" || found == "=>") && fail.expects(AN_OPERATOR) {
        return Some((
            Some("comparisons are written `==`; a single `=` gives a setting its value".into()),
            None,
        ));
    }
    if fail.expects_token("else") {
        return Some((
            Some("`if` needs both branches: `if c1 > 0.5 { 1 } else { 0 }`".into()),
            None,
        ));
    }
    if found.starts_with('"') && !found[1..].contains('"') {
        return Some((
            Some("the closing `\"` is missing: a file name ends on the line it starts".into()),
            None,
        ));
    }
    if is_word && fail.expects_token(",") {
        return Some((Some("separate the items with `,`".into()), None));
    }
    if is_word && fail.expects(AN_OPERATOR) {
        return Some((
            Some(format!(
                "two values need an operator between them, e.g. `k1 * {found}`"
            )),
            None,
        ));
    }
    if found.chars().count() == 1
        && found
            .chars()
            .all(|c| !c.is_alphanumeric() && !"(){}[]=<>!&|+-*/^~.:,;\"_".contains(c))
    {
        let invisible = found
            .chars()
            .all(|c| c.is_whitespace() || c.is_control() || INVISIBLE.contains(&c));
        let help = if invisible {
            "it shows as a space or as nothing (text pasted from a PDF or a word processor \
             carries such characters): delete it and type a plain space"
                .to_string()
        } else {
            format!("`{found}` is not part of the language: remove it")
        };
        return Some((Some(help), None));
    }
    None
}

/// What the unfinished statement suggests: an unclosed `(`, an event without its
/// trigger, a setting without its `=`, an operator without its value.
fn statement_hint(fail: &Failure) -> Option<Hint> {
    let source = fail.source;
    let found = fail.found;
    let words = fail.words;
    let before = fail.before;
    let open = &fail.open;
    if fail.expects_token(")")
        && let Some(&(at, _)) = open.iter().rev().find(|&&(_, c)| c == '(')
    {
        return Some((
            Some(format!(
                "the `(` on line {} is not closed: add the missing `)`",
                line_of(source, at)
            )),
            Some((Span::new(at, at + 1), "this `(` has no `)`".into())),
        ));
    }
    if fail.expects_token("at") && fail.expects_token("when") {
        return Some((
            Some("an event starts at a time or when a condition holds: `event name at 5 { ... }` or `event name when cell_count > 50 { ... }`".into()),
            None,
        ));
    }
    if words == [Word::Token("=".into())] {
        let key: String = before
            .chars()
            .rev()
            .take_while(|c| c.is_alphanumeric() || *c == '_')
            .collect::<Vec<_>>()
            .into_iter()
            .rev()
            .collect();
        // The words of the statement before the `=` that is missing.
        let stmt_start = before.rfind(['\n', ';', '{']).map_or(0, |i| i + 1);
        let head: Vec<&str> = before[stmt_start..].split_whitespace().collect();
        if let ["boundary", side] = head[..]
            && !found.is_empty()
            && found != "}"
        {
            return Some((
                Some(format!(
                    "a boundary condition is written `boundary {side} = {found}(...)`"
                )),
                None,
            ));
        }
        if !key.is_empty() && !found.is_empty() && found != "}" {
            return Some((
                Some(format!("a setting is written `{key} = {found}`")),
                None,
            ));
        }
    }
    if fail.expects_token("cells") && before.ends_with("remove") {
        return Some((
            Some("write `remove cells` or `remove cells where <condition>`".into()),
            None,
        ));
    }
    if let Some(op) = before.chars().last().filter(|c| "+-*/^<>&|!".contains(*c))
        && fail.expects(AN_EXPRESSION)
    {
        return Some((Some(format!("`{op}` needs a value after it")), None));
    }
    None
}

/// `reaction = -k1 c1 + 1`: the parser reads `c1` as the start of a new setting and fails at
/// `+`, expecting `=`. When the name before `pos` follows a value on the same line, the slip is
/// a missing operator before that name: returns where the name starts.
pub(super) fn missing_operator(source: &str, pos: usize) -> Option<usize> {
    let before = source[..pos].trim_end();
    let start = before
        .char_indices()
        .rev()
        .take_while(|&(_, c)| c.is_alphanumeric() || c == '_')
        .last()
        .map(|(i, _)| i)?;
    let line_start = before[..start].rfind(['\n', ';', '{']).map_or(0, |i| i + 1);
    let prefix = &before[line_start..start];
    let eq = prefix.find('=')?;
    (!prefix[eq + 1..].trim().is_empty()).then_some(start)
}
