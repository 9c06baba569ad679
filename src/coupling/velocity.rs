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
//! Every sum runs in a fixed order (vertices in cell order inside; outside, the same FFTs row
//! by row whatever the split of rows between threads), so the field does not depend on the
//! number of threads.

use super::error::CouplingError;
use super::grid::{GridGeometry, NO_PARENT};
use crate::mechanics::Tissue;
use rayon::prelude::*;
use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// eps of both weightings, as a fraction of the smaller grid spacing.
pub const EPS_FRACTION: f64 = 1e-3;

/// The velocity at nodes outside every cell.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Exterior {
    /// Inverse distance weighting, w = 1/(d^2 + eps^2), over the sources within `cutoff`
    /// (d <= cutoff); zero where there is none. Summed as a convolution by FFT
    /// ([`IdwConvolution`]), exact to round-off.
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

/// Scratch kept between calls: the kernel, plans and buffers of [`Exterior::Idw`], the column
/// sweep of [`Exterior::Bilinear`].
#[derive(Debug, Clone, Default)]
pub(crate) struct Scratch {
    idw: Option<IdwConvolution>,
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
    let key = IdwKey {
        nx: g.nx,
        ny: g.ny,
        dx: g.dx.to_bits(),
        dy: g.dy.to_bits(),
        cutoff: cutoff.to_bits(),
        eps: eps.to_bits(),
    };
    if s.idw.as_ref().is_none_or(|c| c.key != key) {
        s.idw = Some(IdwConvolution::new(g, key, cutoff, eps));
    }
    let c = s.idw.as_mut().expect("made above");
    let (nx, ny) = (g.nx, g.ny);

    // The nodes in cells, boxed; beyond the box dilated by the reach, no cell node is within
    // the cutoff, and the walls' velocity is zero.
    let (mut i0, mut i1, mut j0, mut j1) = (usize::MAX, 0, usize::MAX, 0);
    for (j, row) in parent.chunks(nx).enumerate() {
        if let Some(a) = row.iter().position(|&p| p != NO_PARENT) {
            let b = row.iter().rposition(|&p| p != NO_PARENT).expect("a is one");
            (i0, i1, j0, j1) = (i0.min(a), i1.max(b), j0.min(j), j1.max(j));
        }
    }
    if i0 == usize::MAX {
        return;
    }
    let w = Window {
        i0: i0.saturating_sub(c.reach_i),
        j0: j0.saturating_sub(c.reach_j),
        nx: (i1 + c.reach_i).min(nx - 1) + 1 - i0.saturating_sub(c.reach_i),
        ny: (j1 + c.reach_j).min(ny - 1) + 1 - j0.saturating_sub(c.reach_j),
    };
    c.plan(w);
    let px = c.px;

    // Cell nodes only (walls are in `wall_weight`); the inside pass left zero velocity at
    // every other node, so (vx, vy) there is already the velocity-weighted mask.
    c.flux.fill(Complex::ZERO);
    c.weight.fill(Complex::ZERO);
    for jj in 0..w.ny {
        for ii in 0..w.nx {
            let (i, j) = (w.i0 + ii, w.j0 + jj);
            let (k, q) = (j * nx + i, jj * px + ii);
            c.flux[q] = Complex::new(vx[k], vy[k]);
            if parent[k] != NO_PARENT && !is_wall(g, i, j) {
                c.weight[q] = Complex::ONE;
            }
        }
    }
    c.convolve(w.ny);

    let (flux, weight, wall, threshold) = (&c.flux, &c.weight, &c.wall_weight, c.threshold);
    vx.par_chunks_mut(nx)
        .zip(vy.par_chunks_mut(nx))
        .enumerate()
        .skip(w.j0.max(1))
        .take((w.j0 + w.ny).min(ny - 1).saturating_sub(w.j0.max(1)))
        .for_each(|(j, (rx, ry))| {
            for i in w.i0.max(1)..(w.i0 + w.nx).min(nx - 1) {
                let k = j * nx + i;
                if parent[k] != NO_PARENT {
                    continue;
                }
                let q = (j - w.j0) * px + (i - w.i0);
                let sw = weight[q].re + wall[k];
                if sw > threshold {
                    rx[i] = flux[q].re / sw;
                    ry[i] = flux[q].im / sw;
                }
            }
        });
}

#[inline]
fn is_wall(g: &GridGeometry, i: usize, j: usize) -> bool {
    i == 0 || j == 0 || i == g.nx - 1 || j == g.ny - 1
}

/// What the exterior IDW's kernel depends on (floats as bits: exact match only).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct IdwKey {
    nx: usize,
    ny: usize,
    dx: u64,
    dy: u64,
    cutoff: u64,
    eps: u64,
}

/// The part of the grid that the convolution covers: lower corner and size in nodes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Window {
    i0: usize,
    j0: usize,
    nx: usize,
    ny: usize,
}

/// The exterior IDW sums as convolutions by FFT.
///
/// Sources and targets are both grid nodes, so a source's weight on a target depends only on
/// their offset: sum(w), sum(w vx) and sum(w vy) over the sources within the cutoff are the
/// source mask and the velocity-weighted mask convolved with one fixed kernel, w(offset) =
/// 1/(d^2 + eps^2) for 0 < d <= cutoff. The cost no longer grows with the number of sources:
/// O(M log M) for a window of M nodes against O(N x sources within the cutoff).
///
/// - The walls never move, so their sum(w) is summed directly once per grid
///   (`wall_weight`), and their sum(w v) is zero. Only the cell nodes are convolved, in a
///   window round the tissue's box dilated by the reach: a growing tissue in a large domain
///   pays for its own size.
/// - Zero padding to px >= window width + reach (and likewise in y) keeps the circular
///   convolution from wrapping.
/// - The kernel's zero offset is left out: it meets a source only at a source node, whose
///   result is not used, and leaving it out keeps the largest weight 1/min(dx, dy)^2 rather
///   than 1/eps^2, so the FFT's round-off (relative to the largest sum) stays small.
///
/// Everything is a function of the current tissue and grid alone (no state carried from step
/// to step but the plans and the kernel for a size), so a resumed run computes the same bits.
#[derive(Clone)]
struct IdwConvolution {
    key: IdwKey,
    reach_i: usize,
    reach_j: usize,
    cutoff2: f64,
    eps2: f64,
    dx: f64,
    dy: f64,
    /// Per node of the grid: sum(w) over the wall nodes within the cutoff.
    wall_weight: Vec<f64>,
    /// The padded sizes the plans and the kernel are for (0 before the first plan).
    px: usize,
    py: usize,
    row_forward: Option<Arc<dyn Fft<f64>>>,
    row_inverse: Option<Arc<dyn Fft<f64>>>,
    column_forward: Option<Arc<dyn Fft<f64>>>,
    column_inverse: Option<Arc<dyn Fft<f64>>>,
    /// The kernel's spectrum, transposed (x frequency major), scaled by 1/(px py). The kernel
    /// is even in x and in y, so its spectrum is real.
    kernel: Vec<f64>,
    /// Row major, px wide: vx + i vy at cell nodes on the way in, sum(w vx) + i sum(w vy) on
    /// the way out.
    flux: Vec<Complex<f64>>,
    /// Row major, px wide: the mask of cell nodes on the way in, their sum(w) on the way out.
    weight: Vec<Complex<f64>>,
    transposed: Vec<Complex<f64>>,
    /// Half the smallest nonzero weight, 1/(cutoff^2 + eps^2): a node with any source within
    /// the cutoff has sum(w) at least twice this. The FFT's error is ~1e-16 x sum over the
    /// whole kernel, below 1e-7 of the threshold even at a reach of 1000 nodes.
    threshold: f64,
}

impl std::fmt::Debug for IdwConvolution {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("IdwConvolution")
            .field("key", &self.key)
            .field("px", &self.px)
            .field("py", &self.py)
            .finish_non_exhaustive()
    }
}

/// The smallest n' >= n whose only prime factors are 2, 3 and 5 (FFT sizes that plan fast).
fn smooth_size(n: usize) -> usize {
    (n.max(1)..)
        .find(|&m| {
            let mut m = m;
            for p in [2, 3, 5] {
                while m % p == 0 {
                    m /= p;
                }
            }
            m == 1
        })
        .expect("a smooth number exists above any n")
}

impl IdwConvolution {
    fn new(g: &GridGeometry, key: IdwKey, cutoff: f64, eps: f64) -> Self {
        let (nx, ny) = (g.nx, g.ny);
        let mut c = IdwConvolution {
            key,
            reach_i: ((cutoff / g.dx).ceil() as usize).min(nx),
            reach_j: ((cutoff / g.dy).ceil() as usize).min(ny),
            cutoff2: cutoff * cutoff,
            eps2: eps * eps,
            dx: g.dx,
            dy: g.dy,
            wall_weight: vec![0.0; nx * ny],
            px: 0,
            py: 0,
            row_forward: None,
            row_inverse: None,
            column_forward: None,
            column_inverse: None,
            kernel: Vec::new(),
            flux: Vec::new(),
            weight: Vec::new(),
            transposed: Vec::new(),
            threshold: 0.5 / (cutoff * cutoff + eps * eps),
        };
        // The wall nodes within reach, summed in a fixed order: bottom and top rows, then
        // the left and right columns between them.
        let (ri, rj) = (c.reach_i, c.reach_j);
        let mut wall_weight = std::mem::take(&mut c.wall_weight);
        wall_weight
            .par_chunks_mut(nx)
            .enumerate()
            .for_each(|(j, row)| {
                let cols = |i: usize| i.saturating_sub(ri)..(i + ri + 1).min(nx);
                let rows = |j: usize| j.saturating_sub(rj).max(1)..(j + rj + 1).min(ny - 1);
                for (i, out) in row.iter_mut().enumerate() {
                    let (ii, jj) = (i as isize, j as isize);
                    let mut sum = 0.0;
                    for wj in [0, ny - 1] {
                        if wj.abs_diff(j) <= rj {
                            for wi in cols(i) {
                                sum += c.weight_at(wi as isize - ii, wj as isize - jj);
                            }
                        }
                    }
                    for wi in [0, nx - 1] {
                        if wi.abs_diff(i) <= ri {
                            for wj in rows(j) {
                                sum += c.weight_at(wi as isize - ii, wj as isize - jj);
                            }
                        }
                    }
                    *out = sum;
                }
            });
        c.wall_weight = wall_weight;
        c
    }

    /// w at a node offset: 1/(d^2 + eps^2) within the cutoff, zero beyond it and at zero.
    #[inline]
    fn weight_at(&self, di: isize, dj: isize) -> f64 {
        let (ddx, ddy) = (di as f64 * self.dx, dj as f64 * self.dy);
        let d2 = ddx * ddx + ddy * ddy;
        if (di, dj) != (0, 0) && d2 <= self.cutoff2 {
            1.0 / (d2 + self.eps2)
        } else {
            0.0
        }
    }

    /// Plans and kernel for this window's padded size, kept while the size stays.
    fn plan(&mut self, w: Window) {
        let (px, py) = (
            smooth_size(w.nx + self.reach_i),
            smooth_size(w.ny + self.reach_j),
        );
        if (px, py) == (self.px, self.py) {
            return;
        }
        let mut planner = FftPlanner::<f64>::new();
        (self.px, self.py) = (px, py);
        self.row_forward = Some(planner.plan_fft_forward(px));
        self.row_inverse = Some(planner.plan_fft_inverse(px));
        self.column_forward = Some(planner.plan_fft_forward(py));
        self.column_inverse = Some(planner.plan_fft_inverse(py));
        for b in [&mut self.flux, &mut self.weight, &mut self.transposed] {
            b.clear();
            b.resize(px * py, Complex::ZERO);
        }
        // The kernel at offset (di, dj), stored at (di mod px, dj mod py).
        let (ri, rj) = (self.reach_i as isize, self.reach_j as isize);
        let mut kernel = std::mem::take(&mut self.weight);
        for dj in -rj..=rj {
            for di in -ri..=ri {
                let (i, j) = (di.rem_euclid(px as isize), dj.rem_euclid(py as isize));
                kernel[j as usize * px + i as usize] = Complex::new(self.weight_at(di, dj), 0.0);
            }
        }
        self.forward(&mut kernel, py);
        let scale = 1.0 / (px * py) as f64;
        self.kernel = self.transposed.iter().map(|z| z.re * scale).collect();
        self.weight = kernel;
    }

    /// Both fields convolved with the kernel, in place; rows at and above `rows` are zero on
    /// the way in and not wanted on the way out.
    fn convolve(&mut self, rows: usize) {
        for which in 0..2 {
            let mut field = std::mem::take(if which == 0 {
                &mut self.flux
            } else {
                &mut self.weight
            });
            self.forward(&mut field, rows);
            self.transposed
                .iter_mut()
                .zip(&self.kernel)
                .for_each(|(z, k)| *z *= *k);
            fft_rows(self.column_inverse.as_ref(), &mut self.transposed, self.py);
            transpose::transpose(&self.transposed, &mut field, self.py, self.px);
            fft_rows(
                self.row_inverse.as_ref(),
                &mut field[..rows * self.px],
                self.px,
            );
            if which == 0 {
                self.flux = field;
            } else {
                self.weight = field;
            }
        }
    }

    /// The 2D forward transform of `field` (its rows from `rows` on zero) into `transposed`.
    fn forward(&mut self, field: &mut [Complex<f64>], rows: usize) {
        fft_rows(
            self.row_forward.as_ref(),
            &mut field[..rows * self.px],
            self.px,
        );
        transpose::transpose(field, &mut self.transposed, self.px, self.py);
        fft_rows(self.column_forward.as_ref(), &mut self.transposed, self.py);
    }
}

/// One FFT per row of `len`; each row's result does not depend on how rows are split.
fn fft_rows(fft: Option<&Arc<dyn Fft<f64>>>, data: &mut [Complex<f64>], len: usize) {
    let fft = fft.expect("planned before use");
    let scratch = fft.get_inplace_scratch_len();
    // Below ~64 rows of 1024 a second thread costs more to wake than it saves.
    if data.len() < 1 << 16 {
        fft.process_with_scratch(data, &mut vec![Complex::ZERO; scratch]);
        return;
    }
    data.par_chunks_mut(len * 8).for_each_init(
        || vec![Complex::ZERO; scratch],
        |s, rows| fft.process_with_scratch(rows, s),
    );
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
