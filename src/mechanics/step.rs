//! One mechanics step, stage by stage (physics.md section 4): remesh, forces, contact,
//! semi-implicit Euler, growth, division, removal. Each stage has its timer.

use super::contact::{self, CellList, ContactScratch, Topology};
use super::forces::{self, Terms, Walls};
use super::parallel::{CELLS_PER_TASK, split_by};
use super::params::{CellInputs, MechParams};
use super::random::Streams;
use super::tissue::Tissue;
use super::topology;
use crate::geometry::polygon_area;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// Wall time spent in each stage since the engine was made.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Timers {
    pub remesh: Duration,
    pub forces: Duration,
    pub contact: Duration,
    pub integrate: Duration,
    pub topology: Duration,
}

/// What a step changed.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StepEvents {
    /// (mother's index = first daughter's, second daughter's index) per division.
    pub divisions: Vec<(usize, usize)>,
    pub removed: usize,
    pub contacts: usize,
    /// The first cell that turned inside out or lost more than [`MAX_AREA_LOSS`] of its area
    /// in this step's integration: the step was too long for its forces.
    pub collapse: Option<Collapse>,
}

/// A cell whose area fell from `before` to `after` in one step (`after <= 0`: inside out).
/// `cell` is its index at the integration, before this step's divisions and removals.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Collapse {
    pub cell: usize,
    pub birth_id: u64,
    pub before: f64,
    pub after: f64,
}

/// The largest fraction of its area a cell may lose in one step: a cell that loses more
/// collapses faster than the explicit step resolves (shrinking by growth rates takes many
/// steps, and a division halves a cell after the integration, not in it).
pub const MAX_AREA_LOSS: f64 = 0.5;

/// The mechanics engine: constants, walls and the buffers reused between steps.
#[derive(Debug, Clone)]
pub struct Mechanics {
    pub params: MechParams,
    pub walls: Option<Walls>,
    pub timers: Timers,
    ax: Vec<f64>,
    ay: Vec<f64>,
    areas: Vec<f64>,
    /// The areas before the integration (to find a cell that collapses in it).
    before: Vec<f64>,
    /// Each cell's longest edge, from the forces stage.
    longest: Vec<f64>,
    list: CellList,
    topo: Topology,
    scratch: ContactScratch,
    remesh: topology::RemeshScratch,
}

impl Mechanics {
    pub fn new(params: MechParams, walls: Option<Walls>) -> Self {
        Mechanics {
            params,
            walls,
            timers: Timers::default(),
            ax: Vec::new(),
            ay: Vec::new(),
            areas: Vec::new(),
            before: Vec::new(),
            longest: Vec::new(),
            list: CellList::default(),
            topo: Topology::default(),
            scratch: ContactScratch::default(),
            remesh: topology::RemeshScratch::default(),
        }
    }

    /// The cell areas computed by the last step (after integration).
    pub fn areas(&self) -> &[f64] {
        &self.areas
    }

    /// Neighbour counts of the current tissue (for output; rebuilds the cell list).
    pub fn neighbour_counts(&mut self, t: &Tissue) -> Vec<u32> {
        self.topo.update(t);
        let reach = self.params.lmax.max(max_edge(t)) + self.params.drmax();
        self.list.build(t, &self.topo, reach);
        contact::neighbour_counts(t, &self.topo, &self.list, &self.params)
    }

    /// Advances the tissue by `dt` from time `time`.
    pub fn step(
        &mut self,
        t: &mut Tissue,
        inputs: &CellInputs,
        dt: f64,
        time: f64,
        streams: &Streams,
    ) -> StepEvents {
        let mut events = StepEvents::default();
        let clock = Instant::now();
        topology::remesh_with(t, &self.params, &mut self.remesh);
        let nv = t.vertex_count();
        let nc = t.cell_count();
        self.timers.remesh += clock.elapsed();

        // Internal forces, cell by cell (with each cell's area and longest edge).
        let clock = Instant::now();
        self.areas.resize(nc, 0.0);
        self.longest.resize(nc, 0.0);
        self.ax.resize(nv, 0.0);
        self.ay.resize(nv, 0.0);
        let terms = Terms::new(inputs, &self.params);
        {
            let axs = split_by(&mut self.ax, &t.offsets);
            let ays = split_by(&mut self.ay, &t.offsets);
            let (tt, params, walls) = (&*t, &self.params, self.walls);
            axs.into_par_iter()
                .zip(ays)
                .zip(self.areas.par_iter_mut().zip(self.longest.par_iter_mut()))
                .enumerate()
                .with_min_len(CELLS_PER_TASK)
                .for_each(|(p, ((ax, ay), (a, l)))| {
                    *a = tt.area(p);
                    *l = forces::cell_forces(tt, p, *a, inputs, params, terms, walls, ax, ay);
                });
        }
        self.timers.forces += clock.elapsed();

        // Contact.
        let clock = Instant::now();
        self.topo.update(t);
        let reach = self.longest.iter().copied().fold(0.0, f64::max) + self.params.drmax();
        self.list.build(t, &self.topo, reach);
        events.contacts = contact::contact_forces(
            t,
            &self.topo,
            &self.list,
            inputs,
            &self.params,
            &mut self.scratch,
            &mut self.ax,
            &mut self.ay,
        );
        self.timers.contact += clock.elapsed();

        // Semi-implicit Euler for every non-rigid cell (then its new area), then growth.
        let clock = Instant::now();
        self.before.clear();
        self.before.extend_from_slice(&self.areas);
        {
            let xs = split_by(&mut t.x, &t.offsets);
            let ys = split_by(&mut t.y, &t.offsets);
            let vxs = split_by(&mut t.vx, &t.offsets);
            let vys = split_by(&mut t.vy, &t.offsets);
            let (ax, ay, offsets, rigid) = (&self.ax, &self.ay, &t.offsets, &t.rigid);
            xs.into_par_iter()
                .zip(ys)
                .zip(vxs)
                .zip(vys)
                .zip(self.areas.par_iter_mut())
                .enumerate()
                .with_min_len(CELLS_PER_TASK)
                .for_each(|(p, ((((x, y), vx), vy), area))| {
                    if !rigid[p] {
                        let o = offsets[p];
                        let n = x.len();
                        let (ax, ay) = (&ax[o..o + n], &ay[o..o + n]);
                        let (vx, vy, y) = (&mut vx[..n], &mut vy[..n], &mut y[..n]);
                        for i in 0..n {
                            vx[i] += dt * ax[i];
                            vy[i] += dt * ay[i];
                            x[i] += dt * vx[i];
                            y[i] += dt * vy[i];
                        }
                    }
                    *area = polygon_area(x, y);
                });
        }
        events.collapse = (0..nc)
            .find(|&p| {
                let (a, b) = (self.areas[p], self.before[p]);
                !t.rigid[p] && b > 0.0 && (a <= 0.0 || a < (1.0 - MAX_AREA_LOSS) * b)
            })
            .map(|p| Collapse {
                cell: p,
                birth_id: t.birth_id[p],
                before: self.before[p],
                after: self.areas[p],
            });
        let beta = self.params.beta;
        for p in 0..nc {
            let alpha = inputs.growth_rate.get(p);
            if !t.rigid[p] && (self.areas[p] > beta * t.target_area[p] || alpha < 0.0) {
                t.target_area[p] += alpha * dt;
            }
        }
        self.timers.integrate += clock.elapsed();

        // Division, then removal (which renumbers the cells after it).
        let clock = Instant::now();
        let max_area = |p: usize| inputs.max_area.get(p);
        events.divisions =
            topology::divide_all(t, &self.areas, &max_area, time + dt, &self.params, streams);
        if !events.divisions.is_empty() {
            self.areas.clear();
            self.areas.extend((0..t.cell_count()).map(|p| t.area(p)));
        }
        events.removed = topology::remove_vanished_with_areas(t, &self.areas, &self.params);
        if events.removed > 0 {
            self.areas = (0..t.cell_count()).map(|p| t.area(p)).collect();
        }
        self.timers.topology += clock.elapsed();
        events
    }
}

/// The length of the tissue's longest edge (0 without cells), as the forces stage measures it.
pub fn max_edge(t: &Tissue) -> f64 {
    t.longest_edge().map_or(0.0, |(l2, _, _)| l2.sqrt())
}
