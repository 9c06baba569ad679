//! Why a run cannot start, continue or go on: each failure carries its data (the species,
//! cell, vertex or grid node, the value, the step and the time), and its words are written
//! here, once, so that a library caller matches on the data and the command line prints the
//! text.

use super::numbers::{readable, tidy};
use crate::chemistry::{ChemistryError, StabilityError};
use crate::coupling::CouplingError;
use crate::ir::model::Side;
use std::fmt;

/// A node of the chemistry grid: its indices and position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridNode {
    pub i: usize,
    pub j: usize,
    pub x: f64,
    pub y: f64,
}

impl fmt::Display for GridNode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let GridNode { i, j, x, y } = self;
        write!(f, "grid node ({i}, {j}), x = {x}, y = {y}")
    }
}

/// A vertex array the engine checks after each mechanics step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VertexQuantity {
    X,
    Y,
    VelocityX,
    VelocityY,
}

impl VertexQuantity {
    pub fn name(self) -> &'static str {
        match self {
            VertexQuantity::X => "vertex x",
            VertexQuantity::Y => "vertex y",
            VertexQuantity::VelocityX => "vertex velocity x",
            VertexQuantity::VelocityY => "vertex velocity y",
        }
    }
}

/// A grid stage of the engine's step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stage {
    Scatter,
    Gather,
    Chemistry,
}

impl Stage {
    pub fn name(self) -> &'static str {
        match self {
            Stage::Scatter => "the scatter",
            Stage::Gather => "the gather",
            Stage::Chemistry => "the chemistry",
        }
    }
}

/// Why a grid stage stopped.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StageError {
    /// A species value that is not a finite number after a chemistry step.
    #[error("species {species} is {} at {node}", readable(*value))]
    NonFinite {
        species: usize,
        node: GridNode,
        value: f64,
    },
    #[error(transparent)]
    Coupling(#[from] CouplingError),
    /// The explicit chemistry step would blow up with the present coefficients.
    #[error("{0}")]
    Unstable(StabilityError),
    #[error(transparent)]
    Chemistry(#[from] ChemistryError),
}

/// What stopped a run: the value that is not a finite number and where it is, or the stage
/// that could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// A species on the grid after a chemistry step.
    Species {
        species: usize,
        name: String,
        node: GridNode,
        value: f64,
    },
    /// A species' initial value.
    Initial {
        species: usize,
        name: String,
        node: GridNode,
        value: f64,
    },
    /// The value of a Dirichlet side, which its side's nodes hold from the start.
    Boundary {
        species: usize,
        name: String,
        side: Side,
        node: GridNode,
        value: f64,
    },
    /// A cell rule's value in one cell.
    Rule {
        rule: String,
        cell: usize,
        birth_id: u64,
        centroid: (f64, f64),
        value: f64,
    },
    /// A diffusivity given by an expression that is negative in one cell.
    Diffusivity {
        species: usize,
        name: String,
        cell: usize,
        birth_id: u64,
        centroid: (f64, f64),
        value: f64,
    },
    /// A vertex's position or velocity; `vertex` counts within the cell.
    Vertex {
        quantity: VertexQuantity,
        cell: usize,
        vertex: usize,
        birth_id: u64,
        value: f64,
    },
    /// An edge far longer than remeshing allows (`limit` x lmax): the mechanics blew up. The
    /// edge starts at vertex `vertex` of the cell.
    Edge {
        cell: usize,
        vertex: usize,
        birth_id: u64,
        length: f64,
        limit: f64,
    },
    /// A grid stage that failed.
    Stage { stage: Stage, error: StageError },
}

impl Failure {
    /// The offending value (`None` when the failure is not one value, e.g. a stability limit).
    pub fn value(&self) -> Option<f64> {
        match *self {
            Failure::Species { value, .. }
            | Failure::Initial { value, .. }
            | Failure::Boundary { value, .. }
            | Failure::Rule { value, .. }
            | Failure::Diffusivity { value, .. }
            | Failure::Vertex { value, .. } => Some(value),
            Failure::Edge { length, .. } => Some(length),
            Failure::Stage { .. } => None,
        }
    }

    fn quantity(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Species { name, .. } => write!(f, "species `{name}`"),
            Failure::Initial { name, .. } => write!(f, "the initial value of species `{name}`"),
            Failure::Boundary { name, side, .. } => write!(
                f,
                "the boundary value of species `{name}` on its {} side (`boundary {} = dirichlet(...)`)",
                side.name(),
                side.name()
            ),
            Failure::Rule { rule, .. } => write!(f, "the rule value `{rule}`"),
            Failure::Diffusivity { name, .. } => write!(f, "the diffusivity of species `{name}`"),
            Failure::Vertex { quantity, .. } => write!(f, "{}", quantity.name()),
            Failure::Edge { limit, .. } => write!(f, "an edge's length (more than {limit} x lmax)"),
            Failure::Stage { stage, error } => write!(f, "{} failed: {error};", stage.name()),
        }
    }

    fn place(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Failure::Species { node, .. }
            | Failure::Initial { node, .. }
            | Failure::Boundary { node, .. } => write!(f, "at {node}"),
            Failure::Rule {
                cell,
                birth_id,
                centroid: (cx, cy),
                ..
            }
            | Failure::Diffusivity {
                cell,
                birth_id,
                centroid: (cx, cy),
                ..
            } => write!(
                f,
                "in cell {cell} (birth id {birth_id}, centroid ({cx:.4}, {cy:.4}))"
            ),
            Failure::Vertex {
                cell,
                vertex,
                birth_id,
                ..
            }
            | Failure::Edge {
                cell,
                vertex,
                birth_id,
                ..
            } => write!(f, "at vertex {vertex} of cell {cell} (birth id {birth_id})"),
            Failure::Stage { .. } => Ok(()),
        }
    }
}

/// A value that is not a finite number, or a stage that failed: the run stops.
#[derive(Debug, Clone, PartialEq)]
pub struct NumericalFailure {
    pub failure: Failure,
    pub step: u64,
    pub time: f64,
}

impl NumericalFailure {
    /// The offending value, if the failure is one value.
    pub fn value(&self) -> Option<f64> {
        self.failure.value()
    }
}

impl fmt::Display for NumericalFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.failure.quantity(f)?;
        if let Some(v) = self.value() {
            write!(f, " is {}", readable(v))?;
        }
        write!(f, " at step {} (t = {}) ", self.step, tidy(self.time))?;
        self.failure.place(f)
    }
}

impl std::error::Error for NumericalFailure {}

/// Why an engine could not be made.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("cannot read the tissue file {}: {source}", path.display())]
    Tissue {
        path: std::path::PathBuf,
        source: crate::io::off::OffError,
    },
    #[error(transparent)]
    Jit(#[from] crate::jit::codegen::JitError),
    /// The coupling cannot work on the model's grid.
    #[error(transparent)]
    Coupling(#[from] CouplingError),
    #[error("numerical failure at the start: {0}")]
    Numerical(NumericalFailure),
}

/// Why a saved state does not fit the engine it is restored into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RestoreError {
    #[error("species fields differ from the model")]
    SpeciesCount { stored: usize, model: usize },
    #[error("a species field has another size than the grid")]
    FieldSize {
        species: usize,
        stored: usize,
        nodes: usize,
    },
    /// The scatter of the restored tissue failed.
    #[error("{0}")]
    Scatter(NumericalFailure),
}
