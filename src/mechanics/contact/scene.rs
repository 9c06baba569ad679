//! The narrow phase of one block of the contact loop: the candidates of a box, the contacts
//! of a vertex among them, and the contact law that turns them into accelerations. The
//! scalar scans are here; [`super::avx2`] and [`super::avx512`] scan with vectors.

use super::cell_list::{CellList, PAD, Topology, lane, slot};
use crate::mechanics::params::{CellInputs, MechParams};
use crate::mechanics::tissue::Tissue;

/// Closest point of edge (r1, r2) to r0: (xi, clamped xi, dr = r0 - closest, |dr|^2).
#[inline]
pub(super) fn point_edge(
    r0: (f64, f64),
    r1: (f64, f64),
    r2: (f64, f64),
) -> (f64, f64, f64, f64, f64) {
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
pub(super) struct Candidates {
    /// The geometry lanes of each candidate (see [`lane`]).
    pub(super) lanes: [Vec<f64>; lane::COUNT],
    /// The vertex at each candidate.
    pub(super) vertex: Vec<u32>,
    /// The place of each candidate in box order.
    pub(super) place: Vec<u64>,
    pub(super) len: usize,
}

impl Candidates {
    /// Makes room for a run of `n` candidates.
    pub(super) fn reserve(&mut self, n: usize) {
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
pub(super) struct Hits {
    pub(super) place: Vec<u64>,
    pub(super) pick_b: Vec<u64>,
    pub(super) xt: Vec<f64>,
    pub(super) drx: Vec<f64>,
    pub(super) dry: Vec<f64>,
    pub(super) d2: Vec<f64>,
}

impl Hits {
    /// Makes room for `n` contacts.
    pub(super) fn reserve(&mut self, n: usize) {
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
pub(super) struct BlockScratch {
    /// The accelerations this block gives the places of its reach (see [`Blocks`]), in the
    /// order they arose.
    pub(super) acc_x: Vec<f64>,
    pub(super) acc_y: Vec<f64>,
    /// The candidates of the current box.
    pub(super) cand: Candidates,
    /// The current r0's contacts, in scan order.
    pub(super) hits: Hits,
}

/// What the contact loop reads, shared by all blocks.
pub(super) struct Scene<'a> {
    pub(super) t: &'a Tissue,
    pub(super) topo: &'a Topology,
    pub(super) inputs: &'a CellInputs<'a>,
    pub(super) lanes: [&'a [f64]; lane::COUNT],
    pub(super) ids: &'a [[u32; slot::COUNT]],
    pub(super) vel: [&'a [f64]; 2],
    pub(super) sorted: &'a [u32],
    pub(super) start: &'a [u32],
    pub(super) box_of: &'a [u32],
    pub(super) ny: usize,
    pub(super) reach2: f64,
    pub(super) drmax: f64,
    pub(super) drmax2: f64,
    pub(super) h: f64,
    pub(super) sh: f64,
    pub(super) ss: f64,
    pub(super) kr: f64,
    pub(super) cc: f64,
    pub(super) self_check: bool,
    pub(super) friction_on: bool,
    pub(super) any_rigid: bool,
}

impl<'a> Scene<'a> {
    /// The scene of one contact pass; `list` must have been built for `t` and `topo`.
    pub(super) fn new(
        t: &'a Tissue,
        topo: &'a Topology,
        list: &'a CellList,
        inputs: &'a CellInputs<'a>,
        params: &MechParams,
    ) -> Scene<'a> {
        let n = t.vertex_count();
        // The scans read whole groups past a run's end: the lanes and `sorted` have PAD spare
        // entries.
        assert!(list.lanes.iter().all(|l| l.len() == n + PAD));
        assert!(list.sorted.len() == n + PAD && list.ids.len() == n && list.box_of.len() == n);
        assert!(list.vel.iter().all(|l| l.len() == n) && list.place_of.len() == n);
        assert!(list.start.last().is_some_and(|&e| e as usize == n));
        assert!(list.start.len() == list.nx * list.ny + 1);
        let drmax = params.drmax();
        Scene {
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
        }
    }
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
pub(super) fn block<G, F>(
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
pub(super) fn scalar_gather(s: &Scene, cols: [(usize, usize); 3], c: &mut Candidates) {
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
pub(super) fn scalar_hits(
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
