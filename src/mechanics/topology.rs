//! Changes of the tissue's topology (physics.md section 4): remeshing of long and short edges,
//! division across the long axis, and removal of cells that vanished.

use super::parallel::CELLS_PER_TASK;
use super::params::MechParams;
use super::random::{Purpose, Streams};
use super::tissue::{ColumnKind, Tissue};
use crate::geometry::{polygon_area, polygon_centroid, polygon_perimeter, second_moments};
use rand::Rng;
use rayon::prelude::*;

/// One cell's vertices while its topology is edited.
#[derive(Debug, Default, Clone)]
struct Ring {
    x: Vec<f64>,
    y: Vec<f64>,
    vx: Vec<f64>,
    vy: Vec<f64>,
    rest: Vec<f64>,
}

impl Ring {
    fn of(t: &Tissue, p: usize) -> Ring {
        let r = t.range(p);
        Ring {
            x: t.x[r.clone()].to_vec(),
            y: t.y[r.clone()].to_vec(),
            vx: t.vx[r.clone()].to_vec(),
            vy: t.vy[r.clone()].to_vec(),
            rest: t.rest[r].to_vec(),
        }
    }
    fn len(&self) -> usize {
        self.x.len()
    }
    fn insert(&mut self, at: usize, v: (f64, f64, f64, f64, f64)) {
        self.x.insert(at, v.0);
        self.y.insert(at, v.1);
        self.vx.insert(at, v.2);
        self.vy.insert(at, v.3);
        self.rest.insert(at, v.4);
    }
    fn remove(&mut self, at: usize) {
        self.x.remove(at);
        self.y.remove(at);
        self.vx.remove(at);
        self.vy.remove(at);
        self.rest.remove(at);
    }
    fn len2(&self, i: usize, j: usize) -> f64 {
        let (dx, dy) = (self.x[j] - self.x[i], self.y[j] - self.y[i]);
        dx * dx + dy * dy
    }

    /// Splits edges longer than lmax at their midpoint and merges edges shorter than lmin
    /// (not for rigid cells or triangles); the rest perimeter is kept.
    fn remesh(&mut self, lmax: f64, lmin: f64, rigid: bool) {
        let (lmax2, lmin2) = (lmax * lmax, lmin * lmin);
        let mut n = self.len();
        let (mut k, mut i, mut j) = (n - 2, n - 1, 0);
        while j < n {
            let l2 = self.len2(i, j);
            if l2 > lmax2 {
                self.rest[i] *= 0.5;
                let v = (
                    0.5 * (self.x[i] + self.x[j]),
                    0.5 * (self.y[i] + self.y[j]),
                    0.5 * (self.vx[i] + self.vx[j]),
                    0.5 * (self.vy[i] + self.vy[j]),
                    self.rest[i],
                );
                self.insert(j, v);
                n += 1;
                if k >= j {
                    k += 1;
                }
                if i >= j {
                    i += 1;
                }
            } else if l2 < lmin2 && !rigid && n > 3 {
                self.rest[k] += 0.5 * self.rest[i];
                self.rest[i] = 0.5 * self.rest[i] + self.rest[j];
                self.x[i] = 0.5 * (self.x[i] + self.x[j]);
                self.y[i] = 0.5 * (self.y[i] + self.y[j]);
                self.vx[i] = 0.5 * (self.vx[i] + self.vx[j]);
                self.vy[i] = 0.5 * (self.vy[i] + self.vy[j]);
                self.remove(j);
                n -= 1;
                if k > j {
                    k -= 1;
                }
                if i > j {
                    i -= 1;
                }
                if j == n {
                    break;
                }
            } else {
                k = i;
                i = j;
                j += 1;
            }
        }
    }
}

fn needs_remesh(t: &Tissue, p: usize, lmax2: f64, lmin2: f64) -> bool {
    let r = t.range(p);
    let n = r.len();
    let coarsen = !t.rigid[p] && n > 3;
    let (x, y) = (&t.x[r.clone()], &t.y[r]);
    (0..n).any(|i| {
        let j = if i + 1 == n { 0 } else { i + 1 };
        let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
        let l2 = dx * dx + dy * dy;
        l2 > lmax2 || (coarsen && l2 < lmin2)
    })
}

/// Remeshes every cell that needs it; returns whether anything changed.
pub fn remesh(t: &mut Tissue, params: &MechParams) -> bool {
    remesh_with(t, params, &mut RemeshScratch::default())
}

/// The buffers of [`remesh_with`], kept between calls so that remeshing a large tissue does
/// not allocate (and fault in) fresh arrays every time.
#[derive(Debug, Default, Clone)]
pub struct RemeshScratch {
    out: Ring,
    offsets: Vec<usize>,
}

/// [`remesh`] with reusable buffers: the cells that need it are remeshed in parallel, then the
/// tissue's vertex arrays are rebuilt in `scratch` (unchanged runs of cells copied whole) and
/// swapped in.
pub fn remesh_with(t: &mut Tissue, params: &MechParams, scratch: &mut RemeshScratch) -> bool {
    let (lmax2, lmin2) = (params.lmax * params.lmax, params.lmin * params.lmin);
    if !(0..t.cell_count())
        .into_par_iter()
        .with_min_len(CELLS_PER_TASK)
        .any(|p| needs_remesh(t, p, lmax2, lmin2))
    {
        return false;
    }
    let changed: Vec<(usize, Ring)> = (0..t.cell_count())
        .into_par_iter()
        .with_min_len(CELLS_PER_TASK)
        .filter_map(|p| {
            needs_remesh(t, p, lmax2, lmin2).then(|| {
                let mut ring = Ring::of(t, p);
                ring.remesh(params.lmax, params.lmin, t.rigid[p]);
                (p, ring)
            })
        })
        .collect();
    if changed.is_empty() {
        return false;
    }
    let n = changed.iter().fold(t.vertex_count(), |n, (p, ring)| {
        n + ring.len() - t.range(*p).len()
    });
    let RemeshScratch { out, offsets } = scratch;
    for a in [
        &mut out.x,
        &mut out.y,
        &mut out.vx,
        &mut out.vy,
        &mut out.rest,
    ] {
        a.clear();
        a.reserve(n);
    }
    offsets.clear();
    offsets.reserve(t.offsets.len());
    offsets.push(0);
    // Copies the unchanged cells from..to whole.
    let copy_run = |out: &mut Ring, offsets: &mut Vec<usize>, from: usize, to: usize| {
        let r = t.offsets[from]..t.offsets[to];
        let base = out.x.len();
        out.x.extend_from_slice(&t.x[r.clone()]);
        out.y.extend_from_slice(&t.y[r.clone()]);
        out.vx.extend_from_slice(&t.vx[r.clone()]);
        out.vy.extend_from_slice(&t.vy[r.clone()]);
        out.rest.extend_from_slice(&t.rest[r.clone()]);
        offsets.extend(t.offsets[from + 1..=to].iter().map(|&o| o - r.start + base));
    };
    let mut next = 0;
    for (p, ring) in &changed {
        copy_run(out, offsets, next, *p);
        out.x.extend_from_slice(&ring.x);
        out.y.extend_from_slice(&ring.y);
        out.vx.extend_from_slice(&ring.vx);
        out.vy.extend_from_slice(&ring.vy);
        out.rest.extend_from_slice(&ring.rest);
        offsets.push(out.x.len());
        next = p + 1;
    }
    copy_run(out, offsets, next, t.cell_count());
    std::mem::swap(&mut t.x, &mut out.x);
    std::mem::swap(&mut t.y, &mut out.y);
    std::mem::swap(&mut t.vx, &mut out.vx);
    std::mem::swap(&mut t.vy, &mut out.vy);
    std::mem::swap(&mut t.rest, &mut out.rest);
    std::mem::swap(&mut t.offsets, offsets);
    true
}

/// The division axis of a polygon: the eigenvector of the larger eigenvalue of its
/// second-moment tensor [[int y^2, -int xy], [-int xy, int x^2]], i.e. across its long axis.
/// `None` if the tensor is isotropic.
pub fn division_axis(x: &[f64], y: &[f64]) -> Option<(f64, f64)> {
    let (ixx, iyy, ixy) = second_moments(x, y);
    let (a, d, b) = (ixx, iyy, -ixy);
    let half = 0.5 * (a - d);
    let root = (half * half + b * b).sqrt();
    if root <= 1e-12 * (a + d).abs() {
        return None;
    }
    let lambda = 0.5 * (a + d) + root;
    let (ux, uy) = if a < d {
        (b, lambda - a)
    } else {
        (lambda - d, b)
    };
    let l = ux.hypot(uy);
    Some((ux / l, uy / l))
}

/// Divides cell `p` (which must have at least 6 vertices) across its long axis. The first
/// daughter replaces the mother at index `p`, the second is appended; both get new birth ids
/// (the first daughter the lower) and copy the mother's type and columns. Returns the second
/// daughter's index.
pub fn divide(
    t: &mut Tissue,
    p: usize,
    time: f64,
    params: &MechParams,
    streams: &Streams,
) -> Option<usize> {
    let ring = Ring::of(t, p);
    let n = ring.len();
    if n < 6 {
        return None;
    }
    let (cx, cy) = polygon_centroid(&ring.x, &ring.y);
    let (ux, uy) = division_axis(&ring.x, &ring.y).unwrap_or_else(|| {
        let mut rng = streams.rng(t.birth_id[p], Purpose::DivisionAxis);
        let angle = rng.random::<f64>() * std::f64::consts::TAU;
        (angle.cos(), angle.sin())
    });
    // The two edges the line through the centroid along the axis crosses.
    let side = |i: usize| ux * (ring.y[i] - cy) - uy * (ring.x[i] - cx);
    let mut ends = [0usize; 4];
    let mut found = 0;
    let mut i = n - 1;
    let mut j = 0;
    while found < 4 && j < n {
        if side(i) * side(j) <= 0.0 {
            ends[found] = i;
            ends[found + 1] = j;
            // Move the ends apart along the loop until the new edge is at least h long.
            let mut d = 0;
            let mut guard = 0;
            while ring.len2(ends[found], ends[found + 1]) < params.h * params.h && guard < n {
                ends[found + d] = if d == 0 {
                    (ends[found] + n - 1) % n
                } else {
                    (ends[found + 1] + 1) % n
                };
                d = 1 - d;
                guard += 1;
            }
            j = ends[found + 1] + 1;
            i = ends[found + 1];
            found += 2;
            continue;
        }
        i = j;
        j += 1;
    }
    if found < 4 {
        return None;
    }
    let [e0, e1, e2, e3] = ends;
    // Daughter 1 runs e1 ..= e2, daughter 2 runs e3 ..= e0, each closed by a new edge.
    let collect = |from: usize, to: usize| -> Vec<usize> {
        let mut v = vec![from];
        let mut k = from;
        while k != to {
            k = (k + 1) % n;
            v.push(k);
        }
        v
    };
    let d1 = collect(e1, e2);
    let d2 = collect(e3, e0);
    if d1.len() < 3 || d2.len() < 3 || d1.len() + d2.len() > n {
        return None;
    }
    let stretch = polygon_perimeter(&ring.x, &ring.y) / ring.rest.iter().sum::<f64>();
    let build = |idx: &[usize]| -> Ring {
        let mut r = Ring::default();
        for &k in idx {
            r.x.push(ring.x[k]);
            r.y.push(ring.y[k]);
            r.vx.push(ring.vx[k]);
            r.vy.push(ring.vy[k]);
            r.rest.push(ring.rest[k]);
        }
        let last = idx.len() - 1;
        r.rest[last] = r.len2(last, 0).sqrt() / stretch;
        r
    };
    let (r1, r2) = (build(&d1), build(&d2));
    let (a1, a2) = (polygon_area(&r1.x, &r1.y), polygon_area(&r2.x, &r2.y));
    if a1 <= 0.0 || a2 <= 0.0 {
        return None;
    }
    let a0 = t.target_area[p];
    let a0_1 = a0 * a1 / (a1 + a2);
    // Rebuild: daughter 1 in place of the mother, daughter 2 at the end. Daughter 1 takes
    // the next birth id and daughter 2 the one after (the engine redraws daughters 2 by it).
    let first = t.next_birth_id;
    t.next_birth_id += 1;
    let q = append_like(t, p, &r2, a0 - a0_1, time);
    // Amounts are shared by area; the second daughter takes what the first does not, so
    // the two add up to the mother's amount.
    for (c, kind) in t.column_kinds.iter().enumerate() {
        if *kind == ColumnKind::Amount {
            let whole = t.columns[c][p];
            let first = whole * (a1 / (a1 + a2));
            t.columns[c][p] = first;
            t.columns[c][q] = whole - first;
        }
    }
    replace_vertices(t, p, &r1);
    t.target_area[p] = a0_1;
    t.birth_id[p] = first;
    t.birth_time[p] = time;
    Some(q)
}

fn append_like(t: &mut Tissue, p: usize, r: &Ring, target_area: f64, time: f64) -> usize {
    t.x.extend_from_slice(&r.x);
    t.y.extend_from_slice(&r.y);
    t.vx.extend_from_slice(&r.vx);
    t.vy.extend_from_slice(&r.vy);
    t.rest.extend_from_slice(&r.rest);
    t.offsets.push(t.x.len());
    t.target_area.push(target_area);
    t.phase.push(t.phase[p]);
    t.cell_type.push(t.cell_type[p]);
    t.rigid.push(false);
    t.birth_id.push(t.next_birth_id);
    t.next_birth_id += 1;
    t.birth_time.push(time);
    for c in &mut t.columns {
        c.push(c[p]);
    }
    t.cell_count() - 1
}

/// Replaces cell p's vertices (its count may change), shifting the cells after it.
fn replace_vertices(t: &mut Tissue, p: usize, r: &Ring) {
    let range = t.range(p);
    let old = range.len();
    t.x.splice(range.clone(), r.x.iter().copied());
    t.y.splice(range.clone(), r.y.iter().copied());
    t.vx.splice(range.clone(), r.vx.iter().copied());
    t.vy.splice(range.clone(), r.vy.iter().copied());
    t.rest.splice(range, r.rest.iter().copied());
    let delta = r.len() as isize - old as isize;
    for o in &mut t.offsets[p + 1..] {
        *o = (*o as isize + delta) as usize;
    }
}

/// Divides every non-rigid cell with A > Amax and at least 6 vertices; returns
/// (mother index, second daughter index) pairs.
pub fn divide_all(
    t: &mut Tissue,
    areas: &[f64],
    max_area: &dyn Fn(usize) -> f64,
    time: f64,
    params: &MechParams,
    streams: &Streams,
) -> Vec<(usize, usize)> {
    let n = t.cell_count();
    let mut out = Vec::new();
    for p in 0..n {
        if !t.rigid[p]
            && areas[p] > max_area(p)
            && t.range(p).len() >= 6
            && let Some(q) = divide(t, p, time, params, streams)
        {
            out.push((p, q));
        }
    }
    out
}

/// Removes non-rigid cells with A < Amin or fewer than 3 vertices; returns how many.
pub fn remove_vanished(t: &mut Tissue, params: &MechParams) -> usize {
    let areas: Vec<f64> = (0..t.cell_count()).map(|p| t.area(p)).collect();
    remove_vanished_with_areas(t, &areas, params)
}

/// [`remove_vanished`] given the current area of every cell.
pub fn remove_vanished_with_areas(t: &mut Tissue, areas: &[f64], params: &MechParams) -> usize {
    assert_eq!(areas.len(), t.cell_count());
    // A cell whose area is not a number has not vanished but blown up: it stays, so that the
    // engine's check reports it instead of the run going on without it.
    let keeps = |p: usize| {
        t.rigid[p]
            || (t.range(p).len() >= 3 && (areas[p] >= params.min_area || !areas[p].is_finite()))
    };
    if (0..t.cell_count()).all(keeps) {
        return 0;
    }
    let keep: Vec<bool> = (0..t.cell_count()).map(keeps).collect();
    let removed = keep.iter().filter(|k| !**k).count();
    t.retain_cells(&keep);
    removed
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cell_whose_area_is_not_a_number_is_not_removed() {
        let mut t = Tissue::new();
        t.push_cell(&[0.0, 1.0, 1.0, 0.0], &[0.0, 0.0, 1.0, 1.0], 0, 0.0);
        t.push_cell(&[2.0, 3.0, 3.0, 2.0], &[0.0, 0.0, 1.0, 1.0], 0, 0.0);
        t.push_cell(&[4.0, 5.0, 5.0, 4.0], &[0.0, 0.0, 1.0, 1.0], 0, 0.0);
        let params = MechParams::default();
        // The blown-up cells stay for the engine's check; the inverted one goes.
        let removed = remove_vanished_with_areas(&mut t, &[f64::NAN, -1.0, f64::INFINITY], &params);
        assert_eq!(removed, 1);
        assert_eq!(t.cell_count(), 2);
        assert_eq!(t.x[t.range(1).start], 4.0);
    }

    #[test]
    fn remesh_splits_long_edges_and_keeps_rest_perimeter() {
        let mut t = Tissue::new();
        t.push_cell(&[0.0, 1.0, 1.0, 0.0], &[0.0, 0.0, 1.0, 1.0], 0, 0.0);
        let l0 = t.rest_perimeter(0);
        assert!(remesh(&mut t, &MechParams::default()));
        assert!(t.range(0).len() >= 20);
        assert!((t.rest_perimeter(0) - l0).abs() < 1e-12);
        assert!((t.area(0) - 1.0).abs() < 1e-12);
        for p in 0..1 {
            let r = t.range(p);
            let n = r.len();
            for i in 0..n {
                let j = (i + 1) % n;
                let l = (t.x[r.start + j] - t.x[r.start + i])
                    .hypot(t.y[r.start + j] - t.y[r.start + i]);
                assert!(l <= 0.2 + 1e-12);
            }
        }
        assert!(
            !remesh(&mut t, &MechParams::default()),
            "nothing more to do"
        );
    }

    #[test]
    fn remesh_merges_short_edges() {
        let mut t = Tissue::circle(1.0, 80, 0.0, 0.0);
        // Squash one edge to 0.007.
        let (x1, y1) = (t.x[1], t.y[1]);
        t.x[2] = x1 + 0.005;
        t.y[2] = y1 + 0.005;
        let l0 = t.rest_perimeter(0);
        assert!(remesh(&mut t, &MechParams::default()));
        assert_eq!(t.range(0).len(), 79);
        assert!((t.rest_perimeter(0) - l0).abs() < 1e-12);
    }
}
