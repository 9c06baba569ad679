//! What a model's text means, end to end: folded (constant) rules are applied, coefficients
//! given by expressions are read with their values everywhere, and grid outputs that show
//! the cells get the cells. Each case is a small model whose right answer follows from the
//! language reference (docs/language.md) by hand.

mod common;

use common::binary::{run as run_binary, stderr};
use common::models::engine;
use common::{scratch, write};
use polymorph::io::vtk_read::{read_vtp, read_vts};
use polymorph::sim::engine::Engine;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

fn advance(e: &mut Engine, steps: usize) {
    for _ in 0..steps {
        e.advance().unwrap();
    }
}

/// Runs the model with the binary into a fresh folder (JIT, or the interpreter with
/// `--no-jit`) and returns the folder.
fn run(name: &str, source: &str, extra: &[&str]) -> PathBuf {
    let dir = scratch(name);
    let model = write(&dir, "model.pm", source);
    let out = dir.join("out");
    let o = run_binary(
        &[
            &[
                model.to_str().unwrap(),
                "-o",
                out.to_str().unwrap(),
                "--quiet",
            ],
            extra,
        ]
        .concat(),
    );
    assert!(o.status.success(), "{name}: {}", stderr(&o));
    out
}

/// How many grid nodes of frame `frame` hold each value of `field`.
fn grid_counts(out: &Path, frame: usize, field: &str) -> BTreeMap<String, usize> {
    let g = read_vts(&out.join(format!("grid_{frame:06}.vts"))).unwrap();
    let a = g
        .field(field)
        .unwrap_or_else(|| panic!("no grid field {field}"));
    let mut counts = BTreeMap::new();
    for v in a.scalars() {
        *counts.entry(format!("{v}")).or_insert(0) += 1;
    }
    counts
}

// ---------------------------------------------------------------------------------------
// Rules that are constants

const CONSTANT_RULES: &str = "model constant_rules
param G = 50
time { dt = 1e-4; steps = 10; frames = 1 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.25 }
tissue { circle(radius: 1, vertices: 20) }
cell types { p, q }
mechanics { growth_threshold = 0 }
rules { type = q; growth_rate = G; max_area = 5; acceleration = vec(2000, 0) }
";

#[test]
fn rules_that_are_all_constants_are_applied_from_the_first_step() {
    let mut e = engine(CONSTANT_RULES, 1);
    assert!(
        !e.plan.cell_rules,
        "the case needs every rule folded: {:?}",
        e.plan
    );
    let a0 = e.tissue.target_area[0];
    let x0 = e.tissue.centroid(0).0;
    advance(&mut e, 10);
    let t = &e.tissue;
    // max_area = 5 > the cell's area pi: no division (max_area read as 0 divided every step).
    assert_eq!(t.cell_count(), 1, "the cell divided");
    assert_eq!(t.cell_type[0], 1, "type = q is the second type");
    // A0 += G dt while A > beta A0 (beta = 0 here): ten steps of 1e-4 add 0.05.
    let grown = t.target_area[0] - a0;
    let expected = 10.0 * 50.0 * 1e-4;
    assert!(
        (grown - expected).abs() < 1e-12,
        "target area grew by {grown}, expected {expected}"
    );
    // The acceleration pushes the cell towards +x.
    assert!(
        t.centroid(0).0 > x0,
        "the cell did not move: {}",
        t.centroid(0).0
    );
}

#[test]
fn a_folded_rule_gives_the_same_run_as_the_same_rule_computed() {
    // `+ 0 * cell.area` keeps every rule from folding: the two runs must agree bit for bit.
    let computed = CONSTANT_RULES
        .replace("max_area = 5", "max_area = 5 + 0 * cell.area")
        .replace("model constant_rules", "model computed_rules");
    let mut a = engine(CONSTANT_RULES, 1);
    let mut b = engine(&computed, 1);
    assert!(b.plan.cell_rules, "the second model computes its rules");
    advance(&mut a, 10);
    advance(&mut b, 10);
    assert_eq!(a.tissue.x, b.tissue.x);
    assert_eq!(a.tissue.y, b.tissue.y);
    assert_eq!(a.tissue.target_area, b.tissue.target_area);
    assert_eq!(a.tissue.cell_type, b.tissue.cell_type);
}

// ---------------------------------------------------------------------------------------
// Coefficients given by an expression

const KINETIC_EXPRESSION: &str = "model kinetic_expression
time { dt = 1e-4; steps = 20; frames = 2 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.5 }
tissue { circle(radius: 1, vertices: 20) }
cells { m = 7; growth_rate = 0 }
kinetic ke { inside = cell.m * 2 }
species s { }
rules { max_area = ke + 1 }
output { cells = [m, ke]; grid = [ke] }
";

#[test]
fn a_cell_rule_reads_a_kinetic_coefficient_given_by_an_expression() {
    // ke = 2 m = 14, so max_area = 15: the cell (area about pi) must not divide. Read as 0
    // (max_area 1), it divided at the first step.
    let mut e = engine(KINETIC_EXPRESSION, 1);
    advance(&mut e, 20);
    assert_eq!(e.tissue.cell_count(), 1, "the cell divided");
    let col = e.layout.rule("max_area").expect("a max_area column");
    assert_eq!(e.tissue.columns[col], vec![15.0]);
}

#[test]
fn a_kinetic_coefficient_given_by_an_expression_is_written_with_its_value() {
    for (name, extra) in [("jit", &[][..]), ("interpreter", &["--no-jit"][..])] {
        let out = run(&format!("kinetic-{name}"), KINETIC_EXPRESSION, extra);
        for frame in 0..=2 {
            let c = read_vtp(&out.join(format!("cells_{frame:06}.vtp"))).unwrap();
            let ke = c.cell_array("ke").expect("a ke array").scalars();
            assert_eq!(ke, vec![14.0], "{name}, frame {frame}: per-cell ke");
            // On the grid: 14 at the nodes inside the cell from t = 0 on, 0 outside.
            let counts = grid_counts(&out, frame, "ke");
            assert_eq!(counts.len(), 2, "{name}, frame {frame}: {counts:?}");
            assert!(counts["14"] > 0 && counts["0"] > counts["14"], "{counts:?}");
        }
    }
}

#[test]
fn a_contact_rule_reads_a_kinetic_coefficient_given_by_an_expression() {
    // Two cells pulled apart: with a.ke = 14 the rule gives adhesion 1e6 and they stay in
    // contact; read as 0 there is no adhesion and they separate.
    let source = |rule: &str| {
        format!(
            "model pulled
time {{ dt = 1e-4; steps = 300; frames = 1 }}
domain {{ x = -4 .. 4; y = -4 .. 4; dx = 0.5 }}
tissue {{ hexagonal(rows: 2, cols: 1, size: 1) }}
cells {{ max_area = 100; growth_rate = 0; m = 7 }}
kinetic ke {{ inside = cell.m * 2 }}
rules {{ acceleration = vec(0, if cell.index == 0 {{ -3000 }} else {{ 3000 }}) }}
contact {{ adhesion = {rule} }}
"
        )
    };
    let gap = |rule: &str| {
        let mut e = engine(&source(rule), 1);
        advance(&mut e, 300);
        let t = &e.tissue;
        let (ra, rb) = (t.range(0), t.range(1));
        let mut best = f64::INFINITY;
        for i in ra.clone() {
            for j in rb.clone() {
                best = best.min((t.x[i] - t.x[j]).hypot(t.y[i] - t.y[j]));
            }
        }
        best
    };
    let by_expression = gap("if a.ke > 1 { 1e6 } else { 0 }");
    let stuck = gap("1e6");
    let apart = gap("0");
    assert!(
        apart > 10.0 * stuck,
        "the check has no teeth: {apart} vs {stuck}"
    );
    assert_eq!(by_expression, stuck, "a.ke read as something other than 14");
}

// ---------------------------------------------------------------------------------------
// Grid outputs that show the cells

#[test]
fn grid_outputs_of_parent_inside_and_a_kinetic_show_the_cells_without_any_reaction() {
    // No reaction reads a cell: only the outputs ask for the cells on the grid.
    let out = run(
        "grid-cells",
        "model grid_cells
time { dt = 1e-4; steps = 1; frames = 1 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.5 }
tissue { circle(radius: 1, vertices: 20) }
cells { max_area = 100 }
kinetic kc { inside = 3; outside = 0.5 }
species s { }
output { grid = [parent, inside, kc] }
",
        &[],
    );
    for frame in 0..=1 {
        let parent = grid_counts(&out, frame, "parent");
        let inside = grid_counts(&out, frame, "inside");
        let kc = grid_counts(&out, frame, "kc");
        // Nodes 0.5 apart in the unit disc: the 9 at (0.5 i, 0.5 j), |i|, |j| <= 1, and
        // some of the 4 at distance 1, on the 20-gon's corners.
        let n = parent.get("0").copied().unwrap_or(0);
        assert!(
            (9..=13).contains(&n),
            "frame {frame}: {n} nodes in the cell: {parent:?}"
        );
        assert_eq!(parent.len(), 2, "frame {frame}: {parent:?}");
        assert_eq!(inside.get("1"), Some(&n), "frame {frame}: {inside:?}");
        assert_eq!(kc.get("3"), Some(&n), "frame {frame}: {kc:?}");
        assert_eq!(kc.get("0.5"), Some(&(17 * 17 - n)), "frame {frame}: {kc:?}");
    }
}

// ---------------------------------------------------------------------------------------
// When events fire

fn param(e: &Engine, name: &str) -> f64 {
    let i = e.ir.params.iter().position(|p| p.name == name).unwrap();
    e.params[i]
}

#[test]
fn an_event_at_0_fires_before_the_first_step() {
    // dq/dt = Q, explicit Euler with dt = 1: q gains Q per step. With `at 0` setting Q = 100
    // before the first step, q reads 100, 200, 300 (it read 1, 101, 201).
    let mut e = engine(
        "model at_zero
param Q = 1
time { dt = 1; steps = 3; frames = 3 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 1 }
tissue { none }
species q { reaction = Q }
event z at 0 { set Q = 100 }
",
        1,
    );
    assert_eq!(param(&e, "Q"), 100.0, "not fired at t = 0");
    for k in 1..=3 {
        e.advance().unwrap();
        let q = e.fields()[0];
        assert!(q.iter().all(|&v| v == 100.0 * k as f64), "step {k}: {q:?}");
    }
}

#[test]
fn an_event_between_two_steps_fires_at_the_first_step_after_its_time() {
    // dt = 0.1: `at 0.35` is due at t = 0.4 (step 4), not at the nearer t = 0.3. `at 0.3`,
    // on a step, fires at step 3 although 3 * 0.1 = 0.30000000000000004.
    let mut e = engine(
        "model between
param A = 0
param B = 0
time { dt = 0.1; steps = 5; frames = 5 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 1 }
tissue { none }
species q { reaction = A + B }
event a at 0.35 { set A = 1 }
event b at 0.3 { set B = 1 }
",
        1,
    );
    for step in 1..=5 {
        e.advance().unwrap();
        assert_eq!(
            param(&e, "A"),
            (step >= 4) as u8 as f64,
            "A after step {step}"
        );
        assert_eq!(
            param(&e, "B"),
            (step >= 3) as u8 as f64,
            "B after step {step}"
        );
    }
}

#[test]
fn after_a_removal_every_grid_node_points_at_a_cell_that_covers_it() {
    use polymorph::mechanics::tissue::point_in_polygon;
    let mut e = engine(
        "model removal
time { dt = 1e-4; steps = 20; frames = 2 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.2 }
tissue { hexagonal(rows: 3, cols: 3, size: 0.8) }
cells { max_area = 100; growth_rate = 0 }
species s { }
output { grid = [parent] }
event cut at 1e-3 { remove cells where cell.index < 4 }
",
        1,
    );
    for _ in 0..10 {
        e.advance().unwrap();
    }
    assert_eq!(e.tissue.cell_count(), 5, "the event removed four cells");
    let g = e.grid.as_ref().unwrap();
    let parent = g.coupling.as_ref().unwrap().parent();
    let grid = *g.chem.grid();
    let mut covered = 0;
    for (node, &p) in parent.iter().enumerate() {
        if p == polymorph::coupling::NO_PARENT {
            continue;
        }
        let p = p as usize;
        assert!(p < 5, "node {node} points at cell {p} of 5");
        let r = e.tissue.range(p);
        let (x, y) = (grid.x(node % grid.nx), grid.y(node / grid.nx));
        assert!(
            point_in_polygon(&e.tissue.x[r.clone()], &e.tissue.y[r], x, y),
            "node {node} at ({x}, {y}) is not in cell {p}"
        );
        covered += 1;
    }
    assert!(covered > 20, "only {covered} nodes in cells");
}

// ---------------------------------------------------------------------------------------
// Division

#[test]
fn the_daughter_at_the_mothers_index_keeps_the_mothers_draws_and_the_other_draws_anew() {
    // language.md §3.6 and physics.md §4: daughter 1, which takes the mother's index, keeps
    // her drawn values; daughter 2, appended at the end, draws new ones.
    let mut e = engine(
        "model draws
time { dt = 1e-4; steps = 1; frames = 1 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.5 }
tissue { hexagonal(rows: 2, cols: 1, size: 1) }
cells { max_area = 2; growth_rate = 0; mot ~ uniform(min: 0, max: 1) }
",
        1,
    );
    let col = e.layout.attr[2];
    let before = e.tissue.columns[col].clone();
    assert_eq!(before.len(), 2);
    e.advance().unwrap();
    assert_eq!(
        e.tissue.cell_count(),
        4,
        "both cells divide at the first step"
    );
    let after = &e.tissue.columns[col];
    assert_eq!(
        &after[..2],
        &before[..],
        "daughters 1 keep the mothers' draws"
    );
    for q in 2..4 {
        assert!(
            !before.contains(&after[q]),
            "daughter 2 at {q} has a mother's value {}",
            after[q]
        );
    }
}

// ---------------------------------------------------------------------------------------
// What summary.csv reports

#[test]
fn the_summary_total_is_the_amount_the_solver_conserves() {
    // Zero-flux sides, no reaction: the amount of s stays what it was, to round-off. (The
    // plain node sum times dx dy drifted, 0.31 to 0.20 on a 2 x 2 grid, as the edge nodes
    // filled.)
    let out = run(
        "conserved",
        "model conserved
time { dt = 1e-3; steps = 400; frames = 4 }
domain { x = 0 .. 2; y = 0 .. 1; dx = 0.1 }
tissue { none }
species s { diffusivity = 1; initial = if x < 0.5 && y < 0.3 { 1 } else { 0 } }
",
        &[],
    );
    let text = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header.iter().position(|h| *h == "s_total").unwrap();
    let totals: Vec<f64> = lines
        .map(|l| l.split(',').nth(col).unwrap().parse().unwrap())
        .collect();
    assert_eq!(totals.len(), 5);
    // The initial amount by hand: nodes x = 0..0.4 (5, the first on the edge), y = 0..0.2
    // (3, the first on the edge), each weighted by its own area.
    let (wx, wy) = (0.05 + 4.0 * 0.1, 0.05 + 2.0 * 0.1);
    assert!((totals[0] - wx * wy).abs() < 1e-15, "{totals:?}");
    for t in &totals[1..] {
        assert!((t - totals[0]).abs() < 1e-12 * totals[0], "{totals:?}");
    }
    // It spread: the last frame is not the first.
    let max_col = header.iter().position(|h| *h == "s_max").unwrap();
    let last = text.lines().last().unwrap();
    let max: f64 = last.split(',').nth(max_col).unwrap().parse().unwrap();
    assert!(max < 0.5, "no diffusion: max {max}");
}

#[test]
fn run_json_gives_the_params_as_the_run_started_and_as_events_left_them() {
    let out = run(
        "params",
        "model params
param Q = 1
param R = 3
time { dt = 1; steps = 3; frames = 3 }
domain { x = 0 .. 1; y = 0 .. 1; dx = 1 }
tissue { none }
species q { reaction = Q }
event z at 2 { set Q = 100 }
",
        &["--set", "Q=2"],
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(json["params"]["Q"], 2.0, "{}", json["params"]);
    assert_eq!(json["params"]["R"], 3.0);
    assert_eq!(json["params_now"]["Q"], 100.0, "{}", json["params_now"]);
    assert_eq!(json["params_now"]["R"], 3.0);
}

// ---------------------------------------------------------------------------------------
// A species carried by the tissue (`advection = on`)

/// The amount of species 0 and its centre of mass (x, y).
fn amount_and_centre(e: &Engine) -> (f64, f64, f64) {
    let chem = &e.grid.as_ref().unwrap().chem;
    let g = chem.grid();
    let c = chem.concentration(0);
    let (mut m, mut mx, mut my) = (0.0, 0.0, 0.0);
    for j in 0..g.ny {
        for i in 0..g.nx {
            let w = c[g.index(i, j)] * g.node_area(i, j);
            m += w;
            mx += w * g.x(i);
            my += w * g.y(j);
        }
    }
    (chem.mass(0), mx / m, my / m)
}

fn tissue_centre(e: &Engine) -> (f64, f64) {
    let t = &e.tissue;
    let (mut a, mut ax, mut ay) = (0.0, 0.0, 0.0);
    for p in 0..t.cell_count() {
        let (cx, cy) = t.centroid(p);
        let ap = t.area(p);
        a += ap;
        ax += ap * cx;
        ay += ap * cy;
    }
    (ax / a, ay / a)
}

#[test]
fn a_species_carried_by_a_growing_moving_tissue_keeps_its_amount_in_a_closed_box() {
    // Zero-flux sides, no reaction, no diffusion: advection by the tissue's velocity only
    // moves material, with every scheme and every exterior velocity, while the cells push
    // east, grow and divide. The tissue stays clear of the walls (a cell at a wall carries
    // its material out through it: docs/chemistry.md).
    for (advection, outside) in [
        ("upwind", "zero"),
        ("van_leer", "idw"),
        ("minmod", "bilinear"),
        ("central", "idw"),
    ] {
        let mut e = engine(
            &format!(
                "model carried
time {{ dt = 1e-4; steps = 3000; frames = 1 }}
domain {{ x = -4 .. 4; y = -3 .. 3; dx = 0.1 }}
tissue {{ hexagonal(rows: 2, cols: 2, size: 0.8) }}
cells {{ growth_rate = 3; max_area = 1.6 }}
species s {{ diffusivity = 0; advection = on; initial = if inside {{ 1 + x }} else {{ 0 }} }}
rules {{ acceleration = vec(30, 5) }}
numerics {{ advection = {advection}; velocity_outside = {outside} }}
"
            ),
            1,
        );
        let (m0, x0, _) = amount_and_centre(&e);
        let cells0 = e.tissue.cell_count();
        advance(&mut e, 3000);
        let (m, x, _) = amount_and_centre(&e);
        assert!(e.tissue.cell_count() > cells0, "{advection}: no division");
        assert!(
            x > x0 + 0.1,
            "{advection}/{outside}: not carried east: {x0} -> {x}"
        );
        assert!(
            (m - m0).abs() < 1e-12 * m0,
            "{advection}/{outside}: amount {m0} -> {m} ({:e} relative)",
            (m - m0) / m0
        );
    }
}

/// One cell slides east at a constant push without growing; returns how far the centre of
/// mass of the species inside it moved, how far the cell moved, and the relative change of
/// the species' amount.
fn sliding(dx: f64, outside: &str, steps: usize) -> (f64, f64, f64) {
    let mut e = engine(
        &format!(
            "model sliding
time {{ dt = 1e-4; steps = {steps}; frames = 1 }}
domain {{ x = -4 .. 4; y = -2 .. 2; dx = {dx} }}
tissue {{ circle(radius: 1, vertices: 40) }}
cells {{ growth_rate = 0 }}
species s {{ diffusivity = 0; advection = on; initial = if inside {{ 1 }} else {{ 0 }} }}
rules {{ acceleration = vec(40, 0) }}
numerics {{ advection = van_leer; velocity_outside = {outside} }}
"
        ),
        1,
    );
    let (m0, x0, y0) = amount_and_centre(&e);
    let (cx0, _) = tissue_centre(&e);
    advance(&mut e, steps);
    let (m, x, y) = amount_and_centre(&e);
    let (cx, _) = tissue_centre(&e);
    assert!(
        (y - y0).abs() < 1e-9,
        "{outside}: sideways drift {}",
        y - y0
    );
    (x - x0, cx - cx0, (m - m0) / m0)
}

#[test]
fn a_species_in_a_sliding_cell_moves_with_the_cell() {
    // The species' centre of mass follows the cell's; what lags is the material that the
    // limited upwind flux smears past the cell's edge, a first-order error in dx. Measured
    // (1.9 length units of travel): bilinear exterior velocity 1.8 % behind at dx = 0.1 and
    // 0.8 % at 0.05; IDW 0.3 % at 0.1; zero outside 10.5 % and 7.3 % (what leaves the cell
    // stops there).
    let lag = |dx: f64| {
        let (carried, moved, amount) = sliding(dx, "bilinear", 10_000);
        assert!(moved > 1.5, "the cell moved {moved}");
        assert!(amount.abs() < 1e-12, "amount changed by {amount:e}");
        (moved - carried) / moved
    };
    let (coarse, fine) = (lag(0.1), lag(0.05));
    assert!(
        coarse > 0.0 && coarse < 0.03,
        "bilinear, dx = 0.1: {coarse}"
    );
    assert!(
        fine > 0.0 && fine < 0.6 * coarse,
        "halving dx: lag {coarse} -> {fine}, not first order"
    );
    let (carried, moved, _) = sliding(0.1, "idw", 5_000);
    assert!(
        (moved - carried).abs() < 0.01 * moved,
        "idw: species moved {carried}, the cell {moved}"
    );
}
