//! The relaxed, touching hexagonal sheet of `mechanics/hex_1000` and `mechanics/hex_10000`,
//! shared with examples/mechanics_states.rs (which writes it as an `.off` file).

use polymorph::mechanics::random::Streams;
use polymorph::mechanics::{CellInputs, MechParams, Mechanics, Tissue};

pub const DT: f64 = 1e-4;

/// Relaxing steps before measuring: the gaps between the cells settle into the adhesion zone.
const RELAX: usize = 300;

/// The longest edge of the generated sheet.
const MAX_EDGE: f64 = 0.17;

/// The engine the benches step: default constants, no walls, random streams of seed 1.
pub fn engine() -> (Mechanics, Streams) {
    (Mechanics::new(MechParams::default(), None), Streams::new(1))
}

/// Default per-cell inputs without growth or division.
pub fn no_growth() -> CellInputs<'static> {
    CellInputs::defaults(0.0, 1e9)
}

/// `rows` x `cols` cells of size 1, relaxed `RELAX` steps by [`engine`] with [`no_growth`]:
/// the engine (with its buffers), the sheet, the random streams and the next step's index.
pub fn relaxed(rows: usize, cols: usize) -> (Mechanics, Tissue, Streams, usize) {
    let mut t = Tissue::hexagonal(rows, cols, 1.0, 0.0, 0.0, 0.01, MAX_EDGE);
    let (mut m, s) = engine();
    let inputs = no_growth();
    for k in 0..RELAX {
        m.step(&mut t, &inputs, DT, k as f64 * DT, &s);
    }
    (m, t, s, RELAX)
}
