//! Text to syntax tree, with pest. A syntax error becomes one [`Diagnostic`] at the place
//! where the parser got furthest, naming what it expected there in words.

use super::ast::*;
use super::diagnostics::Diagnostic;
use pest::Parser;
use pest::iterators::Pair;

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/polymorph.pest"]
struct PmParser;

/// Deeper nesting than this is refused before parsing, so that no input can exhaust the stack.
const MAX_NESTING: usize = 64;
/// Characters that show as nothing or as a plain space (zero-width spaces and joiners, word
/// joiner), beyond what `char::is_whitespace` and `is_control` cover.
const INVISIBLE: [char; 5] = ['\u{200b}', '\u{200c}', '\u{200d}', '\u{2060}', '\u{feff}'];
/// The deepest expression the later stages (checker, lowering, code generation, interpreter)
/// walk: they recurse, and chains of a few thousand operators overflow a thread's stack.
pub const MAX_DEPTH: usize = 1000;

thread_local! {
    /// The depth and span of the deepest expression built so far by this parse.
    static DEEPEST: std::cell::Cell<(usize, Span)> = std::cell::Cell::new((0, Span::new(0, 0)));
}
/// Bound on the parser's work, so that no input can make it run for long.
const CALL_LIMIT: usize = 20_000_000;

/// The words that open a top-level item (`cell` for `cell types`).
pub const BLOCK_KEYWORDS: &[&str] = &[
    "model",
    "param",
    "time",
    "domain",
    "tissue",
    "cell",
    "cells",
    "kinetic",
    "species",
    "rules",
    "contact",
    "mechanics",
    "numerics",
    "event",
    "output",
];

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
    DEEPEST.with(|d| d.set((0, Span::new(0, 0))));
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
    let (depth, span) = DEEPEST.with(|d| d.get());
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

/// The grammar's `stray` item catches unknown blocks (`specie c1 { ... }`) so that the checker
/// can name them with a did-you-mean. Block keywords never start one, except `model`, which
/// the grammar accepts only at the start of the file: a later `model` line is out of place.
fn misplaced_model(pair: &Pair<Rule>) -> Option<Diagnostic> {
    let word = pair.clone().into_inner().next()?;
    (word.as_str() == "model").then(|| {
        Diagnostic::error("pm::syntax", "the `model` line must come first in the file")
            .at(span_of(&word), "not at the start")
            .help("name the model once, on the first line: `model my_model`")
    })
}

/// An `if` is an operand that runs to the end of its expression (see the grammar). The
/// grammar reads `if c { 1 } else { 2 } + 1` and `if ... { v } else { w }.x`, and a bare `if`
/// before the `{` of an event's actions or of an `if` branch: all are reported here.
fn misplaced_if(file: Pair<Rule>, source: &str) -> Option<Diagnostic> {
    let mut stack = vec![(file, Rule::file)];
    while let Some((p, parent)) = stack.pop() {
        let rule = p.as_rule();
        let children: Vec<Pair<Rule>> = p.clone().into_inner().collect();
        match rule {
            Rule::or_expr
            | Rule::and_expr
            | Rule::cmp_expr
            | Rule::add_expr
            | Rule::mul_expr
            | Rule::pow_expr => {
                // Operands and operators alternate; every operand but the last is followed by
                // an operator.
                for pair in children.windows(2).step_by(2) {
                    if let Some(i) = trailing_if(&pair[0]) {
                        return Some(operator_after_if(&i, &pair[1], source));
                    }
                }
            }
            Rule::postfix_expr if children.len() > 1 && children[0].as_rule() == Rule::if_expr => {
                return Some(operator_after_if(&children[0], &children[1], source));
            }
            Rule::expr_no_block => {
                if let Some(i) = children.first().cloned().and_then(bare_if) {
                    let (place, opens) = match parent {
                        Rule::trigger_at => ("the time of an event", "the event's actions"),
                        Rule::trigger_when => ("the condition of an event", "the event's actions"),
                        _ => ("the condition of an `if`", "its first branch"),
                    };
                    return Some(
                        Diagnostic::error(
                            "pm::syntax",
                            format!("an `if` in {place} must be in parentheses"),
                        )
                        .at(keyword_span(&i), "not in parentheses")
                        .help(format!(
                            "the `{{` after {place} opens {opens}: write `(if ... {{ ... }} else {{ ... }})`"
                        )),
                    );
                }
            }
            _ => {}
        }
        // Depth first, in source order.
        for c in children.into_iter().rev() {
            stack.push((c, rule));
        }
    }
    None
}

/// The `if` that ends `pair`, when nothing closes it: `1 + if c { a } else { b }`.
fn trailing_if<'i>(pair: &Pair<'i, Rule>) -> Option<Pair<'i, Rule>> {
    match pair.as_rule() {
        Rule::if_expr => Some(pair.clone()),
        Rule::expr
        | Rule::or_expr
        | Rule::and_expr
        | Rule::cmp_expr
        | Rule::add_expr
        | Rule::mul_expr
        | Rule::unary_expr
        | Rule::pow_expr => trailing_if(&pair.clone().into_inner().last()?),
        Rule::postfix_expr => {
            let mut i = pair.clone().into_inner();
            let first = i.next()?;
            if i.next().is_none() {
                trailing_if(&first)
            } else {
                None
            }
        }
        _ => None,
    }
}

/// The first `if` in `pair` that no parentheses, call or branch encloses.
fn bare_if<'i>(pair: Pair<'i, Rule>) -> Option<Pair<'i, Rule>> {
    match pair.as_rule() {
        Rule::if_expr => Some(pair),
        Rule::paren | Rule::call | Rule::block => None,
        _ => pair.into_inner().find_map(bare_if),
    }
}

/// The span of the `if` keyword of an `if_expr`.
fn keyword_span(if_expr: &Pair<Rule>) -> Span {
    let s = if_expr.as_span().start();
    Span::new(s, s + 2)
}

fn operator_after_if(if_expr: &Pair<Rule>, next: &Pair<Rule>, source: &str) -> Diagnostic {
    let next_span = span_of(next);
    let (what, example) = if next.as_rule() == Rule::member {
        let text = &source[next_span.start..next_span.end];
        (
            format!("`{text}`"),
            format!("(if ... {{ ... }} else {{ ... }}){text}"),
        )
    } else {
        let op = next.as_str().trim();
        (
            format!("`{op}`"),
            format!("(if ... {{ ... }} else {{ ... }}) {op} ..."),
        )
    };
    Diagnostic::error(
        "pm::syntax",
        format!("{what} cannot follow an `if` expression without parentheses"),
    )
    .at(next_span, "after the last `}` of the `if`")
    .also(keyword_span(if_expr), "this `if` runs to its last `}`")
    .help(format!(
        "an `if` runs to the end of its expression; to combine it with more, put it in parentheses: `{example}`"
    ))
}

/// A block whose `{` is never closed swallows the rest of the file, and the parser fails
/// far from the slip: say which block is open and where the next block starts inside it.
/// `error_at` is where the parser failed; a failure before the `{` is another problem.
fn unclosed_block(source: &str, error_at: usize) -> Option<Diagnostic> {
    // Braces alone: an unclosed `(` inside a block must not make its `}` look missing.
    let mut open = Vec::new();
    scan(source, 0, source.len(), |i, c| match c {
        b'{' => open.push(i),
        b'}' => {
            open.pop();
        }
        _ => {}
    });
    let &at = open.first()?;
    if error_at < at {
        return None;
    }
    let line_start = source[..at].rfind('\n').map_or(0, |i| i + 1);
    let opener = source[line_start..at]
        .split_whitespace()
        .next()
        .unwrap_or("");
    let head = source[line_start..at].trim();
    let what = if BLOCK_KEYWORDS.contains(&opener) {
        let name = if head.len() <= 30 {
            head
        } else {
            block_name(opener)
        };
        format!("the `{name}` block on line {}", line_of(source, at))
    } else {
        format!("the block on line {}", line_of(source, at))
    };
    // The first line directly inside it that starts a top-level block.
    let mut next = None;
    let mut depth = 1usize;
    scan(source, at + 1, source.len(), |i, c| match c {
        _ if next.is_some() => {}
        b'(' | b'{' | b'[' => depth += 1,
        b')' | b'}' | b']' => depth = depth.saturating_sub(1),
        _ if depth == 1 => {
            let p = i + 1;
            let line = &source[p..];
            let indent = line.len() - line.trim_start_matches([' ', '\t']).len();
            let word_end = line[indent..]
                .find(|c: char| !(c.is_alphanumeric() || c == '_'))
                .map_or(line.len(), |i| indent + i);
            let word = &line[indent..word_end];
            let after = line[word_end..].chars().next();
            if BLOCK_KEYWORDS.contains(&word)
                && after.is_some_and(|c| c == ' ' || c == '\t' || c == '{')
            {
                next = Some((p + indent, word));
            }
        }
        _ => {}
    });
    let d = Diagnostic::error("pm::syntax", format!("{what} is never closed"));
    Some(match next {
        Some((k, word)) => d
            .at(
                Span::new(k, k + word.len()),
                format!("`{}` starts a new block here", block_name(word)),
            )
            .also(Span::new(at, at + 1), "this `{` has no `}`")
            .help(format!(
                "add the missing `}}` before `{}` on line {}",
                block_name(word),
                line_of(source, k)
            )),
        None => d
            .at(
                Span::new(source.trim_end().len(), source.trim_end().len()),
                "the file ends here",
            )
            .also(Span::new(at, at + 1), "this `{` has no `}`")
            .help("add the missing `}` at the end of the block"),
    })
}

/// How a block is called, from its first word.
fn block_name(word: &str) -> &str {
    if word == "cell" { "cell types" } else { word }
}

/// `reaction = -k1 c1 + 1`: the parser reads `c1` as the start of a new setting and fails at
/// `+`, expecting `=`. When the name before `pos` follows a value on the same line, the slip is
/// a missing operator before that name: returns where the name starts.
fn missing_operator(source: &str, pos: usize) -> Option<usize> {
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

/// Block keywords are also names, so an unfinished expression (`kinetic k1 =` and nothing
/// after) takes the next block's keyword as its value: `kinetic k1 = species`, and `c1 { ... }`
/// then reads as an unknown block. A block keyword used as a value at the start of a line is
/// that slip; report it where the expression stops.
fn keyword_in_expression(pair: Pair<Rule>, source: &str) -> Option<Diagnostic> {
    let mut stack = vec![(pair, Rule::file)];
    while let Some((p, parent)) = stack.pop() {
        if p.as_rule() == Rule::ident && parent == Rule::postfix_expr {
            let start = p.as_span().start();
            if let Some(d) = unfinished_before(source, start) {
                return Some(d);
            }
            continue;
        }
        let rule = p.as_rule();
        let children: Vec<_> = p.into_inner().collect();
        // Depth first, in source order.
        for c in children.into_iter().rev() {
            stack.push((c, rule));
        }
    }
    None
}

/// When a block keyword starts the line at `kw` and the text before it ends in an operator, an
/// `=`, a `(` or a `,`: the expression there is unfinished and swallowed the keyword.
fn unfinished_before(source: &str, kw: usize) -> Option<Diagnostic> {
    let rest = &source[kw..];
    let n = rest
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(rest.len());
    let word = &rest[..n];
    let line_start = source[..kw].trim_end_matches([' ', '\t']);
    if !BLOCK_KEYWORDS.contains(&word) || !(line_start.is_empty() || line_start.ends_with('\n')) {
        return None;
    }
    let before = source[..kw].trim_end();
    let last = before.chars().last()?;
    if !"+-*/^<>=&|!(,~".contains(last) {
        return None;
    }
    let at = before.len() - last.len_utf8();
    let label = match last {
        '=' | '~' => format!("no value after `{last}`"),
        '(' | ',' => "the call is not finished".to_string(),
        _ => format!("`{last}` needs a value after it"),
    };
    Some(
        Diagnostic::error(
            "pm::syntax",
            format!(
                "the expression on line {} is unfinished",
                line_of(source, at)
            ),
        )
        .at(Span::new(at, at + last.len_utf8()), label)
        .also(
            Span::new(kw, kw + n),
            format!("`{}` starts the next block", block_name(word)),
        )
        .help(format!(
            "complete the expression before `{}` on line {}",
            block_name(word),
            line_of(source, kw)
        )),
    )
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

/// What the parser expected, in words, at the furthest place it got to.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
enum Word {
    /// A literal token, shown in backticks: `else`, `}`.
    Token(String),
    /// A kind of thing: "an expression", "a name".
    Kind(&'static str),
}

impl Word {
    fn text(&self) -> String {
        match self {
            Word::Token(t) => format!("`{t}`"),
            Word::Kind(k) => k.to_string(),
        }
    }
}

const A_BLOCK: &str = "a block (`param`, `time`, `domain`, `species`, ...)";
const AN_EXPRESSION: &str = "an expression";
const AN_OPERATOR: &str = "an operator";
const A_NAME: &str = "a name";
const A_SETTING: &str = "a setting (`name = value`)";
const A_SPECIES_SETTING: &str =
    "a species setting (`diffusivity`, `boundary`, `reaction`, `initial`, ...)";
const EQ_OR_TILDE: &str = "`=` or `~`";

/// A literal token the parser tried, as a word; `None` for layout (spaces, comments) and for
/// pieces of tokens (digits, letters, the `e` of an exponent) that the rule words cover.
/// (pest does not export its token type; its text is enough: a character range shows as
/// `a..z`, a case-insensitive token in capitals, a built-in rule as `BUILTIN_RULE`.)
fn token_word(token: &str) -> Option<Word> {
    let range = token.len() == 4 && token.get(1..3) == Some("..");
    if range || token == "BUILTIN_RULE" || token == "E" {
        return None;
    }
    Some(match token {
        " " | "\t" | "\r" | "\n" | "//" | "/*" | "*/" | "_" | ";" => return None,
        "||" | "&&" | "==" | "!=" | "<=" | ">=" | "<" | ">" | "+" | "*" | "/" | "^" => {
            Word::Kind(AN_OPERATOR)
        }
        "\"" => Word::Kind("a quoted file name"),
        t => Word::Token(t.to_string()),
    })
}

fn syntax_error(err: &pest::error::Error<Rule>, source: &str, offset: usize) -> Diagnostic {
    use pest::error::{ErrorVariant, InputLocation};
    let loc = match err.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    } + offset;
    let mut pos = loc.min(source.len());
    let mut words: Vec<Word> = match &err.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            positives.iter().filter_map(|r| describe(*r)).collect()
        }
        ErrorVariant::CustomError { .. } => Vec::new(),
    };
    // The literal tokens tried at the furthest position: these name what the rules cannot
    // (`else` after an `if` block, a closing `}`).
    if let Some(attempts) = err.parse_attempts() {
        let max = attempts.max_position + offset;
        let tokens: Vec<Word> = attempts
            .expected_tokens()
            .iter()
            .filter_map(|t| token_word(&t.to_string()))
            .collect();
        if !tokens.is_empty() && max <= source.len() {
            if max > loc {
                pos = max;
                words = tokens;
            } else if max == loc {
                words.extend(tokens);
            }
        }
    }
    let mut words = tidy_words(words);
    if words == [Word::Token("=".into())]
        && let Some(p) = missing_operator(source, pos)
    {
        pos = p;
        words = vec![Word::Kind(AN_OPERATOR)];
    }

    // The parser fails on the line of a block keyword that an unfinished expression took as
    // a name (`param K = 0.5 +` and then `time { ... }`).
    let line_begin = source[..pos].rfind('\n').map_or(0, |i| i + 1);
    let indent =
        source[line_begin..].len() - source[line_begin..].trim_start_matches([' ', '\t']).len();
    if line_begin + indent < pos
        && let Some(d) = unfinished_before(source, line_begin + indent)
    {
        return d;
    }

    let (end, found) = found_token(source, pos);
    let found_text = &source[pos..end];
    let odd_char = found_text.chars().count() == 1
        && found_text
            .chars()
            .all(|c| !c.is_alphanumeric() && !"(){}[]=<>!&|+-*/^~.:,;\"_".contains(c));
    let at_end = pos >= source.len();
    let open = open_brackets(source, pos);
    let unmatched = match found_text {
        ")" => !open.iter().any(|&(_, c)| c == '('),
        "]" => !open.iter().any(|&(_, c)| c == '['),
        "}" => open.is_empty(),
        _ => false,
    };
    let message = match &err.variant {
        ErrorVariant::CustomError { message } => message.clone(),
        ErrorVariant::ParsingError { .. } if unmatched && found_text != "}" => {
            format!("unexpected {found}: nothing is open for it to close")
        }
        ErrorVariant::ParsingError { .. } if odd_char => {
            let c = found_text.chars().next().unwrap_or(' ');
            if c.is_whitespace() || c.is_control() || INVISIBLE.contains(&c) {
                format!(
                    "unexpected invisible character U+{:04X}{}",
                    c as u32,
                    match c {
                        '\u{a0}' => " (a no-break space)",
                        '\0' => " (a NUL byte)",
                        '\u{200b}' => " (a zero-width space)",
                        _ => "",
                    }
                )
            } else {
                format!("unexpected character {found}")
            }
        }
        ErrorVariant::ParsingError { .. } if words.is_empty() => {
            if at_end {
                "the file ends too early".to_string()
            } else {
                format!("unexpected {found}")
            }
        }
        ErrorVariant::ParsingError { .. } => {
            let texts: Vec<String> = words.iter().map(Word::text).collect();
            format!("expected {}, found {found}", join_or(&texts))
        }
    };
    let label = if at_end { "the file ends here" } else { "here" };
    let mut d = Diagnostic::error("pm::syntax", message).at(Span::new(pos, end), label);
    let (help, also) = syntax_hint(source, pos, found_text, &words);
    if let Some((span, text)) = also {
        d = d.also(span, text);
    }
    d.help_opt(help)
}

/// Sorts and dedups the expected words, and drops those that another word already covers.
fn tidy_words(mut words: Vec<Word>) -> Vec<Word> {
    let is_token =
        |w: &Word, set: &[&str]| matches!(w, Word::Token(t) if set.contains(&t.as_str()));
    // Many block keywords at one place: the parser was looking for the next block.
    let keywords = words.iter().filter(|w| is_token(w, BLOCK_KEYWORDS)).count();
    if keywords >= 3 {
        words.retain(|w| !is_token(w, BLOCK_KEYWORDS));
        words.push(Word::Kind(A_BLOCK));
    }
    let kinds: Vec<&'static str> = words
        .iter()
        .filter_map(|w| match w {
            Word::Kind(k) => Some(*k),
            _ => None,
        })
        .collect();
    let has = |k: &str| kinds.contains(&k);
    if has(AN_EXPRESSION) {
        // The tokens that start an expression.
        words.retain(|w| !is_token(w, &["(", "-", "!", "if", "."]));
    }
    if has(AN_OPERATOR) {
        words.retain(|w| !is_token(w, &["-"]));
    }
    if has(A_BLOCK) {
        // `stray` (an unknown block) starts with a name: not worth saying.
        words.retain(|w| *w != Word::Kind(A_NAME));
    }
    if has(A_SPECIES_SETTING) {
        words.retain(|w| {
            !is_token(w, &["diffusivity", "boundary"])
                && *w != Word::Kind(A_NAME)
                && *w != Word::Kind(A_SETTING)
        });
    }
    if has(A_SETTING) {
        words.retain(|w| *w != Word::Kind(A_NAME));
    }
    if has(EQ_OR_TILDE) {
        words.retain(|w| !is_token(w, &["=", "~"]));
    }
    // `.` (a member) and `(` (a call) can follow almost any name: only worth saying alone.
    if words.len() > 1 {
        words.retain(|w| !is_token(w, &[".", "("]));
    }
    words.sort();
    words.dedup();
    words
}

/// The end of the token at `pos` and how to show it: a word, a run of punctuation, a quoted
/// string up to the end of its line, one character, or the end of the file.
fn found_token(source: &str, pos: usize) -> (usize, String) {
    let rest = &source[pos..];
    let Some(c) = rest.chars().next() else {
        return (pos, "the end of the file".into());
    };
    let word_char = |c: char| c.is_alphanumeric() || c == '_';
    let punct = |c: char| "=<>!&|+-*/^~.:".contains(c);
    let number =
        c.is_ascii_digit() || (c == '.' && rest[1..].starts_with(|c: char| c.is_ascii_digit()));
    let len = if number {
        // digits, a point, an exponent: `0.5`, `1e-3`
        let b = rest.as_bytes();
        let mut i = 0;
        while i < b.len() {
            let exp_sign = (b[i] == b'-' || b[i] == b'+') && i > 0 && (b[i - 1] | 0x20) == b'e';
            if b[i].is_ascii_alphanumeric() || b[i] == b'.' || exp_sign {
                i += 1;
            } else {
                break;
            }
        }
        i
    } else if word_char(c) {
        rest.find(|c: char| !word_char(c)).unwrap_or(rest.len())
    } else if c == '"' {
        rest.find('\n').unwrap_or(rest.len()).min(40)
    } else if punct(c) {
        rest.find(|c: char| !punct(c)).unwrap_or(rest.len())
    } else {
        c.len_utf8()
    };
    let mut len = len.max(c.len_utf8());
    while !rest.is_char_boundary(len) {
        len -= 1;
    }
    let text = rest[..len].trim_end();
    (pos + len, format!("`{text}`"))
}

/// Calls `f(i, byte)` for each bracket and each newline of `source[from..to]` that is not in a
/// comment or a string (a string ends on its line; an unterminated one is just a quote).
fn scan(source: &str, from: usize, to: usize, mut f: impl FnMut(usize, u8)) {
    let b = source.as_bytes();
    let to = to.min(b.len());
    let mut i = from;
    while i < to {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i + 1 < b.len() && !(b[i] == b'*' && b[i + 1] == b'/') {
                    i += 1;
                }
                i += 1;
            }
            b'"' => {
                let end = (i + 1..b.len()).find(|&j| b[j] == b'"' || b[j] == b'\n');
                if let Some(j) = end.filter(|&j| b[j] == b'"') {
                    i = j;
                }
            }
            c @ (b'(' | b'{' | b'[' | b')' | b'}' | b']' | b'\n') => f(i, c),
            _ => {}
        }
        i += 1;
    }
}

/// The brackets still open at `pos`, outermost first.
fn open_brackets(source: &str, pos: usize) -> Vec<(usize, char)> {
    let mut stack = Vec::new();
    scan(source, 0, pos, |i, c| match c {
        b'(' | b'{' | b'[' => stack.push((i, c as char)),
        b')' | b'}' | b']' => {
            stack.pop();
        }
        _ => {}
    });
    stack
}

fn line_of(source: &str, pos: usize) -> usize {
    source[..pos.min(source.len())].matches('\n').count() + 1
}

fn closer(open: char) -> char {
    match open {
        '(' => ')',
        '[' => ']',
        _ => '}',
    }
}

/// A hint for the commonest slips, and a second place to point at.
fn syntax_hint(
    source: &str,
    pos: usize,
    found: &str,
    words: &[Word],
) -> (Option<String>, Option<(Span, String)>) {
    let expects = |k: &str| words.iter().any(|w| matches!(w, Word::Kind(w) if *w == k));
    let expects_token = |t: &str| words.iter().any(|w| *w == Word::Token(t.into()));
    let before = source[..pos].trim_end();
    let open = open_brackets(source, pos);
    let is_word = found
        .chars()
        .next()
        .is_some_and(|c| c.is_alphanumeric() || c == '_');

    if pos >= source.len() {
        if let Some(&(at, c)) = open.first() {
            return (
                Some(format!(
                    "the `{c}` on line {} is never closed: add the missing `{}`",
                    line_of(source, at),
                    closer(c)
                )),
                Some((Span::new(at, at + 1), "opened here".into())),
            );
        }
        return (None, None);
    }
    if found == "}" && open.is_empty() {
        return (Some("this `}` closes no block: remove it".into()), None);
    }
    if (found == ")" && !open.iter().any(|&(_, c)| c == '('))
        || (found == "]" && !open.iter().any(|&(_, c)| c == '['))
    {
        let opener = if found == ")" { "(" } else { "[" };
        return (
            Some(format!(
                "this `{found}` has no matching `{opener}`: remove it"
            )),
            None,
        );
    }
    // A new block while a block is still open: its `}` is missing.
    let line_start = source[..pos].trim_end_matches([' ', '\t']);
    if BLOCK_KEYWORDS.contains(&found)
        && (line_start.is_empty() || line_start.ends_with('\n'))
        && let Some(&(at, _)) = open.iter().rev().find(|&&(_, c)| c == '{')
    {
        return (
            Some(format!(
                "`{found}` starts a new block, but the `{{` on line {} is not closed yet: add `}}` before `{found}`",
                line_of(source, at)
            )),
            Some((Span::new(at, at + 1), "this `{` is not closed".into())),
        );
    }
    if (found == "if" || found == "else") && expects(A_NAME) {
        return (
            Some(format!(
                "`{found}` is a keyword and cannot be used as a name"
            )),
            None,
        );
    }
    if before.ends_with('=') && expects(AN_EXPRESSION) {
        return (
            Some("write a value after `=`, e.g. `dt = 1e-4`".into()),
            None,
        );
    }
    if (found == "=" || found == "=>") && expects(AN_OPERATOR) {
        return (
            Some("comparisons are written `==`; a single `=` gives a setting its value".into()),
            None,
        );
    }
    if expects_token("else") {
        return (
            Some("`if` needs both branches: `if c1 > 0.5 { 1 } else { 0 }`".into()),
            None,
        );
    }
    if found.starts_with('"') && !found[1..].contains('"') {
        return (
            Some("the closing `\"` is missing: a file name ends on the line it starts".into()),
            None,
        );
    }
    if is_word && expects_token(",") {
        return (Some("separate the items with `,`".into()), None);
    }
    if is_word && expects(AN_OPERATOR) {
        return (
            Some(format!(
                "two values need an operator between them, e.g. `k1 * {found}`"
            )),
            None,
        );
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
        return (Some(help), None);
    }
    if expects_token(")")
        && let Some(&(at, _)) = open.iter().rev().find(|&&(_, c)| c == '(')
    {
        return (
            Some(format!(
                "the `(` on line {} is not closed: add the missing `)`",
                line_of(source, at)
            )),
            Some((Span::new(at, at + 1), "this `(` has no `)`".into())),
        );
    }
    if expects_token("at") && expects_token("when") {
        return (
            Some("an event starts at a time or when a condition holds: `event name at 5 { ... }` or `event name when cell_count > 50 { ... }`".into()),
            None,
        );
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
            return (
                Some(format!(
                    "a boundary condition is written `boundary {side} = {found}(...)`"
                )),
                None,
            );
        }
        if !key.is_empty() && !found.is_empty() && found != "}" {
            return (
                Some(format!("a setting is written `{key} = {found}`")),
                None,
            );
        }
    }
    if expects_token("cells") && before.ends_with("remove") {
        return (
            Some("write `remove cells` or `remove cells where <condition>`".into()),
            None,
        );
    }
    if let Some(op) = before.chars().last().filter(|c| "+-*/^<>&|!".contains(*c))
        && expects(AN_EXPRESSION)
    {
        return (Some(format!("`{op}` needs a value after it")), None);
    }
    (None, None)
}

fn join_or(words: &[String]) -> String {
    match words {
        [] => String::new(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

fn describe(rule: Rule) -> Option<Word> {
    use Word::{Kind, Token};
    let token = |t: &str| Token(t.to_string());
    Some(match rule {
        Rule::EOI => Kind("the end of the file"),
        Rule::model_decl => token("model"),
        Rule::param_decl
        | Rule::time_block
        | Rule::domain_block
        | Rule::tissue_block
        | Rule::types_block
        | Rule::cells_block
        | Rule::kinetic_decl
        | Rule::species_decl
        | Rule::rules_block
        | Rule::contact_block
        | Rule::mechanics_block
        | Rule::numerics_block
        | Rule::event_block
        | Rule::output_block
        | Rule::stray => Kind(A_BLOCK),
        Rule::expr
        | Rule::expr_no_block
        | Rule::or_expr
        | Rule::and_expr
        | Rule::cmp_expr
        | Rule::add_expr
        | Rule::mul_expr
        | Rule::unary_expr
        | Rule::pow_expr
        | Rule::postfix_expr
        | Rule::paren
        | Rule::call
        | Rule::if_expr
        | Rule::number
        | Rule::unary_op => Kind(AN_EXPRESSION),
        Rule::or_op | Rule::and_op | Rule::cmp_op | Rule::add_op | Rule::mul_op | Rule::pow_op => {
            Kind(AN_OPERATOR)
        }
        // `.field` can follow any value: not worth naming among the alternatives.
        Rule::member => return None,
        Rule::ident => Kind(A_NAME),
        Rule::string => Kind("a quoted file name"),
        Rule::setting | Rule::range_setting | Rule::list_setting => Kind(A_SETTING),
        Rule::attr_def | Rule::sampled | Rule::assigned => Kind(EQ_OR_TILDE),
        Rule::region_body | Rule::block => token("{"),
        Rule::diffusivity_item | Rule::boundary_item => Kind(A_SPECIES_SETTING),
        Rule::tissue_load | Rule::tissue_none | Rule::tissue_gen => {
            Kind("a tissue (`load \"file.off\"`, `circle(...)`, `hexagonal(...)` or `none`)")
        }
        Rule::trigger_at => token("at"),
        Rule::trigger_when => token("when"),
        Rule::remove_action | Rule::set_action => {
            Kind("an action (`remove cells where ...` or `set name = ...`)")
        }
        Rule::args | Rule::arg => Kind("an argument"),
        _ => return None,
    })
}

/// The span of a pair without the spaces and comments that pest takes in after a rule that
/// ends in an optional or repeated part (`kinetic k = 1 // note` ends at `1`).
fn span_of(pair: &Pair<Rule>) -> Span {
    let s = pair.as_span();
    Span::new(s.start(), s.start() + content_len(pair.as_str()))
}

/// The length of `text` up to the end of its last character that is not a space or part of
/// a comment.
fn content_len(text: &str) -> usize {
    let b = text.as_bytes();
    if !text.contains("//") && !text.contains("/*") {
        return text.trim_end().len();
    }
    let mut end = 0;
    let mut i = 0;
    while i < b.len() {
        match b[i] {
            b'/' if b.get(i + 1) == Some(&b'/') => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'/' if b.get(i + 1) == Some(&b'*') => {
                i += 2;
                while i < b.len() && !(b[i] == b'*' && b.get(i + 1) == Some(&b'/')) {
                    i += 1;
                }
                i += 2;
            }
            b'"' => {
                i += 1;
                while i < b.len() && b[i] != b'"' && b[i] != b'\n' {
                    i += 1;
                }
                if b.get(i) == Some(&b'"') {
                    i += 1;
                }
                end = i;
            }
            c if c.is_ascii_whitespace() => i += 1,
            _ => {
                i += 1;
                end = i;
            }
        }
    }
    // A multi-byte character's last byte counts as content; `end` is on a char boundary.
    end.min(b.len())
}

fn first(pair: Pair<Rule>) -> Pair<Rule> {
    pair.into_inner()
        .next()
        .expect("grammar guarantees a child")
}

fn ident(pair: Pair<Rule>) -> Ident {
    Ident {
        name: pair.as_str().to_string(),
        span: span_of(&pair),
    }
}

/// The span of the leading keyword of an item: its first word.
fn head_span(pair: &Pair<Rule>) -> Span {
    let s = span_of(pair);
    let text = pair.as_str();
    let n = text
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(text.len());
    Span::new(s.start, s.start + n)
}

fn item(pair: Pair<Rule>) -> Item {
    let span = span_of(&pair);
    let head = head_span(&pair);
    let rule = pair.as_rule();
    let mut inner = pair.into_inner();
    let kind = match rule {
        Rule::param_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Param {
                name,
                value: expr(inner.next().unwrap()),
            }
        }
        Rule::time_block => ItemKind::Time(inner.map(setting).collect()),
        Rule::domain_block => {
            let mut ranges = Vec::new();
            let mut settings = Vec::new();
            for p in inner {
                match p.as_rule() {
                    Rule::range_setting => {
                        let span = span_of(&p);
                        let mut i = p.into_inner();
                        ranges.push(RangeSetting {
                            key: ident(i.next().unwrap()),
                            lo: expr(i.next().unwrap()),
                            hi: expr(i.next().unwrap()),
                            span,
                        });
                    }
                    _ => settings.push(setting(p)),
                }
            }
            ItemKind::Domain { ranges, settings }
        }
        Rule::tissue_block => ItemKind::Tissue(inner.next().map(|p| {
            let span = span_of(&p);
            match p.as_rule() {
                Rule::tissue_load => {
                    let s = first(p);
                    let text = s.as_str();
                    TissueSource::Load {
                        path: text[1..text.len() - 1].to_string(),
                        span: span_of(&s),
                    }
                }
                Rule::tissue_none => TissueSource::None(span),
                _ => {
                    let mut i = p.into_inner();
                    let name = ident(i.next().unwrap());
                    let args = i.next().map(args).unwrap_or_default();
                    TissueSource::Generator(Call { name, args, span })
                }
            }
        })),
        Rule::types_block => ItemKind::CellTypes(inner.map(ident).collect()),
        Rule::cells_block => ItemKind::Cells(inner.map(attr_def).collect()),
        Rule::kinetic_decl => {
            let name = ident(inner.next().unwrap());
            ItemKind::Kinetic {
                name,
                value: region_value(inner.next().unwrap()),
            }
        }
        Rule::species_decl => {
            let name = ident(inner.next().unwrap());
            let items = inner
                .map(|p| {
                    let span = span_of(&p);
                    match p.as_rule() {
                        Rule::diffusivity_item => {
                            SpeciesItem::Diffusivity(region_value(first(p)), span)
                        }
                        Rule::boundary_item => {
                            let mut i = p.into_inner();
                            SpeciesItem::Boundary {
                                side: ident(i.next().unwrap()),
                                condition: call(i.next().unwrap()),
                                span,
                            }
                        }
                        _ => SpeciesItem::Setting(setting(p)),
                    }
                })
                .collect();
            ItemKind::Species { name, items }
        }
        Rule::rules_block => ItemKind::Rules(inner.map(setting).collect()),
        Rule::contact_block => ItemKind::Contact(inner.map(setting).collect()),
        Rule::mechanics_block => ItemKind::Mechanics(inner.map(setting).collect()),
        Rule::numerics_block => ItemKind::Numerics(inner.map(setting).collect()),
        Rule::event_block => {
            let name = ident(inner.next().unwrap());
            let t = inner.next().unwrap();
            let trigger = match t.as_rule() {
                Rule::trigger_at => Trigger::At(expr(first(t))),
                _ => Trigger::When(expr(first(t))),
            };
            let actions = inner
                .map(|p| {
                    let span = span_of(&p);
                    match p.as_rule() {
                        Rule::remove_action => Action::Remove {
                            condition: p.into_inner().next().map(expr),
                            span,
                        },
                        _ => {
                            let mut i = p.into_inner();
                            Action::Set {
                                param: ident(i.next().unwrap()),
                                value: expr(i.next().unwrap()),
                                span,
                            }
                        }
                    }
                })
                .collect();
            ItemKind::Event {
                name,
                trigger,
                actions,
            }
        }
        Rule::output_block => {
            let mut settings = Vec::new();
            let mut lists = Vec::new();
            for p in inner {
                if p.as_rule() == Rule::list_setting {
                    let span = span_of(&p);
                    let mut i = p.into_inner();
                    let key = ident(i.next().unwrap());
                    lists.push(ListSetting {
                        key,
                        items: i.map(ident).collect(),
                        span,
                    });
                } else {
                    settings.push(setting(p));
                }
            }
            ItemKind::Output { settings, lists }
        }
        Rule::stray => ItemKind::Unknown(ident(inner.next().unwrap())),
        r => unreachable!("unexpected top-level rule {r:?}"),
    };
    Item { kind, head, span }
}

fn setting(pair: Pair<Rule>) -> Setting {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    Setting {
        key: ident(i.next().unwrap()),
        value: expr(i.next().unwrap()),
        span,
    }
}

fn attr_def(pair: Pair<Rule>) -> AttrDef {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    let v = i.next().unwrap();
    let value = match v.as_rule() {
        Rule::sampled => AttrValue::Sampled(call(first(v))),
        _ => AttrValue::Assigned(expr(first(v))),
    };
    AttrDef { name, value, span }
}

fn region_value(pair: Pair<Rule>) -> RegionValue {
    let span = span_of(&pair);
    match pair.as_rule() {
        Rule::assigned => RegionValue::Uniform(expr(first(pair))),
        _ => RegionValue::Regions(pair.into_inner().map(attr_def).collect(), span),
    }
}

fn call(pair: Pair<Rule>) -> Call {
    let span = span_of(&pair);
    let mut i = pair.into_inner();
    let name = ident(i.next().unwrap());
    Call {
        name,
        args: i.next().map(args).unwrap_or_default(),
        span,
    }
}

fn args(pair: Pair<Rule>) -> Vec<Arg> {
    pair.into_inner()
        .map(|a| {
            let span = span_of(&a);
            let mut parts: Vec<Pair<Rule>> = a.into_inner().collect();
            let value = expr(parts.pop().unwrap());
            let name = parts.pop().map(ident);
            Arg { name, value, span }
        })
        .collect()
}

fn expr(pair: Pair<Rule>) -> Expr {
    let (e, depth) = expr_at(pair);
    DEEPEST.with(|d| {
        if depth > d.get().0 {
            d.set((depth, e.span));
        }
    });
    e
}

/// An expression and its depth (the longest chain of operators, calls and `if`s from its top
/// to a leaf), which later stages walk recursively.
fn expr_at(pair: Pair<Rule>) -> (Expr, usize) {
    let span = span_of(&pair);
    let node = |kind, span| Expr { kind, span };
    match pair.as_rule() {
        Rule::expr | Rule::expr_no_block | Rule::primary | Rule::block => expr_at(first(pair)),
        Rule::paren => {
            let (mut e, d) = expr_at(first(pair));
            e.span = span;
            (e, d)
        }
        Rule::if_expr => {
            let mut i = pair.into_inner();
            let (cond, a) = expr_at(i.next().unwrap());
            let (then, b) = expr_at(i.next().unwrap());
            let (other, c) = expr_at(i.next().unwrap());
            (
                node(
                    ExprKind::If(Box::new(cond), Box::new(then), Box::new(other)),
                    span,
                ),
                1 + a.max(b).max(c),
            )
        }
        Rule::or_expr | Rule::and_expr | Rule::cmp_expr | Rule::add_expr | Rule::mul_expr => {
            let mut i = pair.into_inner();
            let (mut lhs, mut depth) = expr_at(i.next().unwrap());
            while let Some(op) = i.next() {
                let (rhs, d) = expr_at(i.next().unwrap());
                let op = binop(op.as_str());
                let span = lhs.span.to(rhs.span);
                lhs = node(ExprKind::Binary(op, Box::new(lhs), Box::new(rhs)), span);
                depth = 1 + depth.max(d);
            }
            (lhs, depth)
        }
        Rule::pow_expr => {
            let mut i = pair.into_inner();
            let (base, a) = expr_at(i.next().unwrap());
            match (i.next(), i.next()) {
                (Some(_), Some(rhs)) => {
                    let (rhs, b) = expr_at(rhs);
                    (
                        node(
                            ExprKind::Binary(BinOp::Pow, Box::new(base), Box::new(rhs)),
                            span,
                        ),
                        1 + a.max(b),
                    )
                }
                _ => (base, a),
            }
        }
        Rule::unary_expr => {
            let parts: Vec<Pair<Rule>> = pair.into_inner().collect();
            let (ops, operand) = parts.split_at(parts.len() - 1);
            let (mut e, mut depth) = expr_at(operand[0].clone());
            for op in ops.iter().rev() {
                let op_span = span_of(op);
                let op = if op.as_str() == "-" {
                    UnOp::Neg
                } else {
                    UnOp::Not
                };
                e = Expr {
                    span: op_span.to(e.span),
                    kind: ExprKind::Unary(op, Box::new(e)),
                };
                depth += 1;
            }
            (e, depth)
        }
        Rule::postfix_expr => {
            let mut i = pair.into_inner();
            let (mut e, mut depth) = expr_at(i.next().unwrap());
            for m in i {
                let field = ident(first(m));
                let span = e.span.to(field.span);
                e = node(ExprKind::Member(Box::new(e), field), span);
                depth += 1;
            }
            (e, depth)
        }
        Rule::call => {
            // The arguments go through `expr`, which notes their depth in DEEPEST: collect
            // theirs alone, then keep the larger of theirs and what was there before.
            let before = DEEPEST.with(|d| d.replace((0, span)));
            let c = call(pair);
            let args = DEEPEST.with(|d| d.get());
            DEEPEST.with(|d| d.set(if before.0 >= args.0 { before } else { args }));
            (node(ExprKind::Call(c), span), 1 + args.0)
        }
        Rule::ident => (node(ExprKind::Name(ident(pair)), span), 1),
        Rule::number => (
            // The grammar only admits decimal literals, which Rust parses (overflow gives inf,
            // which the checker reports).
            node(
                ExprKind::Number(pair.as_str().parse().unwrap_or(f64::INFINITY)),
                span,
            ),
            1,
        ),
        r => unreachable!("unexpected expression rule {r:?}"),
    }
}

fn binop(s: &str) -> BinOp {
    match s {
        "||" => BinOp::Or,
        "&&" => BinOp::And,
        "==" => BinOp::Eq,
        "!=" => BinOp::Ne,
        "<" => BinOp::Lt,
        "<=" => BinOp::Le,
        ">" => BinOp::Gt,
        ">=" => BinOp::Ge,
        "+" => BinOp::Add,
        "-" => BinOp::Sub,
        "*" => BinOp::Mul,
        "/" => BinOp::Div,
        _ => BinOp::Pow,
    }
}
