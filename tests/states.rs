//! Cell states end to end (`state` blocks): exact solutions through the whole engine with each
//! integrator and its fitted order, a stiff system, exchange with the grid that conserves the
//! amount, what daughters get at division, what removed cells carry out, events that set a
//! state, and the same bits with the JIT and the interpreter and at any thread count.

use polymorph::ir::model::ModelIr;
use polymorph::lang::check::{Options, check_source};
use polymorph::sim::engine::Engine;
use std::path::Path;

fn checked(source: &str) -> ModelIr {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("models/inline.pm");
    let c = check_source(source, &file, &Options::default());
    c.ir.unwrap_or_else(|| panic!("model does not check: {:#?}", c.diagnostics))
}

fn engine(source: &str, jit: bool) -> Engine {
    Engine::new(checked(source), 1, jit).unwrap()
}

fn run_to_end(e: &mut Engine) {
    for _ in 0..e.total_steps() {
        e.advance().unwrap();
    }
}

/// One resting cell that neither grows nor divides, and `states` (`state` blocks), run to
/// `end` with mechanics steps of `dt`.
fn one_cell(end: f64, dt: f64, numerics: &str, states: &str) -> String {
    format!(
        "model states\ntime {{ dt = {dt}; end = {end}; frames = 1 }}\n\
         domain {{ x = -3 .. 3; y = -3 .. 3; dx = 0.5 }}\n\
         tissue {{ circle(radius: 1, vertices: 24) }}\n\
         cells {{ growth_rate = 0; max_area = 100 }}\n\
         numerics {{ {numerics} }}\n{states}\n"
    )
}

const METHODS: [&str; 3] = ["euler", "rk4", "rosenbrock"];

fn order_of(method: &str) -> f64 {
    match method {
        "euler" => 1.0,
        _ => 4.0,
    }
}

/// The order fitted by least squares to log(error) against log(h).
fn fitted_order(errors: &[(f64, f64)]) -> f64 {
    let n = errors.len() as f64;
    let (xs, ys): (Vec<f64>, Vec<f64>) = errors.iter().map(|(h, e)| (h.ln(), e.ln())).unzip();
    let (mx, my) = (xs.iter().sum::<f64>() / n, ys.iter().sum::<f64>() / n);
    let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
    let sxx: f64 = xs.iter().map(|x| (x - mx) * (x - mx)).sum();
    sxy / sxx
}

/// Each method's error at the end against `exact` (state by state), over cell_dt halvings
/// (the mechanics step fixed at 1/1024 so that each cell_dt is a whole number of steps), and
/// its fitted order.
fn check_orders(name: &str, states: &str, exact: &[f64]) {
    let end = 1.0;
    let dt = 1.0 / 1024.0;
    for method in METHODS {
        // Euler's error is large enough at small steps; RK4 and RODAS4 need coarse steps for
        // their error to stay above round-off, yet fine enough to be in the asymptotic range
        // (from h = 1/8 on).
        let base = if method == "euler" { 64 } else { 8 };
        let errors: Vec<(f64, f64)> = (0..4)
            .map(|k| {
                let cell_steps = base << k;
                let h = end / cell_steps as f64;
                let numerics = format!("cell_method = {method}; cell_dt = {h}");
                let mut e = engine(&one_cell(end, dt, &numerics, states), true);
                run_to_end(&mut e);
                let err = exact
                    .iter()
                    .enumerate()
                    .map(|(s, x)| (e.state(s)[0] - x).abs())
                    .fold(0.0, f64::max);
                (h, err)
            })
            .collect();
        let order = fitted_order(&errors);
        let want = order_of(method);
        assert!(
            (order - want).abs() <= 0.2,
            "{name} with {method}: fitted order {order:.3}, theory {want}; errors {errors:?}"
        );
    }
}

#[test]
fn exponential_decay_in_a_cell_converges_at_each_integrators_order() {
    // u' = -2 u from 1: u(1) = e^-2.
    check_orders(
        "decay",
        "state u { initial = 1; rate = -2 * u }",
        &[(-2.0f64).exp()],
    );
}

#[test]
fn logistic_growth_in_a_cell_converges_at_each_integrators_order() {
    // u' = 3 u (1 - u) from 0.1: u(t) = 1 / (1 + 9 e^{-3t}).
    let exact = 1.0 / (1.0 + 9.0 * (-3.0f64).exp());
    check_orders(
        "logistic",
        "state u { initial = 0.1; rate = 3 * u * (1 - u) }",
        &[exact],
    );
}

#[test]
fn a_rotation_in_a_cell_follows_the_exact_sines_at_each_integrators_order() {
    // u' = -w v, v' = w u from (1, 0): (cos wt, sin wt), w = 2.
    let w: f64 = 2.0;
    check_orders(
        "rotation",
        "param w = 2\nstate u { initial = 1; rate = -w * v }\nstate v { initial = 0; rate = w * u }",
        &[w.cos(), w.sin()],
    );
}

/// y' = A y with eigenvalues -1 and -1e6 (A = V diag(-1, -1e6) V^-1, V = [[1, 1], [1, -1]]):
/// from (2, 0) both modes have amplitude 1.
const STIFF: &str = "param l1 = -1\nparam l2 = -1e6\n\
    state u { initial = 2; rate = 0.5 * (l1 + l2) * u + 0.5 * (l1 - l2) * v }\n\
    state v { initial = 0; rate = 0.5 * (l1 - l2) * u + 0.5 * (l1 + l2) * v }";

#[test]
fn the_stiff_method_integrates_eigenvalues_minus_1_and_minus_1e6_at_cell_dt_0_1() {
    let model = one_cell(2.0, 1e-4, "cell_method = rosenbrock; cell_dt = 0.1", STIFF);
    let mut e = engine(&model, true);
    run_to_end(&mut e);
    let slow = (-2.0f64).exp();
    for s in 0..2 {
        let err = (e.state(s)[0] - slow).abs();
        assert!(
            err <= 1e-3,
            "state {s}: {} against {slow} (error {err:e})",
            e.state(s)[0]
        );
    }
}

#[test]
fn check_refuses_explicit_euler_on_the_stiff_system_and_names_the_step_and_the_method() {
    let dir = std::env::temp_dir().join(format!("pm-states-stiff-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("stiff.pm");
    std::fs::write(
        &model,
        one_cell(2.0, 1e-4, "cell_method = euler; cell_dt = 0.1", STIFF),
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_polymorph"))
        .args(["check", model.to_str().unwrap()])
        .output()
        .unwrap();
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "{out}");
    // Euler is stable for h <= 2 / 1e6.
    assert!(out.contains("UNSTABLE"), "{out}");
    assert!(out.contains("cell_dt <= 2e-6"), "{out}");
    assert!(out.contains("cell_method = rosenbrock"), "{out}");
    // The stiff method at the same step is accepted.
    std::fs::write(
        &model,
        one_cell(2.0, 1e-4, "cell_method = rosenbrock; cell_dt = 0.1", STIFF),
    )
    .unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_polymorph"))
        .args(["check", model.to_str().unwrap()])
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
}

/// Cells that grow, divide and are pushed along while each secretes `m` into `c` and takes
/// some back: with zero-flux walls, what the cells hold, what the grid holds and what removed
/// cells carried out add up to what there was at the start.
const EXCHANGE: &str = "model exchange
time { dt = 1e-4; steps = 10000; frames = 10 }
domain { x = -6 .. 6; y = -6 .. 6; dx = 0.25 }
tissue { circle(radius: 1, vertices: 40) }
cells { growth_rate = 3; max_area ~ uniform(min: 2.5, max: 3.5) }
species c { diffusivity = 1; reaction = 0 }
state m {
  initial = 10
  division = split
  exchange c = 0.5 * m - 2 * c * cell.area
}
rules { acceleration = vec(30, 10) }
";

#[test]
fn exchange_keeps_the_cells_and_the_grid_amount_over_10000_steps_of_growth_and_division() {
    let mut e = engine(EXCHANGE, true);
    let total = |e: &Engine| {
        let (_, held, removed) = e.state_totals(0);
        held + removed + e.amount(0)
    };
    let start = total(&e);
    assert!((start - 10.0).abs() < 1e-12, "start {start}");
    let mut worst: f64 = 0.0;
    for _ in 0..e.total_steps() {
        e.advance().unwrap();
        worst = worst.max((total(&e) - start).abs() / start);
    }
    assert!(
        e.tissue.cell_count() >= 4,
        "{} cells: the test wants divisions",
        e.tissue.cell_count()
    );
    assert!(
        e.amount(0) > 1.0,
        "grid amount {}: the test wants an exchange",
        e.amount(0)
    );
    assert!(worst <= 1e-12, "relative drift {worst:e}");
}

const DIVISION: &str = "model division
time { dt = 1e-4; steps = 3000; frames = 1 }
domain { x = -6 .. 6; y = -6 .. 6; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
cells { growth_rate = 5; max_area = 3.5 }
state amount { initial = 7; division = split }
state conc { initial = 3; division = copy }
";

#[test]
fn split_shares_the_mothers_amount_by_area_and_copy_gives_both_her_value() {
    let mut e = engine(DIVISION, true);
    let mut before = (1, 7.0);
    for _ in 0..e.total_steps() {
        e.advance().unwrap();
        let n = e.tissue.cell_count();
        if n > before.0 {
            let sum: f64 = e.state(0).iter().sum();
            assert!(
                (sum - before.1).abs() <= 4.0 * f64::EPSILON * before.1,
                "{sum} after a division of {}",
                before.1
            );
            // Each daughter's share is its area's.
            let areas: Vec<f64> = (0..n).map(|p| e.tissue.area(p)).collect();
            let total_area: f64 = areas.iter().sum();
            for p in 0..n {
                let share = e.state(0)[p] / sum;
                assert!(
                    (share - areas[p] / total_area).abs() < 1e-9,
                    "cell {p}: share {share}"
                );
            }
            assert!(e.state(1).iter().all(|&v| v == 3.0), "{:?}", e.state(1));
            before = (n, sum);
            break;
        }
    }
    assert!(before.0 > 1, "no division happened");
}

#[test]
fn a_removed_cell_carries_its_amount_out_and_the_summary_counts_it() {
    let model = "model removal
time { dt = 1e-3; steps = 100; frames = 1 }
domain { x = -6 .. 6; y = -6 .. 6; dx = 0.5 }
tissue { hexagonal(rows: 1, cols: 2, size: 1) }
cells { growth_rate = 0; max_area = 100 }
state m { initial = 1 + cell.centroid.x; division = split }
state k { initial = 2; division = copy }
event cut at 0.05 { remove cells where cell.centroid.x < 0 }
";
    let mut e = engine(model, true);
    // The same run without the removal: its cells' areas at the removal's step.
    let mut twin = engine(&model.replace("cell.centroid.x < 0", "false"), true);
    let m0: Vec<f64> = e.state(0).to_vec();
    let gone = (0..2)
        .find(|&p| e.tissue.centroid(p).0 < 0.0)
        .expect("a cell left of 0");
    let mut area_at_removal = None;
    for _ in 0..e.total_steps() {
        e.advance().unwrap();
        twin.advance().unwrap();
        if e.tissue.cell_count() == 1 && area_at_removal.is_none() {
            area_at_removal = Some(twin.tissue.area(gone));
        }
    }
    let area = area_at_removal.expect("the event removed a cell");
    let (_, held, removed) = e.state_totals(0);
    assert!((held + removed - m0.iter().sum::<f64>()).abs() < 1e-12);
    assert!(
        (removed - m0[gone]).abs() < 1e-12,
        "removed {removed}, {m0:?}"
    );
    // A concentration's amount is its value times the area.
    let (_, _, removed_k) = e.state_totals(1);
    assert!(
        (removed_k - 2.0 * area).abs() < 1e-12 * area,
        "{removed_k} against {}",
        2.0 * area
    );
}

#[test]
fn an_event_sets_a_state_in_every_cell() {
    let model = one_cell(
        1.0,
        2.5e-4,
        "",
        "state u { initial = 1; rate = -u }\nevent reset at 0.5 { set cell.u = 10 * u }",
    );
    let mut e = engine(&model, true);
    run_to_end(&mut e);
    // Euler at dt = 2.5e-4: (1 - dt)^2000 before the event, times 10, then 2000 more steps.
    let exact = 10.0 * (1.0 - 2.5e-4f64).powi(4000);
    assert!(
        (e.state(0)[0] - exact).abs() < 1e-12,
        "{} vs {exact}",
        e.state(0)[0]
    );
}

/// A network of four states in cells that grow and divide, read by rules and reactions.
const NETWORK: &str = "model network
time { dt = 1e-4; steps = 2000; frames = 4 }
domain { x = -6 .. 6; y = -6 .. 6; dx = 0.25 }
tissue { hexagonal(rows: 2, cols: 2, size: 0.9) }
cells { growth_rate ~ lognormal(mean: 2, cv: 0.3); max_area = 3 }
species s { diffusivity = 2; reaction = 0.1 * cell.a * inside - s }
state a { initial ~ uniform(min: 0, max: 1); rate = 1 / (1 + b^2) - a + s }
state b { initial = 0.5; rate = a^2 / (1 + a^2) - 0.5 * b; division = split }
state c { initial = cell.centroid.x; rate = sin(t + a) - c }
state d { initial = 0; rate = a * b - d * c^2; exchange s = 0.01 * d }
rules { growth_rate = cell.growth_rate * (1 + 0.1 * b) }
contact { adhesion = 1e6 * (1 + 0.1 * (a.c - b.c)^2) }
";

fn final_states(method: &str, jit: bool, threads: usize) -> Vec<Vec<u64>> {
    let model = NETWORK.replace(
        "rules {",
        &format!("numerics {{ cell_method = {method} }}\nrules {{"),
    );
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut e = engine(&model, jit);
        run_to_end(&mut e);
        (0..4)
            .map(|s| e.state(s).iter().map(|v| v.to_bits()).collect())
            .chain(std::iter::once(
                e.fields()[0].iter().map(|v| v.to_bits()).collect(),
            ))
            .collect()
    })
}

#[test]
fn the_jit_and_the_interpreter_and_one_and_two_threads_give_the_same_bits() {
    for method in METHODS {
        let reference = final_states(method, true, 1);
        assert_eq!(
            reference,
            final_states(method, false, 1),
            "{method}: JIT vs interpreter"
        );
        assert_eq!(
            reference,
            final_states(method, true, 2),
            "{method}: 1 vs 2 threads"
        );
    }
}

/// Every state feature at once, in a run long enough to be killed mid-way.
const RESUMED: &str = "model resumed
time { dt = 1e-4; end = 0.3; frames = 30 }
domain { x = -4 .. 4; y = -4 .. 4; dx = 0.2 }
tissue { hexagonal(rows: 2, cols: 2, size: 0.8) }
cells { growth_rate ~ lognormal(mean: 2, cv: 0.3); max_area ~ lognormal(mean: 1.8, cv: 0.1) }
species s { diffusivity = 1; reaction = -0.5 * s }
state p { initial ~ uniform(min: 0, max: 1); rate = 1 - p + s; division = split; exchange s = 0.3 * p }
state q { initial = 0; rate = p - 2 * q }
rules { growth_rate = cell.growth_rate * (1 + q) }
numerics { cell_method = rk4 }
output { cells = [area, p, q, s]; grid = [s] }
";

fn bin() -> std::process::Command {
    std::process::Command::new(env!("CARGO_BIN_EXE_polymorph"))
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("summary.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

#[test]
fn a_run_with_states_killed_mid_way_resumes_to_the_same_bytes() {
    let dir = std::env::temp_dir().join(format!("pm-states-resume-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("resumed.pm");
    std::fs::write(&model, RESUMED).unwrap();
    let (straight, killed) = (dir.join("straight"), dir.join("killed"));
    let o = bin()
        .args([
            "run",
            model.to_str().unwrap(),
            "-o",
            straight.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let mut child = bin()
        .args([
            "run",
            model.to_str().unwrap(),
            "-o",
            killed.to_str().unwrap(),
            "--quiet",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while rows(&killed) < 12 {
        assert!(start.elapsed().as_secs() < 120, "the run is too slow");
        assert!(
            child.try_wait().unwrap().is_none(),
            "finished before the kill"
        );
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(!killed.join("final.off").exists(), "killed before the end");
    let o = bin()
        .args(["run", "--resume", killed.to_str().unwrap(), "--quiet"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in [
        "summary.csv",
        "cells_000030.vtp",
        "grid_000030.vts",
        "final.off",
    ] {
        let a = std::fs::read(straight.join(f)).unwrap();
        let b = std::fs::read(killed.join(f)).unwrap();
        assert!(a == b, "{f} differs after resuming");
    }
    let summary = std::fs::read_to_string(straight.join("summary.csv")).unwrap();
    assert!(
        summary.lines().next().unwrap().contains("p_total"),
        "{summary}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

// ---- random systems: the JIT against the interpreter -------------------------------------

use proptest::prelude::*;

/// A rate expression of the states x0, x1, x2, the cell's area, `t` and the species s.
fn rate_expr(depth: u32) -> BoxedStrategy<String> {
    let leaf = prop_oneof![
        Just("x0".to_string()),
        Just("x1".to_string()),
        Just("x2".to_string()),
        Just("cell.area".to_string()),
        Just("t".to_string()),
        Just("s".to_string()),
        (-3.0f64..3.0).prop_map(|c| format!("({c:.3})")),
    ];
    if depth == 0 {
        return leaf.boxed();
    }
    let e = || rate_expr(depth - 1);
    prop_oneof![
        2 => leaf,
        3 => (e(), prop_oneof![Just("+"), Just("-"), Just("*")], e()).prop_map(|(a, o, b)| format!("({a} {o} {b})")),
        1 => (e(), e()).prop_map(|(a, b)| format!("({a} / (1 + ({b})^2))")),
        1 => (prop_oneof![Just("sin"), Just("cos"), Just("tanh")], e()).prop_map(|(f, a)| format!("{f}({a})")),
        1 => e().prop_map(|a| format!("exp(-({a})^2)")),
        1 => (e(), e()).prop_map(|(a, b)| format!("hill({a}, 1, 2) * {b}")),
        1 => (e(), e(), e()).prop_map(|(c, a, b)| format!("(if {c} > 0 {{ {a} }} else {{ {b} }})")),
        1 => (e(), e()).prop_map(|(a, b)| format!("min({a}, {b})")),
    ]
    .boxed()
}

fn random_system(rates: &[String], method: &str) -> String {
    let mut m = String::from(
        "model random\ntime { dt = 1e-3; steps = 20; frames = 1 }\n\
         domain { x = -3 .. 3; y = -3 .. 3; dx = 0.5 }\n\
         tissue { hexagonal(rows: 1, cols: 2, size: 1) }\n\
         species s { diffusivity = 1; initial = 1 + 0.1 * x }\n",
    );
    for (i, r) in rates.iter().enumerate() {
        m.push_str(&format!(
            "state x{i} {{ initial = {}; rate = {r}; exchange s = 0.1 * x{i} }}\n",
            0.5 + i as f64 * 0.25
        ));
    }
    m.push_str(&format!("numerics {{ cell_method = {method} }}\n"));
    m
}

/// The states' bits after the run, or the failure's message.
fn outcome(source: &str, jit: bool) -> Result<Vec<u64>, String> {
    let mut e = engine(source, jit);
    for _ in 0..e.total_steps() {
        e.advance().map_err(|f| f.to_string())?;
    }
    Ok((0..3)
        .flat_map(|s| e.state(s).iter().map(|v| v.to_bits()).collect::<Vec<_>>())
        .collect())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_systems_give_the_same_bits_with_the_jit_and_the_interpreter(
        rates in proptest::collection::vec(rate_expr(3), 3),
        method in prop_oneof![Just("euler"), Just("rk4"), Just("rosenbrock")],
    ) {
        let src = random_system(&rates, method);
        let checked = check_source(&src, Path::new("random.pm"), &Options::default());
        prop_assume!(checked.ir.is_some());
        prop_assert_eq!(outcome(&src, true), outcome(&src, false), "{}", src);
    }
}

#[test]
fn a_state_that_is_no_longer_a_number_stops_the_run_with_exit_3_naming_it() {
    // u' = u^2 from 1 leaves every number at t = 1.
    let dir = std::env::temp_dir().join(format!("pm-states-blow-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let model = dir.join("blow.pm");
    std::fs::write(
        &model,
        one_cell(3.0, 2.5e-4, "", "state u { initial = 1; rate = u * u }"),
    )
    .unwrap();
    let out = dir.join("out");
    let o = bin()
        .args([
            "run",
            model.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--quiet",
        ])
        .output()
        .unwrap();
    let e = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("the state `u` is inf at step")
            && e.contains("in cell 0 (birth id 0)")
            && e.contains("(t = 1.0"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
