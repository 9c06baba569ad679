//! `polymorph render DIR`: every frame of a run as a PNG, the grid field as a heat map and the
//! cells on top.

use crate::exit;
use crate::io::render::{RenderError, RenderOptions, render_folder};
use std::path::PathBuf;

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
    /// Where the PNGs go [default: DIR].
    #[arg(short = 'o', long = "out", value_name = "OUTDIR")]
    pub out: Option<PathBuf>,
}

/// Runs `polymorph render`; returns the exit code.
pub fn render(args: &RenderArgs) -> i32 {
    // The type names, from the run's manifest when it has one.
    let type_names: Vec<String> = std::fs::read_to_string(args.dir.join("run.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|j| serde_json::from_value(j["cell_types"].clone()).ok())
        .unwrap_or_default();
    let opts = RenderOptions {
        field: args.field.clone(),
        cells_by: args.cells_by.clone(),
        type_names,
        ..RenderOptions::default()
    };
    let out = args.out.clone().unwrap_or_else(|| args.dir.clone());
    match render_folder(&args.dir, &opts, &out) {
        Ok(files) => {
            eprintln!("{} picture(s) in {}", files.len(), out.display());
            exit::OK
        }
        Err(e) => {
            eprintln!("error: {e}");
            match e {
                RenderError::Unwritable { .. } | RenderError::Write { .. } => exit::IO,
                _ => exit::INVALID,
            }
        }
    }
}
