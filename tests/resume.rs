//! `polymorph run --resume` with a damaged or foreign run folder: a flipped bit, a checkpoint
//! cut short or of another format, intact checkpoints with impossible values, one from another
//! run, and an edited run.json. Each is refused with exit 1 and an `error:` plus `help:`,
//! never a hang, a panic or a silently different run.

mod common;

use common::binary::{bin, stderr};
use common::{root, scratch};
use polymorph::hash::fnv1a64_bits;
use std::path::{Path, PathBuf};
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

fn model(name: &str) -> PathBuf {
    root().join("tests/run_models").join(name)
}

/// `polymorph run ARGS`, killed after 30 s (a hang fails the test instead of blocking it).
fn run(args: &[&str]) -> Output {
    let mut child = bin()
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
    // As a kill at the last frame leaves it: a resume of a `finished` run reads nothing.
    let path = d.join("run.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json["status"] = "running".into();
    std::fs::write(&path, serde_json::to_string_pretty(&json).unwrap()).unwrap();
    d
}

fn resume(dir: &Path) -> Output {
    run(&["--resume", dir.to_str().unwrap(), "--quiet"])
}

/// Refused as invalid input: exit 1, the message, and what to do.
fn assert_refused(o: &Output, says: &str) {
    let e = stderr(o);
    assert_eq!(
        o.status.code(),
        Some(1),
        "wanted a refusal for `{says}`: {e}"
    );
    assert!(e.contains("error: cannot resume"), "{e}");
    assert!(e.contains(says), "wanted `{says}` in: {e}");
    assert!(e.contains("help:"), "{e}");
}

/// Byte offsets in a checkpoint (format 3): fixed values, and the first item of the arrays.
struct Layout {
    length: usize,
    step: usize,
    time: usize,
    frame: usize,
    x: usize,
    y: usize,
    vx: usize,
    rest: usize,
    offsets: usize,
    cell_type: usize,
    next_birth_id: usize,
}

fn layout(b: &[u8]) -> Layout {
    let u = |at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap()) as usize;
    let length = 8;
    let mut at = 16;
    at += 8 + u(at); // name
    at += 8 + u(at); // model hash
    at += 8 + u(at); // request hash
    at += 8; // seed
    let (step, time, frame) = (at, at + 8, at + 16);
    at += 24;
    at += 8 + 8 * u(at); // params
    at += 8 + 8 * u(at); // fired
    let mut arrays = Vec::new();
    for _ in 0..7 {
        arrays.push(at + 8);
        at += 8 + 8 * u(at); // x, y, vx, vy, rest, target_area, birth_time
    }
    let offsets = at + 8;
    at += 8 + 8 * u(at); // offsets
    at += 8 + 8 * u(at); // phase
    let cell_type = at + 8;
    at += 8 + 8 * u(at); // cell_type
    at += 8 + 8 * u(at); // rigid
    at += 8 + 8 * u(at); // birth_id
    Layout {
        length,
        step,
        time,
        frame,
        x: arrays[0],
        y: arrays[1],
        vx: arrays[2],
        rest: arrays[4],
        offsets,
        cell_type,
        next_birth_id: at,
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
/// changed). run.json, the manifest, is rewritten (its timings), and the folder's lock holds
/// the resuming process's id: not compared.
#[test]
fn an_intact_checkpoint_resumes() {
    let d = finished("intact", &[]);
    let before = contents(&d);
    let o = resume(&d);
    let said = format!("{}{}", String::from_utf8_lossy(&o.stdout), stderr(&o));
    assert!(o.status.success(), "{said}");
    // `finished` runs 0.02 at dt = 1e-4 and leaves its checkpoint at the last frame.
    assert!(
        said.contains("resumed from frame 4 (t = 0.02): 0 steps to t = 0.02")
            && said.contains("(200 steps in all)"),
        "{said}"
    );
    let after = contents(&d);
    assert_eq!(
        before.iter().map(|f| &f.0).collect::<Vec<_>>(),
        after.iter().map(|f| &f.0).collect::<Vec<_>>(),
        "the files of the folder changed"
    );
    for ((name, a), (_, b)) in before.iter().zip(&after) {
        // run.json records the resume; `.lock` holds the pid of whoever holds the folder.
        if name
            .file_name()
            .is_some_and(|n| n != "run.json" && n != ".lock")
        {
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
    b[..8].copy_from_slice(b"PMCKPT02");
    std::fs::write(&path, &b).unwrap();
    assert_refused(&resume(&d), "format 02, this PolyMorph reads format 03");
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

/// Writes `values` at their offsets, then the checksum that matches again.
fn edit_many(dir: &Path, f: impl Fn(&[u8], &Layout) -> Vec<(usize, u64)>) {
    let path = dir.join("checkpoint.bin");
    let mut b = std::fs::read(&path).unwrap();
    let edits = f(&b, &layout(&b));
    for (at, value) in edits {
        b[at..at + 8].copy_from_slice(&value.to_le_bytes());
    }
    seal(&mut b);
    std::fs::write(&path, b).unwrap();
}

/// The length in the header and the checksum for the bytes as they are now.
fn seal(b: &mut [u8]) {
    let len = b.len() as u64;
    b[8..16].copy_from_slice(&len.to_le_bytes());
    let n = b.len() - 8;
    let sum = fnv1a64_bits(&b[..n]);
    b[n..].copy_from_slice(&sum.to_le_bytes());
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().unwrap())
}

/// The checkpoint with its tissue replaced by one of no cells (every array empty).
fn without_cells(b: &[u8]) -> Vec<u8> {
    let l = layout(b);
    let tissue = l.x - 8;
    // After next_birth_id: the per-cell columns, then the fields.
    let mut at = l.next_birth_id + 8;
    let columns = u64_at(b, at) as usize;
    at += 8;
    for _ in 0..columns {
        at += 8 + 8 * u64_at(b, at) as usize;
    }
    let mut out = b[..tissue].to_vec();
    for _ in 0..7 {
        out.extend(0u64.to_le_bytes()); // x, y, vx, vy, rest, target_area, birth_time
    }
    out.extend(1u64.to_le_bytes()); // offsets: [0]
    out.extend(0u64.to_le_bytes());
    for _ in 0..4 {
        out.extend(0u64.to_le_bytes()); // phase, cell_type, rigid, birth_id
    }
    out.extend(&b[l.next_birth_id..l.next_birth_id + 8]);
    out.extend((columns as u64).to_le_bytes());
    for _ in 0..columns {
        out.extend(0u64.to_le_bytes());
    }
    out.extend(&b[at..]);
    seal(&mut out);
    out
}

#[test]
fn forged_checkpoints_with_a_valid_checksum_are_refused() {
    let d = finished("forged", &[]);
    let clean = std::fs::read(d.join("checkpoint.bin")).unwrap();
    type Forge = fn(&[u8], &Layout) -> Vec<(usize, u64)>;
    let cases: [(Forge, &str); 4] = [
        (
            |_, l| vec![(l.rest, (-1f64).to_bits())],
            "the rest length of vertex 0 is -1, not a positive number",
        ),
        (
            |_, l| vec![(l.vx, 1e300f64.to_bits())],
            "more than a step may move a vertex",
        ),
        (
            |_, l| vec![(l.next_birth_id, u64::MAX)],
            "next birth id 18446744073709551615",
        ),
        // Vertex 0 of cell 0 swapped with the one half way round: its outline crosses itself.
        (
            |b, l| {
                let (x, y) = (l.x, l.y);
                // Cell 0's vertices are 0 .. offsets[1].
                let half = 8 * (u64_at(b, l.offsets + 8) as usize / 2);
                vec![
                    (x, u64_at(b, x + half)),
                    (x + half, u64_at(b, x)),
                    (y, u64_at(b, y + half)),
                    (y + half, u64_at(b, y)),
                ]
            },
            "cell 0 is not a simple counter-clockwise polygon (edges",
        ),
    ];
    for (forge, says) in cases {
        std::fs::write(d.join("checkpoint.bin"), &clean).unwrap();
        edit_many(&d, forge);
        assert_refused(&resume(&d), says);
    }
    std::fs::write(d.join("checkpoint.bin"), without_cells(&clean)).unwrap();
    assert_refused(&resume(&d), "0 cells and next birth id");
}

#[test]
fn a_checkpoint_at_frame_0_must_be_the_models_start() {
    // nan.pm stops at step 26, before frame 1 of 2: its checkpoint is frame 0's.
    let d = scratch("frame0");
    let m = model("nan.pm");
    let o = run(&[
        m.to_str().unwrap(),
        "-o",
        d.to_str().unwrap(),
        "--quiet",
        "--frames",
        "2",
    ]);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    // As written: accepted, and the run stops where it stopped.
    let o = resume(&d);
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("step 26"), "{}", stderr(&o));
    // A vertex moved a little: no longer the start.
    edit_many(&d, |b, l| {
        vec![(l.x, (f64::from_bits(u64_at(b, l.x)) + 1e-3).to_bits())]
    });
    assert_refused(&resume(&d), "frame 0 is not the model's starting state");
}

#[test]
fn a_checkpoint_that_is_not_a_regular_file_is_refused_at_once() {
    let d = finished("fifo", &[]);
    let path = d.join("checkpoint.bin");
    // A FIFO would block the read for ever.
    std::fs::remove_file(&path).unwrap();
    let made = std::process::Command::new("mkfifo")
        .arg(&path)
        .status()
        .unwrap();
    assert!(made.success());
    assert_refused(&resume(&d), "is not a regular file");
    // A link to a device that never ends.
    std::fs::remove_file(&path).unwrap();
    std::os::unix::fs::symlink("/dev/zero", &path).unwrap();
    assert_refused(&resume(&d), "is not a regular file");
}

#[test]
fn a_checkpoint_whose_header_promises_more_than_memory_is_refused() {
    let d = finished("huge", &[]);
    edit_many(&d, |_, l| vec![(l.length, 1 << 60)]);
    // The edit's seal wrote the true length back: put the promise in after it.
    let path = d.join("checkpoint.bin");
    let mut b = std::fs::read(&path).unwrap();
    b[8..16].copy_from_slice(&(1u64 << 60).to_le_bytes());
    std::fs::write(&path, &b).unwrap();
    assert_refused(&resume(&d), "says it holds 1048576.0 TiB, more than the");
    // One that only disagrees with the file's size is damaged.
    let longer = (b.len() + 8) as u64;
    b[8..16].copy_from_slice(&longer.to_le_bytes());
    std::fs::write(&path, &b).unwrap();
    assert_refused(&resume(&d), "is damaged (its header gives its length as");
}

#[test]
fn a_run_json_whose_model_path_was_edited_is_refused() {
    let d = finished("path", &[]);
    // The same text elsewhere: only the path differs.
    let copy = scratch("path-copy.pm");
    std::fs::copy(model("coupled.pm"), &copy).unwrap();
    let path = d.join("run.json");
    let mut json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    json["request"]["model_path"] = copy.to_str().unwrap().into();
    std::fs::write(&path, serde_json::to_string(&json).unwrap()).unwrap();
    assert_refused(&resume(&d), "it was written for a request with hash");
}
