//! The bounds of the front end (issue 22, items 1 and 2): no input, however deep, long or
//! large, overflows the stack or panics in the renderer. Nesting beyond the limits is
//! `pm::too-deep` at its place; a diagnostic on a line of any length is drawn, cut around
//! its place, with the line and column of the whole text.

use polymorph::lang::check::{Checked, Options, check_source};
use polymorph::lang::diagnostics::Renderer;
use polymorph::lang::parse::{MAX_DEPTH, MAX_NESTING};
use std::path::Path;

const BODY: &str = "time { dt = 1e-4; end = 0.001; frames = 1 }\n\
                    domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\ntissue { none }\n";

/// Checks and renders `src` in a thread with a stack of `stack` bytes, so that a pass that
/// recurses past its bound aborts the test instead of passing by luck on a large stack.
fn check_in_thread(src: String, stack: usize) -> (Checked, String) {
    std::thread::Builder::new()
        .stack_size(stack)
        .spawn(move || {
            let checked = check_source(&src, Path::new("deep.pm"), &Options::default());
            let shown = Renderer::plain().render_all(&checked.diagnostics, "deep.pm", &src);
            (checked, shown)
        })
        .unwrap()
        .join()
        .expect("the checker returns")
}

/// The generated expressions: (what, the text of `n` terms or levels, the depth it has).
fn shapes(n: usize) -> Vec<(&'static str, String, usize)> {
    let k = n.max(1);
    vec![
        ("a chain of `^`", vec!["2"; k].join("^"), k),
        (
            "an `else if` chain",
            format!(
                "if true {{ 1 }}{} else {{ 2 }}",
                " else if true { 1 }".repeat(k - 1)
            ),
            k + 1,
        ),
        ("a sum", vec!["1"; k].join(" + "), k),
        ("a product", vec!["1"; k].join("*"), k),
        ("unary minus", format!("{}1", "-".repeat(k - 1)), k),
        ("`^` with unary minus", vec!["2"; k].join("^-"), 2 * k - 1),
        (
            "a chain of comparisons joined by `&&`",
            vec!["(1 < 2)"; k].join(" && "),
            k + 1,
        ),
    ]
}

fn assert_bounded(src: String, depth: usize, what: &str, stack: usize) {
    let len = src.len();
    let (checked, shown) = check_in_thread(src, stack);
    let deep = checked
        .diagnostics
        .iter()
        .find(|d| d.code == "pm::too-deep");
    if depth > MAX_DEPTH {
        let d = deep.unwrap_or_else(|| {
            panic!(
                "{what} {depth} deep: no pm::too-deep in {:?}",
                checked.diagnostics
            )
        });
        let at = d.primary.as_ref().expect("located").span;
        assert!(at.start < at.end && at.end <= len, "{what}: {at:?}");
        assert!(shown.contains("pm::too-deep"), "{what}: {shown}");
        assert!(checked.ir.is_none());
    } else {
        assert!(
            deep.is_none(),
            "{what} {depth} deep is within the limit: {deep:?}"
        );
    }
}

#[test]
fn every_shape_of_deep_expression_is_bounded_on_small_and_main_sized_stacks() {
    for stack in [2 << 20, 8 << 20] {
        for n in [10, 500, MAX_DEPTH - 1, MAX_DEPTH + 1, 3_000, 5_700, 100_000] {
            for (what, expr, depth) in shapes(n) {
                let src = format!("param p = {expr}\n{BODY}");
                assert_bounded(src, depth, what, stack);
            }
        }
    }
}

#[test]
fn the_reported_reproducers_are_located_errors() {
    // `param p = 2^2^...^2` with 3,000 terms, alone in a file, and an `if` chain of 5,700.
    let pow = format!("param p = {}", vec!["2"; 3000].join("^"));
    let chain = format!(
        "param p = if true {{ 1 }}{} else {{ 2 }}",
        " else if true { 1 }".repeat(5_700)
    );
    for src in [pow, chain] {
        let (checked, shown) = check_in_thread(src, 2 << 20);
        let d = &checked.diagnostics[0];
        assert_eq!(d.code, "pm::too-deep", "{shown}");
        assert!(
            d.message.contains("more than the 1000 allowed"),
            "{}",
            d.message
        );
        assert!(shown.contains("deep.pm:1:"), "{shown}");
    }
}

#[test]
fn nesting_without_expressions_is_bounded_too() {
    let n = 100_000;
    let cases = [
        // Brackets, calls, blocks, and `if`s in the conditions of `if`s.
        format!("param p = {}1{}", "(".repeat(n), ")".repeat(n)),
        format!("param p = {}1{}", "max(1, ".repeat(n), ")".repeat(n)),
        format!("param p = {}", "if ".repeat(n)),
        format!("species c {{ {} }}", "{".repeat(n)),
        format!("param p = {}", "[".repeat(n)),
    ];
    for stack in [2 << 20, 8 << 20] {
        for src in &cases {
            let (checked, shown) = check_in_thread(src.clone(), stack);
            let d = &checked.diagnostics[0];
            assert_eq!(d.code, "pm::too-deep", "{shown}");
            assert!(d.message.contains(&format!("more than {MAX_NESTING} deep")));
        }
    }
    // Within the bound, brackets in comments and strings do not count.
    let commented = format!("// {}\nparam p = 1\n{BODY}", "(".repeat(1000));
    let (checked, _) = check_in_thread(commented, 2 << 20);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
    let nested = format!("param p = {}1{}\n{BODY}", "(".repeat(60), ")".repeat(60));
    let (checked, _) = check_in_thread(nested, 2 << 20);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
}

/// The header line of the first diagnostic: `[file:line:column]`.
fn header(shown: &str) -> &str {
    let at = shown.find("─[").expect("a located diagnostic") + "─[".len();
    &shown[at..at + shown[at..].find(']').unwrap()]
}

/// The diagnostic with this code, drawn alone.
fn drawn(checked: &Checked, code: &str, src: &str) -> String {
    let d = checked
        .diagnostics
        .iter()
        .find(|d| d.code == code)
        .unwrap_or_else(|| panic!("no {code} in {:?}", checked.diagnostics));
    Renderer::plain().render(d, "deep.pm", src)
}

#[test]
fn a_diagnostic_past_column_65536_is_drawn_with_its_place() {
    // `python3 -c "print(' '*65536+'x')" > c.pm` panicked inside miette.
    let src = format!("{}x\n", " ".repeat(65_536));
    let (checked, shown) = check_in_thread(src.clone(), 8 << 20);
    assert_eq!(
        header(&drawn(&checked, "pm::unknown-block", &src)),
        "deep.pm:1:65537"
    );
    // The line is cut around the place: no line of the drawing is longer than a screen.
    assert!(shown.lines().all(|l| l.chars().count() < 200), "{shown}");
    // A name of 70,000 characters, in the message and under its label.
    let name = "a".repeat(70_000);
    let src = format!("{BODY}{name} {{ }}\n");
    let (checked, shown) = check_in_thread(src.clone(), 8 << 20);
    assert_eq!(
        header(&drawn(&checked, "pm::unknown-block", &src)),
        "deep.pm:4:1"
    );
    assert!(shown.contains("(70000 characters)"), "{shown}");
    assert!(shown.lines().all(|l| l.chars().count() < 200), "{shown}");
    // After a long line, a short one keeps its own numbers.
    let src = format!("param p = {}\nparam q = 1 +\n", "1 + ".repeat(20_000) + "1");
    let (checked, shown) = check_in_thread(src, 8 << 20);
    assert!(checked.has_errors());
    assert!(shown.lines().all(|l| l.chars().count() < 200), "{shown}");
}

#[test]
fn a_100_mb_expression_on_one_line_is_a_located_error() {
    // 50 million terms: refused by the token bound before pest sees it, at its place.
    let src = format!("{BODY}param p = {}1\n", "1+".repeat(50_000_000));
    let (checked, shown) = check_in_thread(src, 8 << 20);
    let d = &checked.diagnostics[0];
    assert_eq!(d.code, "pm::too-large", "{shown}");
    assert!(header(&shown).starts_with("deep.pm:4:"), "{shown}");
    assert!(shown.lines().all(|l| l.chars().count() < 200), "{shown}");
}

#[test]
fn a_million_comment_lines_do_not_hit_the_parser_s_bound() {
    // The bound on the parser's work grows with the text, so padding a valid model with
    // comments does not make it invalid.
    let src = format!("{}{BODY}", "// a comment line\n".repeat(1_000_000));
    let (checked, _) = check_in_thread(src, 8 << 20);
    assert!(!checked.has_errors(), "{:?}", checked.diagnostics);
}

#[test]
fn the_deepest_allowed_expression_compiles_and_dumps_on_a_small_stack() {
    // A reaction 999 deep is not folded away: the IR dump, the code generator and the
    // interpreter's setup walk it whole, on a 2 MiB thread.
    let deep = [
        vec!["c"; MAX_DEPTH - 1].join(" + "),
        format!("{}c", "-".repeat(MAX_DEPTH - 1)),
        vec!["c"; MAX_DEPTH - 1].join("^"),
        format!(
            "if c < 1 {{ c }}{} else {{ 2 * c }}",
            " else if c < 2 { c }".repeat(MAX_DEPTH - 3)
        ),
    ];
    for reaction in deep {
        let src = format!("{BODY}species c {{ diffusivity = 1; reaction = {reaction} }}\n");
        std::thread::Builder::new()
            .stack_size(2 << 20)
            .spawn(move || {
                let checked = check_source(&src, Path::new("deep.pm"), &Options::default());
                let ir = checked
                    .ir
                    .unwrap_or_else(|| panic!("{:?}", checked.diagnostics));
                assert!(!polymorph::ir::dump::dump(&ir).is_empty());
                let specs = polymorph::jit::kernel::kernel_specs(&ir);
                polymorph::jit::codegen::compile(&ir.arena, &specs).expect("compiles");
            })
            .unwrap()
            .join()
            .expect("no overflow");
    }
}
