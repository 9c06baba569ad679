//! Chemistry on the grid (physics.md section 5): species fields, diffusion, advection,
//! reactions, boundaries, time schemes and the stability guard.
//!
//! The grid solver for
//!
//! ```text
//! dc/dt = div(D grad c) (with alpha D on y faces) - div(v c) + R(c, t)
//! ```
//!
//! on a uniform rectangular grid of `nx x ny` nodes, node (i, j) at x0 + i dx, y0 + j dy and at
//! index j * nx + i. Boundary nodes are grid nodes on the domain edge: a Dirichlet side fixes
//! them, a Neumann or zero-flux side mirrors the neighbour across the edge (ghost node
//! c_{-1} = c_1 + 2 h g, g the outward normal derivative). Each species is one contiguous
//! `Vec<f64>`. See `docs/chemistry.md` for the discretisation, the splitting and the orders.
//!
//! The engine owns a [`Chemistry`], hands it the per-step inputs ([`StepInputs`]: borrowed
//! diffusivities, decay rates, boundary values, velocities) and a [`Reactions`] implementation
//! (the JIT node kernel), and calls [`Chemistry::step`] or [`Chemistry::advance`] ([`Chemistry::step_to`] when Dirichlet
//! values change during the step).

pub mod advection;
mod dirichlet;
mod error;
mod explicit;
mod grid;
mod implicit;
mod inputs;
mod operator;
mod solver;
pub mod stability;

pub use dirichlet::SideValues;
pub use error::{ChemistryError, InputError};
pub use grid::{Grid, NodeValues, max_of};
pub use inputs::{BoundaryCondition, Reactions, Schemes, SpeciesInputs, StepInputs, Velocity};
pub use solver::{ADI_STARTUP_STEPS, Chemistry};
pub use stability::{SpeciesBounds, StabilityError};
