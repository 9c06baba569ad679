//! What can go wrong reading an SBML file: every error names where in the XML it arose.

use std::fmt;

/// A place in the XML text: 1-based line and column, and the byte offset (for a source label).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Location {
    pub line: u32,
    pub col: u32,
    pub offset: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}", self.line, self.col)
    }
}

/// Which element an error is about: its tag and, where it has one, its SBML id.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Element {
    pub tag: String,
    pub id: Option<String>,
}

impl fmt::Display for Element {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.id {
            Some(id) => write!(f, "<{}> '{id}'", self.tag),
            None => write!(f, "<{}>", self.tag),
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SbmlError {
    #[error("cannot read {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },

    #[error("{at}: malformed XML: {message}")]
    Xml { message: String, at: Location },

    #[error("{at}: not an SBML file: {message}")]
    NotSbml { message: String, at: Location },

    /// A feature of SBML that the reader does not support: refused, never dropped.
    #[error("{at}: {element}: {feature} is not supported")]
    Unsupported {
        element: Element,
        feature: String,
        at: Location,
    },

    /// MathML that cannot be read: an unknown operator, a wrong number of arguments, a
    /// number that does not parse.
    #[error("{at}: malformed MathML in {element}: {message}")]
    MathMl {
        element: Element,
        message: String,
        at: Location,
    },

    /// A document that breaks one of SBML's rules (a missing attribute, an unknown or
    /// duplicate id, a rule on a constant, a cycle of definitions).
    #[error("{at}: invalid SBML in {element}: {message}")]
    Invalid {
        element: Element,
        message: String,
        at: Location,
    },
}

impl SbmlError {
    /// Where the error arose (none for a file that could not be read).
    pub fn location(&self) -> Option<Location> {
        match self {
            SbmlError::Io { .. } => None,
            SbmlError::Xml { at, .. }
            | SbmlError::NotSbml { at, .. }
            | SbmlError::Unsupported { at, .. }
            | SbmlError::MathMl { at, .. }
            | SbmlError::Invalid { at, .. } => Some(*at),
        }
    }
}

pub type Result<T, E = SbmlError> = std::result::Result<T, E>;
