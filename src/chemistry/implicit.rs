//! Implicit diffusion sweeps: (I - theta Lx) u = rhs along rows and (I - theta Ly) u = rhs
//! along columns, each a tridiagonal system solved by the Thomas algorithm (diagonally
//! dominant, so no pivoting), and the explicit half-operators (I + theta L) of ADI.
//!
//! Rows are independent tasks; columns are solved in blocks of adjacent columns swept row by
//! row, so memory is read contiguously. Every node is written by exactly one task: the
//! results do not depend on the thread count.

use super::operator::{Line, Operator};
use rayon::prelude::*;

/// Columns per task in the y sweeps.
const COLUMN_BLOCK: usize = 64;

/// One tridiagonal row: sub, diag, sup, right-hand side.
#[inline(always)]
fn row(l: Line, theta: f64, rhs: f64) -> (f64, f64, f64, f64) {
    (
        -theta * l.lo,
        1.0 + theta * (l.lo + l.up),
        -theta * l.up,
        rhs + theta * l.src,
    )
}

/// A Dirichlet end node: the identity row.
const FIXED: (f64, f64, f64) = (0.0, 1.0, 0.0);

/// The x sweep; `west` and `east` are the values of the Dirichlet end nodes (`None`: that
/// side is not Dirichlet).
pub(crate) fn solve_x(
    op: &Operator,
    theta: f64,
    rhs: &[f64],
    out: &mut [f64],
    [west, east]: [Option<&[f64]>; 2],
) {
    let g = op.grid;
    let nx = g.nx;
    out.par_chunks_mut(nx)
        .enumerate()
        .for_each_init(Vec::new, |cp: &mut Vec<f64>, (j, u)| {
            cp.resize(nx, 0.0);
            let p0 = j * nx;
            let mut prev_cp = 0.0;
            let mut prev_dp = 0.0;
            for i in 0..nx {
                let (a, b, c, r) = match (i, west, east) {
                    (0, Some(v), _) => (FIXED.0, FIXED.1, FIXED.2, v[j]),
                    (i, _, Some(v)) if i == nx - 1 => (FIXED.0, FIXED.1, FIXED.2, v[j]),
                    _ => row(op.x(i, j), theta, rhs[p0 + i]),
                };
                let m = b - a * prev_cp;
                prev_cp = c / m;
                prev_dp = (r - a * prev_dp) / m;
                cp[i] = prev_cp;
                u[i] = prev_dp;
            }
            for i in (0..nx - 1).rev() {
                u[i] -= cp[i] * u[i + 1];
            }
        });
}

/// The y sweep; `south` and `north` are the values of the Dirichlet end nodes (`None`: that
/// side is not Dirichlet).
pub(crate) fn solve_y(
    op: &Operator,
    theta: f64,
    rhs: &[f64],
    out: &mut [f64],
    [south, north]: [Option<&[f64]>; 2],
) {
    let g = op.grid;
    let (nx, ny) = (g.nx, g.ny);
    assert!(rhs.len() == nx * ny && out.len() == nx * ny);
    // Each task's own columns: one run of at most COLUMN_BLOCK nodes in every row.
    let mut blocks: Vec<Vec<&mut [f64]>> = (0..nx.div_ceil(COLUMN_BLOCK))
        .map(|_| Vec::with_capacity(ny))
        .collect();
    for row in out.chunks_mut(nx) {
        for (b, run) in row.chunks_mut(COLUMN_BLOCK).enumerate() {
            blocks[b].push(run);
        }
    }
    blocks
        .into_par_iter()
        .enumerate()
        .for_each_init(Vec::new, |cp: &mut Vec<f64>, (b, mut u)| {
            let i0 = b * COLUMN_BLOCK;
            let w = u[0].len();
            cp.resize(ny * w, 0.0);
            for j in 0..ny {
                for k in 0..w {
                    let i = i0 + k;
                    let (a, bb, c, r) = match (j, south, north) {
                        (0, Some(v), _) => (FIXED.0, FIXED.1, FIXED.2, v[i]),
                        (j, _, Some(v)) if j == ny - 1 => (FIXED.0, FIXED.1, FIXED.2, v[i]),
                        _ => row(op.y(i, j), theta, rhs[j * nx + i]),
                    };
                    let (prev_cp, prev_dp) = if j == 0 {
                        (0.0, 0.0)
                    } else {
                        (cp[(j - 1) * w + k], u[j - 1][k])
                    };
                    let m = bb - a * prev_cp;
                    cp[j * w + k] = c / m;
                    u[j][k] = (r - a * prev_dp) / m;
                }
            }
            for j in (0..ny - 1).rev() {
                for k in 0..w {
                    let upper = u[j + 1][k];
                    u[j][k] -= cp[j * w + k] * upper;
                }
            }
        });
}

/// out = c + theta Lx c (+ extra).
pub(crate) fn apply_x(
    op: &Operator,
    theta: f64,
    c: &[f64],
    extra: Option<&[f64]>,
    out: &mut [f64],
) {
    apply(op, theta, c, extra, out, |c, i, j| op.apply_x(c, i, j))
}

/// out = c + theta Ly c (+ extra).
pub(crate) fn apply_y(
    op: &Operator,
    theta: f64,
    c: &[f64],
    extra: Option<&[f64]>,
    out: &mut [f64],
) {
    apply(op, theta, c, extra, out, |c, i, j| op.apply_y(c, i, j))
}

/// out = c + theta L c (+ extra) for one half `l` of the operator.
#[inline(always)]
fn apply<L>(op: &Operator, theta: f64, c: &[f64], extra: Option<&[f64]>, out: &mut [f64], l: L)
where
    L: Fn(&[f64], usize, usize) -> f64 + Sync,
{
    let nx = op.grid.nx;
    out.par_chunks_mut(nx).enumerate().for_each(|(j, u)| {
        for (i, ui) in u.iter_mut().enumerate() {
            let p = j * nx + i;
            *ui = c[p] + theta * l(c, i, j);
        }
        if let Some(e) = extra {
            u.iter_mut()
                .zip(&e[j * nx..])
                .for_each(|(ui, ei)| *ui += ei);
        }
    });
}
