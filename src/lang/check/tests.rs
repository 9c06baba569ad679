use super::time_domain::nearest_divisor;
use super::*;
use crate::text::{plural, short};

const HEAD: &str = "time { dt = 0.001; end = 1 }\ndomain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\n";

fn check_with(body: &str, overrides: &[(&str, f64)]) -> Checked {
    let src = format!("{HEAD}{body}\n");
    let opts = Options {
        overrides: overrides.iter().map(|&(n, v)| (n.to_string(), v)).collect(),
    };
    check_source(&src, Path::new("test.pm"), &opts)
}

fn check(body: &str) -> Checked {
    check_with(body, &[])
}

fn messages(c: &Checked) -> String {
    c.diagnostics
        .iter()
        .filter(|d| d.is_error())
        .map(|d| {
            format!(
                "{}: {} ({})",
                d.code,
                d.message,
                d.help.clone().unwrap_or_default()
            )
        })
        .collect::<Vec<_>>()
        .join("\n")
}

fn ok(body: &str) -> ModelIr {
    let c = check(body);
    assert!(!c.has_errors(), "{body}\n{}", messages(&c));
    c.ir.expect("a valid model has an IR")
}

fn fails(body: &str, code: &str, needle: &str) {
    let c = check(body);
    let text = messages(&c);
    assert!(c.has_errors(), "{body}: accepted");
    assert!(
        c.diagnostics
            .iter()
            .any(|d| d.code == code && format!("{} {:?}", d.message, d.help).contains(needle)),
        "{body}: no {code} with `{needle}` in\n{text}"
    );
}

#[test]
fn the_implicit_cell_type_is_default_and_can_be_named() {
    let ir = ok("tissue { circle(radius: 1, vertices: 20) }\n\
                 species c { diffusivity = 1; reaction = (cell.type == default) * 2 }\n\
                 rules { type = if cell.area > 10 { default } else { cell.type } }");
    assert_eq!(ir.cell_types, vec!["default".to_string()]);
    // A model's own `default` wins over the implicit type's name.
    let ir = ok("param default = 3\nspecies c { diffusivity = 1; reaction = default }");
    assert_eq!(ir.params[0].value, 3.0);
    // With `cell types`, `default` is just another name.
    ok("cell types { default, other }\nrules { type = if t > 0.5 { other } else { default } }");
    fails(
        "cell types { a1 }\nrules { type = default }",
        "pm::unknown-name",
        "default",
    );
}

#[test]
fn builtin_cell_attributes_are_declared_names() {
    fails("param growth_rate = 1", "pm::reserved-name", "growth_rate");
    fails("kinetic max_area = 1", "pm::reserved-name", "max_area");
    fails(
        "cell types { growth_rate }",
        "pm::reserved-name",
        "growth_rate",
    );
    // Redefining them in `cells` is what `cells` is for.
    ok("cells { growth_rate = 2; max_area ~ uniform(3, 4) }");
}

#[test]
fn an_if_may_end_an_expression_but_is_parenthesised_in_the_middle() {
    ok("rules { growth_rate = 1 + if t > 0.5 { 1 } else { 2 } }");
    ok("rules { growth_rate = 2 * -if t > 0.5 { 1 } else { 2 } }");
    ok("rules { growth_rate = (if t > 0.5 { 1 } else { 2 }) * 2 }");
    ok("rules { acceleration = vec((if t > 0.5 { vec(1, 2) } else { vec(3, 4) }).y, 0) }");
    ok("rules { growth_rate = if t > 0.5 { 1 } else if t > 0.2 { 2 } else { 3 } }");
    ok("event e when (if t > 0.5 { true } else { false }) { remove cells }");
    fails(
        "rules { growth_rate = if t > 0.5 { 1 } else { 2 } + 1 }",
        "pm::syntax",
        "parentheses",
    );
    fails(
        "rules { growth_rate = 1 + if t > 0.5 { 1 } else { 2 } * 2 }",
        "pm::syntax",
        "parentheses",
    );
    fails(
        "event e at if pi > 3 { 1 } else { 2 } { remove cells }",
        "pm::syntax",
        "time of an event",
    );
    fails(
        "rules { growth_rate = if if t > 1 { true } else { false } { 1 } else { 2 } }",
        "pm::syntax",
        "condition of an `if`",
    );
}

#[test]
fn a_semicolon_may_follow_every_top_level_item() {
    let src = "model m;\nparam T = 1;\ntime { dt = 0.001; end = T };\n\
               domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 };\n\
               tissue { circle(radius: 1, vertices: 20) };\ncell types { a1, b1 };\n\
               cells { motility = 1 };\nkinetic k = 1;\nkinetic q { inside = 1 };\n\
               species c { diffusivity = 1 };\nrules { growth_rate = 1 };\n\
               contact { adhesion = 1 };\nmechanics { damping = 10 };\n\
               numerics { diffusion = lod };\nevent e at 0.5 { remove cells };\n\
               output { every = 100 };\n";
    let c = check_source(src, Path::new("m.pm"), &Options::default());
    assert!(!c.has_errors(), "{}", messages(&c));
    let c = check_source(
        "model m;;\ntime { dt = 1; end = 1 }",
        Path::new("m.pm"),
        &Options::default(),
    );
    assert!(c.has_errors(), "two `;` in a row are still a syntax error");
}

#[test]
fn output_every_alone_divides_the_steps() {
    let ir = ok("output { every = 250 }");
    assert_eq!((ir.time.frames, ir.time.every), (4, 250));
    fails("output { every = 300 }", "pm::conflict", "every = 250");
    fails("output { every = 2000 }", "pm::conflict", "more than");
}

#[test]
fn a_diffusivity_is_never_negative() {
    ok("species c { diffusivity { inside ~ constant(0); outside = 0 } }");
    for d in [
        "diffusivity = -1",
        "diffusivity { inside = -1; outside = 1 }",
        "diffusivity { inside ~ constant(-1); outside = 1 }",
        "diffusivity { inside ~ constant(value: -2 * pi); outside = 1 }",
        "diffusivity { inside ~ uniform(-1, 1); outside = 1 }",
        "diffusivity { inside = 1; outside = -1 }",
    ] {
        fails(
            &format!("species c {{ {d} }}"),
            "pm::out-of-range",
            "negative",
        );
    }
}

#[test]
fn non_finite_constants_are_reported_where_they_arise() {
    fails(
        "species c { diffusivity = 1; reaction = c * log(0) }",
        "pm::not-finite",
        "`log(0)` is -inf",
    );
    fails(
        "species c { diffusivity = 1; reaction = c * sqrt(-1) }",
        "pm::not-finite",
        "`sqrt(-1)` is NaN",
    );
    fails(
        "species c { diffusivity = 1; initial = x * (1e308 * 10) }",
        "pm::not-finite",
        "is inf",
    );
    fails(
        "param P = 0\nrules { growth_rate = P ^ -1 }",
        "pm::not-finite",
        "inf",
    );
    // Only once, at the innermost part: not again for what is made of it.
    let c = check("param K = 2 * log(0) + 1");
    let n = c.diagnostics.iter().filter(|d| d.is_error()).count();
    assert_eq!(n, 1, "{}", messages(&c));
    // A part that a constant condition leaves unused is no mistake.
    ok("param P = 0\nspecies c { diffusivity = 1; reaction = if P > 0 { log(P) } else { 0 } }");
    ok("param P = 0\nrules { growth_rate = if P != 0 { 1 / P } else { 1 } }");
    ok("param P = 0\nevent e when P > 0 && log(P) > 1 { remove cells }");
    // Run-time values are not folded, so `log(c)` is no mistake.
    ok("species c { diffusivity = 1; reaction = log(c) }");
}

#[test]
fn set_still_checks_the_definition() {
    let c = check_with("param T = foo", &[("T", 2.0)]);
    assert!(c.has_errors());
    assert!(
        messages(&c).contains("unknown name `foo`"),
        "{}",
        messages(&c)
    );
    let c = check_with("param T = 1\nparam U = 2 * T", &[("T", 5.0)]);
    assert!(!c.has_errors(), "{}", messages(&c));
    let ir = c.ir.unwrap();
    assert_eq!((ir.params[0].value, ir.params[1].value), (5.0, 10.0));
}

#[test]
fn generated_tissues_are_checked_against_the_domain() {
    let ir = ok("tissue { circle(radius: 1, vertices: 20, x: 3, y: -4) }");
    assert_eq!(
        ir.tissue,
        Tissue::Circle {
            radius: 1.0,
            vertices: 20,
            x: 3.0,
            y: -4.0
        }
    );
    ok("tissue { circle(radius: 5, vertices: 20) }");
    fails(
        "tissue { circle(radius: 1, vertices: 20, y: 4.5) }",
        "pm::tissue-outside",
        "x: 0, y: 0",
    );
    fails(
        "tissue { circle(radius: 6, vertices: 20) }",
        "pm::tissue-outside",
        "larger",
    );
    // 5 x 5 hexagons of size 1: x +- 5.5 sqrt(3) / 2 = 4.76, y +- 16 / 4 = 4.
    let ir = ok("tissue { hexagonal(rows: 5, cols: 5, size: 1) }");
    assert!(matches!(
        ir.tissue,
        Tissue::Hexagonal {
            rows: 5,
            cols: 5,
            x: 0.0,
            y: 0.0,
            ..
        }
    ));
    ok("tissue { hexagonal(rows: 2, cols: 2, size: 1, x: 2.5, y: -3) }");
    fails(
        "tissue { hexagonal(rows: 7, cols: 5, size: 1) }",
        "pm::tissue-outside",
        "sheet",
    );
    fails(
        "tissue { hexagonal(rows: 2, cols: 2, size: 1, x: 4) }",
        "pm::tissue-outside",
        "centred at (4, 0)",
    );
}

#[test]
fn mechanics_lengths_and_the_shape_factor_must_be_positive() {
    for name in [
        "edge_thickness",
        "softening_zone",
        "max_edge_length",
        "min_edge_length",
        "shape_factor",
    ] {
        fails(
            &format!("mechanics {{ {name} = 0 }}"),
            "pm::out-of-range",
            "positive",
        );
    }
    // Zero is a valid value of the others.
    ok("mechanics { hardening_zone = 0; damping = 0; min_area = 0; adhesion = 0 }");
    // A close typo gets a did-you-mean, although there are many settings.
    fails(
        "mechanics { edge_thicknes = 1 }",
        "pm::unknown-setting",
        "edge_thickness",
    );
    fails(
        "mechanics { dampign = 1 }",
        "pm::unknown-setting",
        "damping",
    );
    // Nothing close: the 12 closest of the many settings are listed.
    fails(
        "mechanics { stiff = 1 }",
        "pm::unknown-setting",
        "12 closest",
    );
}

#[test]
fn a_normal_with_one_bound_has_its_mean_on_the_kept_side() {
    ok("cells { motility ~ normal(mean: 1, sd: 0.3, min: 0) }");
    ok("cells { motility ~ normal(mean: 1, sd: 0.3, max: 1) }");
    fails(
        "cells { motility ~ normal(mean: 1, sd: 0.3, min: 2) }",
        "pm::out-of-range",
        "above the mean",
    );
    fails(
        "cells { motility ~ normal(1, 0.3, max: 0.5) }",
        "pm::out-of-range",
        "below the mean",
    );
}

#[test]
fn a_duplicate_event_is_checked_too() {
    let c = check("param K = 1\nevent e at 0.1 { set K = 2 }\nevent e at -1 { set K = nope }");
    let text = messages(&c);
    for needle in ["two events", "negative time", "unknown name `nope`"] {
        assert!(text.contains(needle), "no `{needle}` in\n{text}");
    }
}

#[test]
fn hints_fit_the_scope() {
    fails(
        "species c1 { diffusivity = 1; reaction = cell.c1 }",
        "pm::unknown-name",
        "in a reaction, `c1` alone is its concentration",
    );
    fails(
        "species c1 { diffusivity = 1 }\nrules { growth_rate = cell.c1 }",
        "pm::unknown-name",
        "in a cell rule, write `c1` alone",
    );
    fails(
        "species c1 { diffusivity = 1 }\nrules { growth_rate = (c1 > 1) < (t > 1) }",
        "pm::type-mismatch",
        "have no order",
    );
}

#[test]
fn spans_leave_out_trailing_comments() {
    let src = format!(
        "{HEAD}kinetic k {{ inside = cell.area }}   // per cell\nkinetic q = 1 /* one */\n"
    );
    let c = check_source(&src, Path::new("m.pm"), &Options::default());
    assert!(!c.has_errors(), "{}", messages(&c));
    let ir = c.ir.unwrap();
    let text = |s: Span| &src[s.start..s.end];
    assert_eq!(
        text(ir.kinetics[0].span),
        "kinetic k { inside = cell.area }"
    );
    assert_eq!(text(ir.kinetics[1].span), "kinetic q = 1");
}

#[test]
fn the_ir_dump_shows_the_idw_radius() {
    let ir = ok("numerics { idw_radius = 7 }");
    assert!(crate::ir::dump::dump(&ir).contains("idw_radius=7.0"));
    let ir = ok("");
    assert!(crate::ir::dump::dump(&ir).contains("idw_radius=default"));
}

#[test]
fn numbers_are_shown_short_and_counted_in_words() {
    assert_eq!(short(3.0 * 0.3), "0.9");
    assert_eq!(short(0.8999999999999999), "0.9");
    assert_eq!(short(1000.2500000000001), "1000.25");
    assert_eq!(short(1234567.8901), "1234567.8901");
    assert_eq!(short(1e-4), "0.0001");
    assert_eq!(short(-2.5), "-2.5");
    assert_eq!(plural(1, "frame"), "1 frame");
    assert_eq!(plural(3, "frame"), "3 frames");
    assert_eq!(plural("33.3", "spacing"), "33.3 spacings");
    assert_eq!(nearest_divisor(1000, 300), 250);
    assert_eq!(nearest_divisor(1000, 3000), 1000);
    assert_eq!(nearest_divisor(7, 3), 1);
    // The end hint shows the multiple of dt in short.
    let c = check_source(
        "time { dt = 0.3; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\n",
        Path::new("m.pm"),
        &Options::default(),
    );
    assert!(
        messages(&c).contains("use `end = 0.9` or `steps = 3`"),
        "{}",
        messages(&c)
    );
    let c = check_source(
        "time { dt = 0.3; steps = 3 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\nevent e at 2 { remove cells }\n",
        Path::new("m.pm"),
        &Options::default(),
    );
    let warning = &c.diagnostics[0].message;
    assert!(warning.contains("(t = 0.9)"), "{warning}");
}
