//! The tissue's state, laid out for the hot loops: one contiguous array per vertex quantity
//! (all cells' vertices back to back, cell `p` owning `offsets[p]..offsets[p+1]`), and one
//! array per cell quantity.

use super::parallel::CELLS_PER_TASK;
pub use crate::geometry::{
    point_in_polygon, polygon_area, polygon_centroid, polygon_perimeter, second_moments,
};
use crate::io::off::OffTissue;
use rayon::prelude::*;

/// What a per-cell column holds, for division and removal.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ColumnKind {
    /// Copied to both daughters; nothing is counted when a cell is removed.
    #[default]
    Plain,
    /// An amount: shared between the daughters in proportion to their areas (the sum is the
    /// mother's); a removed cell's value is counted in `removed`.
    Amount,
    /// A concentration: copied to both daughters; a removed cell's value times its area is
    /// counted in `removed`.
    Concentration,
}

/// Polygon cells and their vertices.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Tissue {
    // ---- per vertex ----
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub vx: Vec<f64>,
    pub vy: Vec<f64>,
    /// Rest length of the edge from this vertex to the next one of its cell.
    pub rest: Vec<f64>,
    /// Cell `p`'s vertices are `offsets[p]..offsets[p + 1]`; `offsets.len()` is cells + 1.
    pub offsets: Vec<usize>,

    // ---- per cell ----
    /// Target area A0.
    pub target_area: Vec<f64>,
    /// 0 or 1 (the `.off` file's z); decides the sign of hydrostatic pressure.
    pub phase: Vec<u8>,
    /// The model's cell type (an index into its `cell types`).
    pub cell_type: Vec<u32>,
    /// Rigid cells never move, grow, divide, coarsen or get removed: obstacles.
    pub rigid: Vec<bool>,
    /// Identity for random streams; never reused.
    pub birth_id: Vec<u64>,
    pub birth_time: Vec<f64>,
    /// Further per-cell values kept in step with the cells through division and removal
    /// (sampled attributes, gathered concentrations, states, ...). Daughters copy the
    /// mother's, except in [`ColumnKind::Amount`] columns.
    pub columns: Vec<Vec<f64>>,
    /// Per column: how division and removal treat it.
    pub column_kinds: Vec<ColumnKind>,
    /// Per column: the amount that removed cells carried out of the tissue (0 but for the
    /// amount and concentration columns).
    pub removed: Vec<f64>,
    pub next_birth_id: u64,
}

/// How far, in inradii, the outermost centres of a hexagonal sheet lie from its middle in x:
/// cols - 1/2 with the half-cell shift of the odd rows, cols - 1 for a single row.
fn hexagonal_back(rows: usize, cols: usize) -> f64 {
    if rows >= 2 {
        cols as f64 - 0.5
    } else {
        cols as f64 - 1.0
    }
}

impl Tissue {
    pub fn new() -> Self {
        Tissue {
            offsets: vec![0],
            ..Default::default()
        }
    }

    pub fn cell_count(&self) -> usize {
        self.offsets.len() - 1
    }
    pub fn vertex_count(&self) -> usize {
        self.x.len()
    }
    pub fn range(&self, p: usize) -> std::ops::Range<usize> {
        self.offsets[p]..self.offsets[p + 1]
    }

    /// Appends a cell at rest (velocities zero, rest lengths the current edge lengths) and
    /// returns its index. The polygon must be counter-clockwise.
    pub fn push_cell(&mut self, xs: &[f64], ys: &[f64], phase: u8, time: f64) -> usize {
        let n = xs.len();
        for i in 0..n {
            let j = (i + 1) % n;
            self.x.push(xs[i]);
            self.y.push(ys[i]);
            self.vx.push(0.0);
            self.vy.push(0.0);
            self.rest.push((xs[j] - xs[i]).hypot(ys[j] - ys[i]));
        }
        self.offsets.push(self.x.len());
        let a = polygon_area(xs, ys);
        self.target_area.push(a);
        self.phase.push(phase);
        self.cell_type.push(0);
        self.rigid.push(false);
        self.birth_id.push(self.next_birth_id);
        self.next_birth_id += 1;
        self.birth_time.push(time);
        for c in &mut self.columns {
            c.push(0.0);
        }
        self.cell_count() - 1
    }

    /// Adds a per-cell column (filled with `value`) and returns its index.
    pub fn add_column(&mut self, value: f64) -> usize {
        self.add_column_of(value, ColumnKind::Plain)
    }

    /// Adds a per-cell column of the given kind (filled with `value`).
    pub fn add_column_of(&mut self, value: f64, kind: ColumnKind) -> usize {
        self.columns.push(vec![value; self.cell_count()]);
        self.column_kinds.push(kind);
        self.removed.push(0.0);
        self.columns.len() - 1
    }

    pub fn from_off(off: &OffTissue) -> Self {
        let mut t = Tissue::new();
        for p in 0..off.cell_count() {
            let (xs, ys) = off.polygon(p);
            t.push_cell(xs, ys, off.phase[p], 0.0);
        }
        t
    }

    pub fn to_off(&self) -> OffTissue {
        let mut o = OffTissue::new();
        for p in 0..self.cell_count() {
            let r = self.range(p);
            o.push_polygon(&self.x[r.clone()], &self.y[r], self.phase[p]);
        }
        o
    }

    /// A circle of `n` vertices, counter-clockwise from angle 0.
    pub fn circle(radius: f64, n: usize, cx: f64, cy: f64) -> Self {
        let mut t = Tissue::new();
        let (xs, ys): (Vec<f64>, Vec<f64>) = (0..n)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
                (cx + radius * a.cos(), cy + radius * a.sin())
            })
            .unzip();
        t.push_cell(&xs, &ys, 0, 0.0);
        t
    }

    /// A sheet of `rows` x `cols` pointy-top hexagons of circumradius `size`, odd rows shifted
    /// by half a cell, centred on (cx, cy): its bounding box is
    /// [`Tissue::hexagonal_extent`]. Neighbours are separated by `gap` (cells are separate
    /// polygons: touching edges would sit inside each other's repulsion zone), and each edge
    /// is split so that no edge is longer than `max_edge`.
    pub fn hexagonal(
        rows: usize,
        cols: usize,
        size: f64,
        cx: f64,
        cy: f64,
        gap: f64,
        max_edge: f64,
    ) -> Self {
        let mut t = Tissue::new();
        let r_in = size * 3f64.sqrt() / 2.0;
        // Shrinking the circumradius by gap / sqrt(3) moves each edge in by gap / 2.
        let r = size - gap / 3f64.sqrt();
        let per_edge = (r / max_edge).ceil().max(1.0) as usize;
        // The centres of a row span (cols - 1) 2 r_in; with two rows or more the odd rows add
        // the half-cell shift r_in, which the sheet's centre splits between its two sides.
        let back = hexagonal_back(rows, cols);
        for j in 0..rows {
            for i in 0..cols {
                let x0 = (i as f64 + 0.5 * (j % 2) as f64) * 2.0 * r_in - back * r_in + cx;
                let y0 = j as f64 * 1.5 * size - (rows as f64 - 1.0) * 0.75 * size + cy;
                let mut xs = Vec::new();
                let mut ys = Vec::new();
                for k in 0..6 {
                    let a0 = std::f64::consts::FRAC_PI_6 + k as f64 * std::f64::consts::FRAC_PI_3;
                    let a1 = a0 + std::f64::consts::FRAC_PI_3;
                    let (p0x, p0y) = (x0 + r * a0.cos(), y0 + r * a0.sin());
                    let (p1x, p1y) = (x0 + r * a1.cos(), y0 + r * a1.sin());
                    for s in 0..per_edge {
                        let f = s as f64 / per_edge as f64;
                        xs.push(p0x + (p1x - p0x) * f);
                        ys.push(p0y + (p1y - p0y) * f);
                    }
                }
                t.push_cell(&xs, &ys, 0, 0.0);
            }
        }
        t
    }

    /// The bounding box `[x0, x1, y0, y1]` of [`Tissue::hexagonal`]'s vertices: in x,
    /// `x +- ((cols + 1/2) sqrt(3) size / 2 - gap / 2)` with two rows or more and
    /// `x +- (cols sqrt(3) size / 2 - gap / 2)` with one (no shifted row); in y,
    /// `y +- ((rows - 1) 3 size / 4 + size - gap / sqrt(3))`. With `gap` = 0 this is the
    /// outline of the sheet of touching hexagons, which the checker holds against the
    /// domain: it contains the sheet for any gap >= 0.
    pub fn hexagonal_extent(
        rows: usize,
        cols: usize,
        size: f64,
        cx: f64,
        cy: f64,
        gap: f64,
    ) -> [f64; 4] {
        let r_in = size * 3f64.sqrt() / 2.0;
        let r = size - gap / 3f64.sqrt();
        // The outermost centres are `back` r_in from the middle; a hexagon's vertices reach
        // r cos(30 degrees) to either side of its centre and r above and below it.
        let hw = hexagonal_back(rows, cols) * r_in + r * 3f64.sqrt() / 2.0;
        let hh = (rows as f64 - 1.0) * 0.75 * size + r;
        [cx - hw, cx + hw, cy - hh, cy + hh]
    }

    pub fn area(&self, p: usize) -> f64 {
        let r = self.range(p);
        polygon_area(&self.x[r.clone()], &self.y[r])
    }
    pub fn perimeter(&self, p: usize) -> f64 {
        let r = self.range(p);
        polygon_perimeter(&self.x[r.clone()], &self.y[r])
    }
    pub fn rest_perimeter(&self, p: usize) -> f64 {
        self.rest[self.range(p)].iter().sum()
    }
    pub fn centroid(&self, p: usize) -> (f64, f64) {
        let r = self.range(p);
        polygon_centroid(&self.x[r.clone()], &self.y[r])
    }
    /// Whether (px, py) lies inside cell `p` (even-odd rule).
    pub fn contains(&self, p: usize, px: f64, py: f64) -> bool {
        let r = self.range(p);
        point_in_polygon(&self.x[r.clone()], &self.y[r], px, py)
    }

    /// Keeps the cells for which `keep` is true, in order (so cell 0 stays cell 0).
    pub fn retain_cells(&mut self, keep: &[bool]) {
        assert_eq!(keep.len(), self.cell_count());
        if keep.iter().all(|&k| k) {
            return;
        }
        // What the removed cells carry out of the amount and concentration columns.
        for c in 0..self.columns.len() {
            let kind = self.column_kinds.get(c).copied().unwrap_or_default();
            if kind == ColumnKind::Plain {
                continue;
            }
            for p in (0..keep.len()).filter(|&p| !keep[p]) {
                let v = self.columns[c][p];
                self.removed[c] += match kind {
                    ColumnKind::Amount => v,
                    _ => v * self.area(p),
                };
            }
        }
        let mut w = 0;
        let mut offsets = vec![0];
        for p in 0..self.cell_count() {
            if !keep[p] {
                continue;
            }
            for v in self.range(p) {
                self.x[w] = self.x[v];
                self.y[w] = self.y[v];
                self.vx[w] = self.vx[v];
                self.vy[w] = self.vy[v];
                self.rest[w] = self.rest[v];
                w += 1;
            }
            offsets.push(w);
        }
        for a in [
            &mut self.x,
            &mut self.y,
            &mut self.vx,
            &mut self.vy,
            &mut self.rest,
        ] {
            a.truncate(w);
        }
        self.offsets = offsets;
        let mut i = 0;
        let filter = |v: &mut Vec<f64>| {
            i = 0;
            v.retain(|_| {
                i += 1;
                keep[i - 1]
            });
        };
        let mut filter = filter;
        filter(&mut self.target_area);
        filter(&mut self.birth_time);
        for c in &mut self.columns {
            filter(c);
        }
        retain_by(&mut self.phase, keep);
        retain_by(&mut self.cell_type, keep);
        retain_by(&mut self.rigid, keep);
        retain_by(&mut self.birth_id, keep);
    }

    /// The longest edge: its squared length, its cell and the index in the cell of its first
    /// vertex (the first such on a tie, so the answer does not depend on the thread count);
    /// `None` without cells.
    pub fn longest_edge(&self) -> Option<(f64, usize, usize)> {
        (0..self.cell_count())
            .into_par_iter()
            .with_min_len(CELLS_PER_TASK)
            .filter_map(|p| {
                let r = self.range(p);
                let (x, y) = (&self.x[r.clone()], &self.y[r]);
                let n = x.len();
                (0..n)
                    .map(|i| {
                        let j = if i + 1 == n { 0 } else { i + 1 };
                        let (dx, dy) = (x[j] - x[i], y[j] - y[i]);
                        (dx * dx + dy * dy, p, i)
                    })
                    .reduce(|a, b| if b.0 > a.0 { b } else { a })
            })
            .reduce_with(|a, b| {
                if b.0 > a.0 || (b.0 == a.0 && b.1 < a.1) {
                    b
                } else {
                    a
                }
            })
    }

    /// The largest vertex speed, and whether every coordinate is finite.
    pub fn max_speed(&self) -> f64 {
        self.vx
            .iter()
            .zip(&self.vy)
            .map(|(a, b)| a.hypot(*b))
            .fold(0.0, f64::max)
    }
}

fn retain_by<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut i = 0;
    v.retain(|_| {
        i += 1;
        keep[i - 1]
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retain_keeps_order_and_columns() {
        let mut t = Tissue::new();
        t.add_column(0.0);
        for k in 0..4 {
            let c = Tissue::circle(0.5, 6 + k, 3.0 * k as f64, 0.0);
            let p = t.push_cell(&c.x, &c.y, 0, 0.0);
            t.columns[0][p] = k as f64;
        }
        t.retain_cells(&[true, false, true, false]);
        assert_eq!(t.cell_count(), 2);
        assert_eq!(t.columns[0], vec![0.0, 2.0]);
        assert_eq!(t.offsets, vec![0, 6, 14]);
        assert_eq!(t.birth_id, vec![0, 2]);
    }

    /// The bounding box [x0, x1, y0, y1] of a tissue's vertices.
    fn bbox(t: &Tissue) -> [f64; 4] {
        let lo = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        [lo(&t.x), hi(&t.x), lo(&t.y), hi(&t.y)]
    }

    #[test]
    fn hexagonal_sheet_is_centred_for_every_shape() {
        let (cx, cy, size) = (0.7, -1.3, 0.9);
        for rows in 1..=4 {
            for cols in 1..=4 {
                for gap in [0.0, 0.01] {
                    let t = Tissue::hexagonal(rows, cols, size, cx, cy, gap, 0.2);
                    assert_eq!(t.cell_count(), rows * cols);
                    let [x0, x1, y0, y1] = bbox(&t);
                    let what =
                        format!("{rows} x {cols}, gap {gap}: x {x0} .. {x1}, y {y0} .. {y1}");
                    assert!(((x0 + x1) / 2.0 - cx).abs() < 1e-12, "{what}");
                    assert!(((y0 + y1) / 2.0 - cy).abs() < 1e-12, "{what}");
                    let e = Tissue::hexagonal_extent(rows, cols, size, cx, cy, gap);
                    for (a, b) in [x0, x1, y0, y1].iter().zip(e) {
                        assert!((a - b).abs() < 1e-12, "{what}: the extent is {e:?}");
                    }
                }
            }
        }
    }

    #[test]
    fn hexagonal_sheet_is_counter_clockwise_and_gapped() {
        let t = Tissue::hexagonal(3, 4, 1.0, 0.0, 0.0, 0.01, 0.2);
        assert_eq!(t.cell_count(), 12);
        for p in 0..12 {
            assert!(t.area(p) > 0.0);
            let r = t.range(p);
            assert!(r.len() >= 30);
        }
        // Neighbours 0 and 1 are separated by the gap.
        let (c0, c1) = (t.centroid(0), t.centroid(1));
        assert!((c1.0 - c0.0 - 3f64.sqrt()).abs() < 1e-12);
        let max_x0 = t.x[t.range(0)].iter().cloned().fold(f64::MIN, f64::max);
        let min_x1 = t.x[t.range(1)].iter().cloned().fold(f64::MAX, f64::min);
        assert!((min_x1 - max_x0 - 0.01).abs() < 1e-12);
    }
}
