//! Why a sweep command stops: one error type for every file of the sweep.

use super::spec::SpecError;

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

impl From<SpecError> for Error {
    fn from(e: SpecError) -> Error {
        Error::new(crate::exit::USAGE, e.message).help(e.help)
    }
}
