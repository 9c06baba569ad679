//! A pest error as one diagnostic: the place where the parser got furthest, what it expected
//! there in words, what it found, and a hint.

use super::grammar::{INVISIBLE, Rule};
use super::hints::{missing_operator, syntax_hint};
use super::misplaced::unfinished_before;
use super::scan::open_brackets;
use super::words::{AN_OPERATOR, Word, describe, join_or, tidy_words, token_word};
use crate::lang::ast::Span;
use crate::lang::diagnostics::Diagnostic;

pub(super) fn syntax_error(
    err: &pest::error::Error<Rule>,
    source: &str,
    offset: usize,
) -> Diagnostic {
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
