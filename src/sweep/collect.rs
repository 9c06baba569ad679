//! `polymorph collect DIR`: one CSV of every run's parameters and state joined with its last
//! `summary.csv` row (with `--frames`, every row). Columns: `run_id`, the varied params,
//! `replicate`, `seed`, `status`, `exit_code`, (`frame`,) then the summary's columns. Every
//! run has a row, in id order; what a run has not written yet is left empty, which pandas and R
//! read as missing. No wall times: the table of a sweep is the same wherever it ran.

use super::error::Error;
use super::plan::{Manifest, run_dir, run_name};
use super::task::{State, Status, state};
use crate::exit;
use crate::sim::output::number;
use std::path::Path;

pub const TABLE: &str = "collect.csv";
pub const FRAMES_TABLE: &str = "collect_frames.csv";

/// The table, each run's state in id order, and a warning per run whose `summary.csv` does
/// not read back (that run is reported as failed).
pub struct Collected {
    pub csv: String,
    pub states: Vec<State>,
    pub warnings: Vec<String>,
}

struct Summary {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

/// What is wrong with a `summary.csv`: the line (1 is the header) and what.
struct Damage {
    line: usize,
    what: String,
}

/// The first columns of every `summary.csv` (src/sim/output.rs writes them).
const FIRST_COLUMNS: [&str; 3] = ["t", "cells", "vertices"];

/// Reads a run's `summary.csv`: `Ok(None)` if it has none yet, `Err` if it does not read back
/// as the table a run writes (a header of names, then rows of as many numbers).
fn read_summary(path: &Path) -> Result<Option<Summary>, Damage> {
    let damage = |line: usize, what: String| Damage { line, what };
    let text = match std::fs::read_to_string(path) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(damage(0, format!("cannot be read: {e}"))),
    };
    let mut lines = text.lines().enumerate().map(|(i, l)| (i + 1, l));
    let Some((_, first)) = lines.next() else {
        return Err(damage(1, "is empty: it has no header".into()));
    };
    let header: Vec<String> = first.split(',').map(str::to_string).collect();
    let named =
        |h: &String| !h.is_empty() && h.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_');
    if !header.starts_with(&FIRST_COLUMNS.map(String::from)) || !header.iter().all(named) {
        return Err(damage(
            1,
            format!(
                "`{}` is not a summary header (`{},...`)",
                first.escape_debug(),
                FIRST_COLUMNS.join(",")
            ),
        ));
    }
    if let Some(h) = header
        .iter()
        .enumerate()
        .find_map(|(i, h)| header[..i].contains(h).then_some(h))
    {
        return Err(damage(1, format!("the header names `{h}` twice")));
    }
    let mut rows = Vec::new();
    for (n, l) in lines {
        if l.is_empty() {
            continue;
        }
        let row: Vec<String> = l.split(',').map(str::to_string).collect();
        if row.len() != header.len() {
            return Err(damage(
                n,
                format!(
                    "{} values for the header's {} columns",
                    row.len(),
                    header.len()
                ),
            ));
        }
        if let Some((h, v)) = header
            .iter()
            .zip(&row)
            .find(|(_, v)| v.parse::<f64>().is_err())
        {
            return Err(damage(
                n,
                format!("`{}` ({h}) is not a number", v.escape_debug()),
            ));
        }
        rows.push(row);
    }
    Ok(Some(Summary { header, rows }))
}

pub fn collect(dir: &Path, frames: bool) -> Result<Collected, Error> {
    let m = Manifest::read(dir)?;
    let mut states: Vec<State> = (0..m.runs.len()).map(|id| state(dir, id)).collect();
    let mut warnings = Vec::new();
    let mut damaged = |id: usize, states: &mut Vec<State>, at: String, what: &str| {
        let path = run_dir(dir, id).join("summary.csv");
        warnings.push((id, format!(
            "warning: {}{at} {what}; {} is reported as failed\n  help: delete {} and `polymorph sweep --resume {}` runs it again",
            path.display(),
            run_name(id),
            run_dir(dir, id).display(),
            dir.display()
        )));
        // A run that failed keeps its exit code; a finished one has none to show.
        let exit_code = match &states[id] {
            State::Failed { exit_code, .. } => *exit_code,
            _ => None,
        };
        states[id] = State::Failed {
            exit_code,
            reason: format!("its summary.csv{at} {what}"),
        };
    };
    let mut summaries: Vec<Option<Summary>> = Vec::with_capacity(m.runs.len());
    for id in 0..m.runs.len() {
        match read_summary(&run_dir(dir, id).join("summary.csv")) {
            Ok(s) => summaries.push(s),
            Err(d) => {
                let at = if d.line == 0 {
                    String::new()
                } else {
                    format!(" line {}:", d.line)
                };
                damaged(id, &mut states, at, &d.what);
                summaries.push(None);
            }
        }
    }
    // All runs of one sweep write the same columns (they depend on the model's species, cell
    // types and tissue, not on params): a summary with others is not this sweep's. The
    // columns are those most summaries have, the earliest run's on a tie.
    let mut headers: Vec<(&Vec<String>, usize)> = Vec::new();
    for s in summaries.iter().flatten() {
        match headers.iter_mut().find(|(h, _)| **h == s.header) {
            Some((_, n)) => *n += 1,
            None => headers.push((&s.header, 1)),
        }
    }
    let columns: Vec<String> = headers
        .iter()
        .rev()
        .max_by_key(|(_, n)| *n)
        .map(|(h, _)| (*h).clone())
        .unwrap_or_default();
    for (id, summary) in summaries.iter_mut().enumerate() {
        if let Some(s) = summary.as_ref().filter(|s| s.header != columns) {
            let what = format!(
                "its columns `{}` are not the other runs' `{}`",
                s.header.join(","),
                columns.join(",")
            );
            damaged(id, &mut states, " line 1:".into(), &what);
            *summary = None;
        }
    }
    let mut csv = String::from("run_id");
    for v in &m.vary {
        csv.push(',');
        csv.push_str(&v.name);
    }
    csv.push_str(",replicate,seed,status,exit_code");
    if frames {
        csv.push_str(",frame");
    }
    for c in &columns {
        csv.push(',');
        csv.push_str(c);
    }
    csv.push('\n');
    for (run, (st, summary)) in m.runs.iter().zip(states.iter().zip(&summaries)) {
        let mut head = run.id.to_string();
        for x in &run.values {
            head.push(',');
            head.push_str(&number(*x));
        }
        let code = match st {
            State::Finished => Some(0),
            State::Failed { exit_code, .. } => *exit_code,
            _ => None,
        };
        head.push_str(&format!(
            ",{},{},{},{}",
            run.replicate,
            run.seed,
            st.name(),
            code.map(|c| c.to_string()).unwrap_or_default()
        ));
        let cells = |row: &[String], s: &Summary| -> String {
            columns
                .iter()
                .map(|c| {
                    s.header
                        .iter()
                        .position(|h| h == c)
                        .and_then(|i| row.get(i))
                        .cloned()
                        .unwrap_or_default()
                })
                .collect::<Vec<_>>()
                .join(",")
        };
        let sep = if columns.is_empty() { "" } else { "," };
        match summary {
            Some(s) if frames => {
                for (k, row) in s.rows.iter().enumerate() {
                    csv.push_str(&format!("{head},{k}{sep}{}\n", cells(row, s)));
                }
            }
            Some(s) if !s.rows.is_empty() => {
                let last = s.rows.last().expect("a row");
                csv.push_str(&format!("{head}{sep}{}\n", cells(last, s)));
            }
            // Frames of a run that wrote none: no rows. The final table: a row of its own.
            _ if frames => {}
            _ => {
                csv.push_str(&head);
                csv.push_str(&",".repeat(columns.len()));
                csv.push('\n');
            }
        }
    }
    // By run id: header mismatches are found after the parse failures.
    warnings.sort_by_key(|(id, _)| *id);
    Ok(Collected {
        csv,
        states,
        warnings: warnings.into_iter().map(|(_, w)| w).collect(),
    })
}

/// `12 runs: 10 finished, 1 running, 1 failed, 0 missing`, then one line per failed run.
pub fn progress(dir: &Path, states: &[State]) -> String {
    let count = |name: &str| states.iter().filter(|s| s.name() == name).count();
    let mut line = format!(
        "{} runs: {} finished, {} running, {} failed, {} missing",
        states.len(),
        count("finished"),
        count("running"),
        count("failed"),
        count("missing")
    );
    let stopped = count("stopped");
    if stopped > 0 {
        line.push_str(&format!(
            ", {stopped} stopped (`polymorph sweep --resume {}` continues them)",
            dir.display()
        ));
    }
    for (id, s) in states.iter().enumerate() {
        if let State::Failed { exit_code, reason } = s {
            let code = exit_code.map_or("no exit code".into(), |c| format!("exit {c}"));
            let host = Status::read(&run_dir(dir, id))
                .map(|t| format!(" on {}", t.host))
                .unwrap_or_default();
            line.push_str(&format!(
                "\n  {} failed ({code}{host}): {reason}",
                run_name(id)
            ));
        }
    }
    line
}

/// Writes the table to `out` (`-` for standard output), atomically.
pub fn write(out: &Path, csv: &str) -> Result<(), Error> {
    if out == Path::new("-") {
        use std::io::Write;
        let mut so = std::io::stdout().lock();
        return so
            .write_all(csv.as_bytes())
            .and_then(|_| so.flush())
            .map_err(|e| Error::new(exit::IO, format!("cannot write the table: {e}")));
    }
    crate::sim::output::write_atomically(out, csv.as_bytes())
        .map_err(|e| Error::new(exit::IO, format!("cannot write {}: {e}", out.display())))
}
