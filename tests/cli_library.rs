//! The commands as library calls (`polymorph::cli`), the way the binary makes them, and the
//! simulation's failures as data a caller matches on rather than text it greps.

mod common;

use common::models::file_ir;
use common::scratch;
use polymorph::cli::args::Overrides;
use polymorph::cli::check::{CheckArgs, check};
use polymorph::cli::collect::{CollectArgs, collect};
use polymorph::cli::run::{RunArgs, run};
use polymorph::cli::snapshot::{SnapshotArgs, snapshot};
use polymorph::exit;
use polymorph::sim::engine::Engine;
use polymorph::sim::error::Failure;
use polymorph::sim::run::{TimeError, apply_time};
use std::path::Path;

fn short_run(model: &str, out: &Path) -> RunArgs {
    RunArgs {
        model: Some(model.into()),
        out: Some(out.to_path_buf()),
        set: Vec::new(),
        seed: 1,
        threads: Some(1),
        overrides: Overrides {
            end: Some(0.002),
            frames: Some(2),
            no_jit: false,
        },
        force: false,
        quiet: true,
        resume: None,
        timings: false,
        render: false,
        max_memory: None,
        no_pictures: false,
    }
}

#[test]
fn each_command_is_one_library_call_with_the_binarys_exit_codes() {
    let bad = CheckArgs {
        model: "tests/bad_models/two_errors.pm".into(),
        set: Vec::new(),
        ir: false,
        no_jit: false,
        timings: false,
        seed: 1,
    };
    assert_eq!(check(&bad), exit::INVALID);

    let d = scratch("run");
    let args = short_run("models/morphogen_growth.pm", &d);
    assert_eq!(run(&args), exit::OK);
    let summary = std::fs::read_to_string(d.join("summary.csv")).unwrap();
    assert_eq!(
        summary.lines().count(),
        1 + 3,
        "a header and frames 0, 1, 2"
    );
    // The folder holds a run now: without --force it is refused, as an I/O error.
    assert_eq!(run(&args), exit::IO);
    let resume = RunArgs {
        model: None,
        out: None,
        overrides: Overrides::default(),
        resume: Some(d.clone()),
        ..args.clone()
    };
    assert_eq!(run(&resume), exit::OK);
    assert_eq!(
        std::fs::read_to_string(d.join("summary.csv")).unwrap(),
        summary
    );

    let file = d.join("short.snap");
    let snap = SnapshotArgs {
        model: "models/morphogen_growth.pm".into(),
        end: Some(0.002),
        frames: Some(2),
        set: Vec::new(),
        seed: 1,
        threads: Some(1),
        no_jit: false,
        check: None,
        update: Some(file.clone()),
    };
    assert_eq!(snapshot(&snap), exit::OK);
    let check_it = SnapshotArgs {
        update: None,
        check: Some(file),
        ..snap
    };
    assert_eq!(snapshot(&check_it), exit::OK);

    let missing = CollectArgs {
        dir: d.join("no-sweep-here"),
        frames: false,
        out: None,
    };
    assert_eq!(collect(&missing), exit::IO);
    std::fs::remove_dir_all(&d).unwrap();
}

fn engine(model: &str) -> Engine {
    Engine::new(file_ir(Path::new(model)), 1, true).unwrap()
}

#[test]
fn a_failure_carries_its_quantity_place_step_and_value() {
    // The rule turns into NaN after t = 0.0025 (what tests/run.rs reads in the message).
    let mut e = engine("tests/run_models/nan.pm");
    let failure = loop {
        assert!(e.step < e.total_steps(), "the run must fail");
        if let Err(f) = e.advance() {
            break f;
        }
    };
    assert_eq!(failure.step, 26);
    match &failure.failure {
        Failure::Rule {
            rule, cell, value, ..
        } => {
            assert_eq!((rule.as_str(), *cell), ("acceleration.x", 0));
            assert!(value.is_nan());
        }
        other => panic!("not a rule failure: {other:?}"),
    }

    let e = engine("tests/run_models/nan_initial.pm");
    match e.check_initial().unwrap_err().failure {
        Failure::Initial {
            name, node, value, ..
        } => {
            assert_eq!((name.as_str(), node.i, node.j), ("c1", 0, 0));
            assert!(value.is_nan());
        }
        other => panic!("not an initial value failure: {other:?}"),
    }

    let mut time = engine("models/morphogen_growth.pm").ir.time.clone();
    assert!(matches!(
        apply_time(&mut time, Some(0.00015), None),
        Err(TimeError::NotWholeSteps { .. })
    ));
}
