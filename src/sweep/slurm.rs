//! `--emit slurm`: `DIR/sweep.sbatch`, a SLURM job array with one task per run; each task is
//! `polymorph sweep-task DIR $SLURM_ARRAY_TASK_ID`, so a task that SLURM requeues or that is
//! submitted again skips its finished run and resumes a stopped one.

use super::error::Error;
use super::plan::{LOGS, Manifest};
use crate::exit;
use std::path::Path;

pub const SCRIPT: &str = "sweep.sbatch";

/// SLURM's default `MaxArraySize`: array ids go up to one less.
const DEFAULT_MAX_ARRAY_SIZE: usize = 1001;

/// The limits and placement of every array task.
#[derive(Debug, Clone)]
pub struct Options {
    /// `--time`, e.g. `01:00:00`.
    pub time: String,
    /// `--mem`, e.g. `2G`.
    pub mem: String,
    pub partition: Option<String>,
    pub account: Option<String>,
    /// `%N` of `--array`: at most this many tasks at a time.
    pub max_running: Option<usize>,
    /// Threads of each run (`--cpus-per-task`).
    pub threads: usize,
}

/// Checks a SLURM time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or `D-HH:MM:SS`.
pub fn check_time(t: &str) -> Result<(), Error> {
    let bad = || {
        Error::new(
            exit::USAGE,
            format!("--time {}: not a SLURM time limit", t.escape_debug()),
        )
        .help("write MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS, e.g. --time 02:30:00")
    };
    let digits = |s: &str| !s.is_empty() && s.len() <= 4 && s.bytes().all(|b| b.is_ascii_digit());
    let (days, rest) = match t.split_once('-') {
        Some((d, r)) => (Some(d), r),
        None => (None, t),
    };
    if days.is_some_and(|d| !digits(d)) {
        return Err(bad());
    }
    let parts: Vec<&str> = rest.split(':').collect();
    if parts.len() <= 3 && parts.iter().all(|p| digits(p)) {
        Ok(())
    } else {
        Err(bad())
    }
}

/// Checks a SLURM memory size: a whole number with an optional unit K, M, G or T.
pub fn check_mem(m: &str) -> Result<(), Error> {
    let digits = m.trim_end_matches(['K', 'M', 'G', 'T', 'k', 'm', 'g', 't']);
    let unit = m.len() - digits.len();
    if digits.is_empty() || unit > 1 || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return Err(Error::new(
            exit::USAGE,
            format!("--mem {}: not a SLURM memory size", m.escape_debug()),
        )
        .help("write a whole number with K, M, G or T, e.g. --mem 2G (megabytes without a unit)"));
    }
    Ok(())
}

/// Checks a value that goes into an `#SBATCH` line as it is: a newline would end the line
/// (and start a shell command), whitespace or `#` would end the value, so only letters,
/// digits, `_ - .` and `extra` pass.
fn check_name(option: &str, noun: &str, value: &str, extra: &str, help: &str) -> Result<(), Error> {
    let shown = value.escape_debug();
    if value.is_empty() {
        return Err(Error::new(exit::USAGE, format!("{option} is empty")).help(help.to_string()));
    }
    if let Some(c) = value
        .chars()
        .find(|&c| !(c.is_ascii_alphanumeric() || "_-.".contains(c) || extra.contains(c)))
    {
        let what = match c {
            '\n' => "a newline".to_string(),
            ' ' => "a space".to_string(),
            c if c.is_whitespace() || c.is_control() => format!("the character {c:?}"),
            c => format!("`{c}`"),
        };
        return Err(Error::new(
            exit::USAGE,
            format!("{option} {shown}: {what} is not allowed in a SLURM {noun}"),
        )
        .help(help.to_string()));
    }
    Ok(())
}

/// Checks `--partition`: SLURM partition names, several separated by `,`.
pub fn check_partition(p: &str) -> Result<(), Error> {
    check_name(
        "--partition",
        "partition name",
        p,
        ",",
        "a partition name is letters, digits, `_`, `-` and `.`; several are separated by `,`, e.g. --partition short,long",
    )
}

/// Checks `--account`: a SLURM account name.
pub fn check_account(a: &str) -> Result<(), Error> {
    check_name(
        "--account",
        "account name",
        a,
        "@",
        "an account name is letters, digits, `_`, `-`, `.` and `@`, e.g. --account proj_42",
    )
}

/// Checks every option that goes into the script as the user wrote it.
pub fn check_options(opts: &Options) -> Result<(), Error> {
    check_time(&opts.time)?;
    check_mem(&opts.mem)?;
    if let Some(p) = &opts.partition {
        check_partition(p)?;
    }
    if let Some(a) = &opts.account {
        check_account(a)?;
    }
    Ok(())
}

/// `pm-NAME`, with anything but letters, digits, `_ - .` made `_`: the model's name may be a
/// file name (a model without a `model` line), which may hold anything.
fn job_name(model: &str) -> String {
    let name: String = model
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "_-.".contains(c) {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("pm-{name}")
}

/// `0-3,7,9-11`: SLURM's `--array` list of `ids` (sorted).
pub fn array_list(ids: &[usize]) -> String {
    let mut parts = Vec::new();
    let mut i = 0;
    while i < ids.len() {
        let mut j = i;
        while j + 1 < ids.len() && ids[j + 1] == ids[j] + 1 {
            j += 1;
        }
        parts.push(if j == i {
            ids[i].to_string()
        } else {
            format!("{}-{}", ids[i], ids[j])
        });
        i = j + 1;
    }
    parts.join(",")
}

/// A path that `#SBATCH` lines and the shell take as it is: sbatch reads `#` as the start of
/// a comment, `%` as a pattern and `\` and quotes as escapes, and the script puts the path
/// in single quotes.
pub fn plain_path(p: &Path, what: &str) -> Result<String, Error> {
    let s = p.to_str().ok_or_else(|| {
        Error::new(
            exit::USAGE,
            format!("{what} {} is not valid UTF-8", p.display()),
        )
    })?;
    if let Some(c) = s
        .chars()
        .find(|c| c.is_whitespace() || c.is_control() || "%'\"\\$`#".contains(*c))
    {
        return Err(Error::new(
            exit::USAGE,
            format!(
                "{what} {} holds {c:?}, which SLURM's #SBATCH lines cannot carry",
                s.escape_debug()
            ),
        )
        .help("use a folder whose path has no spaces, quotes, `#`, `%`, `$` or backslashes"));
    }
    Ok(s.to_string())
}

/// The script's text. `dir` and `exe` are absolute: the tasks run wherever SLURM starts them.
pub fn script(
    dir: &Path,
    exe: &Path,
    manifest: &Manifest,
    ids: &[usize],
    opts: &Options,
) -> Result<String, Error> {
    check_options(opts)?;
    let d = plain_path(dir, "the sweep folder")?;
    let x = plain_path(exe, "the polymorph binary")?;
    let job = job_name(&manifest.model.name);
    let name = &job[3..];
    let mut array = array_list(ids);
    if let Some(n) = opts.max_running {
        array.push_str(&format!("%{n}"));
    }
    let mut s = String::new();
    s.push_str("#!/bin/bash\n");
    let total = manifest.runs.len();
    if ids.len() == total {
        s.push_str(&format!(
            "# The PolyMorph sweep of `{name}` in {d}: {total} runs, one array task each.\n"
        ));
    } else {
        s.push_str(&format!(
            "# The PolyMorph sweep of `{name}` in {d}: {total} runs; a task for each of the {} not finished.\n",
            ids.len()
        ));
    }
    s.push_str(
        "# Each task is `polymorph sweep-task DIR ID`: a finished run is skipped and a stopped\n",
    );
    s.push_str(
        "# one resumes from its checkpoint, so submitting this again finishes what is left.\n",
    );
    s.push_str(&format!(
        "# Submit: sbatch {d}/{SCRIPT}   Then: polymorph collect {d}\n"
    ));
    s.push_str(&format!("#SBATCH --job-name={job}\n"));
    s.push_str(&format!("#SBATCH --array={array}\n"));
    s.push_str("#SBATCH --ntasks=1\n");
    s.push_str(&format!("#SBATCH --cpus-per-task={}\n", opts.threads));
    s.push_str(&format!("#SBATCH --time={}\n", opts.time));
    s.push_str(&format!("#SBATCH --mem={}\n", opts.mem));
    if let Some(p) = &opts.partition {
        s.push_str(&format!("#SBATCH --partition={p}\n"));
    }
    if let Some(a) = &opts.account {
        s.push_str(&format!("#SBATCH --account={a}\n"));
    }
    // The run's log, as a local sweep names it; appended, so a resubmitted task keeps the log
    // of its earlier attempt.
    s.push_str(&format!("#SBATCH --output={d}/{LOGS}/run_%4a.log\n"));
    s.push_str("#SBATCH --open-mode=append\n");
    s.push('\n');
    // The sweep's threads per run, unless a resume asked for others.
    let threads = if opts.threads == manifest.threads_per_run {
        String::new()
    } else {
        format!(" --threads {}", opts.threads)
    };
    s.push_str(&format!(
        "exec '{x}' sweep-task '{d}' \"$SLURM_ARRAY_TASK_ID\"{threads}\n"
    ));
    Ok(s)
}

/// A warning when the array ids go past SLURM's default `MaxArraySize`.
pub fn array_size_warning(ids: &[usize]) -> Option<String> {
    let top = *ids.iter().max()?;
    (top >= DEFAULT_MAX_ARRAY_SIZE).then(|| {
        format!(
            "warning: array ids go up to {top}; SLURM's default MaxArraySize takes ids up to {}\n  help: ask for a larger MaxArraySize in slurm.conf, or submit parts with `sbatch --array=0-999 ...`",
            DEFAULT_MAX_ARRAY_SIZE - 1
        )
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_lists_compress_runs_of_ids() {
        assert_eq!(array_list(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_list(&[0, 2, 3, 4, 7, 9, 10]), "0,2-4,7,9-10");
        assert_eq!(array_list(&[5]), "5");
    }

    #[test]
    fn time_and_memory_limits_are_checked() {
        for t in ["30", "30:00", "01:00:00", "2-00", "2-12:00", "1-00:00:00"] {
            assert!(check_time(t).is_ok(), "{t}");
        }
        for t in ["", "1h", "1:2:3:4", "-1", "a-01"] {
            assert!(check_time(t).is_err(), "{t}");
        }
        for m in ["2G", "512M", "4000", "1t"] {
            assert!(check_mem(m).is_ok(), "{m}");
        }
        for m in ["", "G", "2GB", "1.5G", "-2G"] {
            assert!(check_mem(m).is_err(), "{m}");
        }
    }
}
