//! The mechanics of deformable polygon cells (PolyHoop physics; physics.md sections 1-4):
//! the tissue state ([`tissue`]), the per-cell forces ([`forces`]), contact with a cell list
//! ([`contact`]), remeshing, division and removal ([`topology`]), and the step that runs them
//! in order ([`step`]). Random draws come from keyed streams ([`random`]).

pub mod contact;
pub mod forces;
pub mod parallel;
pub mod params;
pub mod random;
pub mod stability;
pub mod step;
pub mod tissue;
pub mod topology;

pub use params::{CellInputs, Field, MechParams, PairField};
pub use step::{Mechanics, StepEvents};
pub use tissue::{ColumnKind, Tissue};
