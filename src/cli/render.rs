//! `polymorph render DIR`: every frame of a run as a PNG, the grid field as a heat map and the
//! cells on top; or with `--animate` all of them as one movie.

use crate::exit;
use crate::io::render::{
    MovieFormat, RenderError, RenderOptions, Zoom, render_folder, render_movie,
};
use std::path::{Path, PathBuf};

/// Which part of the plane a picture shows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ZoomArg {
    /// The run's domain (the grid's extent and the cells').
    Domain,
    /// The tissue's bounding box over all frames, with a margin.
    Tissue,
    /// An explicit window: x0, x1, y0, y1.
    Window([f64; 4]),
}

/// `domain`, `tissue` or `X0,X1,Y0,Y1`.
pub fn parse_zoom(s: &str) -> Result<ZoomArg, String> {
    match s {
        "domain" => return Ok(ZoomArg::Domain),
        "tissue" => return Ok(ZoomArg::Tissue),
        _ => {}
    }
    let bad = || {
        format!(
            "expected `domain`, `tissue` or a window X0,X1,Y0,Y1 (x from X0 to X1, y from Y0 to Y1, e.g. -5,5,-2,2), not `{s}`"
        )
    };
    let v: Vec<f64> = s
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| bad())?;
    match v[..] {
        [x0, x1, y0, y1] if v.iter().all(|x| x.is_finite()) && x0 < x1 && y0 < y1 => {
            Ok(ZoomArg::Window([x0, x1, y0, y1]))
        }
        [_, _, _, _] => Err(format!(
            "the window {s} is not X0,X1,Y0,Y1 with X0 < X1 and Y0 < Y1"
        )),
        _ => Err(bad()),
    }
}

#[derive(Debug, Clone, clap::Args)]
pub struct RenderArgs {
    /// The output folder of a run.
    pub dir: PathBuf,
    /// The grid field of the heat map [default: the first species].
    #[arg(long)]
    pub field: Option<String>,
    /// The per-cell field that colours the cells [default: the cell type].
    #[arg(long = "cells-by", value_name = "NAME")]
    pub cells_by: Option<String>,
    /// What the pictures show: `domain`, `tissue` (its bounding box over all frames, with a
    /// margin) or a window X0,X1,Y0,Y1.
    #[arg(long, value_name = "WHAT", default_value = "domain", value_parser = parse_zoom)]
    pub zoom: ZoomArg,
    /// One movie of all frames instead of a picture per frame: animation.png, an animated PNG
    /// (plays in web browsers; no other tool needed).
    #[arg(long)]
    pub animate: bool,
    /// With --animate: animation.mp4 instead, made by ffmpeg (which must be on the PATH).
    #[arg(long, requires = "animate")]
    pub mp4: bool,
    /// Frames per second of the movie.
    #[arg(long, default_value_t = 10, requires = "animate")]
    pub fps: u16,
    /// Where the pictures go [default: DIR].
    #[arg(short = 'o', long = "out", value_name = "OUTDIR")]
    pub out: Option<PathBuf>,
}

/// The options a run folder's pictures are drawn with: the model's name, its cell types'
/// names and colours, from the run's `run.json` where it has one.
pub fn options_for_run(dir: &Path) -> RenderOptions {
    let manifest: serde_json::Value = std::fs::read_to_string(dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    let type_names: Vec<String> =
        serde_json::from_value(manifest["cell_types"].clone()).unwrap_or_default();
    let type_colours: Vec<Option<[u8; 3]>> = manifest["cell_type_colours"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|c| c.as_str().and_then(crate::text::parse_colour))
                .collect()
        })
        .unwrap_or_default();
    RenderOptions {
        type_names,
        type_colours,
        title: manifest["model"]["name"].as_str().map(str::to_string),
        ..RenderOptions::default()
    }
}

/// Runs `polymorph render`; returns the exit code.
pub fn render(args: &RenderArgs) -> i32 {
    let (domain, zoom) = match args.zoom {
        ZoomArg::Domain => (None, Zoom::Domain),
        ZoomArg::Tissue => (None, Zoom::Tissue),
        ZoomArg::Window(w) => (Some(w), Zoom::Domain),
    };
    let opts = RenderOptions {
        field: args.field.clone(),
        cells_by: args.cells_by.clone(),
        domain,
        zoom,
        ..options_for_run(&args.dir)
    };
    let out = args.out.clone().unwrap_or_else(|| args.dir.clone());
    let done = if !args.animate {
        render_folder(&args.dir, &opts, &out)
            .map(|files| format!("{} picture(s) in {}", files.len(), out.display()))
    } else {
        let format = if args.mp4 {
            MovieFormat::Mp4
        } else {
            MovieFormat::Apng
        };
        render_movie(&args.dir, &opts, &out, format, args.fps).map(|m| {
            format!(
                "{}: {} frames of {} x {} pixels at {} per second",
                m.path.display(),
                m.frames,
                m.width,
                m.height,
                args.fps
            )
        })
    };
    match done {
        Ok(line) => {
            eprintln!("{line}");
            exit::OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                RenderError::Unwritable { .. }
                | RenderError::Write { .. }
                | RenderError::Movie { .. } => exit::IO,
                _ => exit::INVALID,
            }
        }
    }
}
