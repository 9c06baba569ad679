//! What reading a .off file gives: the tissue, the remarks about it, and why a file was
//! rejected.

use std::fmt;

/// A tissue read from .off: flat, contiguous arrays (polygon p's vertices are
/// `x[offsets[p]..offsets[p+1]]`).
///
/// `offsets` has `cell_count() + 1` entries, starting at 0; `phase[p]` is the
/// phase (0 or 1) of polygon p. Polygons read by [`parse_off`](super::parse_off) are simple,
/// counter-clockwise and own their vertices.
#[derive(Debug, Clone, PartialEq)]
pub struct OffTissue {
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub offsets: Vec<usize>,
    pub phase: Vec<u8>,
}

impl Default for OffTissue {
    fn default() -> Self {
        Self::new()
    }
}

impl OffTissue {
    /// An empty tissue (no cells; `offsets == [0]`).
    pub fn new() -> Self {
        OffTissue {
            x: Vec::new(),
            y: Vec::new(),
            offsets: vec![0],
            phase: Vec::new(),
        }
    }

    /// Number of cells (polygons).
    pub fn cell_count(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Total number of vertices over all polygons.
    pub fn vertex_count(&self) -> usize {
        self.x.len()
    }

    /// The x and y coordinates of polygon `p`. Panics if `p >= cell_count()`.
    pub fn polygon(&self, p: usize) -> (&[f64], &[f64]) {
        let range = self.offsets[p]..self.offsets[p + 1];
        (&self.x[range.clone()], &self.y[range])
    }

    /// Appends a polygon as given (no validation, no re-orientation; see
    /// [`check_polygon`](super::check_polygon)). Panics if `x` and `y` differ in length.
    pub fn push_polygon(&mut self, x: &[f64], y: &[f64], phase: u8) {
        assert_eq!(
            x.len(),
            y.len(),
            "polygon x and y must have the same length"
        );
        if self.offsets.is_empty() {
            self.offsets.push(self.x.len());
        }
        self.x.extend_from_slice(x);
        self.y.extend_from_slice(y);
        self.offsets.push(self.x.len());
        self.phase.push(phase);
    }
}

/// A non-fatal remark about a tissue file (e.g. a clockwise face that was
/// re-oriented).
#[derive(Debug, Clone, PartialEq)]
pub struct OffWarning {
    /// 1-based line number.
    pub line: usize,
    pub message: String,
}

impl fmt::Display for OffWarning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

/// Why a tissue file was rejected: file, 1-based line (0 when the file could
/// not be read at all), reason, and an optional hint.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[error("{path}:{line}: {message}")]
pub struct OffError {
    pub path: String,
    pub line: usize,
    pub message: String,
    pub help: Option<String>,
}

impl OffError {
    pub fn new(path: &str, line: usize, message: impl Into<String>) -> Self {
        OffError {
            path: path.to_string(),
            line,
            message: message.into(),
            help: None,
        }
    }

    pub fn with_help(mut self, help: impl Into<String>) -> Self {
        self.help = Some(help.into());
        self
    }
}
