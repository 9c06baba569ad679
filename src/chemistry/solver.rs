//! The grid solver's state and its time step: the order of the passes of each scheme.

use super::dirichlet::{self, Ends, SideValues};
use super::error::{ChemistryError, Coefficient, InputError, StabilityError};
use super::grid::{Grid, NodeValues};
use super::inputs::{BoundaryCondition, Reactions, Schemes, SpeciesInputs, StepInputs};
use super::stability::{self, SpeciesBounds};
use super::{explicit, implicit, operator};
use crate::ir::model::{DiffusionScheme, ReactionScheme, Side};
use rayon::prelude::*;

/// Nodes per parallel block: a block's reaction rates stay in cache while its rows update, and
/// a small grid still has several blocks per thread. The results do not depend on it.
const BLOCK_NODES: usize = 2048;

/// ADI's first steps from t = 0 that are taken as two LOD half steps each
/// ([`Chemistry::startup_step`]; Rannacher, Numer. Math. 43, 1984). Four implicit half steps
/// leave no overshoot that tests/stability.rs can see.
pub const ADI_STARTUP_STEPS: u32 = 2;

/// The grid solver's state: one contiguous field per species and the time.
#[derive(Debug, Clone)]
pub struct Chemistry {
    grid: Grid,
    schemes: Schemes,
    conc: Vec<Vec<f64>>,
    next: Vec<Vec<f64>>,
    /// ADI's half-step sources (dt/2) S, one field per species.
    sources: Vec<Vec<f64>>,
    time: f64,
    /// One scratch per block of the explicit pass, kept between steps (no allocation per step).
    scratch: Vec<explicit::Scratch>,
}

impl Chemistry {
    /// `species` fields of zeros at t = 0.
    pub fn new(grid: Grid, schemes: Schemes, species: usize) -> Chemistry {
        Chemistry {
            grid,
            schemes,
            conc: vec![vec![0.0; grid.nodes()]; species],
            next: vec![vec![0.0; grid.nodes()]; species],
            sources: vec![vec![0.0; grid.nodes()]; species],
            scratch: Vec::new(),
            time: 0.0,
        }
    }

    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    pub fn schemes(&self) -> Schemes {
        self.schemes
    }

    pub fn species(&self) -> usize {
        self.conc.len()
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    pub fn set_time(&mut self, t: f64) {
        self.time = t;
    }

    pub fn concentration(&self, s: usize) -> &[f64] {
        &self.conc[s]
    }

    pub fn concentration_mut(&mut self, s: usize) -> &mut [f64] {
        &mut self.conc[s]
    }

    /// Sets species s from f(x, y).
    pub fn fill(&mut self, s: usize, f: impl Fn(f64, f64) -> f64) {
        let g = self.grid;
        for j in 0..g.ny {
            for i in 0..g.nx {
                self.conc[s][g.index(i, j)] = f(g.x(i), g.y(j));
            }
        }
    }

    /// Total amount of species s: the sum of c times the node areas (trapezoidal rule).
    pub fn mass(&self, s: usize) -> f64 {
        let g = &self.grid;
        let mut total = 0.0;
        for j in 0..g.ny {
            for i in 0..g.nx {
                total += self.conc[s][g.index(i, j)] * g.node_area(i, j);
            }
        }
        total
    }

    /// The largest D, |v| and decay rate of each species in these inputs, named by `names`.
    pub fn bounds(&self, names: &[&str], inputs: &StepInputs) -> Vec<SpeciesBounds> {
        let speed = inputs.velocity.map_or(0.0, |v| {
            v.vx.iter()
                .zip(v.vy)
                .map(|(a, b)| a.hypot(*b))
                .fold(0.0, f64::max)
        });
        inputs
            .species
            .iter()
            .enumerate()
            .map(|(s, sp)| SpeciesBounds {
                species: names
                    .get(s)
                    .map_or_else(|| format!("species {s}"), |n| n.to_string()),
                d_max: sp.diffusivity.max(),
                anisotropy: sp.anisotropy,
                speed_max: if sp.advected { speed } else { 0.0 },
                decay_max: sp.decay.max().max(0.0),
            })
            .collect()
    }

    /// The stability guard before stepping with dt: the number of equal sub-steps per dt
    /// (1 when dt is stable; more only with `substep`), or the limit that dt breaks.
    pub fn substeps(
        &self,
        dt: f64,
        names: &[&str],
        inputs: &StepInputs,
        substep: bool,
    ) -> Result<usize, StabilityError> {
        stability::check(
            &self.grid,
            self.schemes.diffusion,
            self.schemes.advection,
            self.schemes.reaction,
            substep,
            dt,
            &self.bounds(names, inputs),
        )
    }

    /// Advances `interval` in `substeps` equal steps.
    pub fn advance(
        &mut self,
        interval: f64,
        substeps: usize,
        inputs: &StepInputs,
        reactions: Option<&dyn Reactions>,
    ) -> Result<(), ChemistryError> {
        if substeps == 0 {
            return Err(InputError::NoSubsteps.into());
        }
        let dt = interval / substeps as f64;
        let t0 = self.time;
        for k in 0..substeps {
            self.step(dt, inputs, reactions)?;
            // Times from the interval's start, so sub-stepping does not accumulate round-off.
            self.time = t0 + (k + 1) as f64 * dt;
        }
        Ok(())
    }

    /// One step of length dt with the configured schemes, the Dirichlet values holding.
    ///
    /// Explicit: c += dt (L c + A c + R) at once (the seed's scheme). LOD and ADI: reactions
    /// and advection explicitly from c, then the implicit diffusion sweeps (Lie splitting).
    /// ADI's first [`ADI_STARTUP_STEPS`] steps from t = 0 are LOD half steps (Rannacher).
    /// With the exponential reaction scheme the increment is scaled by (1 - e^{-k dt})/(k dt),
    /// which treats the linear decay k exactly.
    pub fn step(
        &mut self,
        dt: f64,
        inputs: &StepInputs,
        reactions: Option<&dyn Reactions>,
    ) -> Result<(), ChemistryError> {
        self.step_to(dt, inputs, None, reactions)
    }

    /// [`Chemistry::step`] over which the Dirichlet values move from those of `inputs` (at
    /// the step's start) to `end` (at its end; per species, [`SideValues`]). The explicit
    /// scheme reads the start values; the implicit sweeps solve with the end values, ADI's
    /// intermediate stage with its own (see `dirichlet.rs`), so that both keep their order in
    /// time. The field ends with the end values.
    pub fn step_to(
        &mut self,
        dt: f64,
        inputs: &StepInputs,
        end: Option<&[SideValues]>,
        reactions: Option<&dyn Reactions>,
    ) -> Result<(), ChemistryError> {
        self.step_with(dt, inputs, end, reactions, false)
    }

    /// [`Chemistry::step_to`]; `startup`: a half step of ADI's start-up, whose LOD sweeps
    /// hold the exact intermediate values (see `dirichlet.rs`), so that ADI stays exact for
    /// solutions linear in t.
    fn step_with(
        &mut self,
        dt: f64,
        inputs: &StepInputs,
        end: Option<&[SideValues]>,
        reactions: Option<&dyn Reactions>,
        startup: bool,
    ) -> Result<(), ChemistryError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(InputError::Step { dt }.into());
        }
        self.validate(inputs)?;
        if let Some(e) = end {
            dirichlet::validate(&self.grid, &inputs.species, e)?;
        }
        // The first ADI_STARTUP_STEPS steps from t = 0 (a function of the time alone, so a
        // resumed run takes the same steps).
        if self.schemes.diffusion == DiffusionScheme::Adi
            && self.time < (ADI_STARTUP_STEPS as f64 - 0.5) * dt
        {
            return self.startup_step(dt, inputs, end, reactions);
        }
        for (s, sp) in inputs.species.iter().enumerate() {
            operator::impose_dirichlet(&self.grid, sp, &mut self.conc[s]);
        }
        let ends: Vec<Ends> = (inputs.species.iter().enumerate())
            .map(|(s, sp)| Ends::new(sp, end.map(|e| &e[s])))
            .collect();
        let sources = reactions.is_some() || inputs.species.iter().any(|s| s.advected);
        match self.schemes.diffusion {
            DiffusionScheme::Explicit => {
                self.explicit_pass(dt, inputs, reactions, true, true);
                self.finish(inputs);
                if end.is_some() {
                    for (s, sp) in inputs.species.iter().enumerate() {
                        operator::impose_dirichlet(
                            &self.grid,
                            &ends[s].at_end(sp),
                            &mut self.conc[s],
                        );
                    }
                }
            }
            // ADI with explicit reactions: the sources S = R + A c at t enter both half steps,
            // which keeps the steady state exact at any dt.
            DiffusionScheme::Adi if self.schemes.reaction == ReactionScheme::Explicit => {
                if sources {
                    self.explicit_pass(0.5 * dt, inputs, reactions, false, false);
                    std::mem::swap(&mut self.next, &mut self.sources);
                }
                for (s, sp) in inputs.species.iter().enumerate() {
                    self.adi_sweeps(s, sp, &ends[s], dt, sources);
                }
            }
            // LOD, and ADI with the exponential update: Lie splitting, the sources first.
            DiffusionScheme::Lod | DiffusionScheme::Adi => {
                if sources {
                    self.explicit_pass(dt, inputs, reactions, false, true);
                    self.finish(inputs);
                }
                let adi = self.schemes.diffusion == DiffusionScheme::Adi;
                for (s, sp) in inputs.species.iter().enumerate() {
                    if adi {
                        self.adi_sweeps(s, sp, &ends[s], dt, false);
                        continue;
                    }
                    let op = operator::Operator::new(&self.grid, sp, self.schemes.form);
                    let at_end = ends[s].at_end(sp);
                    let [west, east] = ends[s].lod_intermediate(&op, dt, startup);
                    let x_ends = [west.as_deref(), east.as_deref()];
                    implicit::solve_x(&op, dt, &self.conc[s], &mut self.next[s], x_ends);
                    operator::impose_dirichlet(&self.grid, &at_end, &mut self.next[s]);
                    let y_ends = ends[s].end_of(Side::South, Side::North);
                    implicit::solve_y(&op, dt, &self.next[s], &mut self.conc[s], y_ends);
                    operator::impose_dirichlet(&self.grid, &at_end, &mut self.conc[s]);
                }
            }
        }
        self.time += dt;
        Ok(())
    }

    /// Peaceman-Rachford's two half steps of species `s` (with the half-step sources of
    /// `self.sources` in both if `sources`). The x sweep's Dirichlet rows hold the
    /// intermediate values; its south and north rows are not read by the y sweep, whose
    /// Dirichlet rows fix them.
    fn adi_sweeps(&mut self, s: usize, sp: &SpeciesInputs, ends: &Ends, dt: f64, sources: bool) {
        let half = 0.5 * dt;
        let op = operator::Operator::new(&self.grid, sp, self.schemes.form);
        let extra = sources.then_some(&self.sources[s][..]);
        let [west, east] = ends.adi_intermediate(&op, half);
        let x_ends = [west.as_deref(), east.as_deref()];
        implicit::apply_y(&op, half, &self.conc[s], extra, &mut self.next[s]);
        implicit::solve_x(&op, half, &self.next[s], &mut self.conc[s], x_ends);
        implicit::apply_x(&op, half, &self.conc[s], extra, &mut self.next[s]);
        let y_ends = ends.end_of(Side::South, Side::North);
        implicit::solve_y(&op, half, &self.next[s], &mut self.conc[s], y_ends);
        operator::impose_dirichlet(&self.grid, &ends.at_end(sp), &mut self.conc[s]);
    }

    /// Rannacher's start-up for ADI: a step from t = 0 as two LOD steps of dt/2 (the
    /// Dirichlet values at the middle linearly between start and end).
    ///
    /// Peaceman-Rachford damps the grid's highest modes by (1 - a/2)/(1 + a/2) per step,
    /// about -1 at a large diffusion number a, so a jump in the initial data (a Dirichlet wall
    /// next to a zero field) rings for hundreds of steps: 1.84 next to a wall held at 1, and
    /// still 40 % off there 40 steps later, at D dt / dx^2 = 284. The implicit Euler sweeps of
    /// LOD damp those modes by 1/(1 + a) instead. The start-up's local errors are O(dt^2),
    /// so ADI stays second order in time.
    fn startup_step(
        &mut self,
        dt: f64,
        inputs: &StepInputs,
        end: Option<&[SideValues]>,
        reactions: Option<&dyn Reactions>,
    ) -> Result<(), ChemistryError> {
        let t0 = self.time;
        let schemes = self.schemes;
        self.schemes.diffusion = DiffusionScheme::Lod;
        let half = 0.5 * dt;
        let done = match end {
            None => self.step(half, inputs, reactions).and_then(|()| {
                self.time = t0 + half;
                self.step(half, inputs, reactions)
            }),
            Some(end) => self.startup_halves(half, inputs, end, reactions, t0),
        };
        self.schemes = schemes;
        self.time = t0 + dt;
        done
    }

    /// The start-up's two half steps when the Dirichlet values move: to the middle values,
    /// then from them to the end.
    fn startup_halves(
        &mut self,
        half: f64,
        inputs: &StepInputs,
        end: &[SideValues],
        reactions: Option<&dyn Reactions>,
        t0: f64,
    ) -> Result<(), ChemistryError> {
        let mids: Vec<[Option<Vec<f64>>; 4]> = (inputs.species.iter().enumerate())
            .map(|(s, sp)| Ends::new(sp, Some(&end[s])).midpoint())
            .collect();
        let mid_values: Vec<SideValues> = mids
            .iter()
            .map(|m| std::array::from_fn(|k| m[k].as_deref()))
            .collect();
        self.step_with(half, inputs, Some(&mid_values), reactions, true)?;
        self.time = t0 + half;
        let at_mid = StepInputs {
            species: (inputs.species.iter().zip(&mid_values))
                .map(|(sp, m)| Ends::new(sp, Some(m)).at_end(sp))
                .collect(),
            velocity: inputs.velocity,
        };
        self.step_with(half, &at_mid, Some(end), reactions, true)
    }

    /// Sets the nodes of every Dirichlet side to the given values (corners: the later side in
    /// west, east, south, north order wins), as a step does at its start and end. The engine
    /// uses it on the initial field and at the end of each chemistry interval, so that the
    /// fields hold the boundary values of their own time.
    pub fn impose_dirichlet(&mut self, inputs: &StepInputs) -> Result<(), ChemistryError> {
        self.validate(inputs)?;
        for (s, sp) in inputs.species.iter().enumerate() {
            operator::impose_dirichlet(&self.grid, sp, &mut self.conc[s]);
        }
        Ok(())
    }

    /// The first non-finite value, as an error naming species, node, place and time.
    pub fn check_finite(&self) -> Result<(), ChemistryError> {
        for (s, c) in self.conc.iter().enumerate() {
            if let Some(p) = first_non_finite(c) {
                let (i, j) = (p % self.grid.nx, p / self.grid.nx);
                return Err(ChemistryError::NonFinite {
                    species: s,
                    i,
                    j,
                    x: self.grid.x(i),
                    y: self.grid.y(j),
                    t: self.time,
                    value: c[p],
                });
            }
        }
        Ok(())
    }

    fn finish(&mut self, inputs: &StepInputs) {
        for (s, sp) in inputs.species.iter().enumerate() {
            operator::impose_dirichlet(&self.grid, sp, &mut self.next[s]);
        }
        std::mem::swap(&mut self.conc, &mut self.next);
    }

    /// next = c + h (L c (if `diffuse`) + A c + R), block-parallel over rows.
    fn explicit_pass(
        &mut self,
        dt: f64,
        inputs: &StepInputs,
        reactions: Option<&dyn Reactions>,
        diffuse: bool,
        add_c: bool,
    ) {
        let g = self.grid;
        let ns = self.conc.len();
        let rows_per_block = (BLOCK_NODES / g.nx).clamp(1, g.ny);
        let block_len = rows_per_block * g.nx;
        let nblocks = g.ny.div_ceil(rows_per_block);
        let mut blocks: Vec<Vec<&mut [f64]>> =
            (0..nblocks).map(|_| Vec::with_capacity(ns)).collect();
        for field in self.next.iter_mut() {
            for (b, chunk) in field.chunks_mut(block_len).enumerate() {
                blocks[b].push(chunk);
            }
        }
        let mut scratch = std::mem::take(&mut self.scratch);
        scratch.resize_with(nblocks, Default::default);
        let conc = &self.conc;
        let t = self.time;
        let ctx = explicit::Pass {
            grid: g,
            schemes: self.schemes,
            dt,
            diffuse,
            add_c,
            velocity: inputs.velocity,
        };
        blocks
            .into_par_iter()
            .zip(scratch.par_iter_mut())
            .enumerate()
            .for_each(|(b, (mut outs, scratch))| {
                let j0 = b * rows_per_block;
                let j1 = (j0 + rows_per_block).min(g.ny);
                ctx.block(
                    conc,
                    &inputs.species,
                    reactions,
                    t,
                    j0..j1,
                    &mut outs,
                    scratch,
                );
            });
        self.scratch = scratch;
    }

    fn validate(&self, inputs: &StepInputs) -> Result<(), ChemistryError> {
        let g = &self.grid;
        let n = g.nodes();
        if inputs.species.len() != self.conc.len() {
            return Err(InputError::SpeciesCount {
                given: inputs.species.len(),
                held: self.conc.len(),
            }
            .into());
        }
        let per_node = |species: usize, what: Coefficient, v: &NodeValues| match v {
            NodeValues::PerNode(a) if a.len() != n => Err(InputError::NodeCount {
                species,
                what,
                got: a.len(),
                nodes: n,
                nx: g.nx,
                ny: g.ny,
            }),
            NodeValues::Uniform(x) if !x.is_finite() => Err(InputError::NotFinite {
                species,
                what,
                value: *x,
            }),
            _ => Ok(()),
        };
        for (s, sp) in inputs.species.iter().enumerate() {
            per_node(s, Coefficient::Diffusivity, &sp.diffusivity)?;
            per_node(s, Coefficient::Decay, &sp.decay)?;
            if !(sp.anisotropy >= 0.0 && sp.anisotropy.is_finite()) {
                return Err(InputError::Anisotropy {
                    species: s,
                    value: sp.anisotropy,
                }
                .into());
            }
            for side in Side::ALL {
                let len = g.side_len(side);
                if let BoundaryCondition::Dirichlet(v) | BoundaryCondition::Neumann(v) =
                    sp.boundary(side)
                    && v.len() != len
                {
                    return Err(InputError::BoundaryLength {
                        species: s,
                        side: side.name(),
                        got: v.len(),
                        len,
                    }
                    .into());
                }
            }
            if sp.advected && inputs.velocity.is_none() {
                return Err(InputError::NoVelocity { species: s }.into());
            }
        }
        if let Some(v) = &inputs.velocity {
            for (name, a) in [("vx", v.vx), ("vy", v.vy)] {
                if a.len() != n {
                    return Err(InputError::VelocityLength {
                        name,
                        got: a.len(),
                        nodes: n,
                    }
                    .into());
                }
            }
        }
        Ok(())
    }
}

/// The first value of `a` that is not finite. Blocks of 256 are tested at once (v * 0 is NaN
/// exactly when v is infinite or NaN, so the sums stay 0 for a finite block), and only a block
/// that fails is searched.
fn first_non_finite(a: &[f64]) -> Option<usize> {
    for (b, block) in a.chunks(256).enumerate() {
        let mut acc = [0.0f64; 8];
        let chunks = block.chunks_exact(8);
        let rest = chunks.remainder();
        for c in chunks {
            for k in 0..8 {
                acc[k] += c[k] * 0.0;
            }
        }
        let sum: f64 = acc.iter().chain(rest).map(|v| v * 0.0).sum();
        if sum != 0.0 {
            return block
                .iter()
                .position(|v| !v.is_finite())
                .map(|k| b * 256 + k);
        }
    }
    None
}

#[cfg(test)]
mod scan_tests {
    use super::first_non_finite;
    use crate::chemistry::grid::max_of;

    #[test]
    fn max_and_first_non_finite_agree_with_the_plain_scans() {
        for n in [0usize, 1, 7, 8, 9, 255, 256, 257, 1000] {
            let a: Vec<f64> = (0..n).map(|i| ((i * 7919) % 101) as f64 - 50.0).collect();
            let plain = a.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            assert_eq!(max_of(&a).to_bits(), plain.to_bits(), "n = {n}");
            assert_eq!(first_non_finite(&a), None);
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in [0, n / 2, n.saturating_sub(1)] {
                    if n == 0 {
                        continue;
                    }
                    let mut b = a.clone();
                    b[at] = bad;
                    if at + 1 < n {
                        b[n - 1] = f64::NAN;
                    }
                    assert_eq!(first_non_finite(&b), Some(at), "n = {n}, at {at}");
                }
            }
        }
    }
}
