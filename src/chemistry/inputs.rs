//! What a step reads besides the concentrations: per-species coefficients and boundary
//! values, node velocities, the reaction source and the schemes.

use super::grid::NodeValues;
use crate::ir::model::{
    AdvectionScheme, DiffusionForm, DiffusionScheme, Numerics, ReactionScheme, Side,
};

/// The condition on one side for one species; values run along the side (south to north on
/// west and east, west to east on south and north).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum BoundaryCondition<'a> {
    ZeroFlux,
    /// The node values on the side.
    Dirichlet(&'a [f64]),
    /// The outward normal derivative dc/dn at each node of the side.
    Neumann(&'a [f64]),
}

/// What one species needs for a step.
#[derive(Debug, Clone, Copy)]
pub struct SpeciesInputs<'a> {
    pub diffusivity: NodeValues<'a>,
    /// alpha: the y faces carry alpha D.
    pub anisotropy: f64,
    /// Linear decay rate k used by the exponential reaction update (R itself includes -k c).
    pub decay: NodeValues<'a>,
    /// Indexed by [`Side`] order: west, east, south, north.
    pub boundaries: [BoundaryCondition<'a>; 4],
    /// Whether -div(v c) applies to this species.
    pub advected: bool,
}

impl<'a> SpeciesInputs<'a> {
    /// Uniform isotropic diffusion, zero flux everywhere, no decay, no advection.
    pub fn uniform(diffusivity: f64) -> SpeciesInputs<'a> {
        SpeciesInputs {
            diffusivity: NodeValues::Uniform(diffusivity),
            anisotropy: 1.0,
            decay: NodeValues::Uniform(0.0),
            boundaries: [BoundaryCondition::ZeroFlux; 4],
            advected: false,
        }
    }

    pub fn boundary(&self, side: Side) -> BoundaryCondition<'a> {
        self.boundaries[side as usize]
    }
}

/// Node velocities (index j * nx + i), for advection.
#[derive(Debug, Clone, Copy)]
pub struct Velocity<'a> {
    pub vx: &'a [f64],
    pub vy: &'a [f64],
}

/// Everything a step reads besides the concentrations.
#[derive(Debug, Clone)]
pub struct StepInputs<'a> {
    pub species: Vec<SpeciesInputs<'a>>,
    pub velocity: Option<Velocity<'a>>,
}

/// Reaction rates R_s, supplied by the caller (the engine's JIT node kernel, or plain Rust).
///
/// Called in parallel on disjoint blocks of whole rows: `c[s]` holds species s at the nodes
/// `first .. first + c[s].len()` at time `t`, and `out[s]` (same length) receives R_s there.
/// The rate at a node may depend only on that node, so any blocking gives the same result.
pub trait Reactions: Sync {
    fn rates(&self, t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]);
}

impl<F: Fn(f64, usize, &[&[f64]], &mut [&mut [f64]]) + Sync> Reactions for F {
    fn rates(&self, t: f64, first: usize, c: &[&[f64]], out: &mut [&mut [f64]]) {
        self(t, first, c, out)
    }
}

/// The schemes of a run (the model's `numerics`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schemes {
    pub diffusion: DiffusionScheme,
    pub form: DiffusionForm,
    pub advection: AdvectionScheme,
    pub reaction: ReactionScheme,
}

impl Schemes {
    pub fn from_numerics(n: &Numerics) -> Schemes {
        Schemes {
            diffusion: n.diffusion,
            form: n.diffusion_form,
            advection: n.advection,
            reaction: n.reaction,
        }
    }
}

impl Default for Schemes {
    fn default() -> Schemes {
        Schemes {
            diffusion: DiffusionScheme::Explicit,
            form: DiffusionForm::Conservative,
            advection: AdvectionScheme::VanLeer,
            reaction: ReactionScheme::Explicit,
        }
    }
}
