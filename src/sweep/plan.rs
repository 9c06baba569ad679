//! The plan of a sweep: which runs, with which values and seeds, kept in `DIR/sweep.json`
//! (written first, so that everything after it reads the same plan) and listed in
//! `DIR/sweep.csv`.
//!
//! Runs are numbered from 0 in the order of the Cartesian product, the first `--vary` outermost
//! and the replicates innermost: with `--vary a=1,2 --vary b=3,4 --replicates 2`, run 0 is
//! (a=1, b=3, replicate 0), run 1 (a=1, b=3, replicate 1), run 2 (a=1, b=4, replicate 0), ...

use super::error::Error;
use super::spec::{MAX_RUNS, Vary};
use crate::exit;
use crate::hash::fnv1a64;
use crate::ir::model::ModelIr;
use crate::sim::output::{number, write_atomically};
use crate::sim::run::Request;
use std::path::{Path, PathBuf};

pub const MANIFEST: &str = "sweep.json";
pub const TABLE: &str = "sweep.csv";
pub const LOGS: &str = "logs";
/// Names `sweep.json` with this layout; a later layout gets another.
pub const FORMAT: &str = "polymorph-sweep/1";

/// What the command line asks for, besides the model.
#[derive(Debug, Clone)]
pub struct Settings {
    pub vary: Vec<Vary>,
    /// `--set` values every run shares.
    pub set: Vec<(String, f64)>,
    pub replicates: u32,
    pub seed: u64,
    pub end: Option<f64>,
    pub frames: Option<u64>,
    pub jit: bool,
    pub threads_per_run: usize,
}

/// `sweep.json`: the whole plan, runs included, so that a later PolyMorph resumes it exactly.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    pub format: String,
    pub polymorph: String,
    /// The command line that planned the sweep.
    pub command: Vec<String>,
    pub model: ModelCopy,
    pub vary: Vec<Vary>,
    pub set: Vec<(String, f64)>,
    pub replicates: u32,
    pub seed: u64,
    pub end: Option<f64>,
    pub frames: Option<u64>,
    pub jit: bool,
    pub threads_per_run: usize,
    pub runs: Vec<Run>,
}

/// The model as it was when the sweep was planned: every run uses this text, so an edit to
/// the file during a sweep changes nothing. The path stays the original one, for the tissue
/// files the model loads next to it.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelCopy {
    pub name: String,
    pub path: PathBuf,
    pub hash: String,
    pub text: String,
}

#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Run {
    pub id: usize,
    /// One value per `--vary`, in their order.
    pub values: Vec<f64>,
    pub replicate: u32,
    pub seed: u64,
}

/// The seed of run `id`: the (id + 1)-th output of SplitMix64 started at the sweep seed, cut to
/// 53 bits so that R, spreadsheets and every other reader of `sweep.csv` that holds numbers as
/// doubles reads it exactly.
pub fn run_seed(sweep_seed: u64, id: usize) -> u64 {
    let mut z = sweep_seed.wrapping_add(
        (id as u64)
            .wrapping_add(1)
            .wrapping_mul(0x9e37_79b9_7f4a_7c15),
    );
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    (z ^ (z >> 31)) >> 11
}

/// The folder of run `id`.
pub fn run_dir(dir: &Path, id: usize) -> PathBuf {
    dir.join(run_name(id))
}

pub fn run_name(id: usize) -> String {
    format!("run_{id:04}")
}

/// The most threads one run of a sweep asks for: more than any machine's cores, and a typo
/// (or a damaged `sweep.json`) rather than a plan.
pub const MAX_THREADS_PER_RUN: usize = 4096;

/// Refuses a sweep of more than [`MAX_RUNS`] runs; overflow-safe, so it may be called after
/// each `--vary` is read, before the next one's values are made.
pub fn check_size(vary: &[Vary], replicates: u32) -> Result<(), Error> {
    let total = vary.iter().try_fold(replicates as u128, |n, v| {
        n.checked_mul(v.values.len() as u128)
    });
    if total.is_some_and(|t| t <= MAX_RUNS as u128) {
        return Ok(());
    }
    let total = total.map_or(format!("more than {}", u128::MAX), |t| t.to_string());
    Err(Error::new(
        exit::USAGE,
        format!("this sweep would be {total} runs, more than the {MAX_RUNS} one sweep plans"),
    )
    .help("fewer values per --vary, fewer --replicates, or several sweeps"))
}

impl Manifest {
    /// Plans the sweep of the model at `path` (text `text`, checked as `ir` with the `--set`
    /// values): the names are checked against the model's params, not yet the values.
    pub fn plan(
        path: &Path,
        text: &str,
        ir: &ModelIr,
        settings: &Settings,
        command: Vec<String>,
    ) -> Result<Manifest, Error> {
        let known: Vec<&str> = ir.params.iter().map(|p| p.name.as_str()).collect();
        for (i, v) in settings.vary.iter().enumerate() {
            if !known.contains(&v.name.as_str()) {
                return Err(unknown_param(&v.name, &v.spec, &ir.name, &known));
            }
            if settings.vary[..i].iter().any(|w| w.name == v.name) {
                return Err(Error::new(
                    exit::USAGE,
                    format!("--vary {}={}: `{}` is varied twice", v.name, v.spec, v.name),
                )
                .help(
                    "give each param one --vary; put all its values in one list, e.g. k=0.1,0.5,1",
                ));
            }
            if settings.set.iter().any(|(n, _)| *n == v.name) {
                return Err(Error::new(
                    exit::USAGE,
                    format!("`{}` is both set (--set) and varied (--vary)", v.name),
                )
                .help("drop one of them: --set fixes a param for every run, --vary gives it several values"));
            }
        }
        if settings.replicates == 0 {
            return Err(Error::new(
                exit::USAGE,
                "--replicates 0: a sweep needs at least one run per point",
            )
            .help("--replicates 1 (the default) runs each point once"));
        }
        check_size(&settings.vary, settings.replicates)?;
        let points: usize = settings.vary.iter().map(|v| v.values.len()).product();
        let total = points * settings.replicates as usize;
        let mut runs = Vec::with_capacity(total);
        for p in 0..points {
            // Mixed radix, the last --vary fastest.
            let mut rest = p;
            let mut values = vec![0.0; settings.vary.len()];
            for (k, v) in settings.vary.iter().enumerate().rev() {
                values[k] = v.values[rest % v.values.len()];
                rest /= v.values.len();
            }
            for r in 0..settings.replicates {
                let id = runs.len();
                runs.push(Run {
                    id,
                    values: values.clone(),
                    replicate: r,
                    seed: run_seed(settings.seed, id),
                });
            }
        }
        Ok(Manifest {
            format: FORMAT.into(),
            polymorph: env!("CARGO_PKG_VERSION").into(),
            command,
            model: ModelCopy {
                name: ir.name.clone(),
                path: path.to_path_buf(),
                hash: fnv1a64(text.as_bytes()),
                text: text.to_string(),
            },
            vary: settings.vary.clone(),
            set: settings.set.clone(),
            replicates: settings.replicates,
            seed: settings.seed,
            end: settings.end,
            frames: settings.frames,
            jit: settings.jit,
            threads_per_run: settings.threads_per_run,
            runs,
        })
    }

    /// The `--set` values of a run: the shared ones, then its point's.
    pub fn overrides(&self, run: &Run) -> Vec<(String, f64)> {
        let mut o = self.set.clone();
        o.extend(
            self.vary
                .iter()
                .map(|v| v.name.clone())
                .zip(run.values.iter().copied()),
        );
        o
    }

    /// What `polymorph run` is asked for in run `run`: the same as `polymorph run MODEL --set
    /// ... --seed ... [--end ...] [--frames ...]` by hand.
    pub fn request(&self, run: &Run) -> Request {
        Request {
            model_path: self.model.path.clone(),
            model_text: self.model.text.clone(),
            model_hash: self.model.hash.clone(),
            overrides: self.overrides(run),
            seed: run.seed,
            end: self.end,
            frames: self.frames,
            jit: self.jit,
        }
    }

    /// `k=0.5 g=1`: a run's point, for messages.
    pub fn point(&self, run: &Run) -> String {
        let parts: Vec<String> = self
            .vary
            .iter()
            .zip(&run.values)
            .map(|(v, x)| format!("{}={}", v.name, number(*x)))
            .collect();
        parts.join(" ")
    }

    /// `k=0.5 g=1 replicate 1`: a run's place in the sweep, for messages.
    pub fn label(&self, run: &Run) -> String {
        let mut label = self.point(run);
        if self.replicates > 1 {
            if !label.is_empty() {
                label.push(' ');
            }
            label.push_str(&format!("replicate {}", run.replicate));
        }
        label
    }

    /// The `polymorph run` command that makes the same run alone, bit for bit.
    pub fn run_command(&self, run: &Run) -> String {
        let mut c = format!("polymorph run {}", self.model.path.display());
        for (n, v) in self.overrides(run) {
            c.push_str(&format!(" --set {n}={}", number(v)));
        }
        c.push_str(&format!(" --seed {}", run.seed));
        if let Some(end) = self.end {
            c.push_str(&format!(" --end {}", number(end)));
        }
        if let Some(frames) = self.frames {
            c.push_str(&format!(" --frames {frames}"));
        }
        if !self.jit {
            c.push_str(" --no-jit");
        }
        c
    }

    /// The run `id`, or a usage error naming the range.
    pub fn run(&self, id: usize) -> Result<&Run, Error> {
        self.runs.get(id).ok_or_else(|| {
            Error::new(
                exit::USAGE,
                format!(
                    "the sweep has no run {id}: its {} runs are 0 to {}",
                    self.runs.len(),
                    self.runs.len().saturating_sub(1)
                ),
            )
            .help("the run ids are the first column of sweep.csv")
        })
    }

    /// `sweep.csv`: run id, the varied values, replicate and seed, one row per run.
    pub fn table(&self) -> String {
        let mut t = String::from("run_id");
        for v in &self.vary {
            t.push(',');
            t.push_str(&v.name);
        }
        t.push_str(",replicate,seed\n");
        for r in &self.runs {
            t.push_str(&r.id.to_string());
            for x in &r.values {
                t.push(',');
                t.push_str(&number(*x));
            }
            t.push_str(&format!(",{},{}\n", r.replicate, r.seed));
        }
        t
    }

    /// Writes `sweep.json` and then `sweep.csv` into `dir`, each atomically.
    pub fn write(&self, dir: &Path) -> Result<(), Error> {
        let json = serde_json::to_string_pretty(self).expect("the manifest serialises");
        let path = dir.join(MANIFEST);
        write_atomically(&path, json.as_bytes()).map_err(|e| write_error(&path, e))?;
        let path = dir.join(TABLE);
        write_atomically(&path, self.table().as_bytes()).map_err(|e| write_error(&path, e))
    }

    /// Reads `DIR/sweep.json`.
    pub fn read(dir: &Path) -> Result<Manifest, Error> {
        let path = dir.join(MANIFEST);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            let e = Error::new(
                exit::IO,
                format!(
                    "{} is not a sweep: cannot read {}: {e}",
                    dir.display(),
                    path.display()
                ),
            );
            if dir.is_dir() {
                e.help("a sweep folder is made by `polymorph sweep MODEL --vary ... -o DIR`")
            } else {
                e
            }
        })?;
        let m: Manifest = serde_json::from_str(&text).map_err(|e| {
            Error::new(
                exit::INVALID,
                format!("{} is not a sweep manifest: {e}", path.display()),
            )
        })?;
        if m.format != FORMAT {
            return Err(Error::new(
                exit::INVALID,
                format!(
                    "{} is a sweep of format `{}`; this PolyMorph reads `{FORMAT}`",
                    path.display(),
                    m.format
                ),
            )
            .help(format!(
                "use PolyMorph {} to resume or collect it",
                m.polymorph
            )));
        }
        if m.runs
            .iter()
            .enumerate()
            .any(|(i, r)| r.id != i || r.values.len() != m.vary.len())
        {
            return Err(Error::new(
                exit::INVALID,
                format!(
                    "{} is damaged: its runs do not match its --vary list",
                    path.display()
                ),
            ));
        }
        m.check_fields(&path)?;
        Ok(m)
    }

    /// The fields that later code divides by, counts with or indexes by: a manifest from disk
    /// may have been edited, and a bad one must stop here rather than panic or run wrongly.
    fn check_fields(&self, path: &Path) -> Result<(), Error> {
        let bad = |field: &str, what: String| {
            Error::new(
                exit::INVALID,
                format!("{} is damaged: `{field}` {what}", path.display()),
            )
            .help(format!(
                "set `{field}` back to what the sweep was planned with, or plan the sweep again with `polymorph sweep MODEL ... --force`"
            ))
        };
        if !(1..=MAX_THREADS_PER_RUN).contains(&self.threads_per_run) {
            return Err(bad(
                "threads_per_run",
                format!(
                    "is {}; it must be 1 to {MAX_THREADS_PER_RUN}",
                    self.threads_per_run
                ),
            ));
        }
        if self.replicates == 0 {
            return Err(bad("replicates", "is 0; it must be at least 1".into()));
        }
        if self.runs.is_empty() || self.runs.len() > MAX_RUNS {
            return Err(bad(
                "runs",
                format!(
                    "lists {} runs; a sweep has 1 to {MAX_RUNS}",
                    self.runs.len()
                ),
            ));
        }
        if let Some(r) = self.runs.iter().find(|r| r.replicate >= self.replicates) {
            return Err(bad(
                "runs",
                format!(
                    "gives run {} replicate {}, but `replicates` is {}",
                    r.id, r.replicate, self.replicates
                ),
            ));
        }
        if let Some(v) = self.vary.iter().find(|v| v.values.is_empty()) {
            return Err(bad("vary", format!("gives `{}` no values", v.name)));
        }
        if let Some(end) = self.end.filter(|e| !(e.is_finite() && *e > 0.0)) {
            return Err(bad("end", format!("is {end}; it must be a positive time")));
        }
        if self.frames == Some(0) {
            return Err(bad("frames", "is 0; it must be at least 1".into()));
        }
        Ok(())
    }
}

fn write_error(path: &Path, e: std::io::Error) -> Error {
    Error::new(exit::IO, format!("cannot write {}: {e}", path.display()))
}

fn unknown_param(name: &str, spec: &str, model: &str, known: &[&str]) -> Error {
    let listed = if known.is_empty() {
        "it declares no `param`; add `param NAME = value` to the model to make a value variable"
            .to_string()
    } else {
        let list: Vec<String> = known.iter().map(|k| format!("`{k}`")).collect();
        let mean = crate::lang::diagnostics::did_you_mean(name, known.iter().copied())
            .map(|c| format!("did you mean `{c}`? "))
            .unwrap_or_default();
        format!("{mean}the params of `{model}` are {}", list.join(", "))
    };
    Error::new(
        exit::USAGE,
        format!("--vary {name}={spec}: the model `{model}` has no param `{name}`"),
    )
    .help(listed)
}

/// Checks every point of the sweep as `polymorph run` would before running it: the model with
/// the point's values, the time overrides, the stability numbers. A point that fails stops the
/// sweep before anything runs.
pub fn check_points(m: &Manifest) -> Result<(), Error> {
    use crate::lang::check::{Options, check_source};
    let display = m.model.path.display().to_string();
    // By bits, in a set: a million points must not be compared pairwise.
    let mut seen = std::collections::HashSet::new();
    for run in &m.runs {
        if !seen.insert(run.values.iter().map(|x| x.to_bits()).collect::<Vec<u64>>()) {
            continue;
        }
        let overrides = m.overrides(run);
        let sets: Vec<String> = overrides
            .iter()
            .map(|(n, v)| format!("--set {n}={}", number(*v)))
            .collect();
        let check_hint = format!(
            "`polymorph check {display} {}` shows the details",
            sets.join(" ")
        );
        let at = if m.vary.is_empty() {
            String::new()
        } else {
            format!(" at {}", m.point(run))
        };
        let checked = check_source(&m.model.text, &m.model.path, &Options { overrides });
        let Some(mut ir) = checked.ir else {
            let first = checked
                .diagnostics
                .iter()
                .find(|d| d.is_error())
                .map(|d| d.message.clone())
                .unwrap_or_else(|| "it has errors".into());
            return Err(
                Error::new(exit::INVALID, format!("the model is invalid{at}: {first}"))
                    .help(check_hint),
            );
        };
        if let Err(msg) = crate::sim::run::apply_time(&mut ir.time, m.end, m.frames) {
            return Err(Error::new(exit::USAGE, format!("{msg}{at}")));
        }
        let (summary, stable) = crate::report::summary(&ir, &m.model.text, &display);
        if !stable {
            let why: Vec<&str> = summary
                .lines()
                .filter(|l| l.contains("UNSTABLE"))
                .map(str::trim)
                .collect();
            return Err(Error::new(
                exit::INVALID,
                format!("the model is numerically unstable{at}: {}", why.join("; ")),
            )
            .help(check_hint));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeds_differ_per_run_and_fit_a_double() {
        let seeds: Vec<u64> = (0..1000).map(|id| run_seed(1, id)).collect();
        let mut sorted = seeds.clone();
        sorted.sort();
        sorted.dedup();
        assert_eq!(sorted.len(), seeds.len());
        assert!(seeds.iter().all(|&s| s < 1 << 53 && (s as f64) as u64 == s));
        assert_ne!(run_seed(1, 0), run_seed(2, 0));
        // The documented rule, pinned: a change would change every published sweep.
        assert_eq!(run_seed(0, 0), 0xe220a8397b1dcdaf >> 11);
    }
}
