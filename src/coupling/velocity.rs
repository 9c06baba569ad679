//! The advection velocity on the grid, from the vertex velocities (physics.md section 5).
//!
//! Inside cell p: inverse distance weighting of p's vertex velocities, w = 1/(d + eps).
//! Outside every cell, per [`Exterior`]; the "sources" there are the nodes inside cells (with
//! their velocity from the rule above) and the domain-boundary nodes (velocity zero: the
//! walls do not move). A boundary node outside every cell has velocity zero.
//!
//! eps = [`EPS_FRACTION`] x min(dx, dy): small enough not to bias the weights at grid
//! distances, large enough that a node on a vertex gets that vertex's velocity, not a NaN.
//!
//! Every sum runs in a fixed order (vertices in cell order; sources bin by bin, in node order
//! within a bin), so the field does not depend on the number of threads.

use super::{CouplingError, GridGeometry, NO_PARENT};
use crate::mechanics::Tissue;
use rayon::prelude::*;

/// eps of both weightings, as a fraction of the smaller grid spacing.
pub const EPS_FRACTION: f64 = 1e-3;

/// The velocity at nodes outside every cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exterior {
    /// Inverse distance weighting, w = 1/(d^2 + eps^2), over the sources within `cutoff`
    /// (d <= cutoff); zero where there is none.
    Idw { cutoff: f64 },
    /// v_x linear between the nearest sources left and right on the node's row, v_y between
    /// the nearest sources below and above on its column.
    Bilinear,
    /// Zero.
    Zero,
}

impl Exterior {
    /// [`Exterior::Idw`] with the default cutoff, 4 sqrt(mean target area) of the tissue.
    pub fn idw_default(tissue: &Tissue) -> Result<Exterior, CouplingError> {
        let n = tissue.target_area.len();
        let cutoff = 4.0 * (tissue.target_area.iter().sum::<f64>() / n as f64).sqrt();
        if cutoff.is_finite() && cutoff > 0.0 {
            Ok(Exterior::Idw { cutoff })
        } else {
            Err(CouplingError::BadCutoff(cutoff))
        }
    }
}

/// Scratch kept between calls: the sources binned for [`Exterior::Idw`], the column sweep of
/// [`Exterior::Bilinear`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    bin_start: Vec<usize>,
    src_x: Vec<f64>,
    src_y: Vec<f64>,
    src_vx: Vec<f64>,
    src_vy: Vec<f64>,
    below: Vec<u32>,
}

#[inline]
fn is_source(g: &GridGeometry, parent: &[u32], i: usize, j: usize) -> bool {
    parent[j * g.nx + i] != NO_PARENT || i == 0 || j == 0 || i == g.nx - 1 || j == g.ny - 1
}

pub(crate) fn velocity(
    g: &GridGeometry,
    t: &Tissue,
    parent: &[u32],
    exterior: Exterior,
    vx: &mut [f64],
    vy: &mut [f64],
    s: &mut Scratch,
) -> Result<(), CouplingError> {
    super::scatter::check_tissue(t)?;
    let n = g.len();
    for (what, got) in [
        ("node x velocities", vx.len()),
        ("node y velocities", vy.len()),
    ] {
        if got != n {
            return Err(CouplingError::Length {
                what,
                expected: n,
                got,
            });
        }
    }
    let nv = t.vertex_count();
    for (what, got) in [
        ("vertex x velocities", t.vx.len()),
        ("vertex y velocities", t.vy.len()),
    ] {
        if got != nv {
            return Err(CouplingError::Length {
                what,
                expected: nv,
                got,
            });
        }
    }
    if let Exterior::Idw { cutoff } = exterior
        && !(cutoff.is_finite() && cutoff > 0.0)
    {
        return Err(CouplingError::BadCutoff(cutoff));
    }
    let eps = EPS_FRACTION * g.dx.min(g.dy);
    let nx = g.nx;

    // Inside: IDW of the cell's vertex velocities; zero elsewhere for now.
    vx.par_chunks_mut(nx)
        .zip(vy.par_chunks_mut(nx))
        .enumerate()
        .for_each(|(j, (rx, ry))| {
            let py = g.node_y(j);
            for i in 0..nx {
                let p = parent[j * nx + i];
                if p == NO_PARENT {
                    rx[i] = 0.0;
                    ry[i] = 0.0;
                    continue;
                }
                let px = g.node_x(i);
                let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
                for k in t.range(p as usize) {
                    let (ddx, ddy) = (t.x[k] - px, t.y[k] - py);
                    let w = 1.0 / ((ddx * ddx + ddy * ddy).sqrt() + eps);
                    sw += w;
                    sx += w * t.vx[k];
                    sy += w * t.vy[k];
                }
                rx[i] = sx / sw;
                ry[i] = sy / sw;
            }
        });

    match exterior {
        Exterior::Zero => {}
        Exterior::Idw { cutoff } => exterior_idw(g, parent, cutoff, eps, vx, vy, s),
        Exterior::Bilinear => exterior_bilinear(g, parent, vx, vy, s),
    }
    Ok(())
}

fn exterior_idw(
    g: &GridGeometry,
    parent: &[u32],
    cutoff: f64,
    eps: f64,
    vx: &mut [f64],
    vy: &mut [f64],
    s: &mut Scratch,
) {
    let (nx, ny) = (g.nx, g.ny);
    // Square bins of about cutoff / 2: a node scans at most 5 x 5 bins' worth of area.
    let bin = ((0.5 * cutoff / g.dx.max(g.dy)).ceil()).clamp(1.0, nx.max(ny) as f64) as usize;
    let (nbx, nby) = (nx.div_ceil(bin), ny.div_ceil(bin));
    let bin_of = |i: usize, j: usize| (j / bin) * nbx + i / bin;

    // Counting sort of the sources by bin, in node order within each bin.
    s.bin_start.clear();
    s.bin_start.resize(nbx * nby + 1, 0);
    for j in 0..ny {
        for i in 0..nx {
            if is_source(g, parent, i, j) {
                s.bin_start[bin_of(i, j) + 1] += 1;
            }
        }
    }
    for b in 0..nbx * nby {
        s.bin_start[b + 1] += s.bin_start[b];
    }
    let total = s.bin_start[nbx * nby];
    for a in [&mut s.src_x, &mut s.src_y, &mut s.src_vx, &mut s.src_vy] {
        a.resize(total, 0.0);
    }
    let mut cursor = s.bin_start[..nbx * nby].to_vec();
    for j in 0..ny {
        for i in 0..nx {
            if is_source(g, parent, i, j) {
                let at = &mut cursor[bin_of(i, j)];
                let k = j * nx + i;
                s.src_x[*at] = g.node_x(i);
                s.src_y[*at] = g.node_y(j);
                s.src_vx[*at] = vx[k];
                s.src_vy[*at] = vy[k];
                *at += 1;
            }
        }
    }

    let (reach_i, reach_j) = (
        (cutoff / g.dx).ceil().min(nx as f64) as usize,
        (cutoff / g.dy).ceil().min(ny as f64) as usize,
    );
    let (cut2, eps2) = (cutoff * cutoff, eps * eps);
    let s = &*s;
    vx.par_chunks_mut(nx)
        .zip(vy.par_chunks_mut(nx))
        .enumerate()
        .for_each(|(j, (rx, ry))| {
            if j == 0 || j == ny - 1 {
                return;
            }
            let py = g.node_y(j);
            let (bj0, bj1) = (
                j.saturating_sub(reach_j) / bin,
                (j + reach_j).min(ny - 1) / bin,
            );
            for i in 1..nx - 1 {
                if parent[j * nx + i] != NO_PARENT {
                    continue;
                }
                let px = g.node_x(i);
                let (bi0, bi1) = (
                    i.saturating_sub(reach_i) / bin,
                    (i + reach_i).min(nx - 1) / bin,
                );
                let (mut sw, mut sx, mut sy) = (0.0, 0.0, 0.0);
                for bj in bj0..=bj1 {
                    for bi in bi0..=bi1 {
                        let b = bj * nbx + bi;
                        for q in s.bin_start[b]..s.bin_start[b + 1] {
                            let (ddx, ddy) = (s.src_x[q] - px, s.src_y[q] - py);
                            let d2 = ddx * ddx + ddy * ddy;
                            if d2 <= cut2 {
                                let w = 1.0 / (d2 + eps2);
                                sw += w;
                                sx += w * s.src_vx[q];
                                sy += w * s.src_vy[q];
                            }
                        }
                    }
                }
                if sw > 0.0 {
                    rx[i] = sx / sw;
                    ry[i] = sy / sw;
                }
            }
        });
}

fn exterior_bilinear(
    g: &GridGeometry,
    parent: &[u32],
    vx: &mut [f64],
    vy: &mut [f64],
    s: &mut Scratch,
) {
    let (nx, ny) = (g.nx, g.ny);
    // v_x along each row; the row's ends are boundary nodes, so both neighbours exist.
    vx.par_chunks_mut(nx).enumerate().for_each_init(
        || vec![0u32; nx],
        |next, (j, rx)| {
            if j == 0 || j == ny - 1 {
                return;
            }
            let mut right = nx - 1;
            for i in (0..nx).rev() {
                if is_source(g, parent, i, j) {
                    right = i;
                }
                next[i] = right as u32;
            }
            let mut left = 0;
            for i in 1..nx - 1 {
                if is_source(g, parent, i, j) {
                    left = i;
                    continue;
                }
                let r = next[i] as usize;
                rx[i] = (rx[left] * (r - i) as f64 + rx[r] * (i - left) as f64) / (r - left) as f64;
            }
        },
    );
    // v_y along each column: an upward sweep records the nearest source below each node, a
    // downward sweep the nearest above (rows at a time, so memory is read in order).
    s.below.resize(g.len(), 0);
    let mut last = vec![0u32; nx];
    for j in 0..ny {
        for i in 0..nx {
            if is_source(g, parent, i, j) {
                last[i] = j as u32;
            } else {
                s.below[j * nx + i] = last[i];
            }
        }
    }
    let next = &mut last;
    for j in (0..ny).rev() {
        for i in 0..nx {
            let k = j * nx + i;
            if is_source(g, parent, i, j) {
                next[i] = j as u32;
            } else {
                let (b, a) = (s.below[k] as usize, next[i] as usize);
                vy[k] = (vy[b * nx + i] * (a - j) as f64 + vy[a * nx + i] * (j - b) as f64)
                    / (a - b) as f64;
            }
        }
    }
}
