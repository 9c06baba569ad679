//! The compiled kernels against the reference interpreter, bit for bit: on generated
//! expressions over every operator, function, comparison, `if/else` and vector operation,
//! and on every kernel of every bundled model.

mod common;

use common::models::{self, file_ir};
use polymorph::ir::ModelIr;
use polymorph::ir::expr::Input;
use polymorph::jit::codegen;
use polymorph::jit::kernel::{Interpreted, Kernel, Slot, SlotMut, kernel_specs};
use polymorph::lang::check::{Options, check_source};
use proptest::prelude::*;
use std::path::Path;

/// Values that break naive code generation.
const SPECIAL: [f64; 14] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    2.5,
    -3.75,
    1e300,
    -1e300,
    1e-300,
    -1e-300,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    0.5,
];

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

/// Runs one kernel of `ir` both ways on `n` elements whose inputs come from `value(k, i)`,
/// and asserts identical bits for every output.
fn compare(
    ir: &ModelIr,
    compiled: &codegen::CompiledKernel,
    n: usize,
    value: &dyn Fn(usize, usize) -> f64,
    what: &str,
) {
    let kernel: &Kernel = &compiled.kernel;
    let columns: Vec<Vec<f64>> = (0..kernel.inputs.len())
        .map(|k| (0..n).map(|i| value(k, i)).collect())
        .collect();
    let inputs: Vec<Slot> = columns.iter().map(|c| Slot::array(c)).collect();
    let m = kernel.computed.len();
    let mut jit_out = vec![vec![f64::from_bits(0x7ff0_dead_beef_0000); n]; m];
    let mut int_out = vec![vec![0.0; n]; m];
    let interp = Interpreted::new(&ir.arena, kernel.clone());
    unsafe {
        let outs: Vec<SlotMut> = jit_out.iter_mut().map(|c| SlotMut::array(c)).collect();
        compiled.run(&inputs, &outs, n);
        let outs: Vec<SlotMut> = int_out.iter_mut().map(|c| SlotMut::array(c)).collect();
        interp.run(&inputs, &outs, n);
    }
    for j in 0..m {
        for i in 0..n {
            assert!(
                same(jit_out[j][i], int_out[j][i]),
                "{what}: output {j} ({}) of the {} kernel, element {i}: jit {:?} vs interpreter {:?}\ninputs {:?}",
                kernel
                    .outputs
                    .iter()
                    .find(|(_, o)| *o == polymorph::jit::kernel::Output::Slot(j))
                    .map_or("?", |o| o.0.as_str()),
                kernel.role.name(),
                jit_out[j][i],
                int_out[j][i],
                kernel
                    .inputs
                    .iter()
                    .zip(&columns)
                    .map(|(inp, c)| (*inp, c[i]))
                    .collect::<Vec<_>>(),
            );
        }
    }
}

// ---- generated expressions ------------------------------------------------------------

fn leaf() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("u"),
        Just("v"),
        Just("w"),
        Just("x"),
        Just("y"),
        Just("t"),
        Just("1.5"),
        Just("2"),
        Just("-0"),
        Just("0"),
        Just("1e300"),
        Just("1e-300"),
        Just("pi"),
        Just("cell.index"),
    ]
    .prop_map(String::from)
}

fn var() -> impl Strategy<Value = String> {
    prop_oneof![Just("u"), Just("v"), Just("w"), Just("x")].prop_map(String::from)
}

/// (scalar, condition, vector) strategies, mutually recursive through `prop_recursive`.
fn scalar(depth: u32) -> BoxedStrategy<String> {
    if depth == 0 {
        return leaf().boxed();
    }
    let s = || scalar(depth - 1);
    let b = || condition(depth - 1);
    let v = || vector(depth - 1);
    prop_oneof![
        2 => leaf(),
        1 => (s(), prop_oneof![Just("+"), Just("-"), Just("*")], s()).prop_map(|(a, o, c)| format!("({a} {o} {c})")),
        // A divisor always reads an input, so it is never a constant zero (which is refused).
        1 => (s(), s(), var()).prop_map(|(a, c, x)| format!("({a} / ({c} + {x}))")),
        1 => (s(), prop_oneof![s(), Just("2".to_string()), Just("3".to_string()), Just("-1".to_string()), Just("4".to_string()), Just("0.5".to_string())])
            .prop_map(|(a, c)| format!("({a} ^ {c})")),
        1 => s().prop_map(|a| format!("(-{a})")),
        1 => (prop_oneof![Just("exp"), Just("log"), Just("sqrt"), Just("sin"), Just("cos"), Just("tanh"), Just("abs"), Just("floor")], s())
            .prop_map(|(f, a)| format!("{f}({a})")),
        1 => (prop_oneof![Just("pow"), Just("min"), Just("max")], s(), s()).prop_map(|(f, a, c)| format!("{f}({a}, {c})")),
        1 => (s(), s(), s()).prop_map(|(a, c, d)| format!("max({a}, {c}, {d})")),
        1 => (s(), s(), s()).prop_map(|(a, c, d)| format!("hill({a}, {c}, {d})")),
        1 => (b(), s(), s()).prop_map(|(c, a, d)| format!("(if {c} {{ {a} }} else {{ {d} }})")),
        1 => v().prop_map(|a| format!("norm({a})")),
        1 => (v(), v()).prop_map(|(a, c)| format!("dot({a}, {c})")),
        1 => (v(), prop_oneof![Just("x"), Just("y")]).prop_map(|(a, c)| format!("({a}).{c}")),
        1 => b().prop_map(|c| format!("(({c}) * 1)")),
    ]
    .boxed()
}

fn condition(depth: u32) -> BoxedStrategy<String> {
    let base = prop_oneof![
        Just("inside".to_string()),
        Just("cell.type == founder".to_string()),
        Just("(cell.type != other)".to_string()),
        Just("true".to_string()),
    ];
    if depth == 0 {
        return base.boxed();
    }
    let s = || scalar(depth - 1);
    let b = || condition(depth - 1);
    prop_oneof![
        1 => base,
        3 => (s(), prop_oneof![Just("<"), Just("<="), Just(">"), Just(">="), Just("=="), Just("!=")], s())
            .prop_map(|(a, o, c)| format!("({a} {o} {c})")),
        1 => (b(), prop_oneof![Just("&&"), Just("||")], b()).prop_map(|(a, o, c)| format!("({a} {o} {c})")),
        1 => b().prop_map(|a| format!("!({a})")),
        1 => (b(), b(), b()).prop_map(|(c, a, d)| format!("(if {c} {{ {a} }} else {{ {d} }})")),
    ]
    .boxed()
}

fn vector(depth: u32) -> BoxedStrategy<String> {
    let base = (leaf(), leaf()).prop_map(|(a, c)| format!("vec({a}, {c})"));
    if depth == 0 {
        return base.boxed();
    }
    let s = || scalar(depth - 1);
    let v = || vector(depth - 1);
    prop_oneof![
        base,
        (s(), s()).prop_map(|(a, c)| format!("vec({a}, {c})")),
        (v(), prop_oneof![Just("+"), Just("-")], v())
            .prop_map(|(a, o, c)| format!("({a} {o} {c})")),
        (s(), v()).prop_map(|(a, c)| format!("({a} * {c})")),
        (v(), s()).prop_map(|(a, c)| format!("({a} * {c})")),
        (v(), s(), var()).prop_map(|(a, c, x)| format!("({a} / ({c} + {x}))")),
        v().prop_map(|a| format!("(-{a})")),
        (condition(depth - 1), v(), v())
            .prop_map(|(c, a, d)| format!("(if {c} {{ {a} }} else {{ {d} }})")),
    ]
    .boxed()
}

fn expression_model(exprs: &[String]) -> String {
    let mut m = String::from(
        "model gen\ntime { dt = 1; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\n\
         cell types { founder, other }\nspecies u {}\nspecies v {}\nspecies w {}\n",
    );
    for (i, e) in exprs.iter().enumerate() {
        m.push_str(&format!("species r{i} {{ reaction = {e} }}\n"));
    }
    m
}

/// Deterministic pseudo-random input values, a third of them special.
fn input_value(seed: u64, k: usize, i: usize) -> f64 {
    let mut z = seed
        ^ (k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15)
        ^ (i as u64).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    match z % 3 {
        0 => SPECIAL[(z >> 8) as usize % SPECIAL.len()],
        1 => ((z >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 8.0,
        _ => ((z >> 11) as f64 / (1u64 << 53) as f64) * 3.0,
    }
}

proptest! {
    // 500 models of 20 expressions: 10,000 expressions.
    #![proptest_config(ProptestConfig { cases: 500, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn generated_expressions_match_the_interpreter(exprs in proptest::collection::vec(scalar(4), 24), seed in any::<u64>()) {
        // Expressions whose constants fold to NaN or an infinity (`1e300 ^ 2`) are refused by
        // the checker; keep the 20 first that check, so that every case compares 20.
        let valid: Vec<String> = exprs
            .into_iter()
            .filter(|e| check_source(&expression_model(std::slice::from_ref(e)), Path::new("gen.pm"), &Options::default()).ir.is_some())
            .take(20)
            .collect();
        prop_assume!(valid.len() == 20);
        let exprs = valid;
        let src = expression_model(&exprs);
        let checked = check_source(&src, Path::new("gen.pm"), &Options::default());
        let ir = checked.ir.unwrap_or_else(|| panic!("generated model does not check: {:?}\n{src}", checked.diagnostics));
        let specs = kernel_specs(&ir);
        let compiled = codegen::compile(&ir.arena, &specs).unwrap();
        for k in &compiled.kernels {
            // Inputs: inside and cell.type as the engine gives them (0/1, a type index or -1).
            let kernel = &k.kernel;
            let value = |slot: usize, i: usize| match kernel.inputs[slot] {
                Input::Inside => (input_value(seed, slot, i) > 0.0) as u8 as f64,
                Input::Cell(_, polymorph::ir::expr::CellAttr::Type) => [-1.0, 0.0, 1.0][i % 3],
                _ => input_value(seed, slot, i),
            };
            compare(&ir, k, 16, &value, &src);
        }
    }
}

// ---- the bundled models ----------------------------------------------------------------

fn bundled() -> Vec<ModelIr> {
    models::bundled().iter().map(|p| file_ir(p)).collect()
}

#[test]
fn every_kernel_of_every_model_matches_on_random_inputs() {
    for ir in bundled() {
        let compiled = codegen::compile(&ir.arena, &kernel_specs(&ir)).unwrap();
        assert!(!compiled.kernels.is_empty(), "{} has kernels", ir.name);
        for (r, k) in compiled.kernels.iter().enumerate() {
            compare(
                &ir,
                k,
                1000,
                &|slot, i| input_value(0x5eed + r as u64, slot, i),
                &ir.name,
            );
        }
    }
}

#[test]
fn strides_broadcast_and_step() {
    // A row segment: u varies along the row (stride 1), t is one value for all (stride 0),
    // and the output is written every other element (stride 2).
    let src = "model s\ntime { dt = 1; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\nspecies u { reaction = u * 10 + t }\n";
    let ir = check_source(src, Path::new("s.pm"), &Options::default())
        .ir
        .unwrap();
    let compiled = codegen::compile(&ir.arena, &kernel_specs(&ir)).unwrap();
    let k = compiled.kernel(polymorph::jit::kernel::Role::Node).unwrap();
    assert_eq!(k.kernel.inputs, vec![Input::Time, Input::Species(0)]);
    let u = [1.0, 2.0, 3.0];
    let t = 0.5;
    let mut out = [f64::NAN; 6];
    unsafe {
        k.run(
            &[Slot::broadcast(&t), Slot::array(&u)],
            &[SlotMut {
                base: out.as_mut_ptr(),
                stride: 2,
            }],
            3,
        );
    }
    assert_eq!(out[0], 10.5);
    assert_eq!(out[2], 20.5);
    assert_eq!(out[4], 30.5);
    assert!(
        out[1].is_nan() && out[3].is_nan() && out[5].is_nan(),
        "only the named slots are written"
    );
    unsafe {
        k.run(
            &[Slot::broadcast(&t), Slot::array(&u)],
            &[SlotMut {
                base: out.as_mut_ptr(),
                stride: 2,
            }],
            0,
        )
    };
}

#[test]
fn constant_rules_are_folded_not_compiled() {
    let src = "model c\nparam k = 2\ntime { dt = 1; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 1 }\n\
               cell types { a1, b1 }\nrules { growth_rate = k * 3; type = if 1 > 2 { a1 } else { b1 } }\n\
               contact { adhesion = 1e6 * k }\n";
    let ir = check_source(src, Path::new("c.pm"), &Options::default())
        .ir
        .unwrap();
    let compiled = codegen::compile(&ir.arena, &kernel_specs(&ir)).unwrap();
    for k in &compiled.kernels {
        assert!(
            !k.kernel.needs_call(),
            "{} kernel is all constants",
            k.kernel.role.name()
        );
    }
    let cell = compiled.kernel(polymorph::jit::kernel::Role::Cell).unwrap();
    assert_eq!(
        cell.kernel.output("growth_rate"),
        Some(polymorph::jit::kernel::Output::Const(6.0))
    );
    assert_eq!(
        cell.kernel.output("type"),
        Some(polymorph::jit::kernel::Output::Const(1.0))
    );
    let pair = compiled.kernel(polymorph::jit::kernel::Role::Pair).unwrap();
    assert_eq!(
        pair.kernel.output("adhesion"),
        Some(polymorph::jit::kernel::Output::Const(2e6))
    );
}
