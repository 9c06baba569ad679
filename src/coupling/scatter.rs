//! Scatter: each grid node's parent cell, by scanline rasterisation of every polygon.
//!
//! The rule is the even-odd test of [`crate::geometry::point_in_polygon`], node by
//! node, evaluated with the same floating-point expressions: the edge from vertex a to vertex
//! b crosses row j when exactly one of y_a, y_b is above node_y(j), at
//! x = (x_a - x_b)(y_j - y_b)/(y_a - y_b) + x_b; the node at x_i is inside when an odd number
//! of crossings lie strictly right of it. With the row's crossings sorted c_0 <= c_1 <= ...,
//! that is c_2k <= x_i < c_2k+1, so each cell marks whole spans of a row, and a node on an
//! edge gets exactly the parent the point test gives it. Where cells overlap, the node takes
//! the lowest cell index.
//!
//! Every scatter rasterises the tissue as it is now, so the result depends only on the
//! current polygons: division, removal and reordering need no remapping. Only the nodes that
//! had a parent are cleared (per row, the span marked by the last scatter), so the cost is
//! proportional to the nodes the tissue covers, not to the grid.
//!
//! Parallel over fixed bands of rows (each band owns its rows of the parent array and
//! rasterises every cell that reaches it); the result does not depend on the partition.

use super::error::CouplingError;
use super::grid::{GridGeometry, NO_PARENT};
use crate::mechanics::Tissue;
use rayon::prelude::*;

/// Vertices per task of the per-vertex pass.
const VERTEX_PASS: usize = 8192;
/// Target nodes per band of rows (the unit of parallel work).
const BAND_NODES: usize = 65536;
/// Cells per task of the per-cell pass.
const CELL_PASS: usize = 1024;
/// Nodes per task of [`fill`].
const FILL_PASS: usize = 16384;

/// Scratch kept between scatters.
#[derive(Debug, Clone)]
pub(crate) struct Scratch {
    band_rows: usize,
    /// Per row: the columns lo..hi written by the last scatter (lo >= hi: none).
    marked: Vec<(u32, u32)>,
    /// Per vertex: the first row at or above it (`first_row_at_or_after(y)`).
    vrow: Vec<u32>,
    /// Per cell: the rows lo..hi its edges cross.
    cell_rows: Vec<(u32, u32)>,
    /// CSR from bands to the cells that reach them, in increasing cell order.
    band_start: Vec<usize>,
    band_cells: Vec<u32>,
    /// The band scratch when the grid is a single band (run inline).
    band: BandScratch,
}

impl Scratch {
    pub(crate) fn new(g: GridGeometry) -> Self {
        Scratch {
            band_rows: BAND_NODES.div_ceil(g.nx).clamp(1, g.ny),
            marked: vec![(u32::MAX, 0); g.ny],
            vrow: Vec::new(),
            cell_rows: Vec::new(),
            band_start: Vec::new(),
            band_cells: Vec::new(),
            band: BandScratch::default(),
        }
    }
}

/// Per band task: the crossings of one cell, grouped by row.
#[derive(Debug, Clone, Default)]
struct BandScratch {
    start: Vec<u32>,
    cursor: Vec<u32>,
    xs: Vec<f64>,
}

/// Checks that the tissue's arrays describe polygons the coupling can use.
pub(crate) fn check_tissue(t: &Tissue) -> Result<(), CouplingError> {
    let bad = |what: String| Err(CouplingError::BadTissue { what });
    if t.offsets.first() != Some(&0) {
        return bad("the vertex offsets must start at 0".into());
    }
    let nv = t.x.len();
    if t.y.len() != nv || *t.offsets.last().unwrap() != nv {
        return bad(format!(
            "{} x, {} y positions and offsets ending at {}",
            nv,
            t.y.len(),
            t.offsets.last().unwrap()
        ));
    }
    let cells = t.cell_count();
    if cells >= NO_PARENT as usize {
        return Err(CouplingError::TooManyCells { cells });
    }
    for p in 0..cells {
        let (a, b) = (t.offsets[p], t.offsets[p + 1]);
        if b < a {
            return bad(format!("the vertex offsets decrease at cell {p}"));
        }
        if b - a < 3 {
            return Err(CouplingError::TooFewVertices {
                cell: p,
                vertices: b - a,
            });
        }
    }
    Ok(())
}

pub(crate) fn scatter(
    g: &GridGeometry,
    t: &Tissue,
    parent: &mut [u32],
    s: &mut Scratch,
) -> Result<(), CouplingError> {
    check_tissue(t)?;
    let (nx, ny) = (g.nx, g.ny);

    // Each vertex's first row at or above it: edge (a, b) crosses exactly the rows
    // min(vrow) .. max(vrow), the same rows for which (y_a > y_j) != (y_b > y_j).
    s.vrow.resize(t.vertex_count(), 0);
    // Small work runs inline: rayon's dispatch would cost more than it saves (the result
    // does not depend on the partition either way).
    let first_bad = if t.vertex_count() <= VERTEX_PASS {
        vertex_rows(g, 0, &mut s.vrow, &t.x, &t.y)
    } else {
        s.vrow
            .par_chunks_mut(VERTEX_PASS)
            .zip(t.x.par_chunks(VERTEX_PASS).zip(t.y.par_chunks(VERTEX_PASS)))
            .enumerate()
            .filter_map(|(c, (rows, (xs, ys)))| vertex_rows(g, c * VERTEX_PASS, rows, xs, ys))
            .min()
    };
    if let Some(v) = first_bad {
        return Err(CouplingError::NonFiniteVertex {
            vertex: v,
            cell: t.offsets.partition_point(|&o| o <= v) - 1,
            x: t.x[v],
            y: t.y[v],
        });
    }

    let cells = t.cell_count();
    s.cell_rows.resize(cells, (0, 0));
    let vrow = &s.vrow;
    let rows_of = |p: usize| {
        vrow[t.range(p)]
            .iter()
            .fold((u32::MAX, 0), |(lo, hi), &k| (lo.min(k), hi.max(k)))
    };
    if cells <= CELL_PASS {
        for (p, r) in s.cell_rows.iter_mut().enumerate() {
            *r = rows_of(p);
        }
    } else {
        s.cell_rows
            .par_iter_mut()
            .enumerate()
            .with_min_len(CELL_PASS)
            .for_each(|(p, r)| *r = rows_of(p));
    }

    // Bucket the cells by the bands of rows they reach (cell order kept within a band).
    let br = s.band_rows;
    let nb = ny.div_ceil(br);
    s.band_start.clear();
    s.band_start.resize(nb + 1, 0);
    for &(lo, hi) in &s.cell_rows {
        if lo < hi {
            for b in lo as usize / br..=(hi as usize - 1) / br {
                s.band_start[b + 1] += 1;
            }
        }
    }
    for b in 0..nb {
        s.band_start[b + 1] += s.band_start[b];
    }
    s.band_cells.resize(s.band_start[nb], 0);
    let mut cursor = s.band_start[..nb].to_vec();
    for (p, &(lo, hi)) in s.cell_rows.iter().enumerate() {
        if lo < hi {
            for b in lo as usize / br..=(hi as usize - 1) / br {
                s.band_cells[cursor[b]] = p as u32;
                cursor[b] += 1;
            }
        }
    }

    let (cell_rows, band_start, band_cells) = (&s.cell_rows, &s.band_start, &s.band_cells);
    let band = |b: usize, par: &mut [u32], marked: &mut [(u32, u32)], bs: &mut BandScratch| {
        // Clear what the last scatter wrote, and only that.
        for (r, m) in marked.iter_mut().enumerate() {
            let (lo, hi) = (m.0 as usize, m.1 as usize);
            if lo < hi {
                par[r * nx + lo..r * nx + hi].fill(NO_PARENT);
            }
            *m = (u32::MAX, 0);
        }
        let j0 = b * br;
        let j1 = (j0 + br).min(ny);
        for &p in &band_cells[band_start[b]..band_start[b + 1]] {
            let p = p as usize;
            rasterise(g, t, p, vrow, cell_rows[p], j0..j1, par, marked, bs);
        }
    };
    if nb == 1 {
        band(0, parent, &mut s.marked, &mut s.band);
    } else {
        parent
            .par_chunks_mut(br * nx)
            .zip(s.marked.par_chunks_mut(br))
            .enumerate()
            .for_each_init(BandScratch::default, |bs, (b, (par, marked))| {
                band(b, par, marked, bs)
            });
    }
    Ok(())
}

/// Each vertex's first row at or above it, for the vertices `first..` given; the first
/// vertex with a non-finite position, if any.
fn vertex_rows(
    g: &GridGeometry,
    first: usize,
    rows: &mut [u32],
    xs: &[f64],
    ys: &[f64],
) -> Option<usize> {
    for k in 0..rows.len() {
        if !(xs[k].is_finite() && ys[k].is_finite()) {
            return Some(first + k);
        }
        rows[k] = g.first_row_at_or_after(ys[k]) as u32;
    }
    None
}

/// Marks the nodes of cell `p` in the rows `band` (the band's rows of the parent array are
/// `par`, its row extents `marked`).
#[allow(clippy::too_many_arguments)]
fn rasterise(
    g: &GridGeometry,
    t: &Tissue,
    p: usize,
    vrow: &[u32],
    (lo, hi): (u32, u32),
    band: std::ops::Range<usize>,
    par: &mut [u32],
    marked: &mut [(u32, u32)],
    bs: &mut BandScratch,
) {
    let r0 = (lo as usize).max(band.start);
    let r1 = (hi as usize).min(band.end);
    if r0 >= r1 {
        return;
    }
    let range = t.range(p);
    let (xs, ys, vr) = (&t.x[range.clone()], &t.y[range.clone()], &vrow[range]);
    let n = xs.len();
    let nrow = r1 - r0;

    // Crossings per row by a difference array (one +1 / -1 pair per edge), then each row's
    // first slot. Wrapping arithmetic: the running sums are never negative.
    let start = &mut bs.start;
    start.clear();
    start.resize(nrow + 1, 0);
    let mut prev = n - 1;
    for k in 0..n {
        let (a, b) = (vr[prev] as usize, vr[k] as usize);
        let (elo, ehi) = (a.min(b).max(r0), a.max(b).min(r1));
        if elo < ehi {
            start[elo - r0] = start[elo - r0].wrapping_add(1);
            start[ehi - r0] = start[ehi - r0].wrapping_sub(1);
        }
        prev = k;
    }
    let (mut count, mut slot) = (0u32, 0u32);
    for v in start.iter_mut().take(nrow) {
        count = count.wrapping_add(*v);
        *v = slot;
        slot += count;
    }
    start[nrow] = slot;
    bs.cursor.clear();
    bs.cursor.extend_from_slice(&start[..nrow]);
    bs.xs.resize(slot as usize, 0.0);

    // The crossings, with point_in_polygon's expression (current vertex k, previous one).
    let mut prev = n - 1;
    for k in 0..n {
        let (a, b) = (vr[prev] as usize, vr[k] as usize);
        let (elo, ehi) = (a.min(b).max(r0), a.max(b).min(r1));
        for r in elo..ehi {
            let py = g.node_y(r);
            let c = (xs[prev] - xs[k]) * (py - ys[k]) / (ys[prev] - ys[k]) + xs[k];
            // A NaN crossing (overflowing coordinates) is never right of a node: as -inf.
            let c = if c.is_nan() { f64::NEG_INFINITY } else { c };
            let at = &mut bs.cursor[r - r0];
            bs.xs[*at as usize] = c;
            *at += 1;
        }
        prev = k;
    }

    let nx = g.nx;
    let cell = p as u32;
    for r in 0..nrow {
        let row = &mut bs.xs[start[r] as usize..start[r + 1] as usize];
        insertion_sort(row);
        let jl = r0 + r - band.start;
        let prow = &mut par[jl * nx..(jl + 1) * nx];
        let m = &mut marked[jl];
        // A closed polygon crosses every row an even number of times.
        for pair in row.chunks_exact(2) {
            let a = g.first_col_at_or_after(pair[0]);
            let b = g.first_col_at_or_after(pair[1]);
            if a < b {
                for v in &mut prow[a..b] {
                    *v = (*v).min(cell);
                }
                m.0 = m.0.min(a as u32);
                m.1 = m.1.max(b as u32);
            }
        }
    }
}

/// Sorts a short slice of non-NaN values (a row usually has two crossings).
fn insertion_sort(v: &mut [f64]) {
    for k in 1..v.len() {
        let x = v[k];
        let mut m = k;
        while m > 0 && v[m - 1] > x {
            v[m] = v[m - 1];
            m -= 1;
        }
        v[m] = x;
    }
}

/// Per node: `per_cell[parent]`, or `outside` where the parent is [`NO_PARENT`]. A parent
/// without a per-cell value is refused (the first such node is named).
pub fn fill(
    parent: &[u32],
    per_cell: &[f64],
    outside: f64,
    out: &mut [f64],
) -> Result<(), CouplingError> {
    if out.len() != parent.len() {
        return Err(CouplingError::Length {
            what: "node output",
            expected: parent.len(),
            got: out.len(),
        });
    }
    let fill_chunk = |c: usize, o: &mut [f64], pa: &[u32]| {
        let mut bad = None;
        for (k, (o, &p)) in o.iter_mut().zip(pa).enumerate() {
            *o = if p == NO_PARENT {
                outside
            } else if let Some(&v) = per_cell.get(p as usize) {
                v
            } else {
                bad = bad.or(Some(c * FILL_PASS + k));
                outside
            };
        }
        bad
    };
    let first_bad = if parent.len() <= FILL_PASS {
        fill_chunk(0, out, parent)
    } else {
        out.par_chunks_mut(FILL_PASS)
            .zip(parent.par_chunks(FILL_PASS))
            .enumerate()
            .filter_map(|(c, (o, pa))| fill_chunk(c, o, pa))
            .min()
    };
    match first_bad {
        Some(node) => Err(CouplingError::BadParent {
            node,
            parent: parent[node],
            cells: per_cell.len(),
        }),
        None => Ok(()),
    }
}

/// Per node: 1 where it has a parent, 0 elsewhere.
pub(crate) fn fill_inside(parent: &[u32], out: &mut [f64]) -> Result<(), CouplingError> {
    if out.len() != parent.len() {
        return Err(CouplingError::Length {
            what: "node output",
            expected: parent.len(),
            got: out.len(),
        });
    }
    let fill_chunk = |o: &mut [f64], pa: &[u32]| {
        for (o, &p) in o.iter_mut().zip(pa) {
            *o = if p == NO_PARENT { 0.0 } else { 1.0 };
        }
    };
    if parent.len() <= FILL_PASS {
        fill_chunk(out, parent);
    } else {
        out.par_chunks_mut(FILL_PASS)
            .zip(parent.par_chunks(FILL_PASS))
            .for_each(|(o, pa)| fill_chunk(o, pa));
    }
    Ok(())
}
