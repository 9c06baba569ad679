//! A run folder's frames: which files make each frame, and drawing them all with steady
//! scales.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rayon::prelude::*;

use super::frame::render_frame;
use super::layout::{bbox_union, data_domain};
use super::options::{RenderError, RenderOptions, check_options};
use super::plan::{bar_range, cell_values, finite_range, grid_field, merge_range};
use crate::io::vtk_read::{CellsFrame, GridFrame, PvdEntry, read_pvd, read_vtp, read_vts};

/// One frame of a run: its time and its files.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameFiles {
    pub time: f64,
    pub cells: Option<PathBuf>,
    pub grid: Option<PathBuf>,
}

/// The frames a run folder's `cells.pvd` and `grid.pvd` list, in time order; a cells file
/// and a grid file of the same time make one frame.
pub fn list_frames(dir: &Path) -> Result<Vec<FrameFiles>, RenderError> {
    let series = |name: &str| -> Result<Option<Vec<PvdEntry>>, RenderError> {
        let p = dir.join(name);
        if p.is_file() {
            Ok(Some(read_pvd(&p)?))
        } else {
            Ok(None)
        }
    };
    if !dir.is_dir() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: if dir.exists() {
                "it is not a folder".into()
            } else {
                "there is no such folder".into()
            },
        });
    }
    let cells = series("cells.pvd")?;
    let grid = series("grid.pvd")?;
    if cells.is_none() && grid.is_none() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: "it has neither cells.pvd nor grid.pvd (is it a run folder?)".into(),
        });
    }
    let mut frames: Vec<FrameFiles> = Vec::new();
    let mut by_time: HashMap<u64, Vec<usize>> = HashMap::new();
    for e in cells.unwrap_or_default() {
        by_time
            .entry(e.time.to_bits())
            .or_default()
            .push(frames.len());
        frames.push(FrameFiles {
            time: e.time,
            cells: Some(e.path),
            grid: None,
        });
    }
    for e in grid.unwrap_or_default() {
        let slot = by_time
            .get(&e.time.to_bits())
            .and_then(|v| v.iter().copied().find(|&k| frames[k].grid.is_none()));
        match slot {
            Some(k) => frames[k].grid = Some(e.path),
            None => frames.push(FrameFiles {
                time: e.time,
                cells: None,
                grid: Some(e.path),
            }),
        }
    }
    if frames.is_empty() {
        return Err(RenderError::NoFrames {
            dir: dir.to_path_buf(),
            reason: "its .pvd files list no frames".into(),
        });
    }
    frames.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(frames)
}

pub(super) fn read_frame(
    f: &FrameFiles,
) -> Result<(Option<CellsFrame>, Option<GridFrame>), RenderError> {
    let cells = f.cells.as_deref().map(read_vtp).transpose()?;
    let grid = f.grid.as_deref().map(read_vts).transpose()?;
    Ok((cells, grid))
}

/// Renders every frame of the run folder `dir` into `out` (created if need be) as
/// `frame_NNNNNN.png`, numbered from 0 in time order; returns the pictures' paths in order.
pub fn render_folder(
    dir: &Path,
    opts: &RenderOptions,
    out: &Path,
) -> Result<Vec<PathBuf>, RenderError> {
    check_options(opts)?;
    let frames = list_frames(dir)?;
    render_some(&frames, &(0..frames.len()).collect::<Vec<_>>(), opts, out)
}

/// Renders the first and the last frame of the run folder `dir` into `out`, named as
/// [`render_folder`] names them, with the scales of these two frames; returns their paths
/// (one when the run has one frame).
pub fn render_first_and_last(
    dir: &Path,
    opts: &RenderOptions,
    out: &Path,
) -> Result<Vec<PathBuf>, RenderError> {
    check_options(opts)?;
    let frames = list_frames(dir)?;
    let last = frames.len() - 1;
    let which: Vec<usize> = if last == 0 { vec![0] } else { vec![0, last] };
    render_some(&frames, &which, opts, out)
}

/// Draws `frames[k]` for each `k` in `which` (as `frame_k.png`) with the scales of those
/// frames.
fn render_some(
    frames: &[FrameFiles],
    which: &[usize],
    opts: &RenderOptions,
    out: &Path,
) -> Result<Vec<PathBuf>, RenderError> {
    writable_folder(out)?;
    let chosen: Vec<FrameFiles> = which.iter().map(|&k| frames[k].clone()).collect();
    let opts = steady_options(&chosen, opts)?;
    let paths: Vec<PathBuf> = which
        .iter()
        .map(|k| out.join(format!("frame_{k:06}.png")))
        .collect();
    let draw = |i: usize| -> Result<(), RenderError> {
        let (c, g) = read_frame(&chosen[i])?;
        render_frame(c.as_ref(), g.as_ref(), &opts, chosen[i].time, &paths[i])
    };
    // The first frame alone, so that a mistake shows at once; then the rest in parallel.
    draw(0)?;
    (1..chosen.len()).into_par_iter().try_for_each(draw)?;
    Ok(paths)
}

/// Creates `out` if need be, and checks that a file can be written in it.
pub(super) fn writable_folder(out: &Path) -> Result<(), RenderError> {
    let unwritable = |source| RenderError::Unwritable {
        path: out.to_path_buf(),
        source,
    };
    std::fs::create_dir_all(out).map_err(unwritable)?;
    let probe = out.join(format!(".polymorph-render-{}.tmp", std::process::id()));
    std::fs::write(&probe, b"").map_err(unwritable)?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// The options [`render_folder`] draws `frames` with: when `same_scales_for_all_frames`,
/// the colour ranges and the domain that the options leave open are fixed to span all the
/// frames (this reads every frame once, and checks its field names).
pub fn steady_options(
    frames: &[FrameFiles],
    opts: &RenderOptions,
) -> Result<RenderOptions, RenderError> {
    let mut opts = opts.clone();
    if !opts.same_scales_for_all_frames || frames.len() < 2 {
        return Ok(opts);
    }
    // A first pass for the ranges and the domain; it checks every frame's field names.
    let ranges = frames
        .par_iter()
        .map(|f| -> Result<_, RenderError> {
            let (c, g) = read_frame(f)?;
            let field = grid_field(g.as_ref(), &opts)?;
            let cv = cell_values(c.as_ref(), &opts)?;
            Ok((
                field.and_then(|(_, v)| finite_range(&v)),
                cv.and_then(|(_, v)| finite_range(&v)),
                data_domain(c.as_ref(), g.as_ref(), opts.zoom),
            ))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let mut domain: Option<[f64; 4]> = None;
    let (mut fr, mut cr) = (None, None);
    for (f, c, d) in ranges {
        fr = merge_range(fr, f);
        cr = merge_range(cr, c);
        domain = bbox_union(domain, Some(d));
    }
    if opts.domain.is_none() {
        opts.domain = domain;
    }
    if opts.field_range.is_none() && fr.is_some() {
        opts.field_range = Some(bar_range(fr));
    }
    if opts.cells_range.is_none() && cr.is_some() {
        opts.cells_range = Some(bar_range(cr));
    }
    Ok(opts)
}
