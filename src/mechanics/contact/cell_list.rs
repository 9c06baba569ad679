//! The broad phase: a cell list of uniform boxes over the tissue, rebuilt every step, with
//! every vertex's values copied into box order (see [`lane`] and [`slot`]), and the vertex
//! topology it is built from.

use super::intrinsics::prefetch;
use crate::mechanics::parallel::split_by;
use crate::mechanics::tissue::Tissue;
use rayon::prelude::*;

/// Spare entries after the box-order lanes and the hits, so that a scan may read and write
/// whole groups of up to eight.
pub(super) const PAD: usize = 8;

/// Vertices per task of the cell list's parallel passes.
pub(super) const PASS: usize = 8192;

/// The box-order lanes of a [`CellList`]: for the vertex `v` at each place, its position and
/// the edges r_va - r_v and r_vb - r_v to its previous and next vertex with the reciprocals of
/// their squared lengths (so that the narrow phase multiplies instead of dividing).
pub mod lane {
    pub const X: usize = 0;
    pub const Y: usize = 1;
    pub const EAX: usize = 2;
    pub const EAY: usize = 3;
    pub const EAA: usize = 4;
    pub const EBX: usize = 5;
    pub const EBY: usize = 6;
    pub const EBB: usize = 7;
    pub const COUNT: usize = 8;
}

/// The fields of a [`CellList`]'s `ids`: the vertex, its previous and next vertex along its
/// cell, its cell, and the places in box order of the previous and next vertex.
pub mod slot {
    pub const V: usize = 0;
    pub const VA: usize = 1;
    pub const VB: usize = 2;
    pub const OWNER: usize = 3;
    pub const PA: usize = 4;
    pub const PB: usize = 5;
    pub const COUNT: usize = 6;
}

/// Uniform boxes over the tissue's bounding box; boxes hold vertex indices in increasing order.
#[derive(Debug, Default, Clone)]
pub struct CellList {
    pub x0: f64,
    pub y0: f64,
    pub size: f64,
    pub nx: usize,
    pub ny: usize,
    /// Box `b` holds `sorted[start[b]..start[b + 1]]` (private to the contact loop, which
    /// relies on it being the prefix sums of the box counts).
    pub(super) start: Vec<u32>,
    /// The vertices in box order, followed by `PAD` spare entries.
    pub(super) sorted: Vec<u32>,
    /// Box of each vertex.
    pub box_of: Vec<u32>,
    /// Place in box order of each vertex (the inverse of `sorted`).
    pub(super) place_of: Vec<u32>,
    /// Per-vertex values in box order (see [`lane`]), each followed by `PAD` spare entries
    /// (private to the contact loop, which relies on their length).
    pub(super) lanes: [Vec<f64>; lane::COUNT],
    /// Neighbours and cell in box order (see [`slot`]).
    pub ids: Vec<[u32; slot::COUNT]>,
    /// The velocity (x, y) of each vertex, in box order.
    pub(super) vel: [Vec<f64>; 2],
    /// Scratch: the next free place of each box while sorting.
    fill: Vec<u32>,
}

/// The boxes a cell list may have at least (more with more vertices, 16 a vertex): about 8 MB
/// of box arrays, far more than a tissue packed in its domain needs.
const MAX_BOXES: usize = 1 << 20;

/// How many places ahead the lanes' gather asks for its vertex's values.
const AHEAD: usize = 16;

#[inline]
fn box_index(x0: f64, y0: f64, size: f64, nx: usize, ny: usize, x: f64, y: f64) -> usize {
    let bx = (((x - x0) / size) as usize + 1).min(nx - 2);
    let by = (((y - y0) / size) as usize + 1).min(ny - 2);
    bx * ny + by
}

impl CellList {
    /// Rebuilds the boxes for the current positions; `reach` is the largest distance at which
    /// two vertices can interact. `topo` must be the tissue's current topology.
    pub fn build(&mut self, t: &Tissue, topo: &Topology, reach: f64) {
        assert_eq!(topo.owner.len(), t.vertex_count());
        self.place_boxes(&t.x, &t.y, reach);
        self.sort_by_box();
        self.gather_lanes(t, topo);
    }

    /// The boxes over the bounding box of (x, y), with room for `reach`, and each vertex's box.
    fn place_boxes(&mut self, x: &[f64], y: &[f64], reach: f64) {
        let n = x.len();
        // min and max are exact, so the bounding box does not depend on the grouping.
        let (xmin, xmax, ymin, ymax) = x
            .par_chunks(PASS)
            .zip(y.par_chunks(PASS))
            .map(|(xs, ys)| {
                let (mut xmin, mut xmax, mut ymin, mut ymax) =
                    (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
                for (&x, &y) in xs.iter().zip(ys) {
                    xmin = xmin.min(x);
                    xmax = xmax.max(x);
                    ymin = ymin.min(y);
                    ymax = ymax.max(y);
                }
                (xmin, xmax, ymin, ymax)
            })
            .reduce(
                || (f64::MAX, f64::MIN, f64::MAX, f64::MIN),
                |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.min(b.2), a.3.max(b.3)),
            );
        let (xmin, xmax, ymin, ymax) = if n == 0 {
            (0.0, 0.0, 0.0, 0.0)
        } else {
            (xmin, xmax, ymin, ymax)
        };
        self.size = reach.max(1e-12);
        self.x0 = xmin;
        self.y0 = ymin;
        // One spare box on every side, so that the 3 x 3 neighbourhood never leaves the grid.
        // A tissue spread far (a cell flung away before the engine stops the run) would ask for
        // as many boxes as its bounding box holds: larger boxes keep their number bounded
        // (every pair within reach is still found, in more work per box).
        let boxes = |size: f64| ((xmax - xmin) / size + 3.0) * ((ymax - ymin) / size + 3.0);
        let cap = (16 * n).max(MAX_BOXES) as f64;
        while boxes(self.size) > cap && self.size < f64::MAX / 4.0 {
            self.size *= 2.0;
        }
        self.nx = ((xmax - xmin) / self.size) as usize + 3;
        self.ny = ((ymax - ymin) / self.size) as usize + 3;
        let (x0, y0, size, nx, ny) = (self.x0, self.y0, self.size, self.nx, self.ny);
        self.box_of.resize(n, 0);
        self.box_of
            .par_chunks_mut(PASS)
            .zip(x.par_chunks(PASS).zip(y.par_chunks(PASS)))
            .for_each(|(bs, (xs, ys))| {
                for ((b, &x), &y) in bs.iter_mut().zip(xs).zip(ys) {
                    *b = box_index(x0, y0, size, nx, ny, x, y) as u32;
                }
            });
    }

    /// `sorted`, `start` and `place_of` from `box_of`.
    fn sort_by_box(&mut self) {
        let n = self.box_of.len();
        let nb = self.nx * self.ny;
        // Counting sort of the vertex indices by box (stable: increasing index in each box), in
        // parallel over ranges of boxes: each task counts, then places, the vertices of its
        // boxes. The result does not depend on the ranges.
        // One part per thread, and one in all for a small tissue (see `CELLS_PER_TASK`).
        let parts = rayon::current_num_threads()
            .clamp(1, 64)
            .min(nb)
            .min(n.div_ceil(PASS).max(1));
        let bounds: Vec<usize> = (0..=parts).map(|i| nb * i / parts).collect();
        self.start.resize(nb + 1, 0);
        self.start[0] = 0;
        self.fill.resize(nb, 0);
        let box_of = &self.box_of[..];
        let mut counts = split_by(&mut self.start[1..], &bounds);
        let totals: Vec<u32> = counts
            .par_iter_mut()
            .enumerate()
            .map(|(i, c)| {
                let lo = bounds[i];
                c.fill(0);
                for &b in box_of {
                    if let Some(c) = c.get_mut((b as usize).wrapping_sub(lo)) {
                        *c += 1;
                    }
                }
                c.iter().sum()
            })
            .collect();
        let mut first = Vec::with_capacity(parts + 1);
        first.push(0);
        for &t in &totals {
            first.push(first[first.len() - 1] + t as usize);
        }
        self.sorted.resize(n + PAD, u32::MAX);
        let sorted = split_by(&mut self.sorted[..n], &first);
        let fill = split_by(&mut self.fill, &bounds);
        counts
            .into_par_iter()
            .zip(fill)
            .zip(sorted)
            .enumerate()
            .for_each(|(i, ((ends, fill), sorted))| {
                let (lo, base) = (bounds[i], first[i]);
                let mut sum = base as u32;
                for (e, f) in ends.iter_mut().zip(fill.iter_mut()) {
                    *f = sum - base as u32;
                    sum += *e;
                    *e = sum;
                }
                for (v, &b) in box_of.iter().enumerate() {
                    if let Some(f) = fill.get_mut((b as usize).wrapping_sub(lo)) {
                        sorted[*f as usize] = v as u32;
                        *f += 1;
                    }
                }
            });
        self.place_of.resize(n, 0);
        for (p, &v) in self.sorted[..n].iter().enumerate() {
            self.place_of[v as usize] = p as u32;
        }
    }

    /// Every vertex's lanes, ids and velocity in box order.
    fn gather_lanes(&mut self, t: &Tissue, topo: &Topology) {
        let (x, y) = (&t.x[..], &t.y[..]);
        let n = x.len();
        self.ids.resize(n, [0; slot::COUNT]);
        let [vel_x, vel_y] = self.vel.each_mut().map(|l| {
            l.resize(n, 0.0);
            l.par_chunks_mut(PASS)
        });
        let place_of = &self.place_of[..];
        let mut lanes = self.lanes.each_mut().map(|l| {
            l.resize(n + PAD, 0.0);
            l[..n].chunks_mut(PASS)
        });
        let parts: Vec<[&mut [f64]; lane::COUNT]> = (0..n.div_ceil(PASS))
            .map(|_| lanes.each_mut().map(|l| l.next().unwrap()))
            .collect();
        let sorted = &self.sorted[..n];
        parts
            .into_par_iter()
            .zip(self.ids.par_chunks_mut(PASS))
            .zip(vel_x.zip(vel_y))
            .zip(sorted.par_chunks(PASS))
            .enumerate()
            .for_each(|(c, (((mut l, is), (ux, uy)), vs))| {
                let len = vs.len();
                assert!(is.len() == len && l.iter().all(|l| l.len() == len));
                assert!(ux.len() == len && uy.len() == len);
                for (k, (i, &v)) in is.iter_mut().zip(vs).enumerate() {
                    if let Some(&w) = sorted.get(c * PASS + k + AHEAD) {
                        let w = w as usize;
                        prefetch(&x[w]);
                        prefetch(&y[w]);
                        prefetch(&t.vx[w]);
                        prefetch(&t.vy[w]);
                        prefetch(&topo.prev[w]);
                        prefetch(&topo.next[w]);
                        prefetch(&topo.owner[w]);
                        prefetch(&place_of[w]);
                    }
                    let v = v as usize;
                    let (va, vb) = (topo.prev[v], topo.next[v]);
                    let (rx, ry) = (x[v], y[v]);
                    let (eax, eay) = (x[va as usize] - rx, y[va as usize] - ry);
                    let (ebx, eby) = (x[vb as usize] - rx, y[vb as usize] - ry);
                    let (pa, pb) = (place_of[va as usize], place_of[vb as usize]);
                    *i = [v as u32, va, vb, topo.owner[v], pa, pb];
                    ux[k] = t.vx[v];
                    uy[k] = t.vy[v];
                    let values = [
                        rx,
                        ry,
                        eax,
                        eay,
                        1.0 / (eax * eax + eay * eay),
                        ebx,
                        eby,
                        1.0 / (ebx * ebx + eby * eby),
                    ];
                    for (lane, value) in l.iter_mut().zip(values) {
                        lane[k] = value;
                    }
                }
            });
    }

    #[inline]
    pub fn box_index(&self, x: f64, y: f64) -> usize {
        box_index(self.x0, self.y0, self.size, self.nx, self.ny, x, y)
    }

    /// The sorted places of the 3 boxes of the column centred on box `col`.
    #[inline]
    pub(super) fn column(&self, col: usize) -> std::ops::Range<usize> {
        self.start[col - 1] as usize..self.start[col + 2] as usize
    }
}

/// The vertex topology the contact loop needs: owner cell, previous and next vertex. It
/// depends only on the tissue's `offsets`, which it remembers.
#[derive(Debug, Default, Clone)]
pub struct Topology {
    pub owner: Vec<u32>,
    pub prev: Vec<u32>,
    pub next: Vec<u32>,
    offsets: Vec<usize>,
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
        self.offsets.clone_from(&t.offsets);
    }

    /// Rebuilds only if the tissue's cells changed since the last build.
    pub fn update(&mut self, t: &Tissue) {
        if self.offsets != t.offsets || self.owner.len() != t.vertex_count() {
            self.build(t);
        }
    }
}
