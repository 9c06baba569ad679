//! The reference interpreter: known values for every operator and function, `if/else`,
//! comparisons, vector operations, and NaN/Inf propagation. Each expression is checked as a
//! reaction of a small model with node variables `u`, `v`, `w`, so it goes through the real
//! front end; the constant-folded form (literals instead of variables) must give the same bits.

use polymorph::ir::expr::Input;
use polymorph::jit::interp;
use polymorph::lang::check::{Options, check_source};
use std::path::Path;

fn model(expr: &str) -> String {
    format!(
        "model t\ntime {{ dt = 1; end = 1 }}\ndomain {{ x = 0 .. 1; y = 0 .. 1; dx = 1 }}\n\
         cell types {{ founder, other }}\n\
         species u {{}}\nspecies v {{}}\nspecies w {{}}\nspecies r {{ reaction = {expr} }}\n"
    )
}

/// Evaluates `expr` at a grid node with u, v, w given (x = 0.25, y = 0.75, t = 2).
fn eval(expr: &str, u: f64, v: f64, w: f64) -> f64 {
    let c = check_source(&model(expr), Path::new("t.pm"), &Options::default());
    let ir =
        c.ir.unwrap_or_else(|| panic!("`{expr}` does not check: {:?}", c.diagnostics));
    let env = |i: Input| match i {
        Input::Species(0) => u,
        Input::Species(1) => v,
        Input::Species(2) => w,
        Input::X => 0.25,
        Input::Y => 0.75,
        Input::Time => 2.0,
        Input::Inside => 1.0,
        other => panic!("unexpected input {other:?}"),
    };
    interp::eval(&ir.arena, ir.species[3].reaction, &env).f64()
}

/// Evaluates with variables, and again with the values written as literals (folded).
fn both(expr: &str, u: f64, v: f64, w: f64) -> f64 {
    let a = eval(expr, u, v, w);
    let lit = |x: f64| {
        if x.is_nan() {
            "(1e308 * 10 - 1e308 * 10)".to_string() // inf - inf = NaN, folded
        } else if x == f64::INFINITY {
            "(1e308 * 10)".to_string()
        } else if x == f64::NEG_INFINITY {
            "(-1e308 * 10)".to_string()
        } else if x == 0.0 && x.is_sign_negative() {
            "(-0)".to_string()
        } else {
            format!("({x:?})")
        }
    };
    let folded = replace_names(expr, &[("u", lit(u)), ("v", lit(v)), ("w", lit(w))]);
    // A constant that folds to NaN or an infinity is refused by the checker (`pm::not-finite`):
    // then there is no folded form to compare with, and the refusal is what the user sees.
    if !a.is_finite() || [u, v, w].iter().any(|x| !x.is_finite()) {
        let c = check_source(&model(&folded), Path::new("t.pm"), &Options::default());
        if let Some(ir) = c.ir {
            let b = interp::eval(&ir.arena, ir.species[3].reaction, &|_| 0.0).f64();
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "`{expr}`: {a:?} vs folded {b:?}"
            );
        } else {
            assert!(
                c.diagnostics
                    .iter()
                    .filter(|d| d.is_error())
                    .all(|d| d.code == "pm::not-finite"),
                "{:?}",
                c.diagnostics
            );
        }
        return a;
    }
    let b = eval(&folded, 0.0, 0.0, 0.0);
    assert!(
        a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
        "`{expr}`: {a:?} but folded `{folded}` gives {b:?}"
    );
    a
}

/// Replaces whole identifiers (not letters inside `vec` or `pow`).
fn replace_names(expr: &str, subs: &[(&str, String)]) -> String {
    let mut out = String::new();
    let mut word = String::new();
    let flush = |word: &mut String, out: &mut String| {
        match subs.iter().find(|(n, _)| *n == word.as_str()) {
            Some((_, v)) => out.push_str(v),
            None => out.push_str(word),
        }
        word.clear();
    };
    for ch in expr.chars() {
        if ch.is_alphanumeric()
            || ch == '_'
            || (ch == '.' && !word.is_empty() && word.chars().all(|c| c.is_ascii_digit()))
        {
            word.push(ch);
        } else {
            flush(&mut word, &mut out);
            out.push(ch);
        }
    }
    flush(&mut word, &mut out);
    out
}

fn close(a: f64, b: f64) {
    assert!((a - b).abs() <= 1e-15 * b.abs().max(1.0), "{a} != {b}");
}

#[test]
fn arithmetic_and_precedence() {
    assert_eq!(both("u + v * w", 1.0, 2.0, 3.0), 7.0);
    assert_eq!(both("(u + v) * w", 1.0, 2.0, 3.0), 9.0);
    assert_eq!(both("u - v - w", 10.0, 2.0, 3.0), 5.0);
    assert_eq!(both("u / v / w", 12.0, 2.0, 3.0), 2.0);
    assert_eq!(both("-u ^ 2", 3.0, 0.0, 0.0), -9.0);
    assert_eq!(both("u ^ v ^ w", 2.0, 3.0, 2.0), 512.0); // right-associative
    assert_eq!(both("u ^ -1", 4.0, 0.0, 0.0), 0.25);
    assert_eq!(both("u ^ 0.5", 9.0, 0.0, 0.0), 3.0);
    assert_eq!(both("u ^ 3", -2.0, 0.0, 0.0), -8.0);
    assert_eq!(both("u ^ 4", 3.0, 0.0, 0.0), 81.0);
    assert_eq!(both("u ^ 0", f64::NAN, 0.0, 0.0), 1.0);
    assert_eq!(both("--u", 5.0, 0.0, 0.0), 5.0);
    assert_eq!(both("u * 2 + 1e-3", 1.0, 0.0, 0.0), 2.001);
}

#[test]
fn functions() {
    close(both("exp(u)", 1.0, 0.0, 0.0), std::f64::consts::E);
    assert_eq!(both("log(u)", 1.0, 0.0, 0.0), 0.0);
    assert_eq!(both("log(u)", 0.0, 0.0, 0.0), f64::NEG_INFINITY);
    assert_eq!(both("sqrt(u)", 16.0, 0.0, 0.0), 4.0);
    assert!(both("sqrt(u)", -1.0, 0.0, 0.0).is_nan());
    assert_eq!(both("sin(u)", 0.0, 0.0, 0.0), 0.0);
    assert_eq!(both("cos(u)", 0.0, 0.0, 0.0), 1.0);
    close(both("sin(pi / 2) * u", 1.0, 0.0, 0.0), 1.0);
    close(both("tanh(u)", 0.5, 0.0, 0.0), 0.5f64.tanh());
    assert_eq!(both("tanh(u)", 1e3, 0.0, 0.0), 1.0);
    assert_eq!(both("abs(u)", -2.5, 0.0, 0.0), 2.5);
    assert_eq!(both("floor(u)", -2.5, 0.0, 0.0), -3.0);
    assert_eq!(both("floor(u)", 2.5, 0.0, 0.0), 2.0);
    assert_eq!(both("pow(u, v)", 2.0, 10.0, 0.0), 1024.0);
    assert_eq!(both("min(u, v)", 2.0, -1.0, 0.0), -1.0);
    assert_eq!(both("max(u, v, w)", 2.0, -1.0, 7.0), 7.0);
    assert_eq!(both("min(u, v, w)", 2.0, -1.0, 7.0), -1.0);
    assert_eq!(both("hill(u, v, w)", 2.0, 2.0, 4.0), 0.5);
    close(both("hill(u, v, w)", 3.0, 1.0, 2.0), 0.9);
    assert_eq!(both("hill(u, v, w)", 0.0, 1.0, 2.0), 0.0);
    close(both("pi", 0.0, 0.0, 0.0), std::f64::consts::PI);
}

#[test]
fn comparisons_and_logic() {
    let c = |e: &str, u, v| both(&format!("if {e} {{ 1 }} else {{ 0 }}"), u, v, 0.0);
    assert_eq!(c("u < v", 1.0, 2.0), 1.0);
    assert_eq!(c("u < v", 2.0, 2.0), 0.0);
    assert_eq!(c("u <= v", 2.0, 2.0), 1.0);
    assert_eq!(c("u > v", 3.0, 2.0), 1.0);
    assert_eq!(c("u >= v", 1.0, 2.0), 0.0);
    assert_eq!(c("u == v", 2.0, 2.0), 1.0);
    assert_eq!(c("u != v", 2.0, 2.0), 0.0);
    assert_eq!(c("u == v", 0.0, -0.0), 1.0); // IEEE: +0 == -0
    assert_eq!(c("u < 1 && v < 1", 0.0, 2.0), 0.0);
    assert_eq!(c("u < 1 || v < 1", 0.0, 2.0), 1.0);
    assert_eq!(c("!(u < 1)", 0.0, 0.0), 0.0);
    assert_eq!(c("u < 1 || v < 1 && u > 1", 0.0, 0.0), 1.0); // && binds tighter
    // Conditions count as 0 and 1 in arithmetic.
    assert_eq!(both("(u > 1) * 5 + (v > 1)", 2.0, 0.0, 0.0), 5.0);
    assert_eq!(both("-(u > 1)", 2.0, 0.0, 0.0), -1.0);
}

#[test]
fn if_else_chains() {
    let e = "if u < 0 { -1 } else if u == 0 { 0 } else { 1 }";
    assert_eq!(both(e, -3.0, 0.0, 0.0), -1.0);
    assert_eq!(both(e, 0.0, 0.0, 0.0), 0.0);
    assert_eq!(both(e, 3.0, 0.0, 0.0), 1.0);
    assert_eq!(both("1 + if u > 0 { u } else { v }", 2.0, 5.0, 0.0), 3.0);
    // The condition of a NaN comparison is false: the else branch is taken.
    assert_eq!(both("if u > 0 { 1 } else { 2 }", f64::NAN, 0.0, 0.0), 2.0);
}

#[test]
fn vector_operations() {
    assert_eq!(both("norm(vec(u, v))", 3.0, 4.0, 0.0), 5.0);
    assert_eq!(both("dot(vec(u, v), vec(v, w))", 1.0, 2.0, 3.0), 8.0);
    assert_eq!(both("(vec(u, v) + vec(w, w)).x", 1.0, 2.0, 3.0), 4.0);
    assert_eq!(both("(vec(u, v) - vec(w, w)).y", 1.0, 2.0, 3.0), -1.0);
    assert_eq!(both("(u * vec(v, w)).y", 2.0, 3.0, 4.0), 8.0);
    assert_eq!(both("(vec(v, w) * u).x", 2.0, 3.0, 4.0), 6.0);
    assert_eq!(both("(vec(v, w) / u).y", 2.0, 3.0, 4.0), 2.0);
    assert_eq!(both("(-vec(u, v)).x", 2.0, 3.0, 0.0), -2.0);
    assert_eq!(
        both(
            "(if u > 0 { vec(1, 2) } else { vec(3, 4) }).y",
            -1.0,
            0.0,
            0.0
        ),
        4.0
    );
}

#[test]
fn positions_time_and_cell_types() {
    assert_eq!(
        eval("x + 10 * y + 100 * t", 0.0, 0.0, 0.0),
        0.25 + 7.5 + 200.0
    );
    assert_eq!(eval("inside * 3", 0.0, 0.0, 0.0), 3.0);
    // Type labels are constants; comparing two labels folds.
    assert_eq!(
        eval("(founder == founder) + (founder == other)", 0.0, 0.0, 0.0),
        1.0
    );
}

#[test]
fn nan_and_inf_propagate() {
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    assert!(both("u + 1", nan, 0.0, 0.0).is_nan());
    assert!(both("u * 0", inf, 0.0, 0.0).is_nan());
    assert!(both("u - u", inf, 0.0, 0.0).is_nan());
    assert_eq!(both("u + 1", inf, 0.0, 0.0), inf);
    assert_eq!(eval("1 / u", 0.0, 0.0, 0.0), inf); // a constant 0 divisor is refused by the checker
    assert_eq!(eval("1 / u", -0.0, 0.0, 0.0), f64::NEG_INFINITY);
    assert_eq!(both("exp(u)", inf, 0.0, 0.0), inf);
    assert_eq!(both("exp(u)", f64::NEG_INFINITY, 0.0, 0.0), 0.0);
    assert!(both("min(u, v)", nan, 1.0, 0.0).is_nan());
    assert!(both("max(u, v)", 1.0, nan, 0.0).is_nan());
    assert!(both("min(u, v)", 0.0, -0.0, 0.0).is_sign_negative());
    assert!(both("max(u, v)", -0.0, 0.0, 0.0).is_sign_positive());
    assert!(both("hill(u, v, w)", nan, 1.0, 2.0).is_nan());
    assert!(both("abs(u)", nan, 0.0, 0.0).is_nan());
    assert!(both("floor(u)", nan, 0.0, 0.0).is_nan());
    assert!(both("sin(u)", inf, 0.0, 0.0).is_nan());
    assert_eq!(both("tanh(u)", f64::NEG_INFINITY, 0.0, 0.0), -1.0);
    assert!(both("u ^ 2", nan, 0.0, 0.0).is_nan());
    assert_eq!(both("u ^ 2", 1e300, 0.0, 0.0), inf);
    assert_eq!(both("u * u", 1e-300, 0.0, 0.0), 0.0);
}

#[test]
fn derivative_for_decay_rates() {
    let c = check_source(
        &model("-3 * r + u * r ^ 2"),
        Path::new("t.pm"),
        &Options::default(),
    );
    let ir = c.ir.unwrap();
    let env = |i: Input| match i {
        Input::Species(0) => 2.0,
        Input::Species(3) => 5.0,
        _ => 0.0,
    };
    // d/dr (-3 r + u r^2) = -3 + 2 u r = 17
    let (v, d) = interp::derivative(&ir.arena, ir.species[3].reaction, Input::Species(3), &env);
    assert_eq!((v, d), (-15.0 + 50.0, 17.0));
}
