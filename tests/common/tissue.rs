//! Geometry checks on a tissue.

use super::numerics::range;
use polymorph::mechanics::Tissue;
use polymorph::mechanics::tissue::point_in_polygon;

/// The first vertex of some cell that lies inside another cell (bounding boxes first).
pub fn first_overlap(t: &Tissue) -> Option<String> {
    let bbox: Vec<(f64, f64, f64, f64)> = (0..t.cell_count())
        .map(|p| {
            let r = t.range(p);
            let (lx, hx) = range(&t.x[r.clone()]);
            let (ly, hy) = range(&t.y[r]);
            (lx, hx, ly, hy)
        })
        .collect();
    for p in 0..t.cell_count() {
        for v in t.range(p) {
            for (q, b) in bbox.iter().enumerate() {
                if q == p || t.x[v] < b.0 || t.x[v] > b.1 || t.y[v] < b.2 || t.y[v] > b.3 {
                    continue;
                }
                let r = t.range(q);
                if point_in_polygon(&t.x[r.clone()], &t.y[r], t.x[v], t.y[v]) {
                    return Some(format!("vertex {v} of cell {p} lies inside cell {q}"));
                }
            }
        }
    }
    None
}
