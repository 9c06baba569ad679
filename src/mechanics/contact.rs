//! Contact between cells and self-contact (physics.md section 3): a cell list of uniform boxes
//! rebuilt every step (broad phase), then the point-edge traction-separation law (narrow
//! phase). The vertices r0 are taken in box order, in blocks of whole box columns; each block
//! adds r0's own acceleration and the reactions on the edge ends r1, r2 to a buffer of the
//! places it reaches, and each place's acceleration is the sum of those buffers in block order.
//! The sums are race-free and in an order that does not depend on the number of threads.
//!
//! Layout for speed: the cell list keeps, in box order, a copy of every vertex's position,
//! velocity, the two edge vectors at it, its neighbours along its cell and their places, so
//! that the contact loop reads and writes only box-ordered memory. The vertices of one box
//! share one run of candidates (their 3 x 3 boxes, copied together), scanned eight or four at a
//! time where the processor has AVX-512F or AVX2. None of this changes a result: every vertex
//! sees its candidates in the same order (box by box, increasing index within a box), and
//! every quantity is computed by the same operations in the same order (vector lanes do
//! exactly the scalar arithmetic, without fused multiply-adds), whatever the path and the
//! number of threads.

use super::parallel::split_by;
use super::params::{CellInputs, MechParams};
use super::tissue::Tissue;
use rayon::prelude::*;

/// Places per block of the contact loop (about): the unit of parallel work.
const BLOCK: usize = 2048;

/// Spare entries after the box-order lanes and the hits, so that a scan may read and write
/// whole groups of up to eight.
const PAD: usize = 8;

/// Vertices per task of the cell list's parallel passes.
const PASS: usize = 8192;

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
    /// Box `b` holds `sorted[start[b]..start[b + 1]]` (private: the contact loop relies on
    /// it being the prefix sums of the box counts).
    start: Vec<u32>,
    /// The vertices in box order, followed by `PAD` spare entries.
    sorted: Vec<u32>,
    /// Box of each vertex.
    pub box_of: Vec<u32>,
    /// Place in box order of each vertex (the inverse of `sorted`).
    place_of: Vec<u32>,
    /// Per-vertex values in box order (see [`lane`]), each followed by `PAD` spare entries
    /// (private: the contact loop relies on their length).
    lanes: [Vec<f64>; lane::COUNT],
    /// Neighbours and cell in box order (see [`slot`]).
    pub ids: Vec<[u32; slot::COUNT]>,
    /// The velocity (x, y) of each vertex, in box order.
    vel: [Vec<f64>; 2],
    /// Scratch: the next free place of each box while sorting.
    fill: Vec<u32>,
}

/// How many places ahead the lanes' gather asks for its vertex's values.
const AHEAD: usize = 16;

/// Hints the processor to load `r`'s cache line: the gather reads by vertex index, in an
/// order the hardware cannot predict (8 % off a `hex_10000` step at 1 thread, 4 % at 2).
#[inline(always)]
fn prefetch<T>(r: &T) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch is only a hint; the address is that of a live reference.
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _mm_prefetch};
        _mm_prefetch::<_MM_HINT_T0>((r as *const T).cast())
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = r;
}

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
        let (x, y) = (&t.x[..], &t.y[..]);
        let n = x.len();
        assert_eq!(topo.owner.len(), n);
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
        self.nx = ((xmax - xmin) / self.size) as usize + 3;
        self.ny = ((ymax - ymin) / self.size) as usize + 3;
        let nb = self.nx * self.ny;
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
        // Gather the lanes in box order.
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
    fn column(&self, col: usize) -> std::ops::Range<usize> {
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

/// Closest point of edge (r1, r2) to r0: (xi, clamped xi, dr = r0 - closest, |dr|^2).
#[inline]
fn point_edge(r0: (f64, f64), r1: (f64, f64), r2: (f64, f64)) -> (f64, f64, f64, f64, f64) {
    let (ex, ey) = (r2.0 - r1.0, r2.1 - r1.1);
    let (wx, wy) = (r0.0 - r1.0, r0.1 - r1.1);
    edge_closest(wx, wy, ex, ey, 1.0 / (ex * ex + ey * ey))
}

/// [`point_edge`] from w = r0 - r1, e = r2 - r1 and inv_ee = 1 / |e|^2.
#[inline(always)]
fn edge_closest(wx: f64, wy: f64, ex: f64, ey: f64, inv_ee: f64) -> (f64, f64, f64, f64, f64) {
    let xi = (wx * ex + wy * ey) * inv_ee;
    let xt = xi.clamp(0.0, 1.0);
    let (dx, dy) = (wx - xt * ex, wy - xt * ey);
    (xi, xt, dx, dy, dx * dx + dy * dy)
}

/// The candidates of the vertices of one box: the places of the 3 x 3 boxes around it, copied
/// into one run in the order of the places, so that each vertex of the box scans them in whole
/// groups, with no branch but the loop's. Each lane has room for `PAD` entries past the run
/// (the vector copies and scans may touch them; the scans mask them off).
#[derive(Debug, Default, Clone)]
struct Candidates {
    /// The geometry lanes of each candidate (see [`lane`]).
    lanes: [Vec<f64>; lane::COUNT],
    /// The vertex at each candidate.
    vertex: Vec<u32>,
    /// The place of each candidate in box order.
    place: Vec<u64>,
    len: usize,
}

impl Candidates {
    /// Makes room for a run of `n` candidates.
    fn reserve(&mut self, n: usize) {
        let n = n + 2 * PAD;
        if self.place.len() < n {
            self.place.resize(n, 0);
            self.vertex.resize(n, 0);
            for l in &mut self.lanes {
                l.resize(n, 0.0);
            }
        }
    }
}

/// A vertex r0's contacts found by the narrow phase, one lane per quantity: for contact `j`,
/// the place in box order of the vertex r1, whether its edge to the next vertex (not the one
/// to the previous vertex) is the closer, the clamped position xt along that edge, the vector
/// dr from the closest point to r0 and its squared length.
#[derive(Debug, Default, Clone)]
struct Hits {
    place: Vec<u64>,
    pick_b: Vec<u64>,
    xt: Vec<f64>,
    drx: Vec<f64>,
    dry: Vec<f64>,
    d2: Vec<f64>,
}

impl Hits {
    /// Makes room for `n` contacts.
    fn reserve(&mut self, n: usize) {
        if self.place.len() < n {
            self.place.resize(n, 0);
            self.pick_b.resize(n, 0);
            for l in [&mut self.xt, &mut self.drx, &mut self.dry, &mut self.d2] {
                l.resize(n, 0.0);
            }
        }
    }
}

/// The buffers of one block of the contact loop.
#[derive(Debug, Default, Clone)]
struct BlockScratch {
    /// The accelerations this block gives the places of its reach (see [`Blocks`]), in the
    /// order they arose.
    acc_x: Vec<f64>,
    acc_y: Vec<f64>,
    /// The candidates of the current box.
    cand: Candidates,
    /// The current r0's contacts, in scan order.
    hits: Hits,
}

/// The buffers of the contact loop, kept between steps.
#[derive(Debug, Default, Clone)]
pub struct ContactScratch {
    blocks: Vec<BlockScratch>,
    /// Each place's contact acceleration, summed over the blocks.
    sum_x: Vec<f64>,
    sum_y: Vec<f64>,
}

/// Box columns per block of the contact loop, at least (more where columns hold few places).
const BLOCK_COLUMNS: usize = 8;
const _: () = assert!(BLOCK_COLUMNS > 2, "a block must be wider than its reach");

/// The blocks of the contact loop: runs of whole box columns (boxes `c * ny .. (c + 1) * ny`
/// for column `c`), in order. A vertex r0 of column c touches r1 in columns c - 1 ..= c + 1
/// and r2, one edge (shorter than a box) from r1, in columns c - 2 ..= c + 2: the block's
/// *reach*, the places it may give accelerations to, is its own places and those of two
/// columns on either side. Blocks are made from the cell list alone, so they and every sum
/// over them are the same at any number of threads.
struct Blocks {
    /// Block `k` owns the places `own[k]..own[k + 1]`.
    own: Vec<usize>,
    /// Block `k` reaches the places `reach[k].0..reach[k].1`.
    reach: Vec<(usize, usize)>,
}

impl Blocks {
    fn new(list: &CellList, n: usize) -> Blocks {
        let (nx, ny) = (list.nx, list.ny);
        // About BLOCK places per block, and at least BLOCK_COLUMNS columns: more than the two
        // columns of reach on either side, so that a place is reached only by its own block
        // and the two beside it (which the sum over the blocks relies on).
        let width = BLOCK_COLUMNS.max((BLOCK * nx).div_ceil(n.max(1)));
        let count = nx.div_ceil(width);
        let at = |c: isize| list.start[(c.clamp(0, nx as isize) as usize) * ny] as usize;
        let own = (0..=count).map(|k| at((k * width) as isize)).collect();
        let reach = (0..count as isize)
            .map(|k| (at(k * width as isize - 2), at((k + 1) * width as isize + 2)))
            .collect();
        Blocks { own, reach }
    }

    fn len(&self) -> usize {
        self.reach.len()
    }
}

/// What the contact loop reads, shared by all blocks.
struct Scene<'a> {
    t: &'a Tissue,
    topo: &'a Topology,
    inputs: &'a CellInputs<'a>,
    lanes: [&'a [f64]; lane::COUNT],
    ids: &'a [[u32; slot::COUNT]],
    vel: [&'a [f64]; 2],
    sorted: &'a [u32],
    start: &'a [u32],
    box_of: &'a [u32],
    ny: usize,
    reach2: f64,
    drmax: f64,
    drmax2: f64,
    h: f64,
    sh: f64,
    ss: f64,
    kr: f64,
    cc: f64,
    self_check: bool,
    friction_on: bool,
    any_rigid: bool,
}

/// How the contact loop finds the contacts of a vertex. All give the same results, bit for bit;
/// they differ in speed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Path {
    Scalar,
    /// Four candidates at a time (x86_64 with AVX2).
    Avx2,
    /// Eight candidates at a time (x86_64 with AVX-512F).
    Avx512,
}

impl Path {
    /// Whether this processor can take the path.
    pub fn available(self) -> bool {
        match self {
            Path::Scalar => true,
            #[cfg(target_arch = "x86_64")]
            Path::Avx2 => std::is_x86_feature_detected!("avx2"),
            #[cfg(target_arch = "x86_64")]
            Path::Avx512 => std::is_x86_feature_detected!("avx512f"),
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    /// The fastest path available.
    pub fn best() -> Path {
        [Path::Avx512, Path::Avx2]
            .into_iter()
            .find(|p| p.available())
            .unwrap_or(Path::Scalar)
    }
}

/// Adds every contact acceleration to `ax`, `ay`. Returns the number of interactions.
#[allow(clippy::too_many_arguments)]
pub fn contact_forces(
    t: &Tissue,
    topo: &Topology,
    list: &CellList,
    inputs: &CellInputs,
    params: &MechParams,
    scratch: &mut ContactScratch,
    ax: &mut [f64],
    ay: &mut [f64],
) -> usize {
    contact_forces_with(t, topo, list, inputs, params, scratch, ax, ay, None)
}

/// [`contact_forces`] along the given path (`None`: the fastest available).
#[allow(clippy::too_many_arguments)]
pub fn contact_forces_with(
    t: &Tissue,
    topo: &Topology,
    list: &CellList,
    inputs: &CellInputs,
    params: &MechParams,
    scratch: &mut ContactScratch,
    ax: &mut [f64],
    ay: &mut [f64],
    path: Option<Path>,
) -> usize {
    let n = t.vertex_count();
    assert!(ax.len() == n && ay.len() == n && topo.owner.len() == n);
    assert!(list.lanes.iter().all(|l| l.len() == n + PAD));
    assert!(list.sorted.len() == n + PAD && list.ids.len() == n && list.box_of.len() == n);
    assert!(list.vel.iter().all(|l| l.len() == n) && list.place_of.len() == n);
    assert!(list.start.last().is_some_and(|&e| e as usize == n));
    assert!(list.start.len() == list.nx * list.ny + 1);
    let drmax = params.drmax();
    let scene = Scene {
        t,
        topo,
        inputs,
        lanes: list.lanes.each_ref().map(|l| &l[..]),
        ids: &list.ids,
        vel: list.vel.each_ref().map(|l| &l[..]),
        sorted: &list.sorted,
        start: &list.start,
        box_of: &list.box_of,
        ny: list.ny,
        reach2: list.size * list.size,
        drmax,
        drmax2: drmax * drmax,
        h: params.h,
        sh: params.sh,
        ss: params.ss,
        kr: params.kr,
        cc: params.cc,
        self_check: params.lmin < params.h,
        friction_on: !inputs.friction.is_zero(),
        any_rigid: t.rigid.iter().any(|&r| r),
    };
    let blocks = Blocks::new(list, n);
    scratch.blocks.resize_with(blocks.len(), Default::default);
    let path = path.unwrap_or_else(Path::best);
    assert!(
        path.available(),
        "{path:?} is not available on this processor"
    );
    let total = scratch
        .blocks
        .par_iter_mut()
        .enumerate()
        .map(|(k, sc)| {
            let own = blocks.own[k]..blocks.own[k + 1];
            let reach = blocks.reach[k];
            match path {
                // SAFETY: the processor has AVX2 (asserted above).
                #[cfg(target_arch = "x86_64")]
                Path::Avx2 => unsafe { simd::block(&scene, own, reach, sc) },
                // SAFETY: the processor has AVX-512F (asserted above).
                #[cfg(target_arch = "x86_64")]
                Path::Avx512 => unsafe { simd512::block(&scene, own, reach, sc) },
                _ => block(&scene, own, reach, sc, scalar_gather, scalar_hits),
            }
        })
        .sum();
    // Each place's acceleration: the sum over the blocks that reach it, in block order.
    scratch.sum_x.resize(n, 0.0);
    scratch.sum_y.resize(n, 0.0);
    let (sums_x, sums_y) = (
        split_by(&mut scratch.sum_x, &blocks.own),
        split_by(&mut scratch.sum_y, &blocks.own),
    );
    let done = &scratch.blocks[..blocks.len()];
    sums_x
        .into_par_iter()
        .zip(sums_y)
        .enumerate()
        .for_each(|(k, (sx, sy))| {
            let first = blocks.own[k];
            sx.fill(0.0);
            sy.fill(0.0);
            // The blocks beside k and k itself, in block order.
            let near = k.saturating_sub(1)..(k + 2).min(done.len());
            for (&(lo, hi), other) in blocks.reach[near.clone()].iter().zip(&done[near]) {
                // The part of block k's places that the other block reaches.
                let (a, b) = (lo.max(first), hi.min(first + sx.len()));
                if a >= b {
                    continue;
                }
                let (from_x, from_y) = (&other.acc_x[a - lo..b - lo], &other.acc_y[a - lo..b - lo]);
                let (to_x, to_y) = (&mut sx[a - first..b - first], &mut sy[a - first..b - first]);
                for (to, from) in to_x.iter_mut().zip(from_x) {
                    *to += from;
                }
                for (to, from) in to_y.iter_mut().zip(from_y) {
                    *to += from;
                }
            }
        });
    let (sum_x, sum_y, place_of) = (&scratch.sum_x[..], &scratch.sum_y[..], &list.place_of[..]);
    ax.par_chunks_mut(PASS)
        .zip(ay.par_chunks_mut(PASS))
        .enumerate()
        .for_each(|(c, (cax, cay))| {
            let places = &place_of[c * PASS..c * PASS + cax.len()];
            for ((a_x, a_y), &p) in cax.iter_mut().zip(cay.iter_mut()).zip(places) {
                *a_x += sum_x[p as usize];
                *a_y += sum_y[p as usize];
            }
        });
    total
}

/// The contact loop over the places `own` in box order: adds, in the order they arise, each
/// r0's own contact acceleration and the reactions on the edge ends r1, r2 to `sc`'s
/// accelerations of the places `reach.0..reach.1`. Returns the number of interactions.
///
/// `gather(scene, cols, cand)` copies the places `cols` (three ranges, in order) into `cand`;
/// `find(scene, r0, excl, cand, hits)` finds r0's contacts among `cand` other than the
/// vertices `excl` (r0 and its neighbours), writes them to `hits` (which has room for every
/// candidate and `PAD` more) and returns how many.
#[inline(always)]
fn block<G, F>(
    s: &Scene,
    own: std::ops::Range<usize>,
    reach: (usize, usize),
    sc: &mut BlockScratch,
    gather: G,
    find: F,
) -> usize
where
    G: Fn(&Scene, [(usize, usize); 3], &mut Candidates),
    F: Fn(&Scene, (f64, f64), [u32; 3], &Candidates, &mut Hits) -> usize,
{
    let t = s.t;
    let [vx, vy] = s.vel;
    let BlockScratch {
        acc_x,
        acc_y,
        cand,
        hits,
    } = sc;
    let lo = reach.0;
    acc_x.clear();
    acc_x.resize(reach.1 - lo, 0.0);
    acc_y.clear();
    acc_y.resize(reach.1 - lo, 0.0);
    if own.is_empty() {
        return 0;
    }
    let mut count = 0;
    let (lx, ly) = (s.lanes[lane::X], s.lanes[lane::Y]);
    // The box of the current place (places are in box order; boxes may be empty).
    let mut b = s.box_of[s.sorted[own.start] as usize] as usize;
    let mut last_box = usize::MAX;
    for place in own {
        while s.start[b + 1] as usize <= place {
            b += 1;
        }
        let [v0, va, vb, p0, _, _] = s.ids[place];
        let (v0, p0) = (v0 as usize, p0 as usize);
        let (x0, y0) = (lx[place], ly[place]);
        let excl = [v0 as u32, va, vb];
        if b != last_box {
            let column = |c: usize| (s.start[c - 1] as usize, s.start[c + 2] as usize);
            let cols = [column(b - s.ny), column(b), column(b + s.ny)];
            cand.reserve(cols.iter().map(|(lo, hi)| hi - lo).sum());
            gather(s, cols, cand);
            hits.reserve(cand.len + PAD);
            last_box = b;
        }
        let nh = find(s, (x0, y0), excl, cand, hits);
        // The contact law.
        let (mut gx, mut gy) = (0.0, 0.0);
        let lanes = hits.place[..nh].iter().zip(&hits.pick_b[..nh]);
        let lanes = lanes.zip(hits.xt[..nh].iter().zip(&hits.drx[..nh]));
        let lanes = lanes.zip(hits.dry[..nh].iter().zip(&hits.d2[..nh]));
        for (((&q1, &pick_b), (&xt, &drx)), (&dry, &d2)) in lanes {
            let q1 = q1 as usize;
            let id = &s.ids[q1];
            let q2 = id[if pick_b != 0 { slot::PB } else { slot::PA }] as usize;
            let p1 = id[slot::OWNER] as usize;
            if s.any_rigid && t.rigid[p0] && t.rigid[p1] {
                continue;
            }
            if s.self_check && p0 == p1 {
                let v1 = id[slot::V] as usize;
                let v2 = id[if pick_b != 0 { slot::VB } else { slot::VA }] as usize;
                if !far_along(t, s.topo, v0, v1, v2, s.h) {
                    continue;
                }
            }
            let d = d2.sqrt();
            let dvx = vx[place] - vx[q1] - xt * (vx[q2] - vx[q1]);
            let dvy = vy[place] - vy[q1] - xt * (vy[q2] - vy[q1]);
            let q = (drx * dvx + dry * dvy) / d2;
            let mut f = -s.cc * q;
            if d < s.h {
                f += s.kr * (s.h / d - 1.0);
            } else if p0 != p1 {
                let kh = s.inputs.adhesion.get(p0, p1, &t.cell_type);
                f += if d < s.h + s.sh {
                    kh * (s.h / d - 1.0)
                } else {
                    kh * s.sh / s.ss * (1.0 - s.drmax / d)
                };
            }
            let (mut fx, mut fy) = (f * drx, f * dry);
            if s.friction_on && p0 != p1 {
                let (tx, ty) = (dvx - q * drx, dvy - q * dry);
                let tv = tx.hypot(ty);
                if tv > 0.0 {
                    let mu = s.inputs.friction.get(p0, p1, &t.cell_type);
                    let c = -mu * f.abs() * d / tv;
                    fx += c * tx;
                    fy += c * ty;
                }
            }
            gx += fx;
            gy += fy;
            // r1 and r2 lie within the block's reach (see `Blocks`); the indexing checks it.
            acc_x[q1 - lo] += (xt - 1.0) * fx;
            acc_y[q1 - lo] += (xt - 1.0) * fy;
            acc_x[q2 - lo] += -xt * fx;
            acc_y[q2 - lo] += -xt * fy;
            count += 1;
        }
        acc_x[place - lo] += gx;
        acc_y[place - lo] += gy;
    }
    count
}

/// `gather` for [`block`], element by element.
fn scalar_gather(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
    let mut m = 0;
    for (lo, hi) in cols {
        let len = hi - lo;
        for (to, from) in c.lanes.iter_mut().zip(&s.lanes) {
            to[m..m + len].copy_from_slice(&from[lo..hi]);
        }
        c.vertex[m..m + len].copy_from_slice(&s.sorted[lo..hi]);
        for (to, p) in c.place[m..m + len].iter_mut().zip(lo..hi) {
            *to = p as u64;
        }
        m += len;
    }
    c.len = m;
}

/// `find` for [`block`], one candidate at a time: the broad phase keeps the candidates within
/// reach, the narrow phase those in contact.
// One index into nine lanes reads as the vector paths do.
#[allow(clippy::needless_range_loop)]
fn scalar_hits(
    s: &Scene,
    r0: (f64, f64),
    excl: [u32; 3],
    c: &Candidates,
    hits: &mut Hits,
) -> usize {
    let l = &c.lanes;
    let mut nh = 0;
    for i in 0..c.len {
        let (wx, wy) = (r0.0 - l[lane::X][i], r0.1 - l[lane::Y][i]);
        let v = c.vertex[i];
        if wx * wx + wy * wy > s.reach2 || excl.contains(&v) {
            continue;
        }
        let ea = edge_closest(wx, wy, l[lane::EAX][i], l[lane::EAY][i], l[lane::EAA][i]);
        let eb = edge_closest(wx, wy, l[lane::EBX][i], l[lane::EBY][i], l[lane::EBB][i]);
        let pick_b = ea.4 > eb.4;
        let (xi, xt, drx, dry, d2) = if pick_b { eb } else { ea };
        hits.place[nh] = c.place[i];
        hits.pick_b[nh] = pick_b as u64;
        hits.xt[nh] = xt;
        hits.drx[nh] = drx;
        hits.dry[nh] = dry;
        hits.d2[nh] = d2;
        nh += !(xi > 1.0 || d2 >= s.drmax2) as usize;
    }
    nh
}

/// The contact loop with AVX2: the candidates copied and scanned four at a time.
#[cfg(target_arch = "x86_64")]
mod simd {
    use super::{BlockScratch, Candidates, Hits, PAD, Scene, lane};
    use std::arch::x86_64::*;

    /// [`super::block`] with [`gather_avx2`] and [`hits_avx2`].
    ///
    /// # Safety
    /// The processor must have AVX2.
    #[target_feature(enable = "avx2")]
    pub(super) unsafe fn block(
        s: &Scene,
        own: std::ops::Range<usize>,
        reach: (usize, usize),
        sc: &mut BlockScratch,
    ) -> usize {
        // The closures inherit AVX2 from this function.
        super::block(
            s,
            own,
            reach,
            sc,
            |s, cols, c| gather_avx2(s, cols, c),
            |s, r0, excl, c, hits| hits_avx2(s, r0, excl, c, hits),
        )
    }

    /// `gather` for [`super::block`], four places at a time (the copies of a range's last
    /// group run past its end, onto entries that the next range or the scan's mask discards).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn gather_avx2(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
        let places: usize = cols.iter().map(|(lo, hi)| hi - lo).sum();
        assert!(c.place.len() >= places + PAD && c.lanes.iter().all(|l| l.len() >= places + PAD));
        let offsets = _mm256_set_epi64x(3, 2, 1, 0);
        let mut m = 0;
        for (lo, hi) in cols {
            // The places end at most at the vertex count n, and the lanes and `sorted` have
            // n + PAD entries (asserted in `contact_forces`): the reads stay in bounds.
            debug_assert!(
                s.lanes.iter().all(|l| hi + PAD <= l.len()) && hi + PAD <= s.sorted.len()
            );
            let mut p = lo;
            while p < hi {
                let at = m + (p - lo);
                // SAFETY: p + 4 <= hi + PAD for the reads (see above); at + 4 <= places + PAD
                // for the writes (asserted above).
                unsafe {
                    for (to, from) in c.lanes.iter_mut().zip(&s.lanes) {
                        let v = _mm256_loadu_pd(from.as_ptr().add(p));
                        _mm256_storeu_pd(to.as_mut_ptr().add(at), v);
                    }
                    let vs = _mm_loadu_si128(s.sorted.as_ptr().add(p).cast());
                    _mm_storeu_si128(c.vertex.as_mut_ptr().add(at).cast(), vs);
                    let ps = _mm256_add_epi64(_mm256_set1_epi64x(p as i64), offsets);
                    _mm256_storeu_si256(c.place.as_mut_ptr().add(at).cast(), ps);
                }
                p += 4;
            }
            m += hi - lo;
        }
        c.len = m;
    }

    /// `find` for [`super::block`], with the same arithmetic as [`super::scalar_hits`] four lanes at
    /// a time (lanes beyond the run are computed on the spare entries and masked off).
    #[target_feature(enable = "avx2")]
    #[inline]
    fn hits_avx2(
        s: &Scene,
        r0: (f64, f64),
        excl: [u32; 3],
        c: &Candidates,
        hits: &mut Hits,
    ) -> usize {
        let l = &c.lanes;
        assert!(hits.place.len() >= c.len + PAD);
        assert!(c.place.len() >= c.len + PAD && l.iter().all(|l| l.len() >= c.len + PAD));
        let (x0, y0) = (_mm256_set1_pd(r0.0), _mm256_set1_pd(r0.1));
        let (reach2, drmax2) = (_mm256_set1_pd(s.reach2), _mm256_set1_pd(s.drmax2));
        let (zero, one) = (_mm256_setzero_pd(), _mm256_set1_pd(1.0));
        let ex = excl.map(|e| _mm_set1_epi32(e as i32));
        let mut nh = 0;
        let mut i = 0;
        while i < c.len {
            // SAFETY: i + 4 <= c.len + PAD <= every lane's length (asserted above).
            let load = |k: usize| unsafe { _mm256_loadu_pd(l[k].as_ptr().add(i)) };
            let wx = _mm256_sub_pd(x0, load(lane::X));
            let wy = _mm256_sub_pd(y0, load(lane::Y));
            let dr2 = _mm256_add_pd(_mm256_mul_pd(wx, wx), _mm256_mul_pd(wy, wy));
            let far = _mm256_cmp_pd::<_CMP_GT_OQ>(dr2, reach2);
            // SAFETY: as for the lanes.
            let vs = unsafe { _mm_loadu_si128(c.vertex.as_ptr().add(i).cast()) };
            let same = |e| _mm_cmpeq_epi32(vs, e);
            let excluded = _mm_or_si128(_mm_or_si128(same(ex[0]), same(ex[1])), same(ex[2]));
            // Widened to 64-bit lanes (all ones stay all ones).
            let excluded = _mm256_cvtepi32_epi64(excluded);
            let far = _mm256_or_pd(far, _mm256_castsi256_pd(excluded));
            let rem = c.len - i;
            let valid = if rem >= 4 { 15 } else { (1 << rem) - 1 };
            // Both edges: xi = (w . e) (1 / |e|^2), xt = clamp(xi, 0, 1), dr = w - xt e.
            let edge = |ekx: usize, eky: usize, ekk: usize| {
                let (ex, ey) = (load(ekx), load(eky));
                let dot = _mm256_add_pd(_mm256_mul_pd(wx, ex), _mm256_mul_pd(wy, ey));
                let xi = _mm256_mul_pd(dot, load(ekk));
                // max(0, xi) is 0 if 0 > xi, else xi (also if xi is NaN); likewise min:
                // exactly f64::clamp.
                let xt = _mm256_min_pd(one, _mm256_max_pd(zero, xi));
                let dx = _mm256_sub_pd(wx, _mm256_mul_pd(xt, ex));
                let dy = _mm256_sub_pd(wy, _mm256_mul_pd(xt, ey));
                let d2 = _mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy));
                (xi, xt, dx, dy, d2)
            };
            let a = edge(lane::EAX, lane::EAY, lane::EAA);
            let b = edge(lane::EBX, lane::EBY, lane::EBB);
            let pick_b = _mm256_cmp_pd::<_CMP_GT_OQ>(a.4, b.4);
            let xi = _mm256_blendv_pd(a.0, b.0, pick_b);
            let xt = _mm256_blendv_pd(a.1, b.1, pick_b);
            let dx = _mm256_blendv_pd(a.2, b.2, pick_b);
            let dy = _mm256_blendv_pd(a.3, b.3, pick_b);
            let d2 = _mm256_blendv_pd(a.4, b.4, pick_b);
            let miss = _mm256_or_pd(
                _mm256_cmp_pd::<_CMP_GT_OQ>(xi, one),
                _mm256_cmp_pd::<_CMP_GE_OQ>(d2, drmax2),
            );
            // SAFETY: as for the lanes.
            let places = unsafe { _mm256_loadu_si256(c.place.as_ptr().add(i).cast()) };
            let reject = _mm256_or_pd(far, miss);
            let keep = !_mm256_movemask_pd(reject) as usize & valid;
            // Compact the kept lanes to the front (each 64-bit lane is two 32-bit ones)
            // and store all four at `nh`: nh + 4 <= c.len + PAD.
            // SAFETY: `COMPACT` has 16 rows of 8 values.
            let order = unsafe { _mm256_loadu_si256(COMPACT[keep].as_ptr().cast()) };
            let pack_pd =
                |v: __m256d| _mm256_castps_pd(_mm256_permutevar8x32_ps(_mm256_castpd_ps(v), order));
            let pack_si = |v: __m256i| _mm256_permutevar8x32_epi32(v, order);
            // SAFETY: every lane of `hits` has room for nh + 4 values (asserted above, and
            // nh counts kept candidates only); the stores are unaligned.
            unsafe {
                let at = |v: &mut Vec<f64>| v.as_mut_ptr().add(nh);
                _mm256_storeu_pd(at(&mut hits.xt), pack_pd(xt));
                _mm256_storeu_pd(at(&mut hits.drx), pack_pd(dx));
                _mm256_storeu_pd(at(&mut hits.dry), pack_pd(dy));
                _mm256_storeu_pd(at(&mut hits.d2), pack_pd(d2));
                let place = hits.place.as_mut_ptr().add(nh).cast();
                _mm256_storeu_si256(place, pack_si(places));
                let pick = hits.pick_b.as_mut_ptr().add(nh).cast();
                _mm256_storeu_si256(pick, pack_si(_mm256_castpd_si256(pick_b)));
            }
            // The number of bits set in `keep`, four bits per value of `keep`.
            nh += (0x4332_3221_3221_2110_u64 >> (4 * keep) & 15) as usize;
            i += 4;
        }
        nh
    }

    /// Row `m`: the 32-bit lanes that move the 64-bit lanes set in `m` to the front, in order.
    const COMPACT: [[i32; 8]; 16] = {
        let mut t = [[0; 8]; 16];
        let mut m = 0;
        while m < 16 {
            let (mut j, mut k) = (0, 0);
            while j < 4 {
                if m >> j & 1 == 1 {
                    t[m][2 * k] = 2 * j;
                    t[m][2 * k + 1] = 2 * j + 1;
                    k += 1;
                }
                j += 1;
            }
            m += 1;
        }
        t
    };
}

/// The contact loop with AVX-512F: as [`simd`], eight candidates at a time, with compressing
/// stores.
#[cfg(target_arch = "x86_64")]
mod simd512 {
    use super::{BlockScratch, Candidates, Hits, PAD, Scene, lane};
    use std::arch::x86_64::*;

    /// [`super::block`] with [`gather_avx512`] and [`hits_avx512`].
    ///
    /// # Safety
    /// The processor must have AVX-512F.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn block(
        s: &Scene,
        own: std::ops::Range<usize>,
        reach: (usize, usize),
        sc: &mut BlockScratch,
    ) -> usize {
        // The closures inherit AVX-512F from this function.
        super::block(
            s,
            own,
            reach,
            sc,
            |s, cols, c| gather_avx512(s, cols, c),
            |s, r0, excl, c, hits| hits_avx512(s, r0, excl, c, hits),
        )
    }

    /// `gather` for [`super::block`], eight places at a time (the copies of a range's last
    /// group run past its end, onto entries that the next range or the scan's mask discards).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn gather_avx512(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
        let places: usize = cols.iter().map(|(lo, hi)| hi - lo).sum();
        assert!(c.place.len() >= places + PAD && c.lanes.iter().all(|l| l.len() >= places + PAD));
        let offsets = _mm512_set_epi64(7, 6, 5, 4, 3, 2, 1, 0);
        let mut m = 0;
        for (lo, hi) in cols {
            // The places end at most at the vertex count n, and the lanes and `sorted` have
            // n + PAD entries (asserted in `contact_forces`): the reads stay in bounds.
            debug_assert!(
                s.lanes.iter().all(|l| hi + PAD <= l.len()) && hi + PAD <= s.sorted.len()
            );
            let mut p = lo;
            while p < hi {
                let at = m + (p - lo);
                // SAFETY: p + 8 <= hi + PAD for the reads (see above); at + 8 <= places + PAD
                // for the writes (asserted above).
                unsafe {
                    for (to, from) in c.lanes.iter_mut().zip(&s.lanes) {
                        let v = _mm512_loadu_pd(from.as_ptr().add(p));
                        _mm512_storeu_pd(to.as_mut_ptr().add(at), v);
                    }
                    let vs = _mm256_loadu_si256(s.sorted.as_ptr().add(p).cast());
                    _mm256_storeu_si256(c.vertex.as_mut_ptr().add(at).cast(), vs);
                    let ps = _mm512_add_epi64(_mm512_set1_epi64(p as i64), offsets);
                    _mm512_storeu_si512(c.place.as_mut_ptr().add(at).cast(), ps);
                }
                p += 8;
            }
            m += hi - lo;
        }
        c.len = m;
    }

    /// `find` for [`super::block`], with the same arithmetic as [`super::scalar_hits`] eight
    /// lanes at a time (lanes beyond the run are masked off).
    #[target_feature(enable = "avx512f")]
    #[inline]
    fn hits_avx512(
        s: &Scene,
        r0: (f64, f64),
        excl: [u32; 3],
        c: &Candidates,
        hits: &mut Hits,
    ) -> usize {
        let l = &c.lanes;
        assert!(hits.place.len() >= c.len + PAD);
        assert!(c.place.len() >= c.len + PAD && l.iter().all(|l| l.len() >= c.len + PAD));
        let (x0, y0) = (_mm512_set1_pd(r0.0), _mm512_set1_pd(r0.1));
        let (reach2, drmax2) = (_mm512_set1_pd(s.reach2), _mm512_set1_pd(s.drmax2));
        let (zero, one) = (_mm512_setzero_pd(), _mm512_set1_pd(1.0));
        let ex = excl.map(|e| _mm512_set1_epi64(e as i64));
        let mut nh = 0;
        let mut i = 0;
        while i < c.len {
            let valid: __mmask8 = if c.len - i >= 8 {
                0xff
            } else {
                (1 << (c.len - i)) - 1
            };
            // SAFETY: i + 8 <= c.len + PAD <= every lane's length (asserted above).
            let load = |k: usize| unsafe { _mm512_loadu_pd(l[k].as_ptr().add(i)) };
            let wx = _mm512_sub_pd(x0, load(lane::X));
            let wy = _mm512_sub_pd(y0, load(lane::Y));
            let dr2 = _mm512_add_pd(_mm512_mul_pd(wx, wx), _mm512_mul_pd(wy, wy));
            let near = _mm512_mask_cmp_pd_mask::<_CMP_NGT_UQ>(valid, dr2, reach2);
            // SAFETY: as for the lanes.
            let vs = unsafe { _mm256_loadu_si256(c.vertex.as_ptr().add(i).cast()) };
            let vs = _mm512_cvtepu32_epi64(vs);
            let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[0]);
            let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[1]);
            let near = _mm512_mask_cmpneq_epi64_mask(near, vs, ex[2]);
            // Both edges: xi = (w . e) (1 / |e|^2), xt = clamp(xi, 0, 1), dr = w - xt e.
            let edge = |ekx: usize, eky: usize, ekk: usize| {
                let (ex, ey) = (load(ekx), load(eky));
                let dot = _mm512_add_pd(_mm512_mul_pd(wx, ex), _mm512_mul_pd(wy, ey));
                let xi = _mm512_mul_pd(dot, load(ekk));
                // max(0, xi) is 0 if 0 > xi, else xi (also if xi is NaN); likewise min:
                // exactly f64::clamp.
                let xt = _mm512_min_pd(one, _mm512_max_pd(zero, xi));
                let dx = _mm512_sub_pd(wx, _mm512_mul_pd(xt, ex));
                let dy = _mm512_sub_pd(wy, _mm512_mul_pd(xt, ey));
                let d2 = _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy));
                (xi, xt, dx, dy, d2)
            };
            let a = edge(lane::EAX, lane::EAY, lane::EAA);
            let b = edge(lane::EBX, lane::EBY, lane::EBB);
            let pick_b = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(a.4, b.4);
            let xi = _mm512_mask_blend_pd(pick_b, a.0, b.0);
            let xt = _mm512_mask_blend_pd(pick_b, a.1, b.1);
            let dx = _mm512_mask_blend_pd(pick_b, a.2, b.2);
            let dy = _mm512_mask_blend_pd(pick_b, a.3, b.3);
            let d2 = _mm512_mask_blend_pd(pick_b, a.4, b.4);
            // Not (xi > 1 or d2 >= drmax^2).
            let keep = _mm512_mask_cmp_pd_mask::<_CMP_NGT_UQ>(near, xi, one);
            let keep = _mm512_mask_cmp_pd_mask::<_CMP_NGE_UQ>(keep, d2, drmax2);
            // SAFETY: as for the lanes.
            let places = unsafe { _mm512_loadu_si512(c.place.as_ptr().add(i).cast()) };
            let picks = _mm512_maskz_mov_epi64(pick_b, _mm512_set1_epi64(-1));
            // SAFETY: every lane of `hits` has room for nh + 8 values (asserted above, and
            // nh counts kept candidates only); the stores are unaligned.
            unsafe {
                let at = |v: &mut Vec<f64>| v.as_mut_ptr().add(nh);
                let pack = |v| _mm512_maskz_compress_pd(keep, v);
                _mm512_storeu_pd(at(&mut hits.xt), pack(xt));
                _mm512_storeu_pd(at(&mut hits.drx), pack(dx));
                _mm512_storeu_pd(at(&mut hits.dry), pack(dy));
                _mm512_storeu_pd(at(&mut hits.d2), pack(d2));
                let place = hits.place.as_mut_ptr().add(nh).cast();
                _mm512_storeu_si512(place, _mm512_maskz_compress_epi64(keep, places));
                let pick = hits.pick_b.as_mut_ptr().add(nh).cast();
                _mm512_storeu_si512(pick, _mm512_maskz_compress_epi64(keep, picks));
            }
            nh += keep.count_ones() as usize;
            i += 8;
        }
        nh
    }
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
                for col in [b - list.ny, b, b + list.ny] {
                    for s in list.column(col) {
                        let q = list.ids[s][slot::OWNER];
                        if q as usize == p || seen.contains(&q) {
                            continue;
                        }
                        let r0 = (list.lanes[lane::X][s], list.lanes[lane::Y][s]);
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
