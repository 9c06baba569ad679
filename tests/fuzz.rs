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
        assert_eq!(d.code, "pm::too-deep");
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
    assert_eq!(checked.diagnostics[0].code, "pm::too-deep");
}

/// A small deterministic generator (xorshift64*), so that a failure is reproducible from its
/// case number.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn pick<'a>(&mut self, xs: &[&'a str]) -> &'a str {
        xs[self.below(xs.len())]
    }
}

/// A number: ordinary, tiny, huge, past f64's range, or with many digits.
fn number(r: &mut Rng) -> String {
    match r.below(8) {
        0 => "1e308".into(),
        1 => "1e400".into(),
        2 => "1e-400".into(),
        3 => "9".repeat(1 + r.below(400)),
        4 => format!("{}", r.below(1_000_000_000)),
        5 => "0".into(),
        _ => format!("{}.{}", r.below(100), r.below(1000)),
    }
}

/// An expression from the grammar's operators, calls, `if`s and names, `depth` levels deep
/// at most.
fn expression(r: &mut Rng, depth: usize) -> String {
    const NAMES: &[&str] = &[
        "c",
        "k",
        "p",
        "t",
        "pi",
        "cell.area",
        "cell.type",
        "cell.d",
        "a.type",
        "b.type",
        "inside",
        "founder",
        "x",
        "y",
        "grad(c)",
        "cell.perimeter",
    ];
    if depth == 0 || r.below(3) == 0 {
        return if r.below(2) == 0 {
            number(r)
        } else {
            r.pick(NAMES).into()
        };
    }
    let sub = |r: &mut Rng| expression(r, depth - 1);
    match r.below(7) {
        0 => format!("-{}", sub(r)),
        1 => format!("({})", sub(r)),
        2 => format!("if {} {{ {} }} else {{ {} }}", sub(r), sub(r), sub(r)),
        3 => format!(
            "{}({}, {})",
            r.pick(&["max", "min", "exp", "hill", "vec", "norm", "dot", "sqrt"]),
            sub(r),
            sub(r)
        ),
        _ => format!(
            "{} {} {}",
            sub(r),
            r.pick(&["+", "-", "*", "/", "^", "<", ">=", "==", "&&", "||"]),
            sub(r)
        ),
    }
}

/// A model put together from the language's blocks with random settings and expressions.
fn generated_model(r: &mut Rng) -> String {
    let mut m = String::new();
    if r.below(3) > 0 {
        m.push_str(&format!("param p = {}\n", expression(r, 3)));
    }
    m.push_str(&format!(
        "time {{ dt = {}; end = {}; frames = {} }}\n",
        r.pick(&["1e-4", "5e-3", "1e-300", "0", "-1", "1e9"]),
        r.pick(&["1", "0.001", "1e15", "1e300", "p"]),
        r.pick(&["1", "10", "7", "1e9", "0"])
    ));
    m.push_str(&format!(
        "domain {{ x = -5 .. 5; y = -5 .. 5; dx = {} }}\n",
        r.pick(&["0.5", "0.3", "1e-6", "0", "11"])
    ));
    m.push_str(&format!(
        "tissue {{ {} }}\n",
        r.pick(&[
            "none",
            "circle(radius: 1, vertices: 40)",
            "circle(radius: 4, vertices: 1e7)",
            "hexagonal(rows: 3, cols: 3, size: 0.5)",
            "circle(radius: 1e9)",
        ])
    ));
    if r.below(2) == 0 {
        m.push_str("cell types { founder, growing }\n");
    }
    if r.below(2) == 0 {
        m.push_str(&format!(
            "cells {{ d ~ normal(mean: {}, sd: 0.1) }}\n",
            number(r)
        ));
    }
    if r.below(2) == 0 {
        m.push_str(&format!("kinetic k = {}\n", expression(r, 2)));
    }
    if r.below(4) > 0 {
        m.push_str(&format!(
            "species c {{ diffusivity {{ inside = {}; outside = 1 }}; reaction = {}; \
             boundary {} = dirichlet({}); advection = {} }}\n",
            expression(r, 3),
            expression(r, 4),
            r.pick(&["all", "west", "north", "up"]),
            number(r),
            r.pick(&["on", "off"])
        ));
    }
    if r.below(2) == 0 {
        m.push_str(&format!(
            "rules {{ {} = {} }}\n",
            r.pick(&[
                "growth_rate",
                "acceleration",
                "type",
                "area_stiffness",
                "max_area"
            ]),
            expression(r, 4)
        ));
    }
    if r.below(3) == 0 {
        m.push_str(&format!("contact {{ adhesion = {} }}\n", expression(r, 3)));
    }
    if r.below(3) == 0 {
        m.push_str(&format!(
            "mechanics {{ {} = {} }}\n",
            r.pick(&[
                "repulsion_stiffness",
                "damping",
                "max_edge_length",
                "min_edge_length"
            ]),
            number(r)
        ));
    }
    if r.below(3) == 0 {
        m.push_str(&format!(
            "numerics {{ advection = {}; diffusion_form = {} }}\n",
            r.pick(&["central", "upwind", "van_leer"]),
            r.pick(&["pointwise", "conservative"])
        ));
    }
    m
}

/// One of the harsher edits: deep nesting, a long line, a huge number or name, bytes that
/// are not UTF-8, a long chain.
fn harsh_edit(r: &mut Rng, src: &[u8]) -> Vec<u8> {
    let at = r.below(src.len() + 1);
    let (head, tail) = src.split_at(at);
    let n = [10, 70, 1100, 20_000][r.below(4)];
    let insert: Vec<u8> = match r.below(8) {
        0 => format!("{}1{}", "(".repeat(n), ")".repeat(n)).into_bytes(),
        1 => format!("{}1", "1 + ".repeat(n)).into_bytes(),
        2 => vec!["2"; n].join("^").into_bytes(),
        3 => " ".repeat(70_000).into_bytes(),
        4 => "a".repeat(n * 4).into_bytes(),
        5 => vec![0xff, 0xc3, 0x28, 0xe9][r.below(4)..].to_vec(),
        6 => format!(
            "if true {{ 1 }}{} else {{ 2 }}",
            " else if true { 1 }".repeat(n)
        )
        .into_bytes(),
        _ => number(r).into_bytes(),
    };
    [head, &insert[..], tail].concat()
}

/// The model of case `i`: generated, a bundled model mutated, or either with a harsh edit.
fn fuzz_case(i: u64, examples: &[String]) -> Vec<u8> {
    let mut r = Rng(0x9e37_79b9_7f4a_7c15 ^ i.wrapping_mul(0x1000_0000_01b3));
    let _ = r.next();
    let base = if r.below(2) == 0 {
        generated_model(&mut r)
    } else {
        let muts: Vec<Mutation> = (0..1 + r.below(4))
            .map(|_| match r.below(5) {
                0 => Mutation::Truncate(r.next() as usize),
                1 => Mutation::Delete(r.next() as usize),
                2 => Mutation::Duplicate(r.next() as usize),
                3 => Mutation::SwapNames(r.next() as usize, r.next() as usize),
                _ => Mutation::InsertByte(r.next() as usize, r.next() as u8),
            })
            .collect();
        mutate(&examples[r.below(examples.len())], &muts)
    };
    let mut bytes = base.into_bytes();
    if r.below(4) == 0 {
        bytes = harsh_edit(&mut r, &bytes);
    }
    bytes
}

/// Everything `check` does with a model in-process: check it, and for a valid one, the
/// summary over the starting cells; the rendered diagnostics. Whether the model is valid,
/// or what went wrong.
fn check_everything(bytes: Vec<u8>) -> Result<bool, String> {
    let path = root().join("models/fuzz.pm");
    let (src, checked) = polymorph::lang::check::check_bytes(bytes, &path, &Options::default());
    for d in checked.diagnostics.iter().filter(|d| d.is_error()) {
        let Some(label) = d.primary.as_ref() else {
            return Err(format!("error without a location: {d:?}"));
        };
        if label.span.start > label.span.end || label.span.end > src.len() {
            return Err(format!("span out of the text: {d:?}"));
        }
    }
    let _ = polymorph::lang::diagnostics::Renderer::plain().render_all(
        &checked.diagnostics,
        "fuzz.pm",
        &src,
    );
    if let Some(ir) = &checked.ir {
        let a = polymorph::sim::start::assess(ir, &src, "fuzz.pm", 1);
        if !a.ok() && a.errors.is_empty() && a.unstable_lines().next().is_none() {
            return Err("refused with no reason".into());
        }
    }
    Ok(checked.ir.is_some())
}

/// The cases the in-process fuzz test checks; the wall-clock limit per case is generous
/// (a hang is minutes), so a loaded machine does not make it flaky.
const FUZZ_CASES: u64 = 10_000;
const HANG: Duration = Duration::from_secs(60);

#[test]
fn ten_thousand_generated_and_mutated_models_never_panic_hang_or_refuse_silently() {
    let ex = examples();
    let (tx, rx) = std::sync::mpsc::channel::<(u64, Result<bool, String>)>();
    let worker = std::thread::Builder::new()
        .stack_size(8 << 20)
        .spawn(move || {
            for i in 0..FUZZ_CASES {
                let bytes = fuzz_case(i, &ex);
                let result =
                    std::panic::catch_unwind(|| check_everything(bytes)).unwrap_or_else(|p| {
                        let why = p
                            .downcast_ref::<String>()
                            .cloned()
                            .or_else(|| p.downcast_ref::<&str>().map(|s| s.to_string()))
                            .unwrap_or_default();
                        Err(format!("panicked: {why}"))
                    });
                if tx.send((i, result)).is_err() {
                    return;
                }
            }
        })
        .unwrap();
    let started = Instant::now();
    let mut failures = Vec::new();
    let mut valid = 0;
    for expected in 0..FUZZ_CASES {
        match rx.recv_timeout(HANG) {
            Ok((i, Err(why))) => failures.push(format!("case {i}: {why}")),
            Ok((_, Ok(v))) => valid += usize::from(v),
            Err(_) => panic!("case {expected} ran for more than {HANG:?}: a hang"),
        }
    }
    worker.join().unwrap();
    assert!(
        failures.is_empty(),
        "{} failures:\n{}",
        failures.len(),
        failures.join("\n")
    );
    // Both sides are reached: the summary of valid models, and the errors of invalid ones.
    assert!(
        (FUZZ_CASES as usize / 50..FUZZ_CASES as usize * 9 / 10).contains(&valid),
        "{valid} of {FUZZ_CASES} cases are valid"
    );
    eprintln!(
        "{FUZZ_CASES} fuzz cases ({valid} valid) in {:?}",
        started.elapsed()
    );
}

/// A sample through the binary: exit 0 or 1 only, and an exit 1 says why on stderr.
#[test]
fn a_sample_through_the_binary_exits_0_or_1_with_a_reason() {
    let ex = examples();
    let dir = std::env::temp_dir().join(format!("pm_fuzz_bin_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for i in (0..FUZZ_CASES).step_by(FUZZ_CASES as usize / 120) {
        let path = dir.join(format!("case{i}.pm"));
        std::fs::write(&path, fuzz_case(i, &ex)).unwrap();
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_polymorph"))
            .arg("check")
            .arg(&path)
            .env("NO_COLOR", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        match out.status.code() {
            Some(0) => {}
            Some(1) => assert!(
                err.contains("error")
                    && (err.contains(&format!("case{i}.pm:")) || err.contains("error: ")),
                "case {i}: exit 1 without a located reason on stderr:\n{err}"
            ),
            c => panic!("case {i}: exit {c:?}\n{err}"),
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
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
        let path = root().join("models/fuzz.pm");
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
