//! `polymorph collect DIR`: every run of a sweep joined with its final summary (or, with
//! `--frames`, every frame) into one CSV.

use super::console::sweep_error;
use crate::exit;
use crate::sweep::collect;
use std::path::PathBuf;

#[derive(Debug, Clone, clap::Args)]
pub struct CollectArgs {
    /// The sweep folder.
    pub dir: PathBuf,
    /// One row per frame of every run instead of its final summary.
    #[arg(long)]
    pub frames: bool,
    /// Where the table goes (`-`: standard output) [default: DIR/collect.csv, with --frames
    /// DIR/collect_frames.csv].
    #[arg(short = 'o', long = "out", value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// Runs `polymorph collect`; returns the exit code.
pub fn collect(args: &CollectArgs) -> i32 {
    let table = match collect::collect(&args.dir, args.frames) {
        Ok(t) => t,
        Err(e) => return sweep_error(e),
    };
    let out = args.out.clone().unwrap_or_else(|| {
        args.dir.join(if args.frames {
            collect::FRAMES_TABLE
        } else {
            collect::TABLE
        })
    });
    if let Err(e) = collect::write(&out, &table.csv) {
        return sweep_error(e);
    }
    for w in &table.warnings {
        eprintln!("{w}");
    }
    eprintln!("{}", collect::progress(&args.dir, &table.states));
    if out != std::path::Path::new("-") {
        let rows = table.csv.lines().count().saturating_sub(1);
        eprintln!("{rows} rows in {}", out.display());
    }
    exit::OK
}
