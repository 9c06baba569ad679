//! The stability guard: the explicit scheme's numbers per species, checked before a run.
//!
//! - diffusion number D dt (1/dx^2 + alpha/dy^2) <= 1/2 (forward Euler on the 5-point
//!   operator: its most negative eigenvalue is -4 D (1/dx^2 + alpha/dy^2), and dt |lambda|
//!   <= 2; for dx = dy this is the seed's dt <= dx^2 / (2 D (1 + alpha))). LOD and ADI have no
//!   limit.
//! - advection (CFL) number |v| dt (1/dx + 1/dy) <= 1 for upwind and central, <= 1/2 for the
//!   limited schemes (TVD with forward Euler); advection is explicit in every scheme.
//! - decay number k dt <= 2 with explicit reactions; the exponential update has no limit.
//! - combined: where two or more of these act in the same forward-Euler update, the sum of
//!   each number over its limit must be <= 1. Each limit alone is not enough: upwind with
//!   explicit diffusion at Courant number C and r = D dt/dx^2 has the amplification factor
//!   1 - 2 (C + 2 r) - k dt at the grid's highest wave number, so it is stable only if
//!   C + 2 r + k dt / 2 <= 1 (the sum of the three ratios); for the limited schemes Harten's
//!   TVD condition gives 2 C + 2 r <= 1 likewise. The central scheme is left out of the sum:
//!   its forward-Euler condition is of another kind (v^2 dt <= 2 D, not guarded).

pub use super::error::{Limit, StabilityError};
use super::grid::Grid;
use crate::ir::model::{AdvectionScheme, DiffusionScheme, ReactionScheme};
use std::fmt;

pub const DIFFUSION_LIMIT: f64 = 0.5;
pub const DECAY_LIMIT: f64 = 2.0;
/// The most sub-steps `substep = on` takes per step: beyond that the run would crawl (or, for a
/// coefficient near overflow, never end), and a smaller dt or an implicit scheme is the fix.
pub const MAX_SUBSTEPS: usize = 10_000;

/// D dt (1/dx^2 + alpha/dy^2).
pub fn diffusion_number(dx: f64, dy: f64, d: f64, alpha: f64, dt: f64) -> f64 {
    d * (dt * (1.0 / (dx * dx) + alpha / (dy * dy)))
}

/// |v| dt (1/dx + 1/dy): bounds |vx| dt/dx + |vy| dt/dy for any direction of v.
pub fn advection_number(dx: f64, dy: f64, speed: f64, dt: f64) -> f64 {
    speed * dt * (1.0 / dx + 1.0 / dy)
}

pub fn advection_limit(scheme: AdvectionScheme) -> f64 {
    match scheme {
        AdvectionScheme::Upwind | AdvectionScheme::Central => 1.0,
        AdvectionScheme::VanLeer | AdvectionScheme::Minmod => 0.5,
    }
}

/// The largest values a species' coefficients take in the run.
#[derive(Debug, Clone, PartialEq)]
pub struct SpeciesBounds {
    pub species: String,
    pub d_max: f64,
    pub anisotropy: f64,
    /// Largest |v| (0 if the species is not advected).
    pub speed_max: f64,
    /// Largest linear decay rate -dR/dc.
    pub decay_max: f64,
}

impl std::error::Error for StabilityError {}

impl fmt::Display for StabilityError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let s3 = crate::text::sig3;
        let (what, coef, fix) = match self.limit {
            Limit::Diffusion => (
                "explicit diffusion number D dt (1/dx^2 + alpha/dy^2)",
                format!("D = {}", s3(self.coefficient)),
                "or `numerics { diffusion = lod }` or `numerics { diffusion = adi }`, which are stable for any dt",
            ),
            Limit::Advection => (
                "advection CFL number |v| dt (1/dx + 1/dy)",
                format!("|v| = {}", s3(self.coefficient)),
                "or `numerics { substep = on }` to sub-step automatically (advection is explicit in every scheme)",
            ),
            Limit::Decay => (
                "explicit decay number k dt",
                format!("k = {}", s3(self.coefficient)),
                "or `numerics { reaction = exponential }`, which is stable for any dt",
            ),
            Limit::Combined => (
                "combined forward-Euler number (the diffusion, advection and decay numbers, each \
                 over its limit, summed)",
                "each number alone within its limit".to_string(),
                "or `numerics { substep = on }`, or an implicit diffusion scheme (`numerics { \
                 diffusion = lod }` or `adi`), which leaves only advection and decay in the sum",
            ),
        };
        write!(
            f,
            "species `{}` would be unstable: the {what} is {} at dt = {} ({coef}), above the limit {}; \
             use dt <= {} (numerics.chemistry_dt), {fix}",
            self.species,
            s3(self.value),
            self.dt,
            self.bound,
            s3(self.max_dt),
        )?;
        if self.substeps_needed > 0.0 {
            write!(
                f,
                " (`substep = on` would take {} sub-steps per step, more than the {MAX_SUBSTEPS} \
                 it allows)",
                s3(self.substeps_needed)
            )?;
        }
        Ok(())
    }
}

/// Checks every species at step dt. Returns the number of equal sub-steps that makes every
/// number stable: 1 if dt is stable, more only if `substep` allows it; otherwise the first
/// violated limit as an error.
pub fn check(
    grid: &Grid,
    diffusion: DiffusionScheme,
    advection: AdvectionScheme,
    reaction: ReactionScheme,
    substep: bool,
    dt: f64,
    species: &[SpeciesBounds],
) -> Result<usize, StabilityError> {
    let mut worst: f64 = 1.0;
    let mut first = None;
    for s in species {
        let mut numbers = Vec::new();
        if diffusion == DiffusionScheme::Explicit {
            numbers.push((
                Limit::Diffusion,
                diffusion_number(grid.dx, grid.dy, s.d_max, s.anisotropy, dt),
                DIFFUSION_LIMIT,
                s.d_max,
            ));
        }
        if s.speed_max > 0.0 {
            numbers.push((
                Limit::Advection,
                advection_number(grid.dx, grid.dy, s.speed_max, dt),
                advection_limit(advection),
                s.speed_max,
            ));
        }
        if reaction == ReactionScheme::Explicit {
            numbers.push((Limit::Decay, s.decay_max * dt, DECAY_LIMIT, s.decay_max));
        }
        // The terms share one forward-Euler update: their ratios add up (see the module
        // docs); central advection is not part of this bound.
        let combined: f64 = numbers
            .iter()
            .filter(|n| !(n.0 == Limit::Advection && advection == AdvectionScheme::Central))
            .map(|n| n.1 / n.2)
            .sum();
        let terms = numbers.iter().filter(|n| n.1 > 0.0).count();
        if terms >= 2 {
            numbers.push((Limit::Combined, combined, 1.0, 0.0));
        }
        for (limit, value, bound, coefficient) in numbers {
            let ratio = value / bound;
            if ratio > 1.0 || !ratio.is_finite() {
                worst = worst.max(ratio);
                first.get_or_insert(StabilityError {
                    species: s.species.clone(),
                    limit,
                    value,
                    bound,
                    dt,
                    max_dt: dt / ratio,
                    coefficient,
                    substeps_needed: 0.0,
                });
            }
        }
    }
    match first {
        None => Ok(1),
        Some(e) if !substep => Err(e),
        Some(e) if !worst.is_finite() || worst.ceil() > MAX_SUBSTEPS as f64 => {
            Err(StabilityError {
                substeps_needed: worst.ceil(),
                ..e
            })
        }
        Some(_) => Ok(worst.ceil() as usize),
    }
}
