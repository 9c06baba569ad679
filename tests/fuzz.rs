//! Generated input for the front end: random bytes, and random mutations of the bundled
//! models (truncations, deleted or duplicated tokens, swapped names). Whatever the input,
//! the checker returns (no panic, no hang), and every error it reports has a place in the text.

mod common;

use common::models::bundled;
use common::root;
use polymorph::lang::check::{Options, check_source};
use proptest::prelude::*;
use std::path::Path;
use std::time::{Duration, Instant};

fn examples() -> Vec<String> {
    bundled()
        .iter()
        .map(|p| std::fs::read_to_string(p).unwrap())
        .collect()
}

/// Splits text into tokens (names, numbers, single symbols) and the whitespace between them.
fn tokens(s: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    let mut cur = String::new();
    let class = |c: char| {
        if c.is_alphanumeric() || c == '_' || c == '.' {
            0
        } else if c.is_whitespace() {
            1
        } else {
            2
        }
    };
    for c in s.chars() {
        if let Some(last) = cur.chars().last()
            && (class(last) != class(c) || class(c) == 2)
        {
            out.push(std::mem::take(&mut cur));
        }
        cur.push(c);
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

#[derive(Debug, Clone)]
enum Mutation {
    Truncate(usize),
    Delete(usize),
    Duplicate(usize),
    /// Put the name at one place in place of the name at another.
    SwapNames(usize, usize),
    InsertByte(usize, u8),
}

fn mutate(src: &str, muts: &[Mutation]) -> String {
    let mut toks = tokens(src);
    for m in muts {
        if toks.is_empty() {
            break;
        }
        let n = toks.len();
        match *m {
            Mutation::Truncate(i) => toks.truncate(i % n),
            Mutation::Delete(i) => {
                toks.remove(i % n);
            }
            Mutation::Duplicate(i) => {
                let t = toks[i % n].clone();
                toks.insert(i % n, t);
            }
            Mutation::SwapNames(i, j) => {
                let names: Vec<usize> = (0..n)
                    .filter(|&k| toks[k].chars().next().is_some_and(|c| c.is_alphabetic()))
                    .collect();
                if !names.is_empty() {
                    let (a, b) = (names[i % names.len()], names[j % names.len()]);
                    toks[a] = toks[b].clone();
                }
            }
            Mutation::InsertByte(i, b) => {
                let c = char::from(b % 96 + 32);
                toks.insert(i % n, c.to_string());
            }
        }
    }
    toks.concat()
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        any::<usize>().prop_map(Mutation::Truncate),
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Duplicate),
        (any::<usize>(), any::<usize>()).prop_map(|(a, b)| Mutation::SwapNames(a, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(a, b)| Mutation::InsertByte(a, b)),
    ]
}

/// Runs the checker and asserts what users rely on, whatever the input.
fn check_robust(src: &str) {
    let path = root().join("models/fuzz.pm");
    let start = Instant::now();
    let checked = check_source(src, &path, &Options::default());
    assert!(
        start.elapsed() < Duration::from_secs(5),
        "the checker took {:?}",
        start.elapsed()
    );
    for d in checked.diagnostics.iter().filter(|d| d.is_error()) {
        let label = d
            .primary
            .as_ref()
            .unwrap_or_else(|| panic!("error without a location: {d:?}\n--- input:\n{src}"));
        assert!(
            label.span.start <= label.span.end && label.span.end <= src.len(),
            "span out of the text: {d:?}"
        );
        assert!(!d.message.is_empty());
    }
    assert_eq!(checked.ir.is_some(), !checked.has_errors());
    // Rendering never fails either.
    let _ = polymorph::lang::diagnostics::Renderer::plain().render_all(
        &checked.diagnostics,
        "fuzz.pm",
        src,
    );
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check_robust(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn random_tokens(words in proptest::collection::vec(prop_oneof![
        Just("species"), Just("c1"), Just("{"), Just("}"), Just("("), Just(")"), Just("="),
        Just("reaction"), Just("if"), Just("else"), Just("1e-3"), Just("-"), Just("^"),
        Just("cell"), Just("."), Just("type"), Just("time"), Just("dt"), Just(";"), Just(".."),
        Just("~"), Just("lognormal"), Just("mean"), Just(":"), Just(","), Just("event"),
        Just("at"), Just("when"), Just("set"), Just("remove"), Just("cells"), Just("where"),
        Just("\n"), Just("/*"), Just("//"), Just("\""), Just("domain"), Just("x")], 0..60)) {
        check_robust(&words.join(" "));
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 6000, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn mutated_examples(which in any::<usize>(), muts in proptest::collection::vec(mutation(), 1..6)) {
        let ex = examples();
        let src = mutate(&ex[which % ex.len()], &muts);
        check_robust(&src);
    }
}

#[test]
fn unmutated_examples_pass_the_same_checks() {
    for src in examples() {
        check_robust(&src);
        assert_eq!(mutate(&src, &[]), src, "tokenising loses nothing");
    }
}

#[test]
fn long_operator_chains_are_refused_not_overflowed() {
    // No brackets: chained operators alone make the tree deep. The checker, the lowering,
    // the code generator and the interpreter all walk it recursively.
    let body = "time { dt = 1e-4; end = 0.001; frames = 1 }\n\
                domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\ntissue { none }\n";
    for chain in [
        "1 + ".repeat(15_000) + "1",
        "-".repeat(30_000) + "1",
        "1 * ".repeat(5_000) + "1",
    ] {
        let src = format!("param p = {chain}\n{body}");
        let checked = check_source(&src, Path::new("chain.pm"), &Options::default());
        assert!(checked.has_errors());
        let d = &checked.diagnostics[0];
        assert_eq!(d.code, "pm::syntax");
        assert!(
            d.message.contains("more than the 1000 allowed"),
            "{}",
            d.message
        );
    }
    // 999 additions are within the limit and check cleanly.
    let src = format!("param p = {}1\n{body}", "1 + ".repeat(999));
    let checked = check_source(&src, Path::new("chain.pm"), &Options::default());
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
}

#[test]
fn a_byte_order_mark_is_whitespace() {
    // Windows editors start UTF-8 files with U+FEFF.
    for src in examples() {
        let checked = check_source(
            &format!("\u{feff}{src}"),
            Path::new("models/bom.pm"),
            &Options::default(),
        );
        assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    }
}

#[test]
fn deep_nesting_is_refused_not_overflowed() {
    let src = format!("param p = {}1{}", "(".repeat(100_000), ")".repeat(100_000));
    let checked = check_source(&src, Path::new("deep.pm"), &Options::default());
    assert!(checked.has_errors());
    assert_eq!(checked.diagnostics[0].code, "pm::syntax");
}
