//! Contact between cells and self-contact (physics.md section 3): a cell list of uniform boxes
//! rebuilt every step (broad phase), then the point-edge traction-separation law (narrow
//! phase). Each vertex `r0` gathers its own contact accelerations; the reactions on the edge
//! ends `r1`, `r2` are recorded per fixed block of vertices and applied block by block, so the
//! sums are race-free and in an order that does not depend on the number of threads.

use super::params::{CellInputs, MechParams};
use super::tissue::Tissue;
use rayon::prelude::*;

/// Vertices per block of the contact loop: the unit of parallel work and of summation order.
const BLOCK: usize = 1024;

/// Uniform boxes over the tissue's bounding box; boxes hold vertex indices in increasing order.
#[derive(Debug, Default, Clone)]
pub struct CellList {
    pub x0: f64,
    pub y0: f64,
    pub size: f64,
    pub nx: usize,
    pub ny: usize,
    /// Box `b` holds `sorted[start[b]..start[b + 1]]`.
    pub start: Vec<u32>,
    pub sorted: Vec<u32>,
    /// Positions in box order (copies, for cache-friendly scans).
    pub sx: Vec<f64>,
    pub sy: Vec<f64>,
    /// Box of each vertex.
    pub box_of: Vec<u32>,
}

impl CellList {
    /// Rebuilds the boxes for the current positions; `reach` is the largest distance at which
    /// two vertices can interact.
    pub fn build(&mut self, x: &[f64], y: &[f64], reach: f64) {
        let n = x.len();
        let (mut xmin, mut xmax, mut ymin, mut ymax) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for i in 0..n {
            xmin = xmin.min(x[i]);
            xmax = xmax.max(x[i]);
            ymin = ymin.min(y[i]);
            ymax = ymax.max(y[i]);
        }
        if n == 0 {
            (xmin, xmax, ymin, ymax) = (0.0, 0.0, 0.0, 0.0);
        }
        self.size = reach.max(1e-12);
        self.x0 = xmin;
        self.y0 = ymin;
        // One spare box on every side, so that the 3 x 3 neighbourhood never leaves the grid.
        self.nx = ((xmax - xmin) / self.size) as usize + 3;
        self.ny = ((ymax - ymin) / self.size) as usize + 3;
        let nb = self.nx * self.ny;
        self.start.clear();
        self.start.resize(nb + 1, 0);
        self.box_of.resize(n, 0);
        for i in 0..n {
            let b = self.box_index(x[i], y[i]);
            self.box_of[i] = b as u32;
            self.start[b + 1] += 1;
        }
        for b in 0..nb {
            self.start[b + 1] += self.start[b];
        }
        self.sorted.resize(n, 0);
        self.sx.resize(n, 0.0);
        self.sy.resize(n, 0.0);
        let mut fill: Vec<u32> = self.start[..nb].to_vec();
        for i in 0..n {
            let b = self.box_of[i] as usize;
            let k = fill[b] as usize;
            self.sorted[k] = i as u32;
            self.sx[k] = x[i];
            self.sy[k] = y[i];
            fill[b] += 1;
        }
    }

    #[inline]
    pub fn box_index(&self, x: f64, y: f64) -> usize {
        let bx = (((x - self.x0) / self.size) as usize + 1).min(self.nx - 2);
        let by = (((y - self.y0) / self.size) as usize + 1).min(self.ny - 2);
        bx * self.ny + by
    }
}

/// The vertex topology the contact loop needs: owner cell, previous and next vertex.
#[derive(Debug, Default, Clone)]
pub struct Topology {
    pub owner: Vec<u32>,
    pub prev: Vec<u32>,
    pub next: Vec<u32>,
}

impl Topology {
    pub fn build(&mut self, t: &Tissue) {
        let n = t.vertex_count();
        self.owner.resize(n, 0);
        self.prev.resize(n, 0);
        self.next.resize(n, 0);
        for p in 0..t.cell_count() {
            let r = t.range(p);
            let (a, b) = (r.start, r.end);
            for v in r {
                self.owner[v] = p as u32;
                self.prev[v] = if v == a { b - 1 } else { v - 1 } as u32;
                self.next[v] = if v + 1 == b { a } else { v + 1 } as u32;
            }
        }
    }
}

/// Closest point of edge (r1, r2) to r0: (xi, clamped xi, dr = r0 - closest, |dr|^2).
#[inline]
fn point_edge(r0: (f64, f64), r1: (f64, f64), r2: (f64, f64)) -> (f64, f64, f64, f64, f64) {
    let (ex, ey) = (r2.0 - r1.0, r2.1 - r1.1);
    let (wx, wy) = (r0.0 - r1.0, r0.1 - r1.1);
    let xi = (wx * ex + wy * ey) / (ex * ex + ey * ey);
    let xt = xi.clamp(0.0, 1.0);
    let (dx, dy) = (wx - xt * ex, wy - xt * ey);
    (xi, xt, dx, dy, dx * dx + dy * dy)
}

/// Adds every contact acceleration to `ax`, `ay`. Returns the number of interactions.
pub fn contact_forces(
    t: &Tissue,
    topo: &Topology,
    list: &CellList,
    inputs: &CellInputs,
    params: &MechParams,
    ax: &mut [f64],
    ay: &mut [f64],
) -> usize {
    let n = t.vertex_count();
    let drmax = params.drmax();
    let reach2 = list.size * list.size;
    let (h, sh, ss, kr, cc) = (params.h, params.sh, params.ss, params.kr, params.cc);
    let self_check = params.lmin < h;
    let friction_on = !inputs.friction.is_zero();
    // Per block: the reactions on other vertices, in the order they arose.
    let blocks: Vec<(Vec<(u32, f64, f64)>, usize)> = ax
        .par_chunks_mut(BLOCK)
        .zip(ay.par_chunks_mut(BLOCK))
        .enumerate()
        .map(|(blk, (bax, bay))| {
            let mut reactions = Vec::new();
            let mut count = 0;
            let first = blk * BLOCK;
            for (k, v0) in (first..(first + bax.len()).min(n)).enumerate() {
                let p0 = topo.owner[v0] as usize;
                let r0 = (t.x[v0], t.y[v0]);
                let b = list.box_of[v0] as usize;
                let (mut gx, mut gy) = (0.0, 0.0);
                for bx in [b - list.ny, b, b + list.ny] {
                    let lo = list.start[bx - 1] as usize;
                    let hi = list.start[bx + 2] as usize;
                    for s in lo..hi {
                        let (dx, dy) = (list.sx[s] - r0.0, list.sy[s] - r0.1);
                        if dx * dx + dy * dy > reach2 {
                            continue;
                        }
                        let v1 = list.sorted[s] as usize;
                        if v1 == v0 || topo.prev[v1] as usize == v0 || topo.next[v1] as usize == v0
                        {
                            continue;
                        }
                        let p1 = topo.owner[v1] as usize;
                        if t.rigid[p0] && t.rigid[p1] {
                            continue;
                        }
                        let r1 = (t.x[v1], t.y[v1]);
                        let (va, vb) = (topo.prev[v1] as usize, topo.next[v1] as usize);
                        let ea = point_edge(r0, r1, (t.x[va], t.y[va]));
                        let eb = point_edge(r0, r1, (t.x[vb], t.y[vb]));
                        let (v2, (xi, xt, drx, dry, d2)) =
                            if ea.4 > eb.4 { (vb, eb) } else { (va, ea) };
                        if xi > 1.0 || d2 >= drmax * drmax {
                            continue;
                        }
                        if self_check && p0 == p1 && !far_along(t, topo, v0, v1, v2, h) {
                            continue;
                        }
                        let d = d2.sqrt();
                        let dvx = t.vx[v0] - t.vx[v1] - xt * (t.vx[v2] - t.vx[v1]);
                        let dvy = t.vy[v0] - t.vy[v1] - xt * (t.vy[v2] - t.vy[v1]);
                        let q = (drx * dvx + dry * dvy) / d2;
                        let mut f = -cc * q;
                        if d < h {
                            f += kr * (h / d - 1.0);
                        } else if p0 != p1 {
                            let kh = inputs.adhesion.get(p0, p1, &t.cell_type);
                            f += if d < h + sh {
                                kh * (h / d - 1.0)
                            } else {
                                kh * sh / ss * (1.0 - drmax / d)
                            };
                        }
                        let (mut fx, mut fy) = (f * drx, f * dry);
                        if friction_on && p0 != p1 {
                            let (tx, ty) = (dvx - q * drx, dvy - q * dry);
                            let tv = tx.hypot(ty);
                            if tv > 0.0 {
                                let mu = inputs.friction.get(p0, p1, &t.cell_type);
                                let c = -mu * f.abs() * d / tv;
                                fx += c * tx;
                                fy += c * ty;
                            }
                        }
                        gx += fx;
                        gy += fy;
                        reactions.push((v1 as u32, (xt - 1.0) * fx, (xt - 1.0) * fy));
                        reactions.push((v2 as u32, -xt * fx, -xt * fy));
                        count += 1;
                    }
                }
                bax[k] += gx;
                bay[k] += gy;
            }
            (reactions, count)
        })
        .collect();
    let mut total = 0;
    for (reactions, count) in blocks {
        total += count;
        for (v, fx, fy) in reactions {
            ax[v as usize] += fx;
            ay[v as usize] += fy;
        }
    }
    total
}

/// Self-contact counts only if r0 is more than `h` away along the polygon from the edge
/// (v1, v2), in both directions.
fn far_along(t: &Tissue, topo: &Topology, v0: usize, v1: usize, v2: usize, h: f64) -> bool {
    for forward in [true, false] {
        let mut l = 0.0;
        let mut i = v0;
        while l <= h && i != v1 && i != v2 {
            let k = if forward { topo.next[i] } else { topo.prev[i] } as usize;
            l += (t.x[i] - t.x[k]).hypot(t.y[i] - t.y[k]);
            i = k;
        }
        if l <= h {
            return false;
        }
    }
    true
}

/// For each cell, how many other cells have a vertex within the interaction range of one of
/// its edges (for output).
pub fn neighbour_counts(
    t: &Tissue,
    topo: &Topology,
    list: &CellList,
    params: &MechParams,
) -> Vec<u32> {
    let drmax2 = params.drmax() * params.drmax();
    (0..t.cell_count())
        .into_par_iter()
        .map(|p| {
            let mut seen: Vec<u32> = Vec::new();
            for v1 in t.range(p) {
                let r1 = (t.x[v1], t.y[v1]);
                let b = list.box_of[v1] as usize;
                for bx in [b - list.ny, b, b + list.ny] {
                    for s in list.start[bx - 1] as usize..list.start[bx + 2] as usize {
                        let v0 = list.sorted[s] as usize;
                        let q = topo.owner[v0];
                        if q as usize == p || seen.contains(&q) {
                            continue;
                        }
                        let r0 = (list.sx[s], list.sy[s]);
                        let (va, vb) = (topo.prev[v1] as usize, topo.next[v1] as usize);
                        let da = point_edge(r0, r1, (t.x[va], t.y[va])).4;
                        let db = point_edge(r0, r1, (t.x[vb], t.y[vb])).4;
                        if da < drmax2 || db < drmax2 {
                            seen.push(q);
                        }
                    }
                }
            }
            seen.len() as u32
        })
        .collect()
}
