//! Parameter sweeps and replicate studies: the Cartesian product of `--vary` values times
//! `--replicates`, each run in its own folder `DIR/run_NNNN/`.
//!
//! One code path runs a run, here or on a cluster: `polymorph sweep-task DIR ID`
//! ([`task`]), which skips a finished run, resumes one with a checkpoint and starts any other
//! afresh. A local sweep ([`local`]) starts `sweep-task` children, `--jobs` at a time; a SLURM
//! sweep ([`slurm`]) is a job array whose tasks call it. [`collect`] joins the runs'
//! parameters with their summaries into one table.

pub mod collect;
pub mod local;
pub mod plan;
pub mod slurm;
pub mod spec;
pub mod task;

/// Why a sweep command stops: the exit code, what is wrong and, if there is one, what to do.
#[derive(Debug, Clone, PartialEq)]
pub struct Error {
    pub code: i32,
    pub message: String,
    pub help: Option<String>,
}

impl Error {
    pub fn new(code: i32, message: impl Into<String>) -> Error {
        Error {
            code,
            message: message.into(),
            help: None,
        }
    }

    pub fn help(mut self, help: impl Into<String>) -> Error {
        self.help = Some(help.into());
        self
    }
}

impl std::fmt::Display for Error {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}", self.message)?;
        if let Some(h) = &self.help {
            write!(f, "\n  help: {h}")?;
        }
        Ok(())
    }
}

impl From<spec::SpecError> for Error {
    fn from(e: spec::SpecError) -> Error {
        Error::new(crate::exit::USAGE, e.message).help(e.help)
    }
}
