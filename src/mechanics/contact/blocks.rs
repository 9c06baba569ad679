//! The contact loop: blocks of whole box columns run in parallel, each with the narrow phase
//! of [`super::scene`] along the chosen [`Path`], and each place's acceleration summed over
//! the blocks that reach it, in block order.

use super::cell_list::{CellList, PASS, Topology};
use super::scene::{self, BlockScratch, Scene};
#[cfg(target_arch = "x86_64")]
use super::{avx2, avx512};
use crate::mechanics::parallel::split_by;
use crate::mechanics::params::{CellInputs, MechParams};
use crate::mechanics::tissue::Tissue;
use rayon::prelude::*;

/// Places per block of the contact loop (about): the unit of parallel work.
const BLOCK: usize = 2048;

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
    let scene = Scene::new(t, topo, list, inputs, params);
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
                #[cfg(target_arch = "x86_64")]
                Path::Avx2 => avx2::block(&scene, own, reach, sc),
                #[cfg(target_arch = "x86_64")]
                Path::Avx512 => avx512::block(&scene, own, reach, sc),
                _ => scene::block(
                    &scene,
                    own,
                    reach,
                    sc,
                    scene::scalar_gather,
                    scene::scalar_hits,
                ),
            }
        })
        .sum();
    sum_blocks(&blocks, scratch, n);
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

/// Each place's acceleration into `scratch.sum_x`, `sum_y` (in box order): the sum over the
/// blocks that reach it, in block order.
fn sum_blocks(blocks: &Blocks, scratch: &mut ContactScratch, n: usize) {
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
}
