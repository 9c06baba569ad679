//! What a run writes into its folder: per frame `cells_NNNNNN.vtp` (and `grid_NNNNNN.vts`
//! with a grid), the `cells.pvd` / `grid.pvd` time series, `summary.csv`, and at the end
//! `final.off`. Every file is written to a temporary name and renamed, so a crash leaves only
//! whole files; `summary.csv` is rewritten whole each frame for the same reason.

use super::engine::Engine;
use super::lock::{FolderLock, LOCK, LockError};
use super::record::{RecordError, RunRecord};
use crate::io::vtk::{CellField, FieldData, GridField, GridMesh, write_pvd, write_vts};
use std::io;
use std::path::{Path, PathBuf};

/// The files of one run's folder, and the folder's lock, held as long as this lives.
pub struct RunFolder {
    pub dir: PathBuf,
    cells: Vec<(f64, String)>,
    grid: Vec<(f64, String)>,
    summary: Vec<String>,
    _lock: Option<FolderLock>,
}

/// Names a run may write (what `sweep --force` clears in a run folder); a run's own
/// `--force` deletes only what its `run.json` proves (see [`RunRecord::wrote`]).
pub fn is_ours(name: &str) -> bool {
    let frame = |prefix: &str, ext: &str| {
        name.strip_prefix(prefix)
            .and_then(|r| r.strip_suffix(ext))
            .is_some_and(|d| !d.is_empty() && d.bytes().all(|b| b.is_ascii_digit()))
    };
    frame("cells_", ".vtp")
        || frame("grid_", ".vts")
        || frame("frame_", ".png")
        || matches!(
            name,
            "cells.pvd"
                | "grid.pvd"
                | "summary.csv"
                | "final.off"
                | "run.json"
                | "checkpoint.bin"
                | "animation.png"
                | "animation.mp4"
        )
        || name.ends_with(".tmp")
}

/// What a fresh run may replace in a folder that already holds files.
#[derive(Debug, Clone, PartialEq)]
pub enum Replace {
    /// Nothing: a folder that holds anything is refused.
    Nothing,
    /// `--force`: the files that the folder's `run.json` proves an earlier run wrote.
    EarlierRun,
    /// The default folder: the files of an earlier run of this model file, as its
    /// `run.json` proves.
    EarlierRunOf(PathBuf),
}

/// Why a folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    #[error(
        "the output folder {} is not empty\n  help: add --force to start over (this deletes the earlier run's files), --resume {} to continue it, or -o to choose another folder",
        .0.display(),
        .0.display()
    )]
    NotEmpty(PathBuf),
    /// `--force` in a folder whose files no run's `run.json` accounts for.
    #[error(
        "the output folder {} holds files, but {why}: --force deletes only the files a run's run.json proves it wrote, so nothing was deleted\n  help: move the files away, or choose another folder with -o",
        dir.display()
    )]
    NotARun { dir: PathBuf, why: RecordError },
    /// The default folder holds another model file's run.
    #[error(
        "the output folder {} holds a run of {}, not of this model file\n  help: choose another folder with -o, or add --force to replace that run",
        dir.display(),
        model.display()
    )]
    OtherModel { dir: PathBuf, model: PathBuf },
    #[error(
        "the output folder {} is a file\n  help: choose a folder with -o (a new one is created)",
        .0.display()
    )]
    IsAFile(PathBuf),
    #[error(transparent)]
    Locked(#[from] LockError),
    #[error("cannot use the output folder {}: {source}", path.display())]
    Io { path: PathBuf, source: io::Error },
    /// The summary being resumed has fewer rows than the checkpoint's frames.
    #[error(
        "cannot use the output folder {}: it has fewer rows than the checkpoint's {frames} frames",
        path.display()
    )]
    ShortSummary {
        path: PathBuf,
        rows: usize,
        frames: u64,
    },
}

fn io_err(path: &Path) -> impl FnOnce(io::Error) -> FolderError + '_ {
    move |source| FolderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A fresh run's folder, and the earlier run it replaced (if any).
pub struct Created {
    pub folder: RunFolder,
    pub replaced: Option<RunRecord>,
}

impl RunFolder {
    /// A fresh run in `dir`, locked for this run's life unless `held` (the caller, a sweep
    /// task, holds the lock and keeps its `task.json` there). A folder that holds files is
    /// refused unless `replace` allows deleting them, and then only the files that its
    /// `run.json` proves an earlier run wrote are deleted (a user's own files stay).
    pub fn create(dir: &Path, replace: &Replace, held: bool) -> Result<Created, FolderError> {
        if dir.is_file() {
            return Err(FolderError::IsAFile(dir.to_path_buf()));
        }
        std::fs::create_dir_all(dir).map_err(io_err(dir))?;
        let lock = if held {
            None
        } else {
            Some(FolderLock::acquire(dir)?)
        };
        let others = |n: &str| n == LOCK || held && n == "task.json";
        let entries: Vec<_> = std::fs::read_dir(dir)
            .map_err(io_err(dir))?
            .collect::<Result<Vec<_>, _>>()
            .map_err(io_err(dir))?
            .into_iter()
            .filter(|e| !others(&e.file_name().to_string_lossy()))
            .collect();
        let mut replaced = None;
        if !entries.is_empty() {
            let not_a_run = |why| FolderError::NotARun {
                dir: dir.to_path_buf(),
                why,
            };
            let record = match replace {
                Replace::Nothing => return Err(FolderError::NotEmpty(dir.to_path_buf())),
                Replace::EarlierRun => RunRecord::read(dir).map_err(not_a_run)?,
                Replace::EarlierRunOf(model) => match RunRecord::read(dir) {
                    Ok(r) if r.ran(model) => r,
                    Ok(r) => {
                        return Err(FolderError::OtherModel {
                            dir: dir.to_path_buf(),
                            model: r.request.model_path,
                        });
                    }
                    Err(_) => return Err(FolderError::NotEmpty(dir.to_path_buf())),
                },
            };
            for e in entries {
                let name = e.file_name().to_string_lossy().into_owned();
                let is_file = e.file_type().is_ok_and(|t| t.is_file());
                if is_file && record.wrote(&name) {
                    std::fs::remove_file(e.path()).map_err(io_err(&e.path()))?;
                }
            }
            replaced = Some(record);
        }
        // Probe now: an unwritable folder is an error before any step runs.
        let probe = dir.join(".polymorph-write-test.tmp");
        std::fs::write(&probe, b"").map_err(io_err(dir))?;
        std::fs::remove_file(&probe).map_err(io_err(dir))?;
        Ok(Created {
            folder: RunFolder {
                dir: dir.to_path_buf(),
                cells: Vec::new(),
                grid: Vec::new(),
                summary: Vec::new(),
                _lock: lock,
            },
            replaced,
        })
    }

    /// The folder of a run to resume at `frame` (its `lock` already taken, unless a sweep
    /// task holds it): the time series and summary keep the frames up to and including it,
    /// and the temporary files a kill left behind are deleted.
    pub fn reopen(
        dir: &Path,
        engine: &Engine,
        frame: u64,
        lock: Option<FolderLock>,
    ) -> Result<RunFolder, FolderError> {
        let mut f = RunFolder {
            dir: dir.to_path_buf(),
            cells: Vec::new(),
            grid: Vec::new(),
            summary: Vec::new(),
            _lock: lock,
        };
        let text = std::fs::read_to_string(dir.join("summary.csv"))
            .map_err(io_err(&dir.join("summary.csv")))?;
        let rows: Vec<&str> = text.lines().collect();
        // The header and frames 0..=frame; checked, since the frame comes from a file.
        let need = usize::try_from(frame).ok().and_then(|f| f.checked_add(2));
        if need.is_none_or(|n| rows.len() < n) {
            return Err(FolderError::ShortSummary {
                path: dir.join("summary.csv"),
                rows: rows.len(),
                frames: frame.saturating_add(1),
            });
        }
        f.summary = rows[1..frame as usize + 2]
            .iter()
            .map(|s| s.to_string())
            .collect();
        let every = engine.ir.time.every;
        for k in 0..=frame {
            let t = (k * every) as f64 * engine.ir.time.dt;
            f.cells.push((t, format!("cells_{k:06}.vtp")));
            if engine.plan.grid {
                f.grid.push((t, format!("grid_{k:06}.vts")));
            }
        }
        if let Ok(record) = RunRecord::read(dir) {
            for e in std::fs::read_dir(dir).map_err(io_err(dir))?.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.ends_with(".tmp") && record.wrote(&name) {
                    std::fs::remove_file(e.path()).map_err(io_err(&e.path()))?;
                }
            }
        }
        Ok(f)
    }

    /// The advected species whose minimum over the frames written fell below frame 0's, or
    /// whose maximum rose above it (what central advection's oscillations do).
    pub fn new_extremes(&self, engine: &Engine) -> Vec<NewExtreme> {
        let ir = &engine.ir;
        let types = if engine.plan.mechanics {
            ir.cell_types.len()
        } else {
            0
        };
        let rows: Vec<Vec<f64>> = self
            .summary
            .iter()
            .map(|r| {
                r.split(',')
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        let mut found = Vec::new();
        for (s, sp) in ir.species.iter().enumerate().filter(|(_, sp)| sp.advection) {
            let (lo, hi) = (3 + types + 4 * s + 1, 3 + types + 4 * s + 2);
            let (Some(first), true) = (rows.first(), rows.iter().all(|r| r.len() > hi)) else {
                continue;
            };
            let initial = (first[lo], first[hi]);
            let reached = rows
                .iter()
                .fold(initial, |(a, b), r| (a.min(r[lo]), b.max(r[hi])));
            if reached.0 < initial.0 || reached.1 > initial.1 {
                found.push(NewExtreme {
                    species: sp.name.clone(),
                    initial,
                    reached,
                });
            }
        }
        found
    }

    /// Writes frame `k` of the engine's present state.
    pub fn write_frame(&mut self, engine: &mut Engine, k: u64) -> io::Result<()> {
        let t = engine.time;
        if engine.plan.mechanics {
            let name = format!("cells_{k:06}.vtp");
            write_cells(&self.dir.join(&name), engine)?;
            self.cells.truncate(k as usize);
            self.cells.push((t, name));
            let entries: Vec<(f64, &str)> =
                self.cells.iter().map(|(t, n)| (*t, n.as_str())).collect();
            write_pvd(&self.dir.join("cells.pvd"), &entries)?;
        }
        if engine.plan.grid {
            let name = format!("grid_{k:06}.vts");
            write_grid(&self.dir.join(&name), engine)?;
            self.grid.truncate(k as usize);
            self.grid.push((t, name));
            let entries: Vec<(f64, &str)> =
                self.grid.iter().map(|(t, n)| (*t, n.as_str())).collect();
            write_pvd(&self.dir.join("grid.pvd"), &entries)?;
        }
        self.summary.truncate(k as usize);
        self.summary.push(summary_row(engine));
        let mut text = summary_header(engine);
        for r in &self.summary {
            text.push_str(r);
            text.push('\n');
        }
        write_atomically(&self.dir.join("summary.csv"), text.as_bytes())
    }

    /// `final.off`: the last state's polygons.
    pub fn write_final(&self, engine: &Engine) -> io::Result<()> {
        if !engine.plan.mechanics {
            return Ok(());
        }
        let path = self.dir.join("final.off");
        crate::io::off::write_off_file(&engine.tissue.to_off(), &path)
    }
}

/// An advected species beyond its initial range: frame 0's (min, max) and the run's.
#[derive(Debug, Clone, PartialEq)]
pub struct NewExtreme {
    pub species: String,
    pub initial: (f64, f64),
    pub reached: (f64, f64),
}

/// Writes `bytes` to `path` through a temporary file and a rename.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let tmp = path.with_extension(format!(
        "{}.tmp",
        path.extension().and_then(|e| e.to_str()).unwrap_or("")
    ));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

fn write_cells(path: &Path, engine: &mut Engine) -> io::Result<()> {
    let neighbours = engine.mechanics.neighbour_counts(&engine.tissue);
    let t = &engine.tissue;
    let (ir, layout) = (&engine.ir, &engine.layout);
    let n = t.cell_count();
    let mut owned: Vec<(String, Vec<f64>)> = Vec::new();
    for name in &ir.output.cells {
        let values: Option<Vec<f64>> = match name.as_str() {
            "area" | "perimeter" | "type" | "neighbours" => None,
            "index" => Some((0..n).map(|p| p as f64).collect()),
            "age" => Some(t.birth_time.iter().map(|b| engine.time - b).collect()),
            "phase" => Some(t.phase.iter().map(|&p| p as f64).collect()),
            "target_area" => Some(t.target_area.clone()),
            other => {
                if let Some(i) = ir.cell_attrs.iter().position(|a| a.name == other) {
                    Some(t.columns[layout.attr[i]].clone())
                } else if let Some(s) = ir.species.iter().position(|s| s.name == other) {
                    Some(t.columns[layout.conc[s]].clone())
                } else if let Some(s) = ir.states.iter().position(|s| s.name == other) {
                    Some(t.columns[layout.state[s]].clone())
                } else {
                    ir.kinetics.iter().position(|k| k.name == other).map(|k| {
                        match layout.kinetic[k] {
                            Some(c) => t.columns[c].clone(),
                            None => vec![ir.kinetics[k].outside; n],
                        }
                    })
                }
            }
        };
        if let Some(v) = values {
            owned.push((name.clone(), v));
        }
    }
    let extra: Vec<CellField> = owned
        .iter()
        .map(|(name, v)| CellField {
            name,
            data: FieldData::F64(v),
        })
        .collect();
    crate::io::cells::write_tissue_vtp(path, t, &neighbours, &extra)
}

/// The grid frame: the fields `output.grid` names.
fn write_grid(path: &Path, engine: &Engine) -> io::Result<()> {
    let g = engine.grid.as_ref().expect("a grid");
    let ir = &engine.ir;
    let d = &ir.domain;
    let mesh = GridMesh {
        nx: d.nx,
        ny: d.ny,
        x0: d.x0,
        y0: d.y0,
        dx: d.dx,
        dy: d.dy,
    };
    let n = mesh.node_count();
    enum Data<'a> {
        Borrowed(&'a [f64]),
        Owned(Vec<f64>),
        Ints(Vec<i32>),
        Vec2(Vec<f64>),
    }
    let parent = || -> Vec<i32> {
        match &g.coupling {
            Some(c) => c
                .parent()
                .iter()
                .map(|&p| {
                    if p == crate::coupling::NO_PARENT {
                        -1
                    } else {
                        p as i32
                    }
                })
                .collect(),
            None => vec![-1; n],
        }
    };
    let mut data: Vec<(&str, Data)> = Vec::new();
    for name in &ir.output.grid {
        let item = if let Some(s) = ir.species.iter().position(|s| &s.name == name) {
            Data::Borrowed(g.chem.concentration(s))
        } else if let Some(k) = ir.kinetics.iter().position(|k| &k.name == name) {
            match &g.nodes.kinetic[k] {
                Some(a) => Data::Borrowed(a),
                None => Data::Owned(vec![kinetic_outside(ir, k); n]),
            }
        } else if let Some(s) = ir
            .species
            .iter()
            .position(|s| format!("diffusivity_{}", s.name) == *name)
        {
            match &g.nodes.diffusivity[s] {
                Some(a) => Data::Borrowed(a),
                None => Data::Owned(vec![ir.species[s].diffusivity.outside; n]),
            }
        } else if let Some(s) = ir
            .species
            .iter()
            .position(|s| format!("grad_{}", s.name) == *name)
        {
            // Central differences inside, one-sided on the edge (as the gather uses).
            let (_, geom) = super::grid::geometry(ir);
            let c = g.chem.concentration(s);
            let mut v = Vec::with_capacity(2 * n);
            for j in 0..d.ny {
                for i in 0..d.nx {
                    let (gx, gy) = crate::coupling::node_gradient(&geom, c, i, j);
                    v.extend([gx, gy]);
                }
            }
            Data::Vec2(v)
        } else if name == "parent" {
            Data::Ints(parent())
        } else if name == "inside" {
            Data::Ints(parent().iter().map(|&p| (p >= 0) as i32).collect())
        } else if name == "velocity" {
            let v = if g.nodes.vx.is_empty() {
                vec![0.0; 2 * n]
            } else {
                g.nodes
                    .vx
                    .iter()
                    .zip(&g.nodes.vy)
                    .flat_map(|(a, b)| [*a, *b])
                    .collect()
            };
            Data::Vec2(v)
        } else {
            continue;
        };
        data.push((name, item));
    }
    let fields: Vec<GridField> = data
        .iter()
        .map(|(name, d)| GridField {
            name,
            data: match d {
                Data::Borrowed(v) => FieldData::F64(v),
                Data::Owned(v) => FieldData::F64(v),
                Data::Ints(v) => FieldData::I32(v),
                Data::Vec2(v) => FieldData::Vec2(v),
            },
        })
        .collect();
    write_vts(path, &mesh, &fields)
}

fn kinetic_outside(ir: &crate::ir::model::ModelIr, k: usize) -> f64 {
    ir.kinetics[k].outside
}

fn summary_header(engine: &Engine) -> String {
    let mut h = vec!["t".to_string(), "cells".into(), "vertices".into()];
    if engine.plan.mechanics {
        for ty in &engine.ir.cell_types {
            h.push(format!("cells_{ty}"));
        }
    }
    for s in &engine.ir.species {
        for q in ["total", "min", "max", "mean"] {
            h.push(format!("{}_{q}", s.name));
        }
    }
    for s in &engine.ir.states {
        for q in ["mean", "total", "removed"] {
            h.push(format!("{}_{q}", s.name));
        }
    }
    h.join(",") + "\n"
}

/// One row of `summary.csv`; numbers in Rust's shortest round-trip form, so equal rows mean
/// equal bits.
fn summary_row(engine: &Engine) -> String {
    let t = &engine.tissue;
    let mut r = vec![
        super::numbers::tidy(engine.time),
        t.cell_count().to_string(),
        t.vertex_count().to_string(),
    ];
    if engine.plan.mechanics {
        let mut counts = vec![0usize; engine.ir.cell_types.len()];
        for &k in &t.cell_type {
            if let Some(c) = counts.get_mut(k as usize) {
                *c += 1;
            }
        }
        r.extend(counts.iter().map(|c| c.to_string()));
    }
    for (s, f) in engine.fields().into_iter().enumerate() {
        let (mut sum, mut lo, mut hi) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
        for &v in f {
            sum += v;
            lo = lo.min(v);
            hi = hi.max(v);
        }
        let mean = sum / f.len().max(1) as f64;
        r.extend([engine.amount(s), lo, hi, mean].iter().map(|&v| number(v)));
    }
    for s in 0..engine.ir.states.len() {
        let (mean, total, removed) = engine.state_totals(s);
        r.extend([mean, total, removed].iter().map(|&v| number(v)));
    }
    r.join(",")
}

/// A number in the shortest form that reads back to the same bits, in exponent notation when
/// it is very small or very large.
pub fn number(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 || (1e-4..1e15).contains(&a) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}
