//! Symbolic differentiation of the IR (`ir::deriv`) against derivatives written by hand, and
//! random expressions against a central finite difference whose error must fall as h^2.

use polymorph::ir::deriv::{derivative, derivative_or_zero};
use polymorph::ir::expr::Input;
use polymorph::ir::model::ModelIr;
use polymorph::jit::interp;
use polymorph::lang::check::{Options, check_source};
use proptest::prelude::*;
use std::path::Path;

/// A model whose species `r` has `expr` as its reaction, with node variables u, v, w.
fn lowered(exprs: &[&str]) -> ModelIr {
    let mut text = String::from(
        "model t\ntime { dt = 1; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\n\
         species u {}\nspecies v {}\nspecies w {}\n",
    );
    for (i, e) in exprs.iter().enumerate() {
        text.push_str(&format!("species r{i} {{ reaction = {e} }}\n"));
    }
    let c = check_source(&text, Path::new("t.pm"), &Options::default());
    c.ir.unwrap_or_else(|| panic!("{exprs:?} do not check: {:?}", c.diagnostics))
}

fn env(u: f64, v: f64, w: f64) -> impl Fn(Input) -> f64 {
    move |i| match i {
        Input::Species(0) => u,
        Input::Species(1) => v,
        Input::Species(2) => w,
        Input::Time => 0.5,
        other => panic!("unexpected input {other:?}"),
    }
}

const U: Input = Input::Species(0);

/// (expression, its derivative in u written by hand)
const PAIRS: &[(&str, &str)] = &[
    ("3 * u + v", "3"),
    ("u * u * v", "2 * u * v"),
    ("u / v", "1 / v"),
    ("v / u", "-v / (u * u)"),
    ("u^3", "3 * u^2"),
    ("u^v", "v * u^(v - 1)"),
    ("v^u", "v^u * log(v)"),
    ("u^u", "u^u * (log(u) + 1)"),
    ("sqrt(u * v)", "v / (2 * sqrt(u * v))"),
    ("exp(2 * u)", "2 * exp(2 * u)"),
    ("log(u + v)", "1 / (u + v)"),
    ("sin(u * v)", "v * cos(u * v)"),
    ("cos(u^2)", "-2 * u * sin(u^2)"),
    ("tanh(u)", "1 - tanh(u)^2"),
    ("abs(u - v)", "if u < v { -1 } else { 1 }"),
    ("-u", "-1"),
    ("floor(u) + u", "1"),
    ("min(u, v)", "if u < v { 1 } else { 0 }"),
    ("max(u, 2 * v)", "if u > 2 * v { 1 } else { 0 }"),
    (
        "if u > v { u^2 } else { w * u }",
        "if u > v { 2 * u } else { w }",
    ),
    ("(u > v) * u", "if u > v { 1 } else { 0 }"),
    ("hill(u, v, w)", "w * u^(w - 1) * v^w / (v^w + u^w)^2"),
    ("hill(v, u, w)", "-w * u^(w - 1) * v^w / (u^w + v^w)^2"),
    ("pow(u, 2.5)", "2.5 * u^1.5"),
    (
        "u * exp(-u / v) / (1 + u)",
        "exp(-u / v) * (1 / (1 + u) - u / (v * (1 + u)) - u / (1 + u)^2)",
    ),
];

#[test]
fn derivatives_match_the_ones_written_by_hand() {
    let exprs: Vec<&str> = PAIRS.iter().flat_map(|(e, d)| [*e, *d]).collect();
    let mut ir = lowered(&exprs);
    for (k, (e, _)) in PAIRS.iter().enumerate() {
        let root = ir.species[3 + 2 * k].reaction;
        let by_hand = ir.species[4 + 2 * k].reaction;
        let d = derivative_or_zero(&mut ir.arena, root, U);
        for &(u, v, w) in &[
            (0.7, 1.3, 2.0),
            (1.9, 0.4, 3.0),
            (0.3, 0.8, 1.5),
            (2.5, 2.2, 4.0),
        ] {
            let env = env(u, v, w);
            let got = interp::eval(&ir.arena, d, &env).f64();
            let want = interp::eval(&ir.arena, by_hand, &env).f64();
            assert!(
                (got - want).abs() <= 1e-12 * (1.0 + want.abs()),
                "d/du `{e}` at u={u}, v={v}, w={w}: {got} but by hand {want}"
            );
        }
    }
}

#[test]
fn an_expression_that_does_not_read_the_variable_has_no_derivative() {
    let mut ir = lowered(&[
        "v * w + sin(v)",
        "floor(u) * v",
        "if u > 1 { v } else { w }",
    ]);
    for k in 0..3 {
        let root = ir.species[3 + k].reaction;
        assert_eq!(derivative(&mut ir.arena, root, U), None, "expression {k}");
    }
}

/// Random smooth expressions of u, v: each operator stays away from its singularities by
/// construction (log and sqrt of 1 + square, division by 2 + square).
fn smooth() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("u".to_string()),
        Just("v".to_string()),
        (1..9i32).prop_map(|k| format!("{}", k as f64 / 4.0)),
    ];
    leaf.prop_recursive(5, 40, 2, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} * {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} / (2 + ({b})^2))")),
            inner.clone().prop_map(|a| format!("sin({a})")),
            inner.clone().prop_map(|a| format!("cos({a})")),
            inner.clone().prop_map(|a| format!("tanh({a})")),
            inner.clone().prop_map(|a| format!("exp(tanh({a}))")),
            inner.clone().prop_map(|a| format!("log(1 + ({a})^2)")),
            inner.clone().prop_map(|a| format!("sqrt(1 + ({a})^2)")),
            inner
                .clone()
                .prop_map(|a| format!("hill(1 + ({a})^2, 1.5, 2)")),
            inner.prop_map(|a| format!("(1 + ({a})^2)^1.5")),
        ]
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// The central difference (f(u + h) - f(u - h)) / 2h differs from the derivative by
    /// f''' h^2 / 6: halving h must divide the gap by about 4 until round-off takes over.
    #[test]
    fn random_expressions_match_a_central_difference(e in smooth(), u in 0.2f64..1.5, v in 0.2f64..1.5) {
        let mut ir = lowered(&[&e]);
        let root = ir.species[3].reaction;
        let d = derivative_or_zero(&mut ir.arena, root, U);
        let exact = interp::eval(&ir.arena, d, &env(u, v, 1.0)).f64();
        let f = |x: f64| interp::eval(&ir.arena, root, &env(x, v, 1.0)).f64();
        let gap = |h: f64| ((f(u + h) - f(u - h)) / (2.0 * h) - exact).abs();
        let (coarse, fine) = (gap(1e-2), gap(5e-3));
        let scale = 1.0 + exact.abs();
        // Either both are at round-off, or the gap falls by the h^2 ratio (4, within 0.2 in
        // the fitted order).
        let order = (coarse / fine).log2();
        prop_assert!(
            coarse <= 1e-9 * scale || (order - 2.0).abs() <= 0.2,
            "`{e}` at u={u}, v={v}: derivative {exact}, gaps {coarse:e} and {fine:e} (order {order})"
        );
    }
}
