//! The bundled models: each checks cleanly, its typed IR is snapshot-tested, and the default
//! scene's `polymorph check` report gives the figures physics.md and the seed program give.

mod common;

use common::binary::bin;
use common::models::bundled;
use common::{fresh_dir, root, write};
use polymorph::ir::dump;
use polymorph::lang::check::{Options, check_file};
use polymorph::report;
use std::path::Path;

fn check(path: &Path) -> polymorph::ir::ModelIr {
    let (source, checked) = check_file(path, &Options::default()).unwrap();
    let text = polymorph::lang::diagnostics::Renderer::plain().render_all(
        &checked.diagnostics,
        &path.display().to_string(),
        &source,
    );
    assert!(
        checked.diagnostics.is_empty(),
        "{} has diagnostics:\n{text}",
        path.display()
    );
    checked.ir.expect("no errors, so an IR")
}

#[test]
fn every_bundled_model_checks_and_its_ir_is_stable() {
    let models = bundled();
    assert!(
        models.len() >= 3,
        "the default scene, a Turing model and a chemotaxis model"
    );
    for path in models {
        let ir = check(&path);
        let name = path.file_stem().unwrap().to_string_lossy().into_owned();
        insta::assert_snapshot!(format!("ir_{name}"), dump::dump(&ir));
    }
}

#[test]
fn default_scene_figures() {
    let path = root().join("models/morphogen_growth.pm");
    let ir = check(&path);
    assert_eq!(
        (ir.domain.nx, ir.domain.ny, ir.domain.nodes()),
        (101, 101, 10201)
    );
    assert_eq!(ir.time.steps, 100_000);
    assert_eq!((ir.time.frames, ir.time.every), (100, 1000));
    assert_eq!(ir.species.len(), 2);
    let stab = report::stability(&ir);
    for s in &stab {
        // D dt (1/dx^2 + alpha/dy^2) at D = 32 and at the lognormal cap D = 64.
        let expect = |d: f64| d * 1e-4 * (1.0 / 0.09 + 1.0 / 0.09);
        assert!((s.diffusion_typical - expect(32.0)).abs() < 1e-12);
        assert!((s.diffusion_max - expect(64.0)).abs() < 1e-12);
        assert_eq!(polymorph::text::sig3(s.diffusion_typical), "0.0711");
        assert_eq!(polymorph::text::sig3(s.diffusion_max), "0.142");
        assert!(s.diffusion_ok && s.decay_ok);
    }
    // c2 decays linearly at k2 = 0.1 everywhere.
    assert!((stab[1].decay_rate - 0.1).abs() < 1e-15);
}

#[test]
fn check_command_reports_grid_steps_and_verdict() {
    let out = bin()
        .current_dir(root())
        .args(["check", "models/morphogen_growth.pm"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(0),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("101 x 101 = 10201 grid nodes"), "{stdout}");
    assert!(stdout.contains("100000 steps"), "{stdout}");
    assert!(
        stdout.contains("= 0.0711 at D = 32, 0.142 at the cap D = 64; limit 0.5: ok"),
        "{stdout}"
    );
    assert!(stdout.contains("verdict    stable"), "{stdout}");
    insta::assert_snapshot!("check_morphogen_growth", stdout);
}

#[test]
fn set_overrides_a_param_and_everything_that_uses_it() {
    let path = root().join("models/morphogen_growth.pm");
    let opts = Options {
        overrides: vec![("T".into(), 20.0)],
    };
    let (_, checked) = check_file(&path, &opts).unwrap();
    let ir = checked.ir.unwrap();
    assert_eq!(ir.time.steps, 200_000);
    assert_eq!(ir.time.every, 2000);
    assert_eq!(ir.params[0].value, 20.0);
}

#[test]
fn unstable_explicit_scheme_is_refused_by_check() {
    let dir = fresh_dir("check");
    let model = write(
        &dir,
        "fast.pm",
        "model fast\ntime { dt = 1e-2; end = 1 }\ndomain { x = 0 .. 1; y = 0 .. 1; dx = 0.1 }\n\
         species c { diffusivity = 1; reaction = -300 * c }\n",
    );
    let out = bin().arg("check").arg(&model).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(1), "{stdout}");
    assert!(
        stdout.contains(
            "diffusion number D dt (1/dx^2 + alpha/dy^2) = 2 at D = 1; limit 0.5: UNSTABLE"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains("decay number k dt = 3 (largest decay rate k = 300); limit 2: UNSTABLE"),
        "{stdout}"
    );
    assert!(stdout.contains("verdict    UNSTABLE"), "{stdout}");
}

/// Writes `text` as `dir/name`, checks it with the binary (it must pass), and returns the
/// listing line that starts with `label` (without it) and the checked IR.
fn listing_line(
    dir: &Path,
    name: &str,
    text: &str,
    label: &str,
) -> (String, polymorph::ir::ModelIr) {
    let path = write(dir, name, text);
    let out = bin().arg("check").arg(&path).output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(0), "{text}\n{stdout}{stderr}");
    let line = stdout
        .lines()
        .find_map(|l| l.strip_prefix(label))
        .unwrap_or_else(|| panic!("no `{label}` line:\n{stdout}"))
        .to_string();
    (line, check(&path))
}

/// `polymorph check` prints the numerics as `numerics { ... }` settings: every setting given
/// shows, and the line pasted back into a `numerics` block checks to the same settings (a
/// default shown by its value, the IDW radius's, left out).
#[test]
fn check_prints_the_numerics_as_settings_that_read_back_to_the_same_numerics() {
    let dir = fresh_dir("check");
    let model = |numerics: &str| {
        format!(
            "model numerics_words\ntime {{ dt = 1e-4; end = 0.01; frames = 10 }}\n\
             domain {{ x = -3 .. 3; y = -3 .. 3; dx = 0.1 }}\n\
             tissue {{ hexagonal(rows: 2, cols: 2, size: 1) }}\n\
             species c {{ diffusivity = 1; advection = on }}\nnumerics {{ {numerics} }}\n"
        )
    };
    let numerics_line = |text: &str, name: &str| {
        let (line, ir) = listing_line(&dir, name, text, "numerics   ");
        (line, ir.numerics)
    };
    for given in [
        "diffusion = lod; diffusion_form = pointwise; reaction = exponential; advection = minmod; idw_radius = 2.5",
        "diffusion = adi; advection = upwind; velocity_outside = bilinear; chemistry_dt = 1e-3",
        "advection = central; velocity_outside = zero; substep = on; chemistry_dt = 5e-5",
        "diffusion = explicit",
    ] {
        let (line, numerics) = numerics_line(&model(given), "given.pm");
        for setting in given.split("; ").filter(|s| !s.starts_with("chemistry_dt")) {
            assert!(line.contains(setting), "`{setting}` missing from: {line}");
        }
        // A default printed with its value, not the model's words, is left to default again.
        let pasted: Vec<&str> = line
            .split(", ")
            .filter(|s| !s.contains("(default:"))
            .collect();
        let (again, numerics_again) = numerics_line(&model(&pasted.join("; ")), "printed.pm");
        assert_eq!(again, line);
        assert_eq!(numerics_again, numerics, "{given}");
    }
}

/// The mechanics line names exactly the constants a model changes, and pasted back into a
/// `mechanics` block gives the same constants.
#[test]
fn check_names_the_mechanics_constants_the_model_changes() {
    let dir = fresh_dir("check");
    let check = |mechanics: &str, name: &str| {
        let text = format!(
            "model mechanics_words\ntime {{ dt = 1e-4; end = 0.01; frames = 10 }}\n\
             domain {{ x = -3 .. 3; y = -3 .. 3; dx = 0.1 }}\n\
             tissue {{ hexagonal(rows: 2, cols: 2, size: 1) }}\n{mechanics}\n"
        );
        let (line, ir) = listing_line(&dir, name, &text, "mechanics  ");
        (line, ir.mechanics)
    };
    let (line, _) = check("", "none.pm");
    assert_eq!(line, "every constant at its default (language.md §3.12)");
    // wall_stiffness follows repulsion_stiffness unless it is given.
    let (line, _) = check("mechanics { repulsion_stiffness = 2e6 }", "kr.pm");
    assert_eq!(
        line,
        "repulsion_stiffness = 2000000; every other constant at its default"
    );
    let given = "line_tension = 2000; damping = 5.5; wall_stiffness = 1e7; growth_threshold = 0.9";
    let (line, mechanics) = check(&format!("mechanics {{ {given} }}"), "given.pm");
    assert_eq!(
        line,
        "line_tension = 2000, damping = 5.5, growth_threshold = 0.9; every other constant at its default"
    );
    let pasted = line
        .split("; every other")
        .next()
        .unwrap()
        .replace(", ", "; ");
    let (again, mechanics_again) = check(&format!("mechanics {{ {pasted} }}"), "printed.pm");
    assert_eq!((again, mechanics_again), (line, mechanics));
}

/// models/seed_comparison/ (docs/accuracy.md) holds the default scene with one change each;
/// the language has no import, so each is a copy, and this keeps the copies the default
/// scene: each file is models/morphogen_growth.pm with exactly its documented edits.
#[test]
fn the_seed_comparison_models_are_the_default_scene_with_one_change_each() {
    let root = root();
    let default = std::fs::read_to_string(root.join("models/morphogen_growth.pm")).unwrap();
    let body = &default[default.find("model morphogen_growth").unwrap()..];
    let edit = |text: &str, old: &str, new: &str| {
        assert_eq!(
            text.matches(old).count(),
            1,
            "`{old}` once in the default scene"
        );
        text.replacen(old, new, 1)
    };
    let named = |name: &str| {
        let t = edit(body, "model morphogen_growth", &format!("model {name}"));
        edit(
            &t,
            "tissue { load \"single_cell.off\" }",
            "tissue { load \"../single_cell.off\" }",
        )
    };
    let domain = "domain { x = -15 .. 15; y = -15 .. 15; dx = 0.3 }\n";
    let pointwise = |t: &str| {
        edit(
            t,
            domain,
            &format!(
                "{domain}numerics {{ diffusion_form = pointwise }}   // D(node) times the 5-point Laplacian\n"
            ),
        )
    };
    let founder_d20 = |t: &str| {
        let draw = "  max_area    ~ lognormal(mean: pi, cv: 0.1)\n";
        let t = edit(
            t,
            draw,
            &format!(
                "{draw}  c1_diffusivity ~ lognormal(mean: 32, cv: 0.3, max: 64)   // every other cell's draw\n"
            ),
        );
        edit(
            &t,
            "species c1 {\n  diffusivity { inside ~ lognormal(mean: 32, cv: 0.3, max: 64); outside = 32 }",
            "species c1 {\n  // the founder's D as the seed's program draws it at its fixed random seed 0\n  \
             diffusivity { inside = if cell.index == 0 { 20.19 } else { cell.c1_diffusivity }; outside = 32 }",
        )
    };
    let seed_like = |t: &str| {
        let t = edit(
            &pointwise(t),
            "numerics { diffusion_form = pointwise }   // D(node) times the 5-point Laplacian\n",
            "numerics { diffusion_form = pointwise; advection = central; velocity_outside = zero }   // as the seed's scene\n",
        );
        let r1 = "  reaction = -k1 * c1 + (cell.type == founder) * k3\n";
        let r2 = "  boundary west = dirichlet(1)\n";
        let t = edit(&t, r1, &format!("  advection = on\n{r1}"));
        edit(&t, r2, &format!("{r2}  advection = on\n"))
    };
    let expected = [
        ("pointwise", pointwise(&named("pointwise"))),
        ("founder_d20", founder_d20(&named("founder_d20"))),
        (
            "pointwise_founder_d20",
            founder_d20(&pointwise(&named("pointwise_founder_d20"))),
        ),
        ("seed_like", seed_like(&named("seed_like"))),
    ];
    let dir = root.join("models/seed_comparison");
    let mut files: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    let mut names: Vec<String> = expected.iter().map(|(n, _)| format!("{n}.pm")).collect();
    names.sort();
    assert_eq!(
        files,
        names,
        "every file in {} is described here",
        dir.display()
    );
    for (name, want) in expected {
        let path = dir.join(format!("{name}.pm"));
        let text = std::fs::read_to_string(&path).unwrap();
        let from_model = &text[text.find("model ").unwrap()..];
        assert_eq!(
            from_model, want,
            "{name}.pm is the default scene with its edits"
        );
        assert!(
            text[..text.find("model ").unwrap()]
                .lines()
                .all(|l| l.starts_with("//")),
            "{name}.pm: only comments above `model`"
        );
        check(&path);
    }
}

/// The output line gives the fields a run writes per cell and per grid node.
#[test]
fn check_lists_the_output_fields() {
    let (line, _) = listing_line(
        &fresh_dir("check"),
        "output_fields.pm",
        "model output_fields\ntime { dt = 1e-4; end = 0.01; frames = 10 }\n\
         domain { x = -3 .. 3; y = -3 .. 3; dx = 0.1 }\n\
         tissue { hexagonal(rows: 2, cols: 2, size: 1) }\nspecies c { diffusivity = 1 }\n\
         output { cells = [neighbours, area, c]; grid = [] }\n",
        "output     ",
    );
    assert_eq!(line, "cells: neighbours, area, c; grid: none");
}
