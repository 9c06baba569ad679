//! The grammar (`grammar/polymorph.pest`) and the words of the language that the syntax
//! messages name.

#[derive(pest_derive::Parser)]
#[grammar = "../grammar/polymorph.pest"]
pub(super) struct PmParser;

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
    "state",
    "rules",
    "contact",
    "mechanics",
    "numerics",
    "event",
    "output",
];

/// How a block is called, from its first word.
pub(super) fn block_name(word: &str) -> &str {
    if word == "cell" { "cell types" } else { word }
}

/// Characters that show as nothing or as a plain space (zero-width spaces and joiners, word
/// joiner), beyond what `char::is_whitespace` and `is_control` cover.
pub(super) const INVISIBLE: [char; 5] =
    ['\u{200b}', '\u{200c}', '\u{200d}', '\u{2060}', '\u{feff}'];
