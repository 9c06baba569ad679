//! What the parser expected at the place it failed, in words: the rules and tokens it tried,
//! named and tidied.

use super::grammar::{BLOCK_KEYWORDS, Rule};

/// What the parser expected, in words, at the furthest place it got to.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub(super) enum Word {
    /// A literal token, shown in backticks: `else`, `}`.
    Token(String),
    /// A kind of thing: "an expression", "a name".
    Kind(&'static str),
}

impl Word {
    pub(super) fn text(&self) -> String {
        match self {
            Word::Token(t) => format!("`{t}`"),
            Word::Kind(k) => k.to_string(),
        }
    }
}

const A_BLOCK: &str = "a block (`param`, `time`, `domain`, `species`, ...)";
pub(super) const AN_EXPRESSION: &str = "an expression";
pub(super) const AN_OPERATOR: &str = "an operator";
pub(super) const A_NAME: &str = "a name";
const A_SETTING: &str = "a setting (`name = value`)";
const A_SPECIES_SETTING: &str =
    "a species setting (`diffusivity`, `boundary`, `reaction`, `initial`, ...)";
const EQ_OR_TILDE: &str = "`=` or `~`";

/// A literal token the parser tried, as a word; `None` for layout (spaces, comments) and for
/// pieces of tokens (digits, letters, the `e` of an exponent) that the rule words cover.
/// (pest does not export its token type; its text is enough: a character range shows as
/// `a..z`, a case-insensitive token in capitals, a built-in rule as `BUILTIN_RULE`.)
pub(super) fn token_word(token: &str) -> Option<Word> {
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

/// Sorts and dedups the expected words, and drops those that another word already covers.
pub(super) fn tidy_words(mut words: Vec<Word>) -> Vec<Word> {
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

pub(super) fn join_or(words: &[String]) -> String {
    match words {
        [] => String::new(),
        [a] => a.to_string(),
        [init @ .., last] => format!("{} or {last}", init.join(", ")),
    }
}

pub(super) fn describe(rule: Rule) -> Option<Word> {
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
        | Rule::state_decl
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
        Rule::type_colour => Kind("a quoted colour (`\"#1f77b4\"`)"),
        Rule::setting | Rule::range_setting | Rule::list_setting => Kind(A_SETTING),
        Rule::attr_def | Rule::sampled | Rule::assigned => Kind(EQ_OR_TILDE),
        Rule::region_body | Rule::block => token("{"),
        Rule::diffusivity_item | Rule::boundary_item => Kind(A_SPECIES_SETTING),
        Rule::exchange_item => {
            Kind("a state setting (`initial`, `rate`, `division` or `exchange SPECIES = ...`)")
        }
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
