//! What a finished run leaves to look at: its first and last frame as pictures in its folder,
//! and the lines that say what the run wrote, how many cells of each type it ended with, and
//! the command that draws every frame.

use super::console::sayln;
use crate::io::render::render_first_and_last;
use crate::sim::engine::Engine;
use crate::sim::output::is_ours;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// What the end of a run draws and prints.
#[derive(Debug, Clone, Copy)]
pub struct EndOfRun {
    /// Draw the first and last frame (off with `--no-pictures`).
    pub pictures: bool,
    /// The frames were drawn as they were written (`--render`): nothing to draw again.
    pub rendered: bool,
    /// Print the lines (not with `--quiet`).
    pub report: bool,
    /// Print the pictures' drawing time (`--timings`).
    pub timings: bool,
}

/// Draws the pictures of the run in `dir` and prints what the run left there. A picture
/// that cannot be drawn is a warning: the run itself is whole.
pub fn end_of_run(engine: &Engine, dir: &Path, how: EndOfRun) {
    let clock = Instant::now();
    let pictures: Result<Vec<PathBuf>, String> = if how.rendered {
        Ok(last_rendered(dir))
    } else if how.pictures && (dir.join("cells.pvd").is_file() || dir.join("grid.pvd").is_file()) {
        // (An `output` block may write no frames at all: nothing to draw, nothing to warn of.)
        let opts = super::render::options_for_run(dir);
        render_first_and_last(dir, &opts, dir).map_err(|e| e.to_string())
    } else {
        Ok(Vec::new())
    };
    let drawing = clock.elapsed();
    if how.report {
        for line in lines(engine, dir, pictures.as_deref().unwrap_or_default()) {
            sayln!("{line}");
        }
    }
    if let Err(e) = &pictures {
        sayln!("warning: the run is complete, but its pictures could not be drawn: {e}");
    }
    if how.timings && how.pictures && !how.rendered {
        sayln!("  {:<10} {:>9.3} s", "pictures", drawing.as_secs_f64());
    }
}

/// With `--render` every frame was drawn: the first and the last of them.
fn last_rendered(dir: &Path) -> Vec<PathBuf> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .into_iter()
        .flatten()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("frame_") && n.ends_with(".png"))
        .collect();
    names.sort();
    let mut ends: Vec<&String> = names.first().into_iter().collect();
    ends.extend(names.last().filter(|_| names.len() > 1));
    ends.into_iter().map(|n| dir.join(n)).collect()
}

/// The lines after the run's own: cells per type, files written, pictures, and the command
/// that draws every frame.
pub fn lines(engine: &Engine, dir: &Path, pictures: &[PathBuf]) -> Vec<String> {
    let mut out = Vec::new();
    if engine.plan.mechanics {
        out.push(format!(
            "  cells at t = {}: {}",
            engine.time,
            cells_by_type(&engine.ir.cell_types, &engine.tissue.cell_type)
        ));
    }
    out.push(format!("  files: {}", files_written(dir)));
    if !pictures.is_empty() {
        let names: Vec<String> = pictures.iter().map(|p| p.display().to_string()).collect();
        out.push(format!("  pictures: {}", names.join(", ")));
    }
    let shown = shell_word(&dir.display().to_string());
    out.push(format!(
        "  every frame: polymorph render {shown}   (a movie: polymorph render {shown} --animate)"
    ));
    out
}

/// `29 (founder 1, growing 6, differentiated 22)`: the count, then every declared type's.
pub fn cells_by_type(names: &[String], types: &[u32]) -> String {
    let mut counts = vec![0usize; names.len()];
    let mut other = 0usize;
    for &t in types {
        match counts.get_mut(t as usize) {
            Some(c) => *c += 1,
            None => other += 1,
        }
    }
    let mut parts: Vec<String> = names
        .iter()
        .zip(&counts)
        .map(|(n, c)| format!("{n} {c}"))
        .collect();
    if other > 0 {
        parts.push(format!("of no declared type {other}"));
    }
    if names.len() <= 1 && other == 0 {
        return types.len().to_string();
    }
    format!("{} ({})", types.len(), parts.join(", "))
}

/// What the run wrote in `dir` and their total size: `101 cells_*.vtp, 101 grid_*.vts,
/// cells.pvd, ..., 2 frame_*.png: 58 MB in all`.
fn files_written(dir: &Path) -> String {
    let mut bytes = 0u64;
    let mut series = [
        ("cells_*.vtp", 0usize),
        ("grid_*.vts", 0),
        ("frame_*.png", 0),
    ];
    let mut others: Vec<String> = Vec::new();
    for e in std::fs::read_dir(dir).into_iter().flatten().flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !is_ours(&name) || name.ends_with(".tmp") {
            continue;
        }
        bytes += e.metadata().map(|m| m.len()).unwrap_or(0);
        match series
            .iter_mut()
            .find(|(p, _)| name.starts_with(&p[..p.len() - 5]))
        {
            Some((_, n)) => *n += 1,
            None => others.push(name),
        }
    }
    others.sort();
    let mut parts: Vec<String> = series[..2]
        .iter()
        .filter(|(_, n)| *n > 0)
        .map(|(p, n)| format!("{n} {p}"))
        .collect();
    parts.extend(others);
    if series[2].1 > 0 {
        parts.push(format!("{} {}", series[2].1, series[2].0));
    }
    format!("{}: {} in all", parts.join(", "), size(bytes))
}

/// A size in bytes as kB, MB or GB (powers of 1000), two or three significant digits.
pub fn size(bytes: u64) -> String {
    let b = bytes as f64;
    let (v, unit) = if b >= 1e9 {
        (b / 1e9, "GB")
    } else if b >= 1e6 {
        (b / 1e6, "MB")
    } else if b >= 1e3 {
        (b / 1e3, "kB")
    } else {
        return format!("{bytes} B");
    };
    if v >= 10.0 {
        format!("{v:.0} {unit}")
    } else {
        format!("{v:.1} {unit}")
    }
}

/// The folder as a shell word (quoted when it holds anything a shell would split).
fn shell_word(s: &str) -> String {
    if !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "/._-+=:,@".contains(c))
    {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_by_type_lists_every_declared_type() {
        let names: Vec<String> = ["founder", "growing", "differentiated"]
            .map(String::from)
            .to_vec();
        assert_eq!(
            cells_by_type(&names, &[0, 1, 1, 2, 2, 2]),
            "6 (founder 1, growing 2, differentiated 3)"
        );
        assert_eq!(
            cells_by_type(&names, &[2]),
            "1 (founder 0, growing 0, differentiated 1)"
        );
        assert_eq!(cells_by_type(&["default".into()], &[0, 0, 0]), "3");
    }

    #[test]
    fn sizes_and_shell_words() {
        assert_eq!(size(512), "512 B");
        assert_eq!(size(58_300_000), "58 MB");
        assert_eq!(size(1_240_000), "1.2 MB");
        assert_eq!(shell_word("out/morphogen_growth"), "out/morphogen_growth");
        assert_eq!(shell_word("my runs/a"), "'my runs/a'");
    }
}
