//! What `run` refuses before it starts and what stops it while it runs, each with a message
//! that names the cause: the memory a run needs, a cell flung out of the domain, a cell that
//! collapses in one step, an expression that is not a number (named at its line), a tissue
//! file that is not one (its content not echoed); and the notes a run ends with (an advected
//! species beyond its initial range) and the `--set` values a snapshot records. Each test runs
//! the binary (`POLYMORPH_BIN` names another build to check).

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn exe() -> PathBuf {
    std::env::var_os("POLYMORPH_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_polymorph")))
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pm-checks-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes `text` as `name.pm` in a fresh folder; returns the model's path.
fn model(name: &str, text: &str) -> PathBuf {
    let path = scratch(name).join(format!("{name}.pm"));
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `sh -c SCRIPT` (for limits), or `polymorph ARGS`, killed after 120 s.
fn wait(mut cmd: Command, what: &str) -> Output {
    let mut child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("starts");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("{what} hangs");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

fn polymorph(args: &[&str]) -> Output {
    let mut c = Command::new(exe());
    c.args(args);
    wait(c, &format!("polymorph {args:?}"))
}

/// `polymorph run MODEL -o DIR --quiet EXTRA`, into the model's folder.
fn run(model: &Path, extra: &[&str]) -> (Output, PathBuf) {
    let out = model.parent().unwrap().join("out");
    let args = [&["run", s(model), "-o", s(&out), "--quiet"][..], extra].concat();
    (polymorph(&args), out)
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

const BIG_GRID: &str = "model big
time { dt = 1e-3; end = 0.01; frames = 1 }
domain { x = 0 .. 5000; y = 0 .. 5000; dx = 1 }
species a { diffusivity = 0.1 }
species b { diffusivity = 0.1 }
";

#[test]
fn a_run_that_needs_more_memory_than_allowed_is_refused_with_the_estimate() {
    let m = model("big", BIG_GRID);
    let (o, out) = run(&m, &["--max-memory", "100M"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(
        e.contains("this run needs about") && e.contains("100.0 MiB --max-memory allows"),
        "{e}"
    );
    assert!(!out.exists(), "nothing was made");
    // The address-space limit of `ulimit -v`, which a shared machine's jobs often have.
    let script = format!(
        "ulimit -v 600000; exec '{}' run '{}' -o '{}' --quiet",
        exe().display(),
        m.display(),
        out.display()
    );
    let mut c = Command::new("sh");
    c.args(["-c", &script]);
    let o = wait(c, "the run under ulimit -v");
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("needs about") && e.contains("ulimit -v"), "{e}");
}

#[test]
fn a_coarse_outline_that_remeshing_would_blow_up_is_refused_before_it_runs() {
    // A circle of radius 3e5 with 40 vertices: the first remeshing would split it into
    // about 2 pi 3e5 / 0.2 = 1e7 vertices.
    let m = model(
        "wide",
        "model wide
time { dt = 1e-4; end = 0.001; frames = 1 }
domain { x = -1e6 .. 1e6; y = -1e6 .. 1e6; dx = 1e5 }
tissue { circle(radius: 3e5, vertices: 40) }
",
    );
    let (o, _) = run(&m, &["--max-memory", "200M"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("needs about") && e.contains("tissue"), "{e}");
}

#[test]
fn a_cell_flung_out_of_the_domain_stops_the_run_with_exit_3() {
    let m = model(
        "flung",
        "model flung
time { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { hexagonal(rows: 1, cols: 2, size: 1) }
rules { acceleration = vec(if cell.index == 0 { 1e16 } else { 0 }, 0) }
",
    );
    let (o, out) = run(&m, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("of cell 0 (birth id ")
            && e.contains("left the domain at step 1")
            && e.contains("x is"),
        "{e}"
    );
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(json["exit_code"], 3);
}

#[test]
fn a_cell_that_collapses_in_one_step_stops_the_engine_naming_the_stiffness() {
    // Cells of radius 0.1 under the line tension and contractility made for radius 1: they are
    // crushed, and one loses more than half its area in a step. The engine stops there, naming
    // the force that limits the step, instead of removing the cell for its area.
    let src = "model collapse
time { dt = 1e-4; steps = 200; frames = 1 }
domain { x = -3 .. 3; y = -3 .. 3; dx = 0.5 }
tissue { hexagonal(rows: 3, cols: 3, size: 0.1, x: 0.25, y: 0.25) }
cells { growth_rate ~ constant(0); max_area ~ constant(100) }
";
    let ir =
        polymorph::lang::check::check_source(src, Path::new("collapse.pm"), &Default::default())
            .ir
            .expect("the model checks");
    let mut e = polymorph::sim::engine::Engine::new(ir, 1, true).unwrap();
    let failure = (0..e.total_steps())
        .find_map(|_| e.advance().err())
        .expect("the engine stops");
    let m = failure.to_string();
    assert!(
        m.contains("cell 0 (birth id 0)")
            && m.contains("in one step at step")
            && m.contains("`repulsion_stiffness` = 10000000"),
        "{m}"
    );
    assert_eq!(e.counters.removals, 0, "the cell was stopped, not removed");
}

#[test]
fn a_reaction_that_is_not_a_number_is_named_at_its_line_without_dt_advice() {
    let m = model(
        "divide",
        "model divide
time { dt = 1e-3; end = 0.01; frames = 1 }
domain { x = -1 .. 1; y = -1 .. 1; dx = 0.1 }
species u {
  diffusivity = 0.01
  initial = 1
  reaction = 1 / (u - u)
}
",
    );
    let (o, _) = run(&m, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("species `u` is inf")
            && e.contains("`1 / (u - u)` is inf there (1 / 0)")
            && e.contains(&format!("--> {}:7:14", m.display())),
        "{e}"
    );
    assert!(!e.contains("smaller dt"), "{e}");
    // A rule: the log of a negative number, named with its values.
    let m = model(
        "rule",
        "model rule
time { dt = 1e-4; end = 0.01; frames = 10 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { circle(radius: 1, vertices: 40) }
rules { acceleration = vec(log(cell.age - 1), 0) }
",
    );
    let (o, _) = run(&m, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("`log(cell.age - 1)` is NaN there (log(-1))"),
        "{e}"
    );
    assert!(!e.contains("smaller dt"), "{e}");
}

#[test]
fn a_blow_up_that_overflows_keeps_the_dt_advice() {
    // u doubles every step until the reaction overflows: growth, which a step too long makes
    // too, so the advice on dt stays, with the operation that overflowed.
    let m = model(
        "grow",
        "model grow
time { dt = 1e-2; end = 20; frames = 2 }
domain { x = -1 .. 1; y = -1 .. 1; dx = 0.5 }
species u { diffusivity = 0.01; initial = 1; reaction = 100 * u }
",
    );
    let (o, _) = run(&m, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("species `u` is inf") && e.contains("`100 * u` overflowed"),
        "{e}"
    );
    assert!(e.contains("a smaller dt"), "{e}");
}

#[test]
fn a_tissue_file_that_is_not_one_is_refused_without_showing_its_content() {
    let dir = scratch("secret");
    std::fs::write(
        dir.join("shadow"),
        "root:*:20228:0:99999:7:::\ndaemon:*:20228:0:99999:7:::\n",
    )
    .unwrap();
    let m = dir.join("m.pm");
    std::fs::write(
        &m,
        "model m
time { dt = 1e-4; end = 0.001; frames = 1 }
domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }
tissue { load \"shadow\" }
",
    )
    .unwrap();
    for command in ["check", "run"] {
        let o = polymorph(
            &[command, s(&m), "-o", s(&dir.join("out"))][..if command == "run" { 4 } else { 2 }],
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{command}: {e}");
        assert!(e.contains("not a tissue file"), "{command}: {e}");
        assert!(
            !e.contains("20228") && !e.contains("root:"),
            "{command}: {e}"
        );
    }
}

#[test]
fn a_run_notes_an_advected_species_beyond_its_initial_range() {
    // A step carried by a sliding cell with D = 0 and central differences: it oscillates.
    let m = model(
        "central",
        "model central
time { dt = 1e-4; end = 0.05; frames = 5 }
domain { x = -4 .. 4; y = -2 .. 2; dx = 0.1 }
tissue { circle(radius: 1, vertices: 40) }
cells { growth_rate = 0 }
species s { diffusivity = 0; advection = on; initial = if inside { 1 } else { 0 } }
rules { acceleration = vec(400, 0) }
numerics { advection = central }
",
    );
    let (o, _) = run(&m, &[]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(
        e.contains("note: species `s` went below its initial minimum 0")
            && e.contains("central advection"),
        "{e}"
    );
}

#[test]
fn a_snapshot_records_its_set_values() {
    let m = model(
        "snap",
        "model snap
param k = 0.5
time { dt = 1e-3; end = 0.01; frames = 2 }
domain { x = -1 .. 1; y = -1 .. 1; dx = 0.1 }
species u { diffusivity = 0.01; initial = 1; reaction = -k * u }
",
    );
    let o = polymorph(&["snapshot", s(&m), "--set", "k=0.6"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    let header = text.lines().next().unwrap();
    assert!(header.ends_with(", set k=0.6"), "{header}");
    let o = polymorph(&["snapshot", s(&m)]);
    let plain = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        plain.lines().next().unwrap().ends_with("2 frames"),
        "{plain}"
    );
}
