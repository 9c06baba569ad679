//! Parameter sweeps and replicate studies: the Cartesian product of `--vary` values times
//! `--replicates`, each run in its own folder `DIR/run_NNNN/`.
//!
//! One code path runs a run, here or on a cluster: `polymorph sweep-task DIR ID`
//! ([`task`]), which skips a finished run, resumes one with a checkpoint and starts any other
//! afresh. A local sweep ([`local`]) starts `sweep-task` children, `--jobs` at a time; a SLURM
//! sweep ([`slurm`]) is a job array whose tasks call it. [`collect`] joins the runs'
//! parameters with their summaries into one table.

pub mod collect;
pub mod error;
pub mod folder;
pub mod local;
pub mod plan;
pub mod slurm;
pub mod spec;
pub mod task;

pub use error::Error;
