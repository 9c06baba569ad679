//! The default scene's engine at its saved 60-cell state, shared by the benches that start
//! from it.

use polymorph::lang::check::{Options, check_file};
use polymorph::sim::checkpoint;
use polymorph::sim::engine::Engine;
use std::path::Path;

/// The saved state: `polymorph run models/morphogen_growth.pm --end 10.6` writes it as the run
/// folder's checkpoint.bin (60 cells, 2,679 vertices).
pub const STATE: &str = "models/morphogen_growth_60_cells.ckpt";

/// models/morphogen_growth.pm (seed 1, JIT kernels) restored to [`STATE`].
pub fn default_scene() -> Engine {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (_, checked) = check_file(
        &root.join("models/morphogen_growth.pm"),
        &Options::default(),
    )
    .expect("the default scene reads");
    let ir = checked.ir.expect("the default scene checks");
    let mut e = Engine::new(ir, 1, true).expect("the default scene sets up");
    checkpoint::read(&root.join(STATE), &mut e).expect("the saved 60-cell state restores");
    e
}
