//! What `polymorph check` says about a valid model (issues 22, 23 and 24): the memory a run
//! will need, the stable step of every stiffness, the cell Peclet number, coefficients over
//! the starting cells, the warnings, and that every refusal says why on stderr.

use polymorph::lang::check::{Options, check_source};
use std::path::{Path, PathBuf};
use std::process::Command;

const GRID: &str = "domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\n";

/// Runs `polymorph ARGS` with the model `text` written to a scratch file named `name`.
fn check(name: &str, text: &str, extra: &[&str]) -> (i32, String, String) {
    let dir = std::env::temp_dir().join(format!("pm_check_report_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path: PathBuf = dir.join(format!("{name}.pm"));
    std::fs::write(&path, text).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_polymorph"))
        .arg("check")
        .arg(&path)
        .args(extra)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&path);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ir(text: &str) -> polymorph::ir::model::ModelIr {
    let checked = check_source(text, Path::new("m.pm"), &Options::default());
    checked
        .ir
        .unwrap_or_else(|| panic!("{:?}", checked.diagnostics))
}

#[test]
fn a_stiffness_whose_step_is_beyond_dt_is_refused_with_the_dt_to_use() {
    // Issue 22 item 13: one cell, dt = 5e-3, a soft repulsion: `check` said ok, the cell
    // collapsed in the run.
    let model = format!(
        "time {{ dt = 5e-3; end = 1 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n\
         mechanics {{ repulsion_stiffness = 1e4 }}\n"
    );
    let (code, out, err) = check("blowup", &model, &[]);
    assert_eq!(code, 1, "{out}\n{err}");
    let line = out
        .lines()
        .find(|l| l.contains("largest stable dt"))
        .unwrap_or_else(|| panic!("{out}"));
    for term in [
        "area elasticity",
        "line tension",
        "edge contractility",
        "contact",
        "all together",
    ] {
        assert!(line.contains(term), "{term}: {line}");
    }
    assert!(line.contains("UNSTABLE: use dt <= "), "{line}");
    // Issue 24 item 13: the refusal is on stderr, as `run` gives it.
    assert!(err.contains("error:"), "{err}");
    assert!(err.contains("use dt <= "), "{err}");
    // At the default dt, the same model checks.
    let (code, out, err) = check("blowup_ok", &model.replace("5e-3", "1e-4"), &[]);
    assert_eq!(code, 0, "{out}\n{err}");
}

#[test]
fn the_step_bounds_follow_the_semi_implicit_euler_condition() {
    use polymorph::mechanics::stability::stable_dt;
    // w^2 dt^2 + 2 c dt = 4 at the bound.
    for (w2, c) in [(1e6, 0.0), (1e6, 20.0), (4e7, 140.0), (0.0, 20.0)] {
        let dt = stable_dt(w2, c);
        assert!((w2 * dt * dt + 2.0 * c * dt - 4.0).abs() < 1e-9, "{w2} {c}");
    }
}

#[test]
fn the_memory_a_run_needs_is_estimated_and_large_runs_are_warned_of() {
    // Issue 22 item 4: the remeshed outline counts, not the generator's vertex count.
    let circle = format!(
        "time {{ dt = 1e-4; end = 0.001 }}\n{GRID}tissue {{ circle(radius: 4, vertices: 1e7) }}\n"
    );
    let (code, out, err) = check("circle", &circle, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("memory     about"), "{out}");
    assert!(out.contains("once remeshed"), "{out}");
    assert!(
        err.contains("warning:") && err.contains("vertices"),
        "{err}"
    );
    let m = polymorph::report::memory_needed(&ir(&circle));
    assert!(m.vertices >= 1e7 && m.total() >= 1e7 * 100.0, "{m:?}");
    // A coarse circle is remeshed to perimeter / lmax vertices.
    let coarse = circle.replace("vertices: 1e7", "vertices: 8");
    let m = polymorph::report::memory_needed(&ir(&coarse));
    let expected = 2.0 * std::f64::consts::PI * 4.0 / 0.2;
    assert!((m.vertices - expected).abs() < 1.0, "{m:?}");

    let frames =
        format!("time {{ dt = 1e-6; end = 1000; frames = 1e9 }}\n{GRID}tissue {{ none }}\n");
    let (code, out, err) = check("frames", &frames, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(err.contains("warning: 1000000000 frames"), "{err}");
}

#[test]
fn a_diffusivity_given_by_cell_attributes_is_taken_over_the_starting_cells() {
    // Issue 22 item 14: D = 2000 * cell.area on a circle of radius 2 (area about 12.5) is
    // about 25,000 in the run, not 2000 pi.
    let model = format!(
        "time {{ dt = 1e-4; end = 1 }}\n{GRID}tissue {{ circle(radius: 2, vertices: 80) }}\n\
         species s {{ diffusivity {{ inside = 2000 * cell.area; outside = 1 }} }}\n"
    );
    let (code, out, err) = check("area_d", &model, &[]);
    assert_eq!(code, 1, "unstable: {out}\n{err}");
    let line = out
        .lines()
        .find(|l| l.contains("diffusion number"))
        .unwrap_or_else(|| panic!("{out}"));
    let d: f64 = line
        .rsplit("D = ")
        .next()
        .and_then(|t| t.split(';').next())
        .and_then(|t| t.trim().parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!((24_000.0..26_000.0).contains(&d), "{line}");
    assert!(out.contains("it may grow in the run"), "{out}");
    // A negative one is refused, at its place.
    let negative = format!(
        "time {{ dt = 1e-4; end = 1 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n\
         cells {{ d ~ normal(mean: -1, sd: 0.1) }}\n\
         species s {{ diffusivity {{ inside = cell.d; outside = 1 }} }}\n"
    );
    let (code, out, err) = check("negative_d", &negative, &[]);
    assert_eq!(code, 1, "{out}\n{err}");
    assert!(err.contains("pm::out-of-range"), "{err}");
    assert!(err.contains("a diffusivity must be 0 or more"), "{err}");
}

#[test]
fn central_advection_reports_the_cell_peclet_number() {
    // Issue 22 item 15: a front carried at speed 10 with D = 0.01.
    let model = |scheme: &str| {
        format!(
            "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n\
             rules {{ acceleration = vec(200, 0) }}\n\
             numerics {{ advection = {scheme} }}\n\
             species s {{ diffusivity = 0.01; advection = on }}\n"
        )
    };
    let (code, out, err) = check("central", &model("central"), &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("cell Peclet number |v| dx / D = 500 at |v| = 10"),
        "{out}"
    );
    assert!(
        err.contains("warning:") && err.contains("cell Peclet number"),
        "{err}"
    );
    let (code, out, err) = check("van_leer", &model("van_leer"), &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("cell Peclet number"), "{out}");
    assert!(!err.contains("Peclet"), "{err}");
}

#[test]
fn pointwise_diffusion_where_d_varies_is_warned_of_once() {
    // Issue 22 item 16.
    let model = format!(
        "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n\
         numerics {{ diffusion_form = pointwise }}\n\
         species a {{ diffusivity {{ inside = 1; outside = 0.001 }} }}\n\
         species b {{ diffusivity {{ inside = 1; outside = 0.001 }} }}\n"
    );
    let (code, out, err) = check("pointwise", &model, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert_eq!(
        err.matches("diffusion_form = conservative").count(),
        1,
        "{err}"
    );
    let uniform = model.replace("outside = 0.001", "outside = 1");
    let (_, _, err) = check("pointwise_uniform", &uniform, &[]);
    assert!(!err.contains("diffusion_form"), "{err}");
}

#[test]
fn small_wording_issues_of_check() {
    // Issue 22 item 17: `boundary all = dirichlet(0)` is on all sides.
    let model = format!(
        "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ none }}\n\
         species s {{ diffusivity = 1; boundary all = dirichlet(0) }}\n"
    );
    let (code, out, err) = check("all_sides", &model, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        out.contains("boundaries   dirichlet(0) on all sides"),
        "{out}"
    );
    assert!(!out.contains("zero flux elsewhere"), "{out}");
    // Issue 24 item 15: no cells, no cell types, attributes or bytes per vertex.
    assert!(!out.contains("cell types"), "{out}");
    assert!(!out.contains("per vertex"), "{out}");
    // A circle's summary gives its centre; a long rule is shown whole, wrapped.
    let long: Vec<String> = (0..40).map(|i| format!("{i}.5 * cell.area")).collect();
    let circle = format!(
        "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40, x: 1, y: -2) }}\n\
         rules {{ growth_rate = {} }}\n",
        long.join(" + ")
    );
    let (code, out, err) = check("circle_centre", &circle, &[]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("centred at (1, -2)"), "{out}");
    assert!(!out.contains("..."), "{out}");
    assert!(out.contains("39.5 * cell.area"), "{out}");
    assert!(out.lines().all(|l| l.chars().count() < 200), "{out}");
}

#[test]
fn a_shrinking_rule_changes_the_removal_note() {
    let model = |rule: &str| {
        format!(
            "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n{rule}"
        )
    };
    let plain = polymorph::report::removal_note(&ir(&model("")), 1, 0.0);
    assert!(plain.contains("with no shrinking cells"), "{plain}");
    let shrinking = ir(&model("rules { growth_rate = -1 }\n"));
    let note = polymorph::report::removal_note(&shrinking, 1, 0.0);
    assert!(!note.contains("with no shrinking cells"), "{note}");
    assert!(note.contains("may shrink"), "{note}");
}

#[test]
fn an_invalid_utf8_model_is_located_by_line_and_column() {
    let dir = std::env::temp_dir().join(format!("pm_check_utf8_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("latin1.pm");
    let mut bytes = format!("time {{ dt = 1e-4; end = 1 }}\n{GRID}// caf").into_bytes();
    bytes.push(0xe9);
    bytes.extend_from_slice(b"\ntissue { none }\n");
    std::fs::write(&path, bytes).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_polymorph"))
        .arg("check")
        .arg(&path)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(err.contains("latin1.pm:3:7]"), "{err}");
    assert!(err.contains("0xe9"), "{err}");
    assert!(!err.contains("byte index"), "{err}");
}

#[test]
fn errors_are_listed_in_the_order_of_the_text() {
    let model = format!(
        "time {{ dt = 1e-4; end = 1 }}\n{GRID}tissue {{ none }}\n\
         species a {{ diffusivity = 1; reaction = -undeclared1 * a }}\n\
         param p = -1\n\
         mechanics {{ area_stifness = 1 }}\n\
         species b {{ diffusivity = -1; reaction = -undeclared2 * b }}\n"
    );
    let checked = check_source(&model, Path::new("order.pm"), &Options::default());
    let starts: Vec<usize> = checked
        .diagnostics
        .iter()
        .map(|d| d.primary.as_ref().unwrap().span.start)
        .collect();
    assert!(starts.len() >= 3, "{:?}", checked.diagnostics);
    assert!(starts.windows(2).all(|w| w[0] <= w[1]), "{starts:?}");
}

#[test]
fn a_time_flag_that_does_not_fit_is_given_the_nearest_that_do() {
    // Issue 24 item 14, through `run` (nothing runs: the flags are refused first).
    let out_dir = std::env::temp_dir().join(format!("pm_check_flags_{}", std::process::id()));
    let run = |flag: &str, value: &str| {
        let out = Command::new(env!("CARGO_BIN_EXE_polymorph"))
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["run", "models/morphogen_growth.pm", "-o"])
            .arg(&out_dir)
            .args([flag, value])
            .env("NO_COLOR", "1")
            .output()
            .unwrap();
        String::from_utf8_lossy(&out.stderr).into_owned()
    };
    let err = run("--frames", "7");
    assert!(
        err.contains("`--frames 5`") && err.contains("`--frames 8`"),
        "{err}"
    );
    let err = run("--end", "1.00005");
    assert!(err.contains("`--end 1` or `--end 1.0001`"), "{err}");
    let _ = std::fs::remove_dir_all(&out_dir);
}

#[test]
fn the_plan_says_contact_rules_given_by_type_apply() {
    let (code, out, err) = check(
        "contact",
        &format!(
            "time {{ dt = 1e-4; end = 0.01 }}\n{GRID}tissue {{ circle(radius: 1, vertices: 40) }}\n\
             cell types {{ a, b }}\ncontact {{ adhesion = if a.type == b.type {{ 1e6 }} else {{ 1e5 }} }}\n"
        ),
        &[],
    );
    assert_eq!(code, 0, "{out}\n{err}");
    let line = out
        .lines()
        .find(|l| l.trim_start().starts_with("pair rules"))
        .unwrap_or_else(|| panic!("{out}"));
    assert!(line.contains("contact rules applied"), "{line}");
}
