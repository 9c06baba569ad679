//! The `polymorph` command line: kernels, timings, the interpreter fallback, and how an
//! internal compiler error reaches the user.

mod common;

use common::binary::plain;

fn polymorph(args: &[&str], env: &[(&str, &str)]) -> (i32, String, String) {
    let mut cmd = plain();
    cmd.args(args);
    for (k, v) in env {
        cmd.env(k, v);
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `--timings` lists each stage and the compile of every kernel. How long the compile takes
/// is the `jit_compile` bench's business (`cargo bench --bench kernels -- jit_compile`).
#[test]
fn timings_list_every_kernel_and_the_stages() {
    for model in [
        "models/morphogen_growth.pm",
        "models/turing_sheet.pm",
        "models/chemotaxis.pm",
    ] {
        let (code, out, err) = polymorph(&["check", model, "--timings"], &[]);
        assert_eq!(code, 0, "{model}: {out}{err}");
        assert!(
            out.contains("kernels    compiled with Cranelift: node ("),
            "{out}"
        );
        let line = out
            .lines()
            .find(|l| l.contains("all kernels"))
            .unwrap_or_else(|| panic!("{out}"));
        let total: f64 = line
            .rsplit("all kernels ")
            .next()
            .unwrap()
            .trim_end_matches(" ms")
            .parse()
            .unwrap_or_else(|e| panic!("{model}: {line}: {e}"));
        assert!(total.is_finite() && total > 0.0, "{model}: {line}");
        for stage in ["timings    parse ", "check ", "jit node ", "link "] {
            assert!(out.contains(stage), "{model}: no `{stage}` in {out}");
        }
    }
}

#[test]
fn no_jit_uses_the_interpreter() {
    let (code, out, _) = polymorph(
        &[
            "check",
            "models/morphogen_growth.pm",
            "--no-jit",
            "--timings",
        ],
        &[],
    );
    assert_eq!(code, 0);
    assert!(
        out.contains("kernels    interpreted (--no-jit): node (2 of 2 outputs"),
        "{out}"
    );
    assert!(!out.contains("jit node"), "{out}");
}

#[test]
fn constant_kernels_are_reported_as_folded() {
    let (_, out, _) = polymorph(&["check", "models/morphogen_growth.pm"], &[]);
    assert!(
        out.contains("initial (constant: folded, never called)"),
        "{out}"
    );
}

#[test]
fn a_code_generator_bug_is_an_internal_compiler_error_not_a_panic() {
    let (code, _, err) = polymorph(
        &["check", "models/morphogen_growth.pm"],
        &[("POLYMORPH_JIT_FAULT", "cell")],
    );
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("internal compiler error in the cell kernel"),
        "{err}"
    );
    assert!(
        err.contains("models/morphogen_growth.pm:37:18"),
        "points at the model text: {err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    // The interpreter path is unaffected.
    let (code, _, _) = polymorph(
        &["check", "models/morphogen_growth.pm", "--no-jit"],
        &[("POLYMORPH_JIT_FAULT", "cell")],
    );
    assert_eq!(code, 0);
}

#[test]
fn usage_errors_exit_2() {
    let (code, _, err) = polymorph(&["check"], &[]);
    assert_eq!(code, 2, "{err}");
    let (code, _, err) = polymorph(&["check", "models/morphogen_growth.pm", "--set", "T"], &[]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("is not NAME=VALUE"), "{err}");
    let (code, _, err) = polymorph(
        &["check", "models/morphogen_growth.pm", "--set", "T=ten"],
        &[],
    );
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`ten` is not a number"), "{err}");
    for (v, why) in [
        ("1e400", "`1e400` is not a finite number"),
        ("nan", "`nan` is not a finite number"),
    ] {
        let set = format!("T={v}");
        let (code, _, err) =
            polymorph(&["check", "models/morphogen_growth.pm", "--set", &set], &[]);
        assert_eq!(code, 2, "{err}");
        assert!(err.contains(why), "{err}");
        assert!(
            !err.contains("neither `end` nor `steps`"),
            "one error, not two: {err}"
        );
    }
}

#[test]
fn a_thread_count_that_cannot_be_started_is_a_usage_error() {
    for n in ["0", "100000"] {
        for cmd in ["run", "snapshot"] {
            let (code, _, err) = polymorph(
                &[
                    cmd,
                    "models/morphogen_growth.pm",
                    "--threads",
                    n,
                    "--end",
                    "0.001",
                ],
                &[],
            );
            assert_eq!(code, 2, "{cmd} --threads {n}: {err}");
            assert!(
                err.contains(&format!("--threads {n}: give 1 to 4096 threads")),
                "{cmd} --threads {n}: {err}"
            );
        }
    }
}

#[test]
fn a_missing_model_file_exits_1_with_a_clear_line() {
    let (code, _, err) = polymorph(&["check", "models/nope.pm"], &[]);
    assert_eq!(code, 1);
    assert!(
        err.contains("cannot read model file `models/nope.pm`: no such file"),
        "{err}"
    );
}
