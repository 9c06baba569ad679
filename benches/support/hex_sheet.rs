//! The relaxed, touching hexagonal sheet of `mechanics/hex_1000` and `mechanics/hex_10000`,
//! shared with examples/mechanics_states.rs (which writes it as an `.off` file).

use polymorph::mechanics::random::Streams;
use polymorph::mechanics::{CellInputs, MechParams, Mechanics, Tissue};

pub const DT: f64 = 1e-4;

/// Relaxing steps before measuring: the gaps between the cells settle into the adhesion zone.
pub const RELAX: usize = 300;

/// The longest edge of the generated sheet.
const MAX_EDGE: f64 = 0.17;

/// `rows` x `cols` cells of size 1, default constants, no growth, relaxed `RELAX` steps: the
/// engine (with its buffers), the sheet, the random streams and the next step's index.
pub fn relaxed(rows: usize, cols: usize) -> (Mechanics, Tissue, Streams, usize) {
    let mut t = Tissue::hexagonal(rows, cols, 1.0, 0.0, 0.0, 0.01, MAX_EDGE);
    let mut m = Mechanics::new(MechParams::default(), None);
    let s = Streams::new(1);
    let inputs = CellInputs::defaults(0.0, 1e9);
    for k in 0..RELAX {
        m.step(&mut t, &inputs, DT, k as f64 * DT, &s);
    }
    (m, t, s, RELAX)
}
