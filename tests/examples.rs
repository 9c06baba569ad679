//! Every bundled example model, run for a short time: its snapshot summary (the text
//! `polymorph snapshot` prints) is an insta snapshot, and 1 and 2 threads give the same text.

use polymorph::lang::check::{Options, check_file};
use polymorph::sim::engine::Engine;
use polymorph::sim::run::apply_time;
use polymorph::sim::snapshot::snapshot;
use std::path::Path;

fn summary(name: &str, end: f64, frames: u64, threads: usize) -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("models")
        .join(format!("{name}.pm"));
    let (_, checked) = check_file(&path, &Options::default()).unwrap();
    let mut ir = checked.ir.expect("the example checks");
    apply_time(&mut ir.time, Some(end), Some(frames)).unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut e = Engine::new(ir, 1, true).unwrap();
        snapshot(&mut e).unwrap()
    })
}

fn example(name: &str, end: f64, frames: u64) {
    let one = summary(name, end, frames, 1);
    let two = summary(name, end, frames, 2);
    assert_eq!(one, two, "{name}: 1 and 2 threads differ");
    insta::assert_snapshot!(format!("example_{name}"), one);
}

#[test]
fn morphogen_growth() {
    example("morphogen_growth", 0.1, 4);
}

#[test]
fn turing_sheet() {
    example("turing_sheet", 0.1, 5);
}

#[test]
fn chemotaxis() {
    example("chemotaxis", 0.1, 4);
}

#[test]
fn french_flag() {
    example("french_flag", 0.1, 4);
}

#[test]
fn cell_sorting() {
    example("cell_sorting", 0.1, 4);
}

#[test]
fn nutrient_growth() {
    example("nutrient_growth", 0.1, 4);
}

#[test]
fn wound_healing() {
    // Past the wound at t = 0.5.
    example("wound_healing", 0.6, 6);
}
