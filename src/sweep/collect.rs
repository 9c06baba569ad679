//! `polymorph collect DIR`: one CSV of every run's parameters and state joined with its last
//! `summary.csv` row (with `--frames`, every row). Columns: `run_id`, the varied params,
//! `replicate`, `seed`, `status`, `exit_code`, (`frame`,) then the summary's columns. Every
//! run has a row, in id order; what a run has not written yet is left empty, which pandas and R
//! read as missing. No wall times: the table of a sweep is the same wherever it ran.

use super::Error;
use super::plan::{Manifest, run_dir, run_name};
use super::task::{State, Status, state};
use crate::exit;
use crate::sim::output::number;
use std::path::Path;

pub const TABLE: &str = "collect.csv";
pub const FRAMES_TABLE: &str = "collect_frames.csv";

/// The table, and each run's state in id order.
pub struct Collected {
    pub csv: String,
    pub states: Vec<State>,
}

struct Summary {
    header: Vec<String>,
    rows: Vec<Vec<String>>,
}

fn read_summary(path: &Path) -> Option<Summary> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header = lines.next()?.split(',').map(str::to_string).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    Some(Summary { header, rows })
}

pub fn collect(dir: &Path, frames: bool) -> Result<Collected, Error> {
    let m = Manifest::read(dir)?;
    let states: Vec<State> = (0..m.runs.len()).map(|id| state(dir, id)).collect();
    let summaries: Vec<Option<Summary>> = (0..m.runs.len())
        .map(|id| read_summary(&run_dir(dir, id).join("summary.csv")))
        .collect();
    // Every summary column, in the order they first appear (all runs of one model share
    // them, unless a param changes which effects run).
    let mut columns: Vec<String> = Vec::new();
    for s in summaries.iter().flatten() {
        for h in &s.header {
            if !columns.contains(h) {
                columns.push(h.clone());
            }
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
    Ok(Collected { csv, states })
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
