//! Gather: each cell's mean, over the grid nodes inside it, of a field and of the field's
//! central-difference gradient (one-sided on the domain edge). Each cell's sums run over its
//! nodes in node order (row by row, x fastest), whatever the number of threads.
//!
//! A cell that contains no node (smaller than the grid spacing, or outside the grid) gets the
//! bilinear interpolation of the node values and node gradients at its centroid, clamped into
//! the grid: the seed's program keeps the cell's stale value instead.

use super::error::CouplingError;
use super::grid::{GridGeometry, NO_PARENT};
use crate::geometry::polygon_centroid;
use crate::mechanics::Tissue;
use rayon::prelude::*;

/// Cells per task of the gather.
const CELL_TASK: usize = 256;
/// Target nodes per task when the runs are built.
const RUN_PASS: usize = 65536;

/// Each cell's nodes as runs along rows, in node order.
#[derive(Debug, Clone, Default)]
pub(crate) struct Runs {
    /// Cell p's runs are `start[p]..start[p + 1]`.
    start: Vec<usize>,
    /// First node of each run (runs never leave their row), and its length.
    node: Vec<u32>,
    len: Vec<u32>,
}

impl Runs {
    pub(crate) fn build(&mut self, g: &GridGeometry, parent: &[u32], cells: usize) {
        let nx = g.nx;
        let rows = RUN_PASS.div_ceil(nx).max(1);
        let runs_of = |b: usize, chunk: &[u32]| {
            let mut v = Vec::new();
            for (r, row) in chunk.chunks(nx).enumerate() {
                let base = (b * rows + r) * nx;
                let mut i = 0;
                while i < nx {
                    let p = row[i];
                    if p == NO_PARENT {
                        i += 1;
                        continue;
                    }
                    let mut k = i + 1;
                    while k < nx && row[k] == p {
                        k += 1;
                    }
                    v.push((p, (base + i) as u32, (k - i) as u32));
                    i = k;
                }
            }
            v
        };
        // Small grids inline: rayon's dispatch would cost more than the pass.
        let parts: Vec<Vec<(u32, u32, u32)>> = if parent.len() <= rows * nx {
            vec![runs_of(0, parent)]
        } else {
            parent
                .par_chunks(rows * nx)
                .enumerate()
                .map(|(b, chunk)| runs_of(b, chunk))
                .collect()
        };
        // Stable counting sort by cell: each cell's runs stay in node order.
        self.start.clear();
        self.start.resize(cells + 1, 0);
        for &(p, _, _) in parts.iter().flatten() {
            self.start[p as usize + 1] += 1;
        }
        for p in 0..cells {
            self.start[p + 1] += self.start[p];
        }
        let total = self.start[cells];
        self.node.resize(total, 0);
        self.len.resize(total, 0);
        let mut cursor = self.start[..cells].to_vec();
        for &(p, node, len) in parts.iter().flatten() {
            let at = &mut cursor[p as usize];
            self.node[*at] = node;
            self.len[*at] = len;
            *at += 1;
        }
    }

    pub(crate) fn node_count(&self, p: usize) -> usize {
        self.len[self.start[p]..self.start[p + 1]]
            .iter()
            .map(|&l| l as usize)
            .sum()
    }
}

/// The gradient of `field` at node (i, j): central differences inside, one-sided on the
/// domain edge. `field` must hold `g.len()` values and (i, j) be a node.
#[inline]
pub fn node_gradient(g: &GridGeometry, field: &[f64], i: usize, j: usize) -> (f64, f64) {
    let (nx, ny) = (g.nx, g.ny);
    let k = j * nx + i;
    let gx = if i == 0 {
        (field[k + 1] - field[k]) / g.dx
    } else if i == nx - 1 {
        (field[k] - field[k - 1]) / g.dx
    } else {
        (field[k + 1] - field[k - 1]) / (2.0 * g.dx)
    };
    let gy = if j == 0 {
        (field[k + nx] - field[k]) / g.dy
    } else if j == ny - 1 {
        (field[k] - field[k - nx]) / g.dy
    } else {
        (field[k + nx] - field[k - nx]) / (2.0 * g.dy)
    };
    (gx, gy)
}

/// Bilinear interpolation at (x, y), clamped into the grid, of `field` and of its node
/// gradients ([`node_gradient`]): (value, d/dx, d/dy).
pub fn interpolate(
    g: &GridGeometry,
    field: &[f64],
    x: f64,
    y: f64,
) -> Result<(f64, f64, f64), CouplingError> {
    g.validate()?;
    if field.len() != g.len() {
        return Err(CouplingError::Length {
            what: "grid field",
            expected: g.len(),
            got: field.len(),
        });
    }
    Ok(bilinear(g, field, x, y))
}

fn bilinear(g: &GridGeometry, field: &[f64], x: f64, y: f64) -> (f64, f64, f64) {
    let fx = ((x - g.x0) / g.dx).clamp(0.0, (g.nx - 1) as f64);
    let fy = ((y - g.y0) / g.dy).clamp(0.0, (g.ny - 1) as f64);
    // `as usize` maps NaN to 0: a NaN position gives NaN values, not a panic.
    let i = (fx.floor() as usize).min(g.nx - 2);
    let j = (fy.floor() as usize).min(g.ny - 2);
    let (tx, ty) = (fx - i as f64, fy - j as f64);
    let corners = [
        (i, j, (1.0 - tx) * (1.0 - ty)),
        (i + 1, j, tx * (1.0 - ty)),
        (i, j + 1, (1.0 - tx) * ty),
        (i + 1, j + 1, tx * ty),
    ];
    let (mut v, mut gx, mut gy) = (0.0, 0.0, 0.0);
    for (ci, cj, w) in corners {
        let (a, b) = node_gradient(g, field, ci, cj);
        v += w * field[cj * g.nx + ci];
        gx += w * a;
        gy += w * b;
    }
    (v, gx, gy)
}

/// Where a cell without nodes samples the field: its centroid, or the mean of its vertices
/// when its area is zero (the centroid is then undefined).
fn sample_point(t: &Tissue, p: usize) -> (f64, f64) {
    let r = t.range(p);
    let (cx, cy) = polygon_centroid(&t.x[r.clone()], &t.y[r.clone()]);
    if cx.is_finite() && cy.is_finite() {
        return (cx, cy);
    }
    let n = r.len() as f64;
    (
        t.x[r.clone()].iter().sum::<f64>() / n,
        t.y[r].iter().sum::<f64>() / n,
    )
}

fn check_len(what: &'static str, expected: usize, got: usize) -> Result<(), CouplingError> {
    if expected == got {
        Ok(())
    } else {
        Err(CouplingError::Length {
            what,
            expected,
            got,
        })
    }
}

pub(crate) fn gather(
    g: &GridGeometry,
    t: &Tissue,
    runs: &Runs,
    field: &[f64],
    mean: &mut [f64],
    grad: Option<(&mut [f64], &mut [f64])>,
) -> Result<(), CouplingError> {
    let cells = t.cell_count();
    check_len("grid field", g.len(), field.len())?;
    check_len("per-cell means", cells, mean.len())?;
    let nx = g.nx;
    let sum = |p: usize, with_grad: bool| {
        let (mut s, mut sx, mut sy, mut n) = (0.0, 0.0, 0.0, 0usize);
        for r in runs.start[p]..runs.start[p + 1] {
            let k0 = runs.node[r] as usize;
            let len = runs.len[r] as usize;
            if with_grad {
                let (i0, j) = (k0 % nx, k0 / nx);
                for i in i0..i0 + len {
                    let (a, b) = node_gradient(g, field, i, j);
                    s += field[j * nx + i];
                    sx += a;
                    sy += b;
                }
            } else {
                for &v in &field[k0..k0 + len] {
                    s += v;
                }
            }
            n += len;
        }
        if n > 0 {
            let n = n as f64;
            (s / n, sx / n, sy / n)
        } else {
            let (x, y) = sample_point(t, p);
            bilinear(g, field, x, y)
        }
    };
    // Few cells inline: rayon's dispatch would cost more than the sums.
    let serial = cells <= CELL_TASK;
    match grad {
        None => {
            if serial {
                for (p, m) in mean.iter_mut().enumerate() {
                    *m = sum(p, false).0;
                }
            } else {
                mean.par_iter_mut()
                    .enumerate()
                    .with_min_len(CELL_TASK)
                    .for_each(|(p, m)| *m = sum(p, false).0);
            }
        }
        Some((gx, gy)) => {
            check_len("per-cell x gradients", cells, gx.len())?;
            check_len("per-cell y gradients", cells, gy.len())?;
            if serial {
                for (p, (m, (mx, my))) in mean.iter_mut().zip(gx.iter_mut().zip(gy)).enumerate() {
                    (*m, *mx, *my) = sum(p, true);
                }
            } else {
                mean.par_iter_mut()
                    .zip(gx.par_iter_mut().zip(gy.par_iter_mut()))
                    .enumerate()
                    .with_min_len(CELL_TASK)
                    .for_each(|(p, (m, (mx, my)))| (*m, *mx, *my) = sum(p, true));
            }
        }
    }
    Ok(())
}
