//! Slips that the grammar accepts or reports far from where they are: a late `model` line,
//! an `if` without parentheses, a block keyword taken as a value, a block never closed.

use super::grammar::{BLOCK_KEYWORDS, Rule, block_name};
use super::scan::{line_of, scan};
use super::tree::span_of;
use crate::lang::ast::Span;
use crate::lang::diagnostics::Diagnostic;
use pest::iterators::Pair;

/// The grammar's `stray` item catches unknown blocks (`specie c1 { ... }`) so that the checker
/// can name them with a did-you-mean. Block keywords never start one, except `model`, which
/// the grammar accepts only at the start of the file: a later `model` line is out of place.
pub(super) fn misplaced_model(pair: &Pair<Rule>) -> Option<Diagnostic> {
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
pub(super) fn misplaced_if(file: Pair<Rule>, source: &str) -> Option<Diagnostic> {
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
                // Every operand but the last is followed by an operator (in a chain of `^`,
                // unary operators may come between an operator and its operand).
                for pair in children.windows(2).filter(|w| is_operator(w[1].as_rule())) {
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

fn is_operator(rule: Rule) -> bool {
    matches!(
        rule,
        Rule::or_op | Rule::and_op | Rule::cmp_op | Rule::add_op | Rule::mul_op | Rule::pow_op
    )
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

/// Block keywords are also names, so an unfinished expression (`kinetic k1 =` and nothing
/// after) takes the next block's keyword as its value: `kinetic k1 = species`, and `c1 { ... }`
/// then reads as an unknown block. A block keyword used as a value at the start of a line is
/// that slip; report it where the expression stops.
pub(super) fn keyword_in_expression(pair: Pair<Rule>, source: &str) -> Option<Diagnostic> {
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
pub(super) fn unfinished_before(source: &str, kw: usize) -> Option<Diagnostic> {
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

/// A block whose `{` is never closed swallows the rest of the file, and the parser fails
/// far from the slip: say which block is open and where the next block starts inside it.
/// `error_at` is where the parser failed; a failure before the `{` is another problem.
pub(super) fn unclosed_block(source: &str, error_at: usize) -> Option<Diagnostic> {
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
