//! Dirichlet sides whose values change during a step: which values each sweep of the
//! implicit schemes holds there.
//!
//! The explicit scheme reads the values at the step's start (forward Euler). The implicit
//! sweeps solve for the step's end, so their Dirichlet rows hold the end values g1. ADI's
//! intermediate stage c* is the state at no time: its boundary values follow from the scheme.
//! Subtracting Peaceman-Rachford's two half steps, (I - theta Lx) c* = (I + theta Ly) c0 and
//! (I - theta Ly) c1 = (I + theta Lx) c* (theta = dt/2, the sources cancel), gives
//! c* = ((I + theta Ly) g0 + (I - theta Ly) g1) / 2 on the west and east sides (Fairweather &
//! Mitchell, SIAM J. Numer. Anal. 4, 1967). Holding g0 or g(t + dt/2) there instead makes
//! ADI first order in time. LOD holds g1 in both sweeps: first order, as LOD is, and monotone.
//! Its exact intermediate, (I - dt Ly) g1, would make it exact for solutions linear in t but
//! can leave the range of the data at large dt (Ly g1 is large at a corner of a curved side);
//! only ADI's start-up, two LOD half steps, holds it, so that ADI stays exact for them.

use super::error::InputError;
use super::grid::Grid;
use super::inputs::{BoundaryCondition, SpeciesInputs};
use super::operator::Operator;
use crate::ir::model::Side;
use std::borrow::Cow;

/// The values of a species' Dirichlet sides at a step's end, by side (west, east, south,
/// north); `None` for a side that is not Dirichlet or whose values hold.
pub type SideValues<'a> = [Option<&'a [f64]>; 4];

/// Checks the end values against the species' sides and the grid.
pub(crate) fn validate(
    g: &Grid,
    species: &[SpeciesInputs],
    end: &[SideValues],
) -> Result<(), InputError> {
    if end.len() != species.len() {
        return Err(InputError::SpeciesCount {
            given: end.len(),
            held: species.len(),
        });
    }
    for (s, (sp, e)) in species.iter().zip(end).enumerate() {
        for side in Side::ALL {
            let Some(v) = e[side as usize] else { continue };
            if !matches!(sp.boundary(side), BoundaryCondition::Dirichlet(_)) {
                return Err(InputError::EndNotDirichlet {
                    species: s,
                    side: side.name(),
                });
            }
            let len = g.side_len(side);
            if v.len() != len {
                return Err(InputError::BoundaryLength {
                    species: s,
                    side: side.name(),
                    got: v.len(),
                    len,
                });
            }
        }
    }
    Ok(())
}

/// One species' Dirichlet values at a step's start and end.
pub(crate) struct Ends<'a> {
    start: SideValues<'a>,
    end: SideValues<'a>,
    /// Whether the end values were given (else they are the start values).
    moving: bool,
}

impl<'a> Ends<'a> {
    pub(crate) fn new(sp: &SpeciesInputs<'a>, end: Option<&SideValues<'a>>) -> Ends<'a> {
        let start = Side::ALL.map(|side| match sp.boundary(side) {
            BoundaryCondition::Dirichlet(v) => Some(v),
            _ => None,
        });
        let end = match end {
            Some(e) => std::array::from_fn(|k| e[k].or(start[k])),
            None => start,
        };
        Ends {
            start,
            end,
            moving: end != start,
        }
    }

    /// The end values of the sides `a` and `b`.
    pub(crate) fn end_of(&self, a: Side, b: Side) -> [Option<&'a [f64]>; 2] {
        [self.end[a as usize], self.end[b as usize]]
    }

    /// The species' inputs with the end values on its Dirichlet sides.
    pub(crate) fn at_end(&self, sp: &SpeciesInputs<'a>) -> SpeciesInputs<'a> {
        let mut at = *sp;
        for (k, v) in self.end.iter().enumerate() {
            if let Some(v) = v {
                at.boundaries[k] = BoundaryCondition::Dirichlet(v);
            }
        }
        at
    }

    /// The values at the step's middle, linearly between start and end (for the start-up's
    /// two half steps).
    pub(crate) fn midpoint(&self) -> [Option<Vec<f64>>; 4] {
        std::array::from_fn(|k| {
            let (a, b) = (self.start[k]?, self.end[k]?);
            Some(a.iter().zip(b).map(|(a, b)| 0.5 * (a + b)).collect())
        })
    }

    /// ADI's intermediate values on the west and east sides (see the module docs), written
    /// as (g0 + g1)/2 + theta/2 (Ly g0 - Ly g1): exactly g0 when the values hold.
    pub(crate) fn adi_intermediate(&self, op: &Operator, theta: f64) -> [Option<Vec<f64>>; 2] {
        let g = op.grid;
        [(Side::West, 0), (Side::East, g.nx - 1)].map(|(side, i)| {
            let c0 = self.column(&self.start, side, i, &g)?;
            if !self.moving {
                return Some(c0);
            }
            let c1 = self.column(&self.end, side, i, &g)?;
            let (l0, l1) = (op.line_y(i, &c0), op.line_y(i, &c1));
            Some(
                (0..g.ny)
                    .map(|j| 0.5 * (c0[j] + c1[j]) + 0.5 * theta * (l0[j] - l1[j]))
                    .collect(),
            )
        })
    }

    /// LOD's x-sweep values on the west and east sides: the end values, or with `exact` (and
    /// moving values) the intermediate (I - dt Ly) g1 that LOD's y sweep maps to g1.
    pub(crate) fn lod_intermediate(
        &self,
        op: &Operator,
        dt: f64,
        exact: bool,
    ) -> [Option<Cow<'a, [f64]>>; 2] {
        let g = op.grid;
        [(Side::West, 0), (Side::East, g.nx - 1)].map(|(side, i)| {
            let g1 = self.end[side as usize]?;
            if !(exact && self.moving) {
                return Some(Cow::Borrowed(g1));
            }
            let c1 = self.column(&self.end, side, i, &g)?;
            let l1 = op.line_y(i, &c1);
            Some(Cow::Owned(
                c1.iter().zip(&l1).map(|(c, l)| c - dt * l).collect(),
            ))
        })
    }

    /// The field's values along column `i` (the side `side`) when `values` are imposed:
    /// the corners take the south and north values, as `impose_dirichlet` leaves them.
    fn column(&self, values: &SideValues, side: Side, i: usize, g: &Grid) -> Option<Vec<f64>> {
        let mut col = values[side as usize]?.to_vec();
        if let Some(s) = values[Side::South as usize] {
            col[0] = s[i];
        }
        if let Some(n) = values[Side::North as usize] {
            col[g.ny - 1] = n[i];
        }
        Some(col)
    }
}
