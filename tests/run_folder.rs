//! A run's folder as a whole: one writer at a time (the lock), `--force` and the default
//! folder deleting only what a run's `run.json` proves it wrote, `run.json` saying why a run
//! stopped, a closed standard error that does not stop a run, `--quiet`, and what a resume
//! says. Each test runs the binary (`POLYMORPH_BIN` names another build to check, e.g. an
//! older one, which these tests are meant to fail on).

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

fn exe() -> PathBuf {
    std::env::var_os("POLYMORPH_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from(env!("CARGO_BIN_EXE_polymorph")))
}

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn model(name: &str) -> PathBuf {
    root().join("tests/run_models").join(name)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pm-folder-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `polymorph ARGS` in `cwd`, killed after 120 s (a hang fails the test).
fn polymorph_in(cwd: &Path, args: &[&str]) -> Output {
    let child = Command::new(exe())
        .args(args)
        .current_dir(cwd)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    wait(child, args)
}

fn polymorph(args: &[&str]) -> Output {
    polymorph_in(root(), args)
}

fn wait(mut child: Child, args: &[&str]) -> Output {
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(120) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("polymorph {args:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn manifest(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("run.json")).expect("a run.json");
    serde_json::from_str(&text).unwrap()
}

fn rows(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("summary.csv"))
        .map(|s| s.lines().count().saturating_sub(1))
        .unwrap_or(0)
}

/// A short run of coupled.pm (5 frames) into `dir`, with `extra` arguments.
fn short_run(dir: &Path, extra: &[&str]) -> Output {
    let m = model("coupled.pm");
    let mut args = vec!["run", s(&m), "-o", s(dir), "--end", "0.02", "--frames", "4"];
    args.extend_from_slice(extra);
    polymorph(&args)
}

/// A run of coupled.pm's full 40 frames, started in the background.
fn long_run(dir: &Path) -> Child {
    let m = model("coupled.pm");
    Command::new(exe())
        .args(["run", s(&m), "-o", s(dir), "--quiet"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

/// Waits until `dir` has a summary with `n` rows (the run holds its folder by then).
fn until_rows(child: &mut Child, dir: &Path, n: usize) {
    let start = Instant::now();
    while rows(dir) < n {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before frame {n}"
        );
        assert!(start.elapsed() < Duration::from_secs(120), "too slow");
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn a_second_writer_is_refused_with_the_first_ones_pid() {
    let d = scratch("lock");
    let mut first = long_run(&d);
    until_rows(&mut first, &d, 2);
    let pid = first.id().to_string();
    // Another run into the same folder, even with --force: refused, nothing of it written.
    let o = short_run(&d, &["--force", "--seed", "2"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{e}");
    assert!(
        e.contains("in use by another run") && e.contains(&format!("pid {pid}")),
        "{e}"
    );
    // A resume of the run that is still going: refused the same way.
    let o = polymorph(&["run", "--resume", s(&d), "--quiet"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{e}");
    assert!(e.contains(&format!("pid {pid}")), "{e}");
    assert!(first.wait().unwrap().success());
    let json = manifest(&d);
    assert_eq!(json["status"], "finished");
    assert_eq!(json["seed"], 1, "the first run's folder, unmixed");
    assert_eq!(rows(&d), 41);
}

#[test]
fn force_refuses_a_folder_that_no_run_json_accounts_for() {
    let d = scratch("force-theirs");
    std::fs::create_dir_all(&d).unwrap();
    let theirs = [
        "summary.csv",
        "final.off",
        "checkpoint.bin",
        "grid.pvd",
        "cells_000099.vtp",
    ];
    for f in theirs {
        std::fs::write(d.join(f), format!("the user's own {f}")).unwrap();
    }
    let o = short_run(&d, &["--force"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{e}");
    assert!(
        e.contains("no run.json") && e.contains("nothing was deleted"),
        "{e}"
    );
    for f in theirs {
        assert_eq!(
            std::fs::read_to_string(d.join(f)).unwrap(),
            format!("the user's own {f}"),
            "{f} was touched"
        );
    }
}

#[test]
fn force_deletes_only_what_the_earlier_run_wrote() {
    let d = scratch("force-ours");
    assert!(short_run(&d, &[]).status.success());
    // Besides the earlier run's files: a note, and a frame file beyond its frames.
    std::fs::write(d.join("notes.txt"), "mine").unwrap();
    std::fs::write(d.join("cells_000099.vtp"), "mine too").unwrap();
    std::fs::write(d.join("summary.csv.tmp"), "left by a kill").unwrap();
    let m = model("coupled.pm");
    let o = polymorph(&[
        "run",
        s(&m),
        "-o",
        s(&d),
        "--end",
        "0.02",
        "--frames",
        "2",
        "--force",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(d.join("notes.txt")).unwrap(),
        "mine"
    );
    assert_eq!(
        std::fs::read_to_string(d.join("cells_000099.vtp")).unwrap(),
        "mine too"
    );
    assert!(!d.join("summary.csv.tmp").exists());
    // The earlier run's frames 3 and 4 are gone: the folder is the new run's alone.
    assert!(!d.join("cells_000003.vtp").exists());
    assert_eq!(rows(&d), 3);
}

#[test]
fn the_quick_start_runs_twice_into_its_default_folder() {
    let cwd = scratch("default");
    std::fs::create_dir_all(&cwd).unwrap();
    let m = model("coupled.pm");
    let args = ["run", s(&m), "--end", "0.01", "--frames", "2"];
    let o = polymorph_in(&cwd, &args);
    assert!(o.status.success(), "{}", stderr(&o));
    let out = cwd.join("out/coupled");
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    // The same command again: the earlier run of this model is replaced, and said so.
    let o = polymorph_in(&cwd, &args);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(e.contains("replacing the earlier run"), "{e}");
    assert_eq!(manifest(&out)["status"], "finished");
    assert_eq!(
        std::fs::read_to_string(out.join("notes.txt")).unwrap(),
        "mine"
    );
    // Another model file of the same name is not replaced.
    let other = cwd.join("coupled.pm");
    std::fs::copy(&m, &other).unwrap();
    let o = polymorph_in(&cwd, &["run", s(&other), "--end", "0.01", "--frames", "2"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{e}");
    assert!(e.contains("holds a run of") && e.contains("--force"), "{e}");
    // An explicit -o stays strict.
    let o = polymorph_in(&cwd, &[&args[..], &["-o", s(&out)]].concat());
    assert_eq!(o.status.code(), Some(4), "{}", stderr(&o));
    assert!(stderr(&o).contains("is not empty"));
}

#[test]
fn a_closed_standard_error_does_not_stop_the_run() {
    let d = scratch("pipe");
    let m = model("coupled.pm");
    // Not quiet, and stderr not a terminal: a line per frame, into a pipe nobody reads.
    let mut child = Command::new(exe())
        .args(["run", s(&m), "-o", s(&d), "--end", "0.02", "--frames", "4"])
        .current_dir(root())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stderr.take());
    drop(child.stdout.take());
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(start.elapsed() < Duration::from_secs(120), "hangs");
        std::thread::sleep(Duration::from_millis(5));
    };
    assert_eq!(status.code(), Some(0));
    assert_eq!(manifest(&d)["status"], "finished");
    assert_eq!(rows(&d), 5);
}

#[test]
fn quiet_prints_the_final_line_only() {
    let d = scratch("quiet");
    let o = short_run(&d, &["--quiet"]);
    assert!(o.status.success());
    let e = stderr(&o);
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(
        e.contains("steps to t = 0.02") && e.contains("output in"),
        "{e}"
    );
    // Without it, off a terminal: a line per frame for a batch job's log, then the final one.
    let d = scratch("loud");
    let o = short_run(&d, &[]);
    let e = stderr(&o);
    assert_eq!(
        e.lines().filter(|l| l.starts_with("frame ")).count(),
        5,
        "{e}"
    );
}

#[test]
fn a_write_that_fails_is_recorded_in_run_json() {
    // A file-size limit stands in for a full disk: the first grid frame cannot be written.
    // SIGXFSZ is ignored so that the write fails with EFBIG instead of killing the process.
    let d = scratch("fsize");
    std::fs::create_dir_all(&d).unwrap();
    let m = model("coupled.pm");
    let script = format!(
        "trap '' XFSZ; ulimit -f 64; exec '{}' run '{}' -o '{}' --end 0.02 --frames 4 --quiet",
        exe().display(),
        m.display(),
        d.display()
    );
    let o = Command::new("sh").args(["-c", &script]).output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(4), "{e}");
    let json = manifest(&d);
    let status = json["status"].as_str().unwrap();
    assert!(
        status.starts_with("failed: cannot write") && status.contains("too large"),
        "{status}"
    );
    assert_eq!(json["exit_code"], 4);
}

#[test]
fn a_numerical_failure_records_its_exit_code() {
    let d = scratch("nan");
    let o = polymorph(&["run", s(&model("nan.pm")), "-o", s(&d), "--quiet"]);
    assert_eq!(o.status.code(), Some(3));
    let json = manifest(&d);
    assert!(json["status"].as_str().unwrap().starts_with("failed: "));
    assert_eq!(json["exit_code"], 3);
}

#[test]
fn resume_says_what_it_resumes_and_that_a_finished_run_is_finished() {
    let d = scratch("resume-words");
    let mut child = long_run(&d);
    until_rows(&mut child, &d, 5);
    child.kill().unwrap();
    child.wait().unwrap();
    let o = polymorph(&["run", "--resume", s(&d)]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    let first = e.lines().next().unwrap();
    assert!(
        first.starts_with(&format!("resuming {} from frame ", d.display()))
            && first.contains(" of 40 at t = "),
        "{e}"
    );
    // The run's summary line (the lines after it say what the run left to look at).
    assert!(
        e.lines()
            .any(|l| l.contains("resumed from frame") && l.contains("(2000 steps in all)")),
        "{e}"
    );
    let o = polymorph(&["run", "--resume", s(&d)]);
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("finished already") && !e.contains("steps to t"),
        "{e}"
    );
}

/// Every file of a run folder by name, `run.json` without its timing fields, and without the
/// lock (which holds its last holder's pid).
fn contents(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap())
        .filter(|e| e.file_name() != ".lock")
        .map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            let mut bytes = std::fs::read(e.path()).unwrap();
            if name == "run.json" {
                let mut json: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                let o = json.as_object_mut().unwrap();
                o.remove("wall_seconds");
                o.remove("stage_seconds");
                bytes = serde_json::to_vec_pretty(&json).unwrap();
            }
            (name, bytes)
        })
        .collect();
    files.sort();
    files
}

#[test]
fn a_run_killed_three_times_and_resumed_equals_an_uninterrupted_one() {
    let straight = scratch("fault-straight");
    let m = model("coupled.pm");
    let o = polymorph(&["run", s(&m), "-o", s(&straight), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Three kills, each after a frame file appears (frames from a fixed seed, so that every
    // run of the test kills on the same events; where in the writing the kill lands is
    // the scheduler's).
    let d = scratch("fault-killed");
    let mut state: u64 = 0x2545_f491_4f6c_dd1d;
    let mut next = |lo: u64, hi: u64| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        lo + state % (hi - lo)
    };
    let kills = [next(2, 12), next(14, 24), next(26, 36)];
    let mut child = long_run(&d);
    for (i, k) in kills.iter().enumerate() {
        let frame = d.join(format!("cells_{k:06}.vtp"));
        let start = Instant::now();
        while !frame.exists() {
            assert!(
                child.try_wait().unwrap().is_none(),
                "ended before frame {k}"
            );
            assert!(start.elapsed() < Duration::from_secs(120), "too slow");
            std::thread::sleep(Duration::from_micros(200));
        }
        child.kill().unwrap(); // SIGKILL
        child.wait().unwrap();
        assert_ne!(manifest(&d)["status"], "finished", "kill {i} came too late");
        child = Command::new(exe())
            .args(["run", "--resume", s(&d), "--quiet"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
    }
    assert!(child.wait().unwrap().success());
    let (a, b) = (contents(&straight), contents(&d));
    let names = |c: &[(String, Vec<u8>)]| c.iter().map(|f| f.0.clone()).collect::<Vec<_>>();
    assert_eq!(names(&a), names(&b), "the same files");
    for ((name, x), (_, y)) in a.iter().zip(&b) {
        assert!(x == y, "{name} differs after three kills and resumes");
    }
}
