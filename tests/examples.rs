//! Every bundled example model, run for a short time: its snapshot summary (the text
//! `polymorph snapshot` prints) is an insta snapshot, and 1 and 2 threads give the same text.

mod common;

use common::models::file_ir;
use common::{root, with_threads};
use polymorph::sim::engine::{Counters, Engine};
use polymorph::sim::run::apply_time;
use polymorph::sim::snapshot::snapshot;

fn summary(name: &str, end: f64, frames: u64, threads: usize) -> (String, Counters) {
    let mut ir = file_ir(&root().join("models").join(format!("{name}.pm")));
    apply_time(&mut ir.time, Some(end), Some(frames)).unwrap();
    with_threads(threads, || {
        let mut e = Engine::new(ir, 1, true).unwrap();
        let text = snapshot(&mut e).unwrap();
        (text, e.counters.clone())
    })
}

/// Runs the example and returns its stage counters (how often each effect ran).
fn example(name: &str, end: f64, frames: u64) -> Counters {
    let (one, counters) = summary(name, end, frames, 1);
    let (two, _) = summary(name, end, frames, 2);
    assert_eq!(one, two, "{name}: 1 and 2 threads differ");
    insta::assert_snapshot!(format!("example_{name}"), one);
    counters
}

/// Scatter and gather at the start and after every step; no velocity field (no species of
/// these examples is advected).
fn coupled_without_advection(c: &Counters, steps: u64) {
    coupled_without_advection_removing(c, steps, 0);
}

/// The same, with `removal_events` events that removed cells (each scatters once more, so
/// that the frame shows the cells left).
fn coupled_without_advection_removing(c: &Counters, steps: u64, removal_events: u64) {
    assert_eq!(c.steps, steps);
    assert_eq!(c.mechanics, steps);
    assert_eq!(c.scatter, steps + 1 + removal_events);
    assert_eq!(c.gather, steps + 1);
    assert_eq!(c.velocity, 0, "no species is advected");
    assert_eq!(c.cell_rules, steps + 1);
}

#[test]
fn morphogen_growth() {
    let c = example("morphogen_growth", 0.1, 4);
    coupled_without_advection(&c, 1000);
    assert_eq!(c.chemistry, 1000);
    assert_eq!(c.pair_calls, 0, "no contact rules");
    assert!(c.divisions >= 1);
}

#[test]
fn turing_sheet() {
    let c = example("turing_sheet", 0.1, 5);
    // Reactions read `inside`: scatter every step; no rule reads a concentration, but the
    // output lists u and v per cell, so they are gathered.
    assert_eq!(c.scatter, 1001);
    assert_eq!(c.gather, 1001);
    assert_eq!(c.chemistry, 100, "chemistry_dt = 1e-3: once per 10 steps");
    assert_eq!(c.velocity, 0);
    assert_eq!(c.cell_rules, 0, "no rules");
    assert_eq!(c.divisions, 0, "max_area 100: no division");
}

#[test]
fn chemotaxis() {
    let c = example("chemotaxis", 0.1, 4);
    coupled_without_advection(&c, 1000);
    assert_eq!(c.chemistry, 1000);
    assert_eq!(
        c.pair_calls, 0,
        "adhesion by type: a table, no call per contact"
    );
    assert_eq!(c.events_fired, 0, "the event is at t = 4");
}

#[test]
fn french_flag() {
    let c = example("french_flag", 0.1, 4);
    coupled_without_advection(&c, 1000);
    assert_eq!(c.divisions, 0);
}

#[test]
fn cell_sorting() {
    let c = example("cell_sorting", 0.1, 4);
    // No species: no grid code at all.
    assert_eq!(c.mechanics, 1000);
    for (stage, n) in [
        ("scatter", c.scatter),
        ("chemistry", c.chemistry),
        ("gather", c.gather),
        ("velocity", c.velocity),
    ] {
        assert_eq!(n, 0, "{stage} ran without species");
    }
    assert_eq!(c.pair_calls, 0, "adhesion by type: a table");
}

#[test]
fn nutrient_growth() {
    let c = example("nutrient_growth", 0.1, 4);
    coupled_without_advection(&c, 1000);
    assert_eq!(c.chemistry, 1000);
}

#[test]
fn wound_healing() {
    // Past the wound at t = 0.5.
    let c = example("wound_healing", 0.6, 6);
    coupled_without_advection_removing(&c, 6000, 1);
    assert_eq!(c.events_fired, 1, "the wound at t = 0.5");
    assert!(c.removals >= 5, "the wound removes cells");
}
