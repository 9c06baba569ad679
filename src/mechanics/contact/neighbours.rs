//! Neighbour counts for output, from the cell list.

use super::cell_list::{CellList, Topology, lane, slot};
use super::scene::point_edge;
use crate::mechanics::params::MechParams;
use crate::mechanics::tissue::Tissue;
use rayon::prelude::*;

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
