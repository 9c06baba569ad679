//! `polymorph sweep`, `sweep-task` and `collect` end to end: bad specs, a 3 x 2 x 2 sweep and
//! the bitwise rerun of one of its runs alone, a sweep killed part-way and resumed, the SLURM
//! script (run by hand, task by task, as SLURM would), failed, running and missing runs.

mod common;

use common::binary::{bin, polymorph, rows, stderr};
use common::{root, scratch};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

fn model(name: &str) -> PathBuf {
    root().join("tests/sweep_models").join(name)
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `polymorph sweep colony.pm ARGS -o DIR`, which must succeed.
fn sweep(dir: &Path, args: &[&str]) {
    let m = model("colony.pm");
    let mut all = vec!["sweep", s(&m), "-o", s(dir)];
    all.extend(args);
    let o = polymorph(&all);
    assert!(o.status.success(), "sweep {args:?}: {}", stderr(&o));
}

/// `polymorph collect DIR -o -`: the table and the progress report.
fn collect(dir: &Path, extra: &[&str]) -> (String, String) {
    let mut all = vec!["collect", s(dir), "-o", "-"];
    all.extend(extra);
    let o = polymorph(&all);
    assert!(o.status.success(), "collect: {}", stderr(&o));
    let report = stderr(&o);
    (String::from_utf8(o.stdout).unwrap(), report)
}

fn finished(dir: &Path) -> bool {
    std::fs::read_to_string(dir.join("run.json"))
        .is_ok_and(|t| t.contains("\"status\": \"finished\""))
}

#[test]
fn bad_specs_are_refused_with_exit_2_and_one_clear_line() {
    let m = model("colony.pm");
    let dir = scratch("bad");
    for (vary, says) in [
        (
            "k=1:0:3",
            "--vary k=1:0:3: the range does not rise: STOP 0 is not above START 1",
        ),
        (
            "kk=1,2",
            "--vary kk=1,2: the model `colony` has no param `kk`",
        ),
        ("k=", "--vary k=: gives `k` no values"),
        ("k=log:0:1:3", "a logarithmic range needs positive ends"),
        ("k=1,,2", "the value 2 of the list is missing"),
        ("k=0:1:1", "a range of 1 value is not a range"),
    ] {
        let o = polymorph(&["sweep", s(&m), "--vary", vary, "-o", s(&dir)]);
        assert_eq!(o.status.code(), Some(2), "{vary}: {}", stderr(&o));
        let e = stderr(&o);
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 2, "{vary}: an error line and a help line: {e}");
        assert_eq!(
            lines[0],
            format!("error: {}", lines[0].trim_start_matches("error: "))
        );
        assert!(lines[0].contains(says), "{vary}: {e}");
        assert!(lines[1].starts_with("  help: "), "{vary}: {e}");
        assert!(!dir.exists(), "{vary}: nothing is written");
    }
    // The unknown param's help lists the known ones.
    let o = polymorph(&["sweep", s(&m), "--vary", "kk=1,2", "-o", s(&dir)]);
    assert!(
        stderr(&o).contains("did you mean `k`? the params of `colony` are `k`, `g`"),
        "{}",
        stderr(&o)
    );
    let o = polymorph(&[
        "sweep",
        s(&m),
        "--vary",
        "k=1",
        "--vary",
        "k=2",
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("`k` is varied twice"), "{}", stderr(&o));
    let o = polymorph(&[
        "sweep",
        s(&m),
        "--vary",
        "k=1",
        "--replicates",
        "0",
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let o = polymorph(&[
        "sweep",
        s(&m),
        "--vary",
        "k=1",
        "--emit",
        "slurm",
        "--time",
        "1h",
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--time 1h: not a SLURM time limit"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.exists());
}

#[test]
fn a_3x2_sweep_with_2_replicates_collects_12_rows_and_each_run_reruns_alone_bitwise() {
    let dir = scratch("3x2x2");
    sweep(
        &dir,
        &[
            "--vary",
            "k=0.5,1,2",
            "--vary",
            "g=1:3:2",
            "--replicates",
            "2",
            "--jobs",
            "2",
        ],
    );

    // The plan: the first --vary outermost, replicates innermost, a seed per run.
    let plan = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    let lines: Vec<&str> = plan.lines().collect();
    assert_eq!(lines[0], "run_id,k,g,replicate,seed");
    assert_eq!(lines.len(), 13);
    let points: Vec<String> = lines[1..]
        .iter()
        .map(|l| l.split(',').take(4).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(
        points[..5],
        [
            "0,0.5,1,0",
            "1,0.5,1,1",
            "2,0.5,3,0",
            "3,0.5,3,1",
            "4,1,1,0"
        ]
    );
    assert_eq!(points[11], "11,2,3,1");
    let mut seeds: Vec<&str> = lines[1..]
        .iter()
        .map(|l| l.rsplit(',').next().unwrap())
        .collect();
    seeds.sort();
    seeds.dedup();
    assert_eq!(seeds.len(), 12, "every run has its own seed");

    let (table, report) = collect(&dir, &[]);
    let t: Vec<&str> = table.lines().collect();
    assert_eq!(t.len(), 13, "{table}");
    assert!(
        t[0].starts_with("run_id,k,g,replicate,seed,status,exit_code,t,cells,"),
        "{}",
        t[0]
    );
    assert!(
        t[1..].iter().all(|r| r.contains(",finished,0,0.05,")),
        "{table}"
    );
    assert!(
        report.starts_with("12 runs: 12 finished, 0 running, 0 failed, 0 missing"),
        "{report}"
    );
    // Replicates differ: the growth rates are drawn from each run's seed.
    let summary = |r: &str| r.split(',').skip(7).collect::<Vec<_>>().join(",");
    assert!(
        (0..6).any(|p| summary(t[1 + 2 * p]) != summary(t[2 + 2 * p])),
        "{table}"
    );
    let (frames, _) = collect(&dir, &["--frames"]);
    assert_eq!(frames.lines().count(), 1 + 12 * 6);
    assert!(
        frames
            .lines()
            .next()
            .unwrap()
            .contains(",exit_code,frame,t,")
    );

    // Run 5 again by hand, from what its run.json says.
    let run = dir.join("run_0005");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("run.json")).unwrap()).unwrap();
    let request = &json["request"];
    let again = scratch("rerun");
    let mut args: Vec<String> = vec![
        "run".into(),
        request["model_path"].as_str().unwrap().into(),
        "-o".into(),
        s(&again).into(),
        "--quiet".into(),
        "--seed".into(),
        request["seed"].to_string(),
    ];
    for o in request["overrides"].as_array().unwrap() {
        args.push("--set".into());
        args.push(format!("{}={}", o[0].as_str().unwrap(), o[1]));
    }
    assert_eq!(args[args.len() - 3..], ["k=1.0", "--set", "g=1.0"]);
    assert!(request["end"].is_null() && request["frames"].is_null());
    // The run's log says the same command.
    let log = std::fs::read_to_string(dir.join("logs/run_0005.log")).unwrap();
    let said = format!("--set k=1 --set g=1 --seed {}", request["seed"]);
    assert!(log.contains(&said), "{log}");
    let o = bin().args(&args).output().unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let mut compared = 0;
    for e in std::fs::read_dir(&run).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        // run.json has wall times; task.json and .lock are the sweep's.
        if matches!(name.as_str(), "run.json" | "task.json" | ".lock") {
            continue;
        }
        let a = std::fs::read(run.join(&name)).unwrap();
        let b = std::fs::read(again.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(
            a == b,
            "{name} differs between the sweep's run 5 and its rerun"
        );
        compared += 1;
    }
    // 6 cell frames, 6 grid frames, 2 .pvd, summary.csv, final.off, checkpoint.bin.
    assert_eq!(compared, 17);

    // The same sweep again is refused; --force starts over and keeps foreign files.
    let o = polymorph(&[
        "sweep",
        s(&model("colony.pm")),
        "--vary",
        "k=1",
        "-o",
        s(&dir),
    ]);
    assert_eq!(o.status.code(), Some(4));
    assert!(
        stderr(&o).contains("holds a sweep already"),
        "{}",
        stderr(&o)
    );
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(run.join("notes.txt"), "mine").unwrap();
    sweep(&dir, &["--vary", "k=1", "--force"]);
    assert!(dir.join("notes.txt").exists() && run.join("notes.txt").exists());
    assert!(
        !run.join("summary.csv").exists(),
        "the old run's files are gone"
    );
    assert!(
        !dir.join("run_0011").exists(),
        "a run folder the new sweep does not have is gone"
    );
    assert_eq!(collect(&dir, &[]).0.lines().count(), 2);
}

/// The process group of a spawned sweep, killed at once (the sweep and its runs).
fn kill_group(pid: u32) {
    let o = Command::new("kill")
        .args(["-KILL", "--", &format!("-{pid}")])
        .output()
        .expect("kill runs");
    assert!(
        o.status.success(),
        "kill: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// Starts the sweep in `dir` and kills its process group while run 1 is part-way: run 0
/// finished, run 1 with a checkpoint, runs 2 and 3 not started. Returns false when the kill
/// landed elsewhere (the test was descheduled for longer than run 1's remaining frames).
fn kill_during_run_1(dir: &Path, args: &[&str]) -> bool {
    use std::os::unix::process::CommandExt;
    let _ = std::fs::remove_dir_all(dir);
    let m = model("colony.pm");
    let mut all = vec!["sweep", s(&m), "-o", s(dir)];
    all.extend(args);
    let mut child = bin()
        .args(&all)
        .stderr(std::process::Stdio::null())
        .process_group(0)
        .spawn()
        .unwrap();
    let start = Instant::now();
    while rows(&dir.join("run_0001")) < 4 {
        assert!(
            start.elapsed() < Duration::from_secs(120),
            "the sweep is too slow"
        );
        assert!(
            child.try_wait().unwrap().is_none(),
            "the sweep ended before the kill"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    kill_group(child.id());
    let _ = child.wait();
    finished(&dir.join("run_0000"))
        && !finished(&dir.join("run_0001"))
        && !dir.join("run_0002").exists()
}

#[test]
fn a_sweep_killed_part_way_resumes_to_the_table_of_an_uninterrupted_one() {
    // Runs of 0.6 s: after the 4th of run 1's 60 frames, the kill has half a second to land.
    let args = [
        "--vary",
        "k=0.5,2",
        "--replicates",
        "2",
        "--end",
        "0.6",
        "--frames",
        "60",
        "--jobs",
        "1",
    ];
    let straight = scratch("straight");
    sweep(&straight, &args);
    let (expected, _) = collect(&straight, &[]);

    let dir = scratch("killed");
    let tries = (0..3)
        .take_while(|_| !kill_during_run_1(&dir, &args))
        .count();
    assert!(tries < 3, "three kills in a row missed run 1");
    let (_, report) = collect(&dir, &[]);
    assert!(
        report.contains("4 runs: 1 finished, 0 running, 0 failed, 2 missing, 1 stopped"),
        "{report}"
    );

    let o = polymorph(&["sweep", "--resume", s(&dir)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("1 of 4 runs finished, 3 to run"),
        "{}",
        stderr(&o)
    );
    let log = std::fs::read_to_string(dir.join("logs/run_0001.log")).unwrap();
    assert!(log.contains("resuming from its checkpoint"), "{log}");
    let (table, report) = collect(&dir, &[]);
    assert!(report.starts_with("4 runs: 4 finished"), "{report}");
    assert_eq!(table, expected);
    // Resuming a finished sweep runs nothing.
    let o = polymorph(&["sweep", "--resume", s(&dir)]);
    assert!(o.status.success() && stderr(&o).contains("4 of 4 runs finished, 0 to run"));
}

#[test]
fn the_slurm_script_runs_every_task_through_sweep_task_and_matches_a_local_sweep() {
    let args = ["--vary", "g=1,3", "--replicates", "2", "--seed", "9"];
    let local = scratch("slurm-local");
    sweep(&local, &args);
    let dir = scratch("slurm");
    let mut emit = args.to_vec();
    emit.extend([
        "--emit",
        "slurm",
        "--jobs",
        "2",
        "--threads-per-run",
        "2",
        "--time",
        "00:10:00",
        "--mem",
        "500M",
        "--partition",
        "short",
    ]);
    sweep(&dir, &emit);
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    let d = std::path::absolute(&dir).unwrap();
    for line in [
        "#!/bin/bash".to_string(),
        "#SBATCH --array=0-3%2".into(),
        "#SBATCH --cpus-per-task=2".into(),
        "#SBATCH --time=00:10:00".into(),
        "#SBATCH --mem=500M".into(),
        "#SBATCH --partition=short".into(),
        format!("#SBATCH --output={}/logs/run_%4a.log", d.display()),
        format!(
            "exec '{}' sweep-task '{}' \"$SLURM_ARRAY_TASK_ID\"",
            env!("CARGO_BIN_EXE_polymorph"),
            d.display()
        ),
    ] {
        assert!(
            script.lines().any(|l| l == line),
            "no line {line:?} in\n{script}"
        );
    }
    assert!(!dir.join("run_0000").exists(), "--emit runs nothing");
    let (_, report) = collect(&dir, &[]);
    assert!(
        report.starts_with("4 runs: 0 finished, 0 running, 0 failed, 4 missing"),
        "{report}"
    );

    // What SLURM does: the script once per array task, with the task's id.
    for id in 0..4 {
        let o = Command::new("bash")
            .arg(dir.join("sweep.sbatch"))
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .output()
            .unwrap();
        assert!(o.status.success(), "task {id}: {}", stderr(&o));
        // A task submitted again skips its finished run.
        if id == 0 {
            let o = polymorph(&["sweep-task", s(&dir), "0"]);
            assert!(
                o.status.success() && stderr(&o).contains("finished already"),
                "{}",
                stderr(&o)
            );
        }
    }
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("run_0002/run.json")).unwrap())
            .unwrap();
    assert_eq!(json["threads"], 2);
    assert_eq!(collect(&dir, &[]).0, collect(&local, &[]).0);

    let o = polymorph(&["sweep-task", s(&dir), "4"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the sweep has no run 4: its 4 runs are 0 to 3"),
        "{}",
        stderr(&o)
    );

    // Resuming with --emit lists only the runs left.
    std::fs::remove_dir_all(dir.join("run_0001")).unwrap();
    std::fs::remove_dir_all(dir.join("run_0003")).unwrap();
    let o = polymorph(&["sweep", "--resume", s(&dir), "--emit", "slurm"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    assert!(script.contains("#SBATCH --array=1,3\n"), "{script}");
}

#[test]
fn collect_reports_failed_running_and_missing_runs() {
    let dir = scratch("failed");
    let m = model("explode.pm");
    let o = polymorph(&[
        "sweep",
        s(&m),
        "--vary",
        "r=1,100,2",
        "-o",
        s(&dir),
        "--jobs",
        "1",
    ]);
    assert_eq!(
        o.status.code(),
        Some(3),
        "the sweep exits with the failed run's code"
    );
    let e = stderr(&o);
    assert!(
        e.contains("run_0001 (r=100) failed with exit 3: species `c` is inf"),
        "{e}"
    );
    assert!(e.contains("error: 1 run failed: run_0001 (exit 3)"), "{e}");

    // run_0002 "running": another process holds its lock.
    let lock = std::fs::File::open(dir.join("run_0002/.lock")).unwrap();
    lock.lock().unwrap();
    // run_0003 never started.
    let manifest_path = dir.join("sweep.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&manifest_path).unwrap()).unwrap();
    let extra = json["runs"][0].clone();
    let mut extra = extra;
    extra["id"] = 3.into();
    json["runs"].as_array_mut().unwrap().push(extra);
    std::fs::write(&manifest_path, serde_json::to_string(&json).unwrap()).unwrap();

    let (table, report) = collect(&dir, &[]);
    assert!(
        report.starts_with("4 runs: 1 finished, 1 running, 1 failed, 1 missing\n"),
        "{report}"
    );
    assert!(report.contains("  run_0001 failed (exit 3 on "), "{report}");
    let t: Vec<&str> = table.lines().collect();
    assert!(
        t[0].starts_with("run_id,r,replicate,seed,status,exit_code,t,"),
        "{}",
        t[0]
    );
    assert!(
        t[1].starts_with("0,1,0,") && t[1].contains(",finished,0,0.05,"),
        "{table}"
    );
    // The failed run's row is its last frame.
    assert!(
        t[2].starts_with("1,100,0,") && t[2].contains(",failed,3,0.02,"),
        "{table}"
    );
    assert!(t[3].contains(",running,,"), "{table}");
    assert!(
        t[4].contains(",missing,,") && t[4].ends_with(",,,,,"),
        "{table}"
    );
    drop(lock);
}

/// Plans a 2-run sweep of colony.pm in `dir` without running it (`--emit slurm`).
fn plan_only(dir: &Path) {
    sweep(dir, &["--vary", "k=1,2", "--emit", "slurm"]);
}

#[test]
fn a_damaged_sweep_json_is_refused_naming_the_file_and_field() {
    let dir = scratch("damaged");
    plan_only(&dir);
    let path = dir.join("sweep.json");
    let good: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    for (field, value, says) in [
        (
            "threads_per_run",
            serde_json::json!(0),
            "`threads_per_run` is 0",
        ),
        (
            "threads_per_run",
            serde_json::json!(1u64 << 40),
            "`threads_per_run` is 1099511627776",
        ),
        ("replicates", serde_json::json!(0), "`replicates` is 0"),
        ("runs", serde_json::json!([]), "`runs` lists 0 runs"),
        ("frames", serde_json::json!(0), "`frames` is 0"),
        ("end", serde_json::json!(-1.0), "`end` is -1"),
    ] {
        let mut json = good.clone();
        json[field] = value;
        std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
        // --jobs does not avoid the check (it used to divide by threads_per_run anyway).
        for args in [
            vec!["sweep", "--resume", s(&dir), "--jobs", "1"],
            vec!["sweep", "--resume", s(&dir), "--emit", "slurm"],
            vec!["sweep-task", s(&dir), "0"],
            vec!["collect", s(&dir)],
        ] {
            let o = polymorph(&args);
            let e = stderr(&o);
            assert_eq!(o.status.code(), Some(1), "{field} {args:?}: {e}");
            assert!(
                e.starts_with(&format!("error: {} is damaged: {says}", path.display())),
                "{field} {args:?}: {e}"
            );
            assert!(e.contains("\n  help: "), "{field} {args:?}: {e}");
        }
    }
    assert!(!dir.join("run_0000").exists(), "nothing ran");
    // A replicate past `replicates`.
    let mut json = good.clone();
    json["runs"][1]["replicate"] = 5.into();
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    let o = polymorph(&["collect", s(&dir)]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("`runs` gives run 1 replicate 5, but `replicates` is 1"),
        "{}",
        stderr(&o)
    );
    // The command line has the same bounds, so that a planned sweep always reads back.
    let m = model("colony.pm");
    let other = scratch("damaged-cli");
    for t in ["0", "100000"] {
        let o = polymorph(&[
            "sweep",
            s(&m),
            "--vary",
            "k=1",
            "--threads-per-run",
            t,
            "-o",
            s(&other),
        ]);
        assert_eq!(o.status.code(), Some(2), "{t}: {}", stderr(&o));
        assert!(stderr(&o).contains("--threads-per-run"), "{}", stderr(&o));
    }
    assert!(!other.exists());
}

/// `polymorph sweep colony.pm ARGS -o DIR`: the exit code and standard error.
fn sweep_fails(dir: &Path, args: &[&str]) -> (Option<i32>, String) {
    let m = model("colony.pm");
    let mut all = vec!["sweep", s(&m), "-o", s(dir)];
    all.extend(args);
    let o = polymorph(&all);
    (o.status.code(), stderr(&o))
}

#[test]
fn a_huge_count_is_refused_before_its_values_are_made_and_counts_take_exponents() {
    let dir = scratch("huge");
    for (args, says) in [
        (
            vec!["--vary", "k=0:1:1000000000000"],
            "--vary k=0:1:1000000000000: the COUNT 1000000000000 is more than the 1000000 runs one sweep plans",
        ),
        (
            vec!["--vary", "k=log:1:2:1e300"],
            "the COUNT 1e300 is more than",
        ),
        (
            vec!["--vary", "k=0:1:1000", "--vary", "g=1:2:1e4"],
            "this sweep would be 10000000 runs, more than the 1000000 one sweep plans",
        ),
        (
            vec!["--vary", "k=0:1:1e6", "--replicates", "4294967295"],
            "this sweep would be 4294967295000000 runs",
        ),
        (
            vec!["--vary", "k=0:1:2.5e0"],
            "the COUNT `2.5e0` is not a whole number",
        ),
    ] {
        let (code, e) = sweep_fails(&dir, &args);
        assert_eq!(code, Some(2), "{args:?}: {e}");
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(lines.len(), 2, "{args:?}: {e}");
        assert!(
            lines[0].starts_with("error: ") && lines[0].contains(says),
            "{args:?}: {e}"
        );
        assert!(lines[1].starts_with("  help: "), "{args:?}: {e}");
        assert!(!dir.exists(), "{args:?}: nothing is written");
    }
    // A COUNT in exponent notation that is a whole number is that many values.
    sweep(
        &dir,
        &[
            "--vary",
            "k=0:1:1e1",
            "--vary",
            "g=1:2:2E0",
            "--emit",
            "slurm",
        ],
    );
    let table = std::fs::read_to_string(dir.join("sweep.csv")).unwrap();
    assert_eq!(table.lines().count(), 1 + 20, "{table}");
    assert!(table.lines().any(|l| l.starts_with("19,1,2,")), "{table}");
}

#[test]
fn slurm_options_and_paths_that_the_script_cannot_carry_are_refused_before_anything_is_written() {
    let dir = scratch("inject");
    for (args, says) in [
        (
            vec!["--partition", "short\ntouch /tmp/pwned"],
            "error: --partition short\\ntouch /tmp/pwned: a newline is not allowed in a SLURM partition name",
        ),
        (
            vec!["--account", "a b;c"],
            "error: --account a b;c: a space is not allowed in a SLURM account name",
        ),
        (
            vec!["--account", "a;c"],
            "error: --account a;c: `;` is not allowed in a SLURM account name",
        ),
        (
            vec!["--partition", "short#x"],
            "error: --partition short#x: `#` is not allowed",
        ),
        (vec!["--partition", ""], "error: --partition is empty"),
        (
            vec!["--partition", "a\u{1b}[2J"],
            "the character '\\u{1b}' is not allowed",
        ),
        (
            vec!["--time", "01:00:00\n#SBATCH --x"],
            "error: --time 01:00:00\\n#SBATCH --x: not a SLURM time limit",
        ),
    ] {
        let mut all = vec!["--vary", "k=1,2", "--emit", "slurm"];
        all.extend(&args);
        let (code, e) = sweep_fails(&dir, &all);
        assert_eq!(code, Some(2), "{args:?}: {e}");
        let lines: Vec<&str> = e.lines().collect();
        assert_eq!(
            lines.len(),
            2,
            "{args:?}: one error line and a help line: {e}"
        );
        assert!(lines[0].contains(says), "{args:?}: {e}");
        assert!(lines[1].starts_with("  help: "), "{args:?}: {e}");
        assert!(!dir.exists(), "{args:?}: nothing is written");
    }
    // Folders the #SBATCH lines or the quoted command cannot carry: refused up front too.
    for name in ["with space", "with'quote", "with#hash"] {
        let bad = scratch(name);
        let (code, e) = sweep_fails(&bad, &["--vary", "k=1,2", "--emit", "slurm"]);
        assert_eq!(code, Some(2), "{name}: {e}");
        assert!(
            e.starts_with("error: the sweep folder ") && e.contains("cannot carry"),
            "{name}: {e}"
        );
        assert!(!bad.exists(), "{name}: nothing is written");
    }
    // What SLURM takes passes as it is.
    sweep(
        &dir,
        &[
            "--vary",
            "k=1,2",
            "--emit",
            "slurm",
            "--partition",
            "short,long-2",
            "--account",
            "proj_4.x@site",
        ],
    );
    let script = std::fs::read_to_string(dir.join("sweep.sbatch")).unwrap();
    assert!(
        script.contains("\n#SBATCH --partition=short,long-2\n"),
        "{script}"
    );
    assert!(
        script.contains("\n#SBATCH --account=proj_4.x@site\n"),
        "{script}"
    );
    // A model without a `model` line is named after its file, which may hold anything: the
    // job name keeps to what SLURM takes.
    let folder = scratch("odd-model");
    std::fs::create_dir_all(&folder).unwrap();
    let text = std::fs::read_to_string(model("colony.pm")).unwrap();
    let odd = folder.join("a;b c\nd.pm");
    std::fs::write(&odd, text.replace("model colony\n", "")).unwrap();
    let out = folder.join("out");
    let o = polymorph(&[
        "sweep",
        s(&odd),
        "--vary",
        "k=1,2",
        "--emit",
        "slurm",
        "-o",
        s(&out),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let script = std::fs::read_to_string(out.join("sweep.sbatch")).unwrap();
    assert!(
        script.contains("\n#SBATCH --job-name=pm-a_b_c_d\n"),
        "{script}"
    );
    assert!(
        script
            .lines()
            .all(|l| l.is_empty() || l.starts_with('#') || l.starts_with("exec ")),
        "every line a comment, an #SBATCH line or the command:\n{script}"
    );
}

#[test]
fn collect_reports_a_run_with_a_malformed_summary_as_failed_and_keeps_its_columns_out() {
    let dir = scratch("bad-summary");
    sweep(&dir, &["--vary", "k=1,2,3,4,5", "--emit", "slurm"]);
    let header = "t,cells,vertices,m_total,m_min,m_max,m_mean";
    let good = format!("{header}\n0,4,16,1,0,1,0.5\n0.01,4,16,2,0,1,0.5\n");
    for (id, summary) in [
        (0, good.clone()),
        (1, "garbage\n".to_string()),
        (
            2,
            format!("{header}\n0,4,16,1,0,1,0.5\n0.01,4,16,x,0,1,0.5\n"),
        ),
        (
            3,
            good.replace(header, &format!("{header},extra"))
                .replace(".5\n", ".5,7\n"),
        ),
        (4, format!("{header}\n0,4,16\n")),
    ] {
        let rd = dir.join(format!("run_{id:04}"));
        std::fs::create_dir_all(&rd).unwrap();
        std::fs::write(rd.join("run.json"), "{\"status\": \"finished\"}").unwrap();
        std::fs::write(rd.join("summary.csv"), summary).unwrap();
    }
    let (table, report) = collect(&dir, &[]);
    let t: Vec<&str> = table.lines().collect();
    assert_eq!(
        t[0],
        format!("run_id,k,replicate,seed,status,exit_code,{header}"),
        "no column of a damaged summary: {table}"
    );
    assert!(t[1].contains(",finished,0,0.01,4,16,2,0,1,0.5"), "{table}");
    for row in &t[2..] {
        assert!(
            row.contains(",failed,,") && row.ends_with(",,,,,,,"),
            "{table}"
        );
    }
    let summary = |id: usize| {
        dir.join(format!("run_{id:04}/summary.csv"))
            .display()
            .to_string()
    };
    for (id, says) in [
        (
            1,
            "line 1: `garbage` is not a summary header (`t,cells,vertices,...`)".to_string(),
        ),
        (2, "line 3: `x` (m_total) is not a number".into()),
        (
            3,
            format!("line 1: its columns `{header},extra` are not the other runs' `{header}`"),
        ),
        (4, "line 2: 3 values for the header's 7 columns".into()),
    ] {
        assert!(
            report.contains(&format!(
                "warning: {} {says}; run_{id:04} is reported as failed\n  help: delete ",
                summary(id)
            )),
            "{id}: {report}"
        );
        assert!(
            report.contains(&format!(
                "  run_{id:04} failed (no exit code): its summary.csv {says}"
            )),
            "{id}: {report}"
        );
    }
    let at = |id: usize| report.find(&format!("warning: {}", summary(id))).unwrap();
    assert!(
        at(1) < at(2) && at(2) < at(3) && at(3) < at(4),
        "by run id: {report}"
    );
    assert!(
        report.contains("5 runs: 1 finished, 0 running, 4 failed, 0 missing"),
        "{report}"
    );
    // The frames table has the good run's frames only.
    let (frames, _) = collect(&dir, &["--frames"]);
    assert_eq!(frames.lines().count(), 1 + 2, "{frames}");
}
