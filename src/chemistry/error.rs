//! What the chemistry refuses or reports: bad inputs, an unstable step, a non-finite value.

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChemistryError {
    /// Inputs that do not fit the grid or the species (what and where in the message).
    #[error("chemistry: {0}")]
    Input(String),
    #[error(transparent)]
    Unstable(#[from] StabilityError),
    /// A NaN or infinity appeared.
    #[error(
        "chemistry: species {species} became {value} at node ({i}, {j}) (x = {x}, y = {y}) at t = {t}"
    )]
    NonFinite {
        species: usize,
        i: usize,
        j: usize,
        x: f64,
        y: f64,
        t: f64,
        value: f64,
    },
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    Diffusion,
    Advection,
    Decay,
    /// The sum of the diffusion, advection and decay numbers, each over its limit.
    Combined,
}

/// An explicit step that would blow up (its message is written in [`super::stability`]).
#[derive(Debug, Clone, PartialEq)]
pub struct StabilityError {
    pub species: String,
    pub limit: Limit,
    /// The number at this dt, and its bound.
    pub value: f64,
    pub bound: f64,
    pub dt: f64,
    /// The largest stable dt.
    pub max_dt: f64,
    /// The coefficient behind the number (D, |v| or k; 0 for the combined number).
    pub coefficient: f64,
    /// With `substep = on`: the sub-steps per step it would take (above
    /// [`MAX_SUBSTEPS`](super::stability::MAX_SUBSTEPS)); 0 otherwise.
    pub substeps_needed: f64,
}
