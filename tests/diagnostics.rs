//! Wrong models: every file in `tests/bad_models/` is a near-complete model with one or two
//! deliberate mistakes. Each must give at least one error, placed in the file (line, column,
//! caret), and the full rendered text of its diagnostics is snapshot-tested, so that a change
//! in wording or in where a caret points is seen in review. None may panic, none may lower
//! to an IR, and `polymorph check` must exit 1 on every one. The bundled models in `models/`
//! must check without errors.

mod common;

use common::binary::plain as polymorph;
use common::models::{bundled, pm_files};
use common::root;
use polymorph::lang::check::{Checked, Options, check_source};
use polymorph::lang::diagnostics::Renderer;
use std::path::Path;

const DIR: &str = "tests/bad_models";

/// `--set` values that a bad model is checked with.
fn overrides(name: &str) -> Vec<(String, f64)> {
    match name {
        "unknown_set_name" => vec![("TT".into(), 2.0)],
        "set_param_with_bad_definition" => vec![("T".into(), 2.0)],
        _ => Vec::new(),
    }
}

/// Whether the mistake is on the command line (an unknown `--set` name), with no place in
/// the file.
fn on_command_line(name: &str) -> bool {
    name == "unknown_set_name"
}

/// The display path of a bad model, stable whatever the machine (relative to the crate root,
/// which is where cargo runs integration tests).
fn display(name: &str) -> String {
    format!("{DIR}/{name}.pm")
}

fn source(name: &str) -> String {
    let path = root().join(display(name));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn check(name: &str) -> (String, Checked) {
    let src = source(name);
    let opts = Options {
        overrides: overrides(name),
    };
    let checked = check_source(&src, Path::new(&display(name)), &opts);
    (src, checked)
}

/// Checks one bad model and snapshots its diagnostics.
fn bad_model(name: &str) {
    let (src, checked) = check(name);
    let text = Renderer::plain().render_all(&checked.diagnostics, &display(name), &src);
    let errors: Vec<_> = checked
        .diagnostics
        .iter()
        .filter(|d| d.is_error())
        .collect();
    assert!(!errors.is_empty(), "{name}: no error reported:\n{text}");
    assert!(
        checked.ir.is_none(),
        "{name}: has errors but was lowered to an IR"
    );
    // A command-line mistake has no place in the file; every other error points into it.
    if !on_command_line(name) {
        for d in &errors {
            let Some(p) = &d.primary else {
                panic!("{name}: error `{}` has no place in the file", d.message);
            };
            assert!(
                p.span.start <= p.span.end && p.span.end <= src.len(),
                "{name}: span {:?} outside the file",
                p.span
            );
        }
        assert!(
            has_location(&text, &display(name)),
            "{name}: no `file:line:col` in\n{text}"
        );
    }
    let first_line = src.lines().next().unwrap_or("");
    let description = format!(
        "{}: {}",
        display(name),
        first_line.trim_start_matches("// ")
    );
    insta::with_settings!({ description => description, omit_expression => true }, {
        insta::assert_snapshot!(name, text);
    });
}

/// Whether `text` names `file:LINE:COL`.
fn has_location(text: &str, file: &str) -> bool {
    text.match_indices(&format!("{file}:")).any(|(i, m)| {
        let rest = &text[i + m.len()..];
        let mut parts = rest.splitn(3, ':');
        let line = parts.next().unwrap_or("");
        let col: String = parts
            .next()
            .unwrap_or("")
            .chars()
            .take_while(char::is_ascii_digit)
            .collect();
        !line.is_empty() && line.chars().all(|c| c.is_ascii_digit()) && !col.is_empty()
    })
}

macro_rules! bad_models {
    ($($name:ident),* $(,)?) => {
        const LISTED: &[&str] = &[$(stringify!($name)),*];
        $(
            #[test]
            fn $name() {
                bad_model(stringify!($name));
            }
        )*
    };
}

bad_models! {
    // syntax
    syntax_extra_close_brace,
    syntax_keyword_as_name,
    syntax_missing_else,
    syntax_missing_operator,
    syntax_missing_value,
    syntax_remove_without_cells,
    syntax_single_equals,
    syntax_stray_character,
    syntax_trailing_operator,
    syntax_unclosed_brace,
    syntax_unclosed_brace_eof,
    syntax_unclosed_paren,
    syntax_unterminated_string,
    syntax_cell_types_typo,
    syntax_event_trigger,
    syntax_missing_equals,
    model_not_first,
    syntax_unfinished_expression,
    syntax_unfinished_param,
    syntax_unmatched_paren,
    syntax_list_missing_comma,
    syntax_error_in_named_block,
    syntax_operator_after_if,
    syntax_if_in_trigger,
    // unknown and misspelled names
    misspelled_species,
    misspelled_species_grad,
    unknown_block,
    unknown_block_keyword_typo,
    unknown_boundary_condition,
    unknown_boundary_side,
    unknown_cell_attribute,
    unknown_cell_type,
    unknown_distribution,
    unknown_distribution_argument,
    unknown_event_param,
    unknown_function,
    unknown_mechanics_setting,
    unknown_mechanics_symbol,
    unknown_name,
    unknown_output_field,
    unknown_region,
    unknown_rule,
    unknown_set_name,
    unknown_species_setting,
    unknown_time_setting,
    unknown_tissue_generator,
    numerics_enum_typo,
    cell_attr_without_cell,
    unknown_pair_attribute,
    unknown_numerics_setting,
    // declarations
    duplicate_block,
    duplicate_boundary,
    duplicate_rule,
    duplicate_species,
    reserved_name,
    param_used_before_definition,
    missing_time_block,
    missing_dt,
    end_and_steps,
    duplicate_event,
    duplicate_event_with_error,
    param_named_growth_rate,
    species_without_diffusivity_region,
    // values
    negative_diffusivity,
    negative_diffusivity_param,
    dx_zero,
    dx_negative,
    dx_not_dividing,
    negative_end_time,
    negative_dt,
    end_not_multiple_of_dt,
    empty_range,
    frames_every_mismatch,
    frames_not_dividing,
    division_by_zero,
    division_by_zero_literal,
    lognormal_negative_mean,
    negative_anisotropy,
    negative_mechanics,
    circle_too_few_vertices,
    circle_missing_argument,
    number_too_large,
    log_of_zero_param,
    not_constant_param,
    kinetic_not_constant,
    missing_tissue_file,
    broken_tissue_file,
    event_negative_time,
    normal_diffusivity_unbounded,
    outside_sampled,
    lognormal_cap_below_mean,
    hexagonal_missing_size,
    mutable_param_as_constant,
    every_not_dividing,
    frames_more_than_steps,
    negative_diffusivity_constant,
    log_of_zero_in_reaction,
    sqrt_of_negative_in_rule,
    set_param_with_bad_definition,
    circle_outside_domain,
    hexagonal_outside_domain,
    zero_softening_zone,
    normal_mean_below_min,
    lognormal_cv_too_large,
    normal_window_too_narrow,
    chemistry_dt_too_small,
    chemistry_dt_not_dividing_frames,
    hexagonal_too_many_vertices,
    edges_cut_too_fine,
    invisible_character,
    // types and scopes
    vector_as_scalar,
    vector_in_reaction,
    scalar_acceleration,
    grad_in_reaction,
    x_in_cell_rule,
    species_in_contact_rule,
    cell_in_contact_rule,
    time_in_initial,
    and_with_number,
    if_branches_differ,
    if_condition_number,
    wrong_arity,
    named_args_to_math,
    type_in_arithmetic,
    type_compared_with_number,
    not_on_number,
    distribution_in_expression,
    event_when_number,
    grad_of_expression,
    set_value_not_global,
    species_as_cell_attr_in_reaction,
    ordering_on_conditions,
    two_errors,
}

fn bad_model_names() -> Vec<String> {
    pm_files(&root().join(DIR))
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect()
}

#[test]
fn every_bad_model_is_listed_and_there_are_enough() {
    let on_disk = bad_model_names();
    for name in &on_disk {
        assert!(
            LISTED.contains(&name.as_str()),
            "{DIR}/{name}.pm has no test: add it to `bad_models!`"
        );
    }
    for name in LISTED {
        assert!(
            on_disk.iter().any(|n| n == name),
            "`{name}` is listed but {DIR}/{name}.pm is missing"
        );
    }
    assert!(on_disk.len() >= 40, "only {} bad models", on_disk.len());
}

/// `polymorph check` exits 1 on every bad model, prints where the mistake is, and never panics.
#[test]
fn the_binary_exits_1_on_every_bad_model() {
    for name in bad_model_names() {
        let mut cmd = polymorph();
        cmd.arg("check").arg(display(&name));
        for (k, v) in overrides(&name) {
            cmd.arg("--set").arg(format!("{k}={v}"));
        }
        let out = cmd.output().unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            !stderr.contains("panicked"),
            "{name}: the binary panicked:\n{stderr}"
        );
        assert_eq!(out.status.code(), Some(1), "{name}: exit status\n{stderr}");
        assert!(
            stderr.contains(&format!("{} has ", display(&name))),
            "{name}: no error count in\n{stderr}"
        );
        if !on_command_line(&name) {
            assert!(
                has_location(&stderr, &display(&name)),
                "{name}: no `file:line:col` in\n{stderr}"
            );
        }
        if !overrides(&name).is_empty() {
            assert!(stderr.contains("--set"), "{name}: {stderr}");
        }
    }
}

#[test]
fn the_binary_names_the_unknown_set_param() {
    let out = polymorph()
        .args(["check", "models/morphogen_growth.pm", "--set", "TT=20"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no param `TT`"), "{stderr}");
    assert!(stderr.contains("did you mean `T`?"), "{stderr}");
}

#[test]
fn a_malformed_set_is_a_usage_error() {
    for bad in ["T", "T=", "T=abc", "=3"] {
        let out = polymorph()
            .args(["check", "models/morphogen_growth.pm", "--set", bad])
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "--set {bad}: {stderr}");
        assert!(stderr.contains("--set"), "--set {bad}: {stderr}");
    }
}

#[test]
fn a_missing_model_file_exits_1() {
    let out = polymorph()
        .args(["check", "tests/bad_models/no_such_model.pm"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no_such_model.pm"), "{stderr}");
}

/// The good models give no error (warnings are allowed).
#[test]
fn the_bundled_models_check_without_errors() {
    let models = bundled();
    assert!(!models.is_empty());
    for path in models {
        let src = std::fs::read_to_string(&path).unwrap();
        let checked = check_source(&src, &path, &Options::default());
        let text =
            Renderer::plain().render_all(&checked.diagnostics, &path.display().to_string(), &src);
        assert!(!checked.has_errors(), "{}:\n{text}", path.display());
        assert!(checked.ir.is_some(), "{}", path.display());
    }
}
