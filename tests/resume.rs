//! `polymorph run --resume` with a damaged or foreign run folder: a flipped bit, a checkpoint
//! cut short or of another format, intact checkpoints with impossible values, one from another
//! run, and an edited run.json. Each is refused with exit 1 and an `error:` plus `help:`,
//! never a hang, a panic or a silently different run.

use polymorph::hash::fnv1a64_bits;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn model(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/run_models")
        .join(name)
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pm-resume-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// `polymorph run ARGS`, killed after 30 s (a hang fails the test instead of blocking it).
fn run(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_polymorph"))
        .arg("run")
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("the binary runs");
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(30) {
            child.kill().unwrap();
            child.wait().unwrap();
            panic!("polymorph run {args:?} hangs");
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    child.wait_with_output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A finished short run of `coupled.pm` in a fresh folder (its checkpoint at the last frame).
fn finished(name: &str, extra: &[&str]) -> PathBuf {
    finished_from(&model("coupled.pm"), name, extra)
}

fn finished_from(model: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let d = scratch(name);
    let mut args = vec![
        model.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
        "--end",
        "0.02",
        "--frames",
        "4",
    ];
    args.extend_from_slice(extra);
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    d
}

fn resume(dir: &Path) -> Output {
    run(&["--resume", dir.to_str().unwrap(), "--quiet"])
}

/// Refused as invalid input: exit 1, the message, and what to do.
fn assert_refused(o: &Output, says: &str) {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(1), "{e}");
    assert!(e.contains("error: cannot resume"), "{e}");
    assert!(e.contains(says), "wanted `{says}` in: {e}");
    assert!(e.contains("help:"), "{e}");
}

/// Byte offsets in a checkpoint (format 2): fixed values, and the first item of the arrays.
struct Layout {
    step: usize,
    time: usize,
    frame: usize,
    x: usize,
    cell_type: usize,
}

fn layout(b: &[u8]) -> Layout {
    let u = |at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    let mut at = 8;
    at += 8 + u(at); // name
    at += 8 + u(at); // model hash
    at += 8; // seed
    let (step, time, frame) = (at, at + 8, at + 16);
    at += 24;
    at += 8 + 8 * u(at); // params
    at += 8 + 8 * u(at); // fired
    let x = at + 8;
    for _ in 0..7 {
        at += 8 + 8 * u(at); // x, y, vx, vy, rest, target_area, birth_time
    }
    at += 8 + 8 * u(at); // offsets
    at += 8 + 8 * u(at); // phase
    Layout {
        step,
        time,
        frame,
        x,
        cell_type: at + 8,
    }
}

/// Writes `value` at `at` and a checksum that matches again: an intact file with a bad value.
fn edit(dir: &Path, f: impl Fn(&Layout) -> (usize, u64)) {
    let path = dir.join("checkpoint.bin");
    let mut b = std::fs::read(&path).unwrap();
    let (at, value) = f(&layout(&b));
    b[at..at + 8].copy_from_slice(&value.to_le_bytes());
    let n = b.len() - 8;
    let sum = fnv1a64_bits(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
    std::fs::write(&path, b).unwrap();
}

/// Every file of `dir` (names and bytes, sorted by name).
fn contents(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut v: Vec<(PathBuf, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .map(|p| {
            let b = std::fs::read(&p).unwrap();
            (p, b)
        })
        .collect();
    v.sort();
    v
}

/// Resuming a run that has finished has nothing left to run: it succeeds, reports the run's
/// end, and leaves every output as it was (no frame, summary row, checkpoint or final tissue
/// changed). run.json, the manifest, is rewritten (its timings): not compared.
#[test]
fn an_intact_checkpoint_resumes() {
    let d = finished("intact", &[]);
    let before = contents(&d);
    let o = resume(&d);
    let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{said}");
    // `finished` runs 0.02 at dt = 1e-4.
    assert!(said.contains("200 steps to t = 0.02"), "{said}");
    let after = contents(&d);
    assert_eq!(
        before.iter().map(|f| &f.0).collect::<Vec<_>>(),
        after.iter().map(|f| &f.0).collect::<Vec<_>>(),
        "the files of the folder changed"
    );
    for ((name, a), (_, b)) in before.iter().zip(&after) {
        if name.file_name().is_some_and(|n| n != "run.json") {
            assert!(a == b, "{} was rewritten", name.display());
        }
    }
}

#[test]
fn a_flipped_bit_in_the_checkpoint_is_refused_as_damaged() {
    let d = finished("bitflip", &[]);
    let path = d.join("checkpoint.bin");
    let mut b = std::fs::read(&path).unwrap();
    let at = layout(&b).x + 3; // a vertex coordinate: a different state, still well-formed
    b[at] ^= 0x40;
    std::fs::write(&path, b).unwrap();
    assert_refused(&resume(&d), "checkpoint.bin is damaged (checksum");
}

#[test]
fn a_checkpoint_cut_short_is_refused_as_damaged() {
    let d = finished("short", &[]);
    let path = d.join("checkpoint.bin");
    let b = std::fs::read(&path).unwrap();
    std::fs::write(&path, &b[..b.len() / 2]).unwrap();
    assert_refused(&resume(&d), "is damaged");
}

#[test]
fn a_checkpoint_of_another_format_is_refused_with_its_version() {
    let d = finished("format", &[]);
    let path = d.join("checkpoint.bin");
    let mut b = std::fs::read(&path).unwrap();
    b[..8].copy_from_slice(b"PMCKPT01");
    std::fs::write(&path, &b).unwrap();
    assert_refused(&resume(&d), "format 01");
    std::fs::write(&path, b"not a checkpoint at all").unwrap();
    assert_refused(&resume(&d), "not a PolyMorph checkpoint");
}

#[test]
fn impossible_values_in_an_intact_checkpoint_are_refused() {
    let d = finished("values", &[]);
    let clean = std::fs::read(d.join("checkpoint.bin")).unwrap();
    type Edit = fn(&Layout) -> (usize, u64);
    let cases: [(Edit, &str); 6] = [
        // frame + 2 wrapped: the resume looped over 2^64 frames.
        (|l| (l.frame, u64::MAX), "frame 18446744073709551615"),
        (|l| (l.step, u64::MAX), "step 18446744073709551615"),
        (|l| (l.step, 100), "step 100 at frame 4"),
        (|l| (l.time, f64::NAN.to_bits()), "time NaN"),
        (|l| (l.x, 1e6f64.to_bits()), "far outside the domain"),
        (|l| (l.cell_type, 99), "the type of cell 0 is 99"),
    ];
    for (f, says) in cases {
        std::fs::write(d.join("checkpoint.bin"), &clean).unwrap();
        edit(&d, f);
        assert_refused(&resume(&d), says);
    }
}

#[test]
fn a_checkpoint_of_another_model_text_or_seed_is_refused() {
    let d = finished("own", &[]);
    // Same model name, another reaction: only the model hash tells them apart.
    let text = std::fs::read_to_string(model("coupled.pm")).unwrap();
    let changed = text.replace("-0.2 * b", "-0.3 * b");
    assert_ne!(text, changed);
    let other_pm = scratch("other.pm");
    std::fs::write(&other_pm, changed).unwrap();
    let other = finished_from(&other_pm, "other", &[]);
    std::fs::copy(other.join("checkpoint.bin"), d.join("checkpoint.bin")).unwrap();
    assert_refused(
        &resume(&d),
        "belongs to another run (its model text has hash",
    );

    let seeded = finished("seed2", &["--seed", "2"]);
    std::fs::copy(seeded.join("checkpoint.bin"), d.join("checkpoint.bin")).unwrap();
    assert_refused(&resume(&d), "belongs to another run (seed 2");
}

#[test]
fn an_edited_model_text_in_run_json_is_refused() {
    let d = finished("runjson", &[]);
    let path = d.join("run.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let text = json["request"]["model_text"].as_str().unwrap().to_string();
    let changed = text.replace("-0.2 * b", "-50 * b");
    assert_ne!(text, changed);
    json["request"]["model_text"] = changed.into();
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    assert_refused(&resume(&d), "run.json is damaged: its model text has hash");
}

#[test]
fn a_summary_with_fewer_rows_than_the_checkpoint_is_invalid_input() {
    let d = finished("summary", &[]);
    let path = d.join("summary.csv");
    let text = std::fs::read_to_string(&path).unwrap();
    std::fs::write(&path, text.lines().next().unwrap()).unwrap();
    assert_refused(&resume(&d), "fewer rows");
}
