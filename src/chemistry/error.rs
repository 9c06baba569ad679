//! What the chemistry refuses or reports: bad inputs, an unstable step, a non-finite value.

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChemistryError {
    /// Inputs that do not fit the grid or the species.
    #[error("chemistry: {0}")]
    Input(#[from] InputError),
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

/// Which per-node coefficient of a species.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Coefficient {
    Diffusivity,
    Decay,
}

impl Coefficient {
    pub fn name(self) -> &'static str {
        match self {
            Coefficient::Diffusivity => "diffusivity",
            Coefficient::Decay => "decay rate",
        }
    }
}

/// Inputs that do not fit the grid or the species: a caller's mistake, not the model's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum InputError {
    #[error("grid of {nx} x {ny} nodes: the solver needs at least 3 nodes in each direction")]
    GridTooSmall { nx: usize, ny: usize },
    #[error("grid spacing {name} = {value} must be positive and finite")]
    Spacing { name: &'static str, value: f64 },
    #[error("grid origin ({x0}, {y0}) must be finite")]
    Origin { x0: f64, y0: f64 },
    #[error("advance needs at least one sub-step")]
    NoSubsteps,
    #[error("time step dt = {dt} must be positive and finite")]
    Step { dt: f64 },
    #[error("inputs for {given} species given, the solver holds {held}")]
    SpeciesCount { given: usize, held: usize },
    #[error("species {species}: {} has {got} values, the grid has {nodes} nodes ({nx} x {ny})", .what.name())]
    NodeCount {
        species: usize,
        what: Coefficient,
        got: usize,
        nodes: usize,
        nx: usize,
        ny: usize,
    },
    #[error("species {species}: {} = {value} is not finite", .what.name())]
    NotFinite {
        species: usize,
        what: Coefficient,
        value: f64,
    },
    #[error("species {species}: anisotropy {value} must be non-negative and finite")]
    Anisotropy { species: usize, value: f64 },
    #[error("species {species}: {side} boundary has {got} values, the side has {len} nodes")]
    BoundaryLength {
        species: usize,
        side: &'static str,
        got: usize,
        len: usize,
    },
    #[error(
        "species {species}: end-of-step values given for its {side} side, which is not Dirichlet"
    )]
    EndNotDirichlet { species: usize, side: &'static str },
    #[error("species {species} is advected but no velocity field was given")]
    NoVelocity { species: usize },
    #[error("velocity {name} has {got} values, the grid has {nodes} nodes")]
    VelocityLength {
        name: &'static str,
        got: usize,
        nodes: usize,
    },
}
