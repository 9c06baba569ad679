//! `polymorph run` end to end: resume after a kill, thread-count independence, the plan's
//! counters, and every failure's exit code and message.

mod common;

use common::binary::{bin, rows, run, stderr};
use common::{root, scratch};
use std::path::{Path, PathBuf};
use std::process::Output;
use std::time::{Duration, Instant};

fn model(name: &str) -> PathBuf {
    root().join("tests/run_models").join(name)
}

fn read(dir: &Path, file: &str) -> Vec<u8> {
    std::fs::read(dir.join(file)).unwrap_or_else(|e| panic!("{}/{file}: {e}", dir.display()))
}

#[test]
fn a_run_killed_mid_way_and_resumed_matches_a_straight_run() {
    let sheet = model("coupled.pm");
    let straight = scratch("straight");
    let o = run(&[
        sheet.to_str().unwrap(),
        "-o",
        straight.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(rows(&straight), 41);

    // The kill lands wherever the run is when the test sees frame 21: retried (as the sweep
    // tests do) when the test was descheduled past the window of frames 21-30.
    let killed = scratch("killed");
    let at = (0..3)
        .find_map(|_| kill_after_frame_21(&sheet, &killed))
        .expect("three kills, none during frames 21-30");
    assert!((22..=31).contains(&at), "killed at {at} rows");
    assert!(!killed.join("final.off").exists(), "killed before the end");

    let o = run(&["--resume", killed.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["summary.csv", "cells_000040.vtp", "final.off", "cells.pvd"] {
        assert!(
            read(&straight, f) == read(&killed, f),
            "{f} differs after resuming"
        );
    }
}

/// Starts a run of `sheet` into `dir` and kills it (SIGKILL) once frames 0..=21 are
/// written; the rows it had then, if that was during frames 21-30 (else `None`).
fn kill_after_frame_21(sheet: &Path, dir: &Path) -> Option<usize> {
    let _ = std::fs::remove_dir_all(dir);
    let mut child = bin()
        .args([
            "run",
            sheet.to_str().unwrap(),
            "-o",
            dir.to_str().unwrap(),
            "--quiet",
        ])
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let start = Instant::now();
    while rows(dir) < 22 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the run is too slow"
        );
        if child.try_wait().unwrap().is_some() {
            return None;
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let at = rows(dir);
    (22..=31).contains(&at).then_some(at)
}

#[test]
fn one_and_two_threads_give_identical_files() {
    let sheet = model("coupled.pm");
    let dirs: Vec<PathBuf> = ["1", "2"]
        .iter()
        .map(|n| {
            let d = scratch(&format!("threads{n}"));
            let o = run(&[
                sheet.to_str().unwrap(),
                "-o",
                d.to_str().unwrap(),
                "--threads",
                n,
                "--quiet",
            ]);
            assert!(o.status.success(), "{}", stderr(&o));
            d
        })
        .collect();
    for f in [
        "summary.csv",
        "cells_000040.vtp",
        "grid_000040.vts",
        "final.off",
    ] {
        assert!(read(&dirs[0], f) == read(&dirs[1], f), "{f} differs");
    }
}

#[test]
fn a_scene_without_species_runs_no_grid_code() {
    let d = scratch("plan");
    let o = run(&[
        model("sheet.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&read(&d, "run.json")).unwrap();
    let c = &json["counters"];
    assert_eq!(c["steps"], 2000);
    assert_eq!(c["mechanics"], 2000);
    for stage in ["scatter", "velocity", "chemistry", "gather"] {
        assert_eq!(c[stage], 0, "{stage} ran");
    }
    // Rules once at the start and after every step; the removal event once.
    assert_eq!(c["cell_rules"], 2001);
    assert_eq!(c["events_fired"], 1);
    assert_eq!(json["status"], "finished");
    let grid = json["plan"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["name"] == "grid")
        .unwrap();
    assert_eq!(grid["on"], false);
    assert!(!d.join("grid.pvd").exists());
}

#[test]
fn a_non_empty_folder_needs_force_and_force_never_deletes_what_no_run_wrote() {
    let d = scratch("nonempty");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    let m = model("sheet.pm");
    let args = [
        m.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--end",
        "0.01",
        "--quiet",
    ];
    let o = run(&args);
    assert_eq!(o.status.code(), Some(4));
    let e = stderr(&o);
    assert!(
        e.contains("is not empty") && e.contains("--force") && e.contains("--resume"),
        "{e}"
    );
    // No run.json: nothing proves a run wrote these files, so --force deletes nothing.
    let o = run(&[&args[..], &["--force"]].concat());
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("it has no run.json"), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    // In a folder of its own, the run keeps the frame spacing.
    let own = scratch("own");
    let o = run(&[
        m.to_str().unwrap(),
        "-o",
        own.to_str().unwrap(),
        "--end",
        "0.01",
        "--quiet",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        rows(&own),
        3,
        "--end 0.01 keeps the frame spacing: frames at 0, 0.005, 0.01"
    );
}

#[test]
fn an_unwritable_folder_is_an_io_error() {
    let d = scratch("file");
    std::fs::create_dir_all(&d).unwrap();
    let file = d.join("plain");
    std::fs::write(&file, "x").unwrap();
    let out = file.join("sub");
    let o = run(&[
        model("sheet.pm").to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4));
    let e = stderr(&o);
    assert!(
        e.contains("cannot use the output folder") && e.contains("plain"),
        "{e}"
    );
    // The folder named is itself a file: said so, not "File exists".
    let o = run(&[
        model("sheet.pm").to_str().unwrap(),
        "-o",
        file.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4));
    let e = stderr(&o);
    assert!(
        e.contains("plain is a file") && e.contains("help: choose a folder"),
        "{e}"
    );
}

#[test]
fn bad_inputs_exit_with_their_codes() {
    let d = scratch("bad");
    let o = run(&[
        model("missing.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("does not exist"), "{}", stderr(&o));
    assert!(!d.exists(), "nothing is created for an invalid model");

    let sheet = model("sheet.pm");
    for (extra, code, says) in [
        (["--set", "Q=1"], 1, "`Q`"),
        (["--set", "T=abc"], 2, "not a number"),
        (["--frames", "7"], 2, "--frames 7"),
    ] {
        let o = run(&[
            &[sheet.to_str().unwrap(), "-o", d.to_str().unwrap()],
            &extra[..],
        ]
        .concat());
        assert_eq!(o.status.code(), Some(code));
        assert!(stderr(&o).contains(says), "{}", stderr(&o));
    }
    let o = run(&["--resume", d.join("nowhere").to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(4));
    assert!(stderr(&o).contains("cannot resume"), "{}", stderr(&o));

    // A model file that is not UTF-8 says so, with the byte where it stops being text.
    std::fs::create_dir_all(&d).unwrap();
    let latin1 = d.join("latin1.pm");
    std::fs::write(&latin1, b"model m // caf\xe9\n").unwrap();
    let o = run(&[
        latin1.to_str().unwrap(),
        "-o",
        d.join("out").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let e = stderr(&o);
    // Located by line and column (issue 22 item 17), not by a byte index.
    assert!(
        e.contains("latin1.pm:1:15]") && e.contains("not UTF-8 text"),
        "{e}"
    );

    // Devices never end: a model or tissue file that is one is refused, not read forever.
    if !Path::new("/dev/zero").exists() {
        assert!(
            std::env::var_os("POLYMORPH_CI").is_none(),
            "CI has no /dev/zero: the device-file refusal is untested"
        );
        eprintln!("SKIPPED: no /dev/zero here, the device-file refusal is not tested");
    } else {
        for m in [PathBuf::from("/dev/zero"), model("device_tissue.pm")] {
            let o = run(&[m.to_str().unwrap(), "-o", d.to_str().unwrap()]);
            assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
            assert!(
                stderr(&o).contains("`/dev/zero`: not a regular file"),
                "{}",
                stderr(&o)
            );
        }
    }
}

#[test]
fn an_unstable_time_step_is_refused_before_running() {
    let d = scratch("unstable");
    let o = run(&[
        model("sheet.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--set",
        "DT=5e-4",
        "--set",
        "T=0.2",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("numerically unstable") && e.contains("mechanics"),
        "{e}"
    );
    // Every stiffness's bound, all of them together the smallest (issue 22 item 13).
    assert!(e.contains("use dt <= 0.000298"), "{e}");
    assert!(!d.exists(), "nothing was run");
}

#[test]
fn a_nan_stops_the_run_with_exit_3_and_keeps_the_frames_before_it() {
    let d = scratch("nan");
    let o = run(&[
        model("nan.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(
        e.contains("acceleration.x")
            && e.contains("NaN")
            && e.contains("step 26")
            && e.contains("t = 0.0026")
            && e.contains("cell 0"),
        "{e}"
    );
    // Frames 0, 1, 2 (t = 0, 0.001, 0.002) were written before the failure and are whole.
    assert_eq!(rows(&d), 3);
    let summary = std::fs::read_to_string(d.join("summary.csv")).unwrap();
    for (k, line) in summary.lines().skip(1).enumerate() {
        let cells: usize = line.split(',').nth(1).unwrap().parse().unwrap();
        let vtp = String::from_utf8(read(&d, &format!("cells_{k:06}.vtp"))).unwrap();
        assert!(vtp.trim_end().ends_with("</VTKFile>"), "frame {k} is whole");
        assert!(
            vtp.contains(&format!("NumberOfPolys=\"{cells}\"")),
            "frame {k}: {cells} cells"
        );
    }
    assert!(!d.join("cells_000003.vtp").exists());
    let json: serde_json::Value = serde_json::from_slice(&read(&d, "run.json")).unwrap();
    assert!(json["status"].as_str().unwrap().starts_with("failed:"));
}

#[test]
fn a_mechanical_blow_up_stops_with_exit_3_instead_of_remeshing_without_end() {
    let d = scratch("runaway");
    let mut child = bin()
        .args(["run", model("runaway_growth.pm").to_str().unwrap(), "-o"])
        .arg(&d)
        .arg("--quiet")
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let started = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if started.elapsed() > Duration::from_secs(60) {
            child.kill().unwrap();
            panic!("the run hangs");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    // The vertex is flung out of the domain in the same step its edge blows up: that check
    // comes first.
    assert!(
        e.contains("left the domain at step 2") && e.contains("e292") && e.contains("cell 0"),
        "{e}"
    );
}

/// Runs `file` (a model that is not a number at t = 0) into a fresh folder: it must stop with
/// exit 3 before writing any frame. Returns the folder and the error output.
fn stopped_at_t_0(file: &str, name: &str) -> (PathBuf, String) {
    let d = scratch(name);
    let o = run(&[
        model(file).to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(!d.join("grid_000000.vts").exists(), "a frame was written");
    (d, stderr(&o))
}

#[test]
fn a_boundary_value_that_is_not_a_number_at_t_0_is_named_as_the_boundary() {
    let (_, e) = stopped_at_t_0("nan_boundary.pm", "nan-boundary");
    assert!(
        e.contains("the boundary value of species `b` on its west side (`boundary west = dirichlet(...)`) is -inf at step 0 (t = 0)"),
        "{e}"
    );
}

#[test]
fn an_initial_value_that_is_not_a_number_stops_the_run_at_t_0() {
    let (d, e) = stopped_at_t_0("nan_initial.pm", "nan-initial");
    assert!(
        e.contains(
            "the initial value of species `c1` is NaN at step 0 (t = 0) at grid node (0, 0)"
        ) && e.contains("check that value's expression"),
        "{e}"
    );
    let json: serde_json::Value = serde_json::from_slice(&read(&d, "run.json")).unwrap();
    assert!(json["status"].as_str().unwrap().starts_with("failed:"));
}

#[test]
fn a_bending_too_stiff_for_dt_is_refused_before_the_run() {
    // It used to run, turn the cells inside out and remove them (issue 22 item 13).
    let d = scratch("stiff-bending");
    let o = run(&[
        model("stiff_bending.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("lower `bending_stiffness`"), "{e}");
}

#[test]
fn cells_the_mechanics_removes_are_reported() {
    let d = scratch("shrinking");
    let o = run(&[
        model("shrinking.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(0));
    let e = stderr(&o);
    assert!(
        e.contains("cell(s) were removed for an area below min_area = 0.1"),
        "{e}"
    );
    // The model's cells shrink: the note does not call it a blow-up outright.
    assert!(e.contains("the model has cells that may shrink"), "{e}");
    let summary = std::fs::read_to_string(d.join("summary.csv")).unwrap();
    let last: usize = summary
        .lines()
        .last()
        .unwrap()
        .split(',')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    assert_eq!(last, 0, "the cells are gone: {summary}");
}

fn snapshot(args: &[&str]) -> Output {
    bin()
        .arg("snapshot")
        .args(args)
        .output()
        .expect("the binary runs")
}

#[test]
fn snapshot_update_check_and_diff() {
    let d = scratch("snap");
    std::fs::create_dir_all(&d).unwrap();
    let stored = d.join("sheet.snap");
    let m = model("sheet.pm");
    let m = m.to_str().unwrap();
    let s = stored.to_str().unwrap();
    let o = snapshot(&[m, "--end", "0.02", "--update", s]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&stored).unwrap();
    assert!(
        text.starts_with("# polymorph snapshot of model sheet: seed 1"),
        "{text}"
    );
    assert_eq!(
        text.lines().count(),
        1 + 5,
        "a header and frames at 0, 0.005, ..., 0.02"
    );
    assert!(text.contains("t=0 cells=20 a=10 b=10\n"), "{text}");
    // The same run on another thread count matches.
    let o = snapshot(&[m, "--end", "0.02", "--threads", "1", "--check", s]);
    assert!(o.status.success(), "{}", stderr(&o));
    // So does the stored file with CRLF line ends (a Windows checkout of it).
    let crlf = d.join("crlf.snap");
    std::fs::write(&crlf, text.replace('\n', "\r\n")).unwrap();
    let o = snapshot(&[m, "--end", "0.02", "--check", crlf.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    // A changed stored line is reported as a unified diff and exit 1.
    let changed = text.replacen("t=0 cells=20", "t=0 cells=21", 1);
    std::fs::write(&stored, &changed).unwrap();
    let o = snapshot(&[m, "--end", "0.02", "--check", s]);
    assert_eq!(o.status.code(), Some(1));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("-t=0 cells=21 a=10 b=10") && out.contains("+t=0 cells=20 a=10 b=10"),
        "{out}"
    );
    assert!(stderr(&o).contains("--update"), "{}", stderr(&o));
    // Without a stored file: an I/O error that says how to make one.
    let o = snapshot(&[
        m,
        "--end",
        "0.02",
        "--check",
        d.join("none.snap").to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(4));
    assert!(
        stderr(&o).contains("create it with --update"),
        "{}",
        stderr(&o)
    );
}

fn counters(model_file: &Path, extra: &[&str], name: &str) -> serde_json::Value {
    let d = scratch(name);
    let o = run(&[
        &[
            model_file.to_str().unwrap(),
            "-o",
            d.to_str().unwrap(),
            "--quiet",
        ],
        extra,
    ]
    .concat());
    assert!(o.status.success(), "{}", stderr(&o));
    let json: serde_json::Value = serde_json::from_slice(&read(&d, "run.json")).unwrap();
    json["counters"].clone()
}

#[test]
fn each_scene_runs_only_the_effects_it_needs() {
    // No tissue: no mechanics, no scatter, no gather, no rules; the chemistry every step.
    let c = counters(&model("pure_rd.pm"), &[], "plan-rd");
    assert_eq!(c["steps"], 200);
    assert_eq!(c["chemistry"], 200);
    for stage in ["mechanics", "scatter", "velocity", "gather", "cell_rules"] {
        assert_eq!(c[stage], 0, "{stage} ran without a tissue");
    }
    // The default scene: scatter and gather every step, but no species is advected.
    let c = counters(
        &root().join("models/morphogen_growth.pm"),
        &["--end", "0.01", "--frames", "1"],
        "plan-mg",
    );
    assert_eq!(c["mechanics"], 100);
    assert_eq!(c["chemistry"], 100);
    assert_eq!(c["scatter"], 101, "once at the start and after every step");
    assert_eq!(c["gather"], 101);
    assert_eq!(c["velocity"], 0, "no species is advected");
    // Advection: the velocity field with every scatter.
    let c = counters(
        &model("coupled.pm"),
        &["--end", "0.01", "--frames", "1"],
        "plan-adv",
    );
    assert_eq!(c["velocity"], c["scatter"]);
    assert_eq!(c["velocity"], 101);
    // A chemistry step of 1e-3 with dt = 1e-4: one chemistry step per 10 mechanics steps.
    let c = counters(
        &root().join("models/turing_sheet.pm"),
        &["--end", "0.01", "--frames", "1"],
        "plan-turing",
    );
    assert_eq!(c["mechanics"], 100);
    assert_eq!(c["chemistry"], 10);
}

#[test]
fn a_blow_up_on_the_grid_stops_with_exit_3_naming_species_and_node() {
    let d = scratch("blowup");
    let o = run(&[
        model("blowup.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(o.status.code(), Some(3));
    let e = stderr(&o);
    assert!(
        e.contains("species `u` is inf")
            && e.contains("step 18")
            && e.contains("grid node (10, 10), x = 0, y = 0"),
        "{e}"
    );
    // Frame 0 was written before; nothing after.
    assert_eq!(rows(&d), 1);
    let vts = String::from_utf8(read(&d, "grid_000000.vts")).unwrap();
    assert!(vts.trim_end().ends_with("</VTKFile>"));
    assert!(!d.join("grid_000001.vts").exists());
}

#[test]
fn run_render_and_the_render_command_draw_every_frame() {
    let d = scratch("render");
    let o = run(&[
        model("coupled.pm").to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--end",
        "0.01",
        "--frames",
        "2",
        "--quiet",
        "--render",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    for k in 0..=2 {
        let png = read(&d, &format!("frame_{k:06}.png"));
        assert_eq!(&png[1..4], b"PNG", "frame {k} is a PNG");
    }
    // The command on the finished folder, into another folder, by another field.
    let pics = d.join("pics");
    let o = bin()
        .args([
            "render",
            d.to_str().unwrap(),
            "--field",
            "b",
            "-o",
            pics.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&pics).unwrap().count(), 3);
    // An unknown field: exit 1 and the fields there are.
    let o = bin()
        .args([
            "render",
            d.to_str().unwrap(),
            "--field",
            "nope",
            "-o",
            pics.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(e.contains("nope") && e.contains("a, b, k"), "{e}");
}

/// A diffusivity given by an expression of the time, positive at the start (so `check`,
/// which looks at the starting tissue, accepts it) and negative after t = 0.1: the run
/// stops with exit 3 at the first step after that, naming the species and the cell, and
/// keeps the frames before it.
#[test]
fn a_diffusivity_that_turns_negative_stops_the_run_with_exit_3() {
    let d = scratch("negative-d");
    std::fs::create_dir_all(&d).unwrap();
    let m = d.join("negative.pm");
    std::fs::write(
        &m,
        "model negative_d\n\
         time { dt = 2e-4; end = 0.2; frames = 4 }\n\
         domain { x = -5 .. 5; y = -5 .. 5; dx = 0.5 }\n\
         tissue { circle(radius: 1, vertices: 40) }\n\
         species s { diffusivity { inside = 1 - 10 * t; outside = 1 } }\n",
    )
    .unwrap();
    let out = d.join("out");
    let o = run(&[m.to_str().unwrap(), "-o", out.to_str().unwrap(), "--quiet"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(3), "{e}");
    assert!(
        e.contains("diffusivity of species `s`") && e.contains("cell 0"),
        "{e}"
    );
    // D = 1 - 10 t is first negative at the first step after t = 0.1 (step 501 of 2e-4).
    let t: f64 = e
        .split("(t = ")
        .nth(1)
        .and_then(|r| r.split(')').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no time in {e}"));
    assert!(t > 0.1 && t <= 0.1 + 3e-4, "stopped at t = {t}: {e}");
    // The frames at t = 0 and 0.05 were written before it.
    assert_eq!(rows(&out), 3, "{e}");
    let _ = std::fs::remove_dir_all(&d);
}
