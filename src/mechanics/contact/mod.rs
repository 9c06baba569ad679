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

#[cfg(target_arch = "x86_64")]
mod avx2;
#[cfg(target_arch = "x86_64")]
mod avx512;
mod blocks;
mod cell_list;
mod intrinsics;
mod neighbours;
mod scene;

pub use blocks::{ContactScratch, Path, contact_forces, contact_forces_with};
pub use cell_list::{CellList, Topology, lane, slot};
pub use neighbours::neighbour_counts;
