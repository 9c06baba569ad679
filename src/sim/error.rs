//! Why a run cannot start, continue or go on: each failure carries its data (the species,
//! cell, vertex or grid node, the value, the step and the time), and its words are written
//! here, once, so that a library caller matches on the data and the command line prints the
//! text.

pub use super::diagnose::Cause;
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
    /// A species value that is not a finite number after a chemistry step; `cause` is the
    /// reaction's first operation that gave such a value from finite ones, if one did (else
    /// the step itself made it).
    #[error("species {species} is {} at {node}", readable(*value))]
    NonFinite {
        species: usize,
        node: GridNode,
        value: f64,
        culprit: Option<Box<Culprit>>,
    },
    #[error(transparent)]
    Coupling(#[from] CouplingError),
    /// The explicit chemistry step would blow up with the present coefficients.
    #[error("{0}")]
    Unstable(StabilityError),
    #[error(transparent)]
    Chemistry(#[from] ChemistryError),
}

/// A reaction that gave a value that is not a number from finite concentrations: the
/// species whose reaction it is, where and when, and the operation that did it.
#[derive(Debug, Clone, PartialEq)]
pub struct Culprit {
    pub species: usize,
    pub name: String,
    pub node: GridNode,
    pub time: f64,
    pub cause: Cause,
}

/// What stopped a run: the value that is not a finite number and where it is, or the stage
/// that could not run.
#[derive(Debug, Clone, PartialEq)]
pub enum Failure {
    /// A species on the grid after a chemistry step; `culprit`: the reaction that made it.
    Species {
        species: usize,
        name: String,
        node: GridNode,
        value: f64,
        culprit: Option<Box<Culprit>>,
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
    /// A cell rule's value in one cell; `cause`: the rule's operation that made it.
    Rule {
        rule: String,
        cell: usize,
        birth_id: u64,
        centroid: (f64, f64),
        value: f64,
        cause: Option<Cause>,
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
    /// A vertex beyond the domain by more than the domain's own width or height: flung away
    /// (`from .. to` is the domain along `axis`).
    Outside {
        cell: usize,
        vertex: usize,
        birth_id: u64,
        axis: char,
        value: f64,
        from: f64,
        to: f64,
    },
    /// A vertex that moved further in one step than `limit` (lmax): faster than contacts and
    /// remeshing can follow.
    Jump {
        cell: usize,
        vertex: usize,
        birth_id: u64,
        distance: f64,
        limit: f64,
    },
    /// A cell that turned inside out or lost more than half its area in one step.
    Collapse {
        cell: usize,
        birth_id: u64,
        before: f64,
        after: f64,
        advice: StepAdvice,
    },
    /// A cell whose outline is no longer a simple polygon (found as a frame is written).
    Shape {
        cell: usize,
        birth_id: u64,
        defect: crate::io::off::PolygonDefect,
    },
    /// A cell state after the cells' step (`initial`: its value at the start).
    State {
        state: String,
        cell: usize,
        birth_id: u64,
        initial: bool,
        value: f64,
    },
    /// The stiff integrator's matrix of a cell is singular.
    Singular {
        cell: usize,
        birth_id: u64,
        cell_dt: f64,
    },
    /// A grid stage that failed.
    Stage { stage: Stage, error: StageError },
}

/// The force that limits the step most in a cell that collapsed, by a rough estimate of the
/// explicit step each force allows there (semi-implicit Euler on its stiffness, at the
/// cell's shortest edge): the term to lower, or the step to use instead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepAdvice {
    /// The setting's name in the model (`bending_stiffness`, `repulsion_stiffness`, ...).
    pub term: &'static str,
    pub value: f64,
    /// The largest step it allows, about.
    pub dt_limit: f64,
    pub dt: f64,
}

impl fmt::Display for StepAdvice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the stiffest force there is `{}` = {}, which allows a step of about {} (dt = {}): lower it, or use dt = {} or less",
            self.term,
            readable(self.value),
            crate::text::sig3(self.dt_limit),
            readable(self.dt),
            crate::text::sig3(self.dt_limit / 2.0)
        )
    }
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
            | Failure::Vertex { value, .. }
            | Failure::State { value, .. } => Some(value),
            Failure::Edge { length, .. } => Some(length),
            Failure::Outside { value, .. } => Some(value),
            Failure::Jump { distance, .. } => Some(distance),
            Failure::Collapse { after, .. } => Some(after),
            Failure::Shape { .. } | Failure::Stage { .. } | Failure::Singular { .. } => None,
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
            // Written whole by `NumericalFailure::fmt`.
            Failure::Outside { .. }
            | Failure::Jump { .. }
            | Failure::Collapse { .. }
            | Failure::Shape { .. } => Ok(()),
            Failure::State {
                state,
                initial: false,
                ..
            } => write!(f, "the state `{state}`"),
            Failure::State {
                state,
                initial: true,
                ..
            } => {
                write!(f, "the initial value of the state `{state}`")
            }
            Failure::Singular { cell_dt, .. } => write!(
                f,
                "the stiff integrator's matrix I / (h gamma) - J is singular (cell_dt = {});",
                readable(*cell_dt)
            ),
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
            Failure::Outside { .. }
            | Failure::Jump { .. }
            | Failure::Collapse { .. }
            | Failure::Shape { .. } => Ok(()),
            Failure::State { cell, birth_id, .. } | Failure::Singular { cell, birth_id, .. } => {
                write!(f, "in cell {cell} (birth id {birth_id})")
            }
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

    /// The model's operation that first gave a value that is not a number, if one did: a
    /// failure with a cause is the model's, not the step size's.
    pub fn cause(&self) -> Option<&Cause> {
        match &self.failure {
            Failure::Species {
                culprit: Some(c), ..
            } => Some(&c.cause),
            Failure::Rule { cause, .. } => cause.as_ref(),
            _ => None,
        }
    }

    fn cause_words(&self, cause: &Cause) -> String {
        match &self.failure {
            Failure::Species {
                culprit: Some(c), ..
            } => format!(
                "it came from the reaction of `{}`, which gave a value that is not a number at t = {} at {}: {cause}",
                c.name,
                tidy(c.time),
                c.node
            ),
            _ => format!("it came from the rule's expression: {cause}"),
        }
    }
}

impl fmt::Display for NumericalFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = format!("at step {} (t = {})", self.step, tidy(self.time));
        match &self.failure {
            Failure::Outside {
                cell,
                vertex,
                birth_id,
                axis,
                value,
                from,
                to,
            } => {
                return write!(
                    f,
                    "vertex {vertex} of cell {cell} (birth id {birth_id}) left the domain {at}: its {axis} is {}, the domain is {} .. {} (a cell flung away by a force or an acceleration far too large for the step)",
                    readable(*value),
                    readable(*from),
                    readable(*to)
                );
            }
            Failure::Jump {
                cell,
                vertex,
                birth_id,
                distance,
                limit,
            } => {
                return write!(
                    f,
                    "vertex {vertex} of cell {cell} (birth id {birth_id}) moved {} in one step {at}, more than lmax = {}: faster than contacts and remeshing can follow",
                    readable(*distance),
                    readable(*limit)
                );
            }
            Failure::Collapse {
                cell,
                birth_id,
                before,
                after,
                advice,
            } => {
                let what = if *after <= 0.0 {
                    "turned inside out"
                } else {
                    "lost more than half its area"
                };
                return write!(
                    f,
                    "cell {cell} (birth id {birth_id}) {what} in one step {at}: its area went from {} to {}; {advice}",
                    readable(*before),
                    readable(*after)
                );
            }
            Failure::Shape {
                cell,
                birth_id,
                defect,
            } => {
                return write!(
                    f,
                    "the outline of cell {cell} (birth id {birth_id}) is no longer a simple polygon {at}: {defect}"
                );
            }
            _ => {}
        }
        self.failure.quantity(f)?;
        if let Some(v) = self.value() {
            write!(f, " is {}", readable(v))?;
        }
        write!(f, " at step {} (t = {}) ", self.step, tidy(self.time))?;
        self.failure.place(f)?;
        if let Some(cause) = self.cause() {
            write!(f, "; {}", self.cause_words(cause))?;
        }
        Ok(())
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
    /// A big allocation that cannot be had.
    #[error(transparent)]
    Memory(#[from] super::memory::MemoryError),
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
