//! Generated input for the front end: random bytes, and random mutations of the bundled
//! models (truncations, deleted or duplicated tokens, swapped names). Whatever the input,
//! the checker returns (no panic, no hang), and every error it reports has a place in the text.

use polymorph::lang::check::{Options, check_source};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

fn model_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("models")
}

fn examples() -> Vec<String> {
    let mut v: Vec<(PathBuf, String)> = std::fs::read_dir(model_dir())
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "pm"))
        .map(|p| {
            let s = std::fs::read_to_string(&p).unwrap();
            (p, s)
        })
        .collect();
    v.sort();
    v.into_iter().map(|(_, s)| s).collect()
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
    let path = model_dir().join("fuzz.pm");
    // The checker is fast on any input (no hang, no blow-up): 5 s is far beyond its
    // milliseconds, and a slow check is timed again so that a descheduled test is no failure.
    let timed = || {
        let start = Instant::now();
        let checked = check_source(src, &path, &Options::default());
        (checked, start.elapsed())
    };
    let (mut checked, mut took) = timed();
    if took >= Duration::from_secs(5) {
        (checked, took) = timed();
    }
    assert!(
        took < Duration::from_secs(5),
        "the checker took {took:?}, twice"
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

/// splitmix64: reproducible draws for the engine fuzz (a failure names its seed).
fn splitmix(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Address space a fuzzed run may use: a model that asks for more must be refused with an
/// error, not end in an allocation abort.
const FUZZ_MEMORY_KB: u64 = 4 << 20;

/// Models that check, run by the engine fuzz (well under a minute).
const FUZZ_MODELS: usize = 100;

/// Steps each fuzzed model runs.
const FUZZ_STEPS: f64 = 300.0;

/// The engine on generated models: mutations of the bundled examples (as above, from fixed
/// seeds) that pass the checker are run for FUZZ_STEPS steps by the binary, in a child
/// process under an address-space limit (`ulimit -v`, setrlimit RLIMIT_AS). A model that
/// checks must run, or stop with a clear error: exit 0, 1 or 3, never a panic (101) or an
/// abort (a signal).
#[test]
fn models_that_check_run_without_a_panic_or_an_abort() {
    let ex = examples();
    let dir = std::env::temp_dir().join(format!("pm-engine-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let (mut ran, mut seed) = (0, 0u64);
    let mut failures = Vec::new();
    let mut codes = std::collections::BTreeMap::new();
    while ran < FUZZ_MODELS && seed < 20 * FUZZ_MODELS as u64 {
        seed += 1;
        let mut state = seed;
        let which = splitmix(&mut state) as usize % ex.len();
        let count = 1 + splitmix(&mut state) % 3;
        let muts: Vec<Mutation> = (0..count)
            .map(|_| {
                let (a, b) = (splitmix(&mut state) as usize, splitmix(&mut state) as usize);
                match splitmix(&mut state) % 4 {
                    0 => Mutation::Delete(a),
                    1 => Mutation::Duplicate(a),
                    2 => Mutation::SwapNames(a, b),
                    _ => Mutation::InsertByte(a, b as u8),
                }
            })
            .collect();
        let src = mutate(&ex[which], &muts);
        let path = model_dir().join("fuzz.pm");
        let checked = check_source(&src, &path, &Options::default());
        if checked.has_errors() {
            continue;
        }
        let Some(ir) = checked.ir else { continue };
        ran += 1;
        let file = dir.join(format!("model-{seed}.pm"));
        std::fs::write(&file, &src).unwrap();
        let end = (FUZZ_STEPS * ir.time.dt).min(ir.time.end);
        let out = dir.join(format!("out-{seed}"));
        let o = std::process::Command::new("sh")
            .arg("-c")
            .arg(format!("ulimit -v {FUZZ_MEMORY_KB} && exec \"$0\" \"$@\""))
            .arg(env!("CARGO_BIN_EXE_polymorph"))
            .arg("run")
            .arg(&file)
            .args(["-o", out.to_str().unwrap(), "--quiet", "--frames", "1"])
            .args(["--end", &format!("{end:e}")])
            .output()
            .expect("the binary runs");
        let code = o.status.code();
        *codes.entry(code).or_insert(0) += 1;
        if !matches!(code, Some(0 | 1 | 3)) {
            let err = String::from_utf8_lossy(&o.stderr);
            let tail: String = err.lines().rev().take(6).collect::<Vec<_>>().join(" | ");
            failures.push(format!(
                "seed {seed} (example {which}, {muts:?}): {:?}: {tail}",
                o.status
            ));
        } else {
            let _ = std::fs::remove_file(&file);
        }
        let _ = std::fs::remove_dir_all(&out);
    }
    eprintln!("{ran} models that check, by exit code: {codes:?}");
    assert!(ran >= FUZZ_MODELS, "only {ran} mutated models checked");
    assert!(
        codes.get(&Some(0)).is_some_and(|&n| 2 * n >= ran),
        "most models that check must run to the end: {codes:?}"
    );
    assert!(
        failures.is_empty(),
        "{} of {ran} models that check did not run cleanly (kept in {}):\n{}",
        failures.len(),
        dir.display(),
        failures.join("\n")
    );
    let _ = std::fs::remove_dir_all(&dir);
}
