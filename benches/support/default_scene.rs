//! The default scene's engine at its saved 60-cell state, shared by the benches that start
//! from it.

use polymorph::hash::fnv1a64;
use polymorph::lang::check::{Options, check_file};
use polymorph::sim::checkpoint;
use polymorph::sim::engine::Engine;
use polymorph::sim::run::apply_time;
use std::path::Path;

/// The saved state: `polymorph run models/morphogen_growth.pm --end 10.6` wrote it as the run
/// folder's checkpoint.bin (60 cells, 2,679 vertices); converted to checkpoint format 2 (the
/// model's hash and a checksum added), then 3 (its length and a request hash of zeros, which
/// `read_state` does not check), the same state bit for bit. The model's header comment
/// has changed since: the file carries the hash of today's text (the state's bytes as saved),
/// since a comment changes the hash but not the run.
pub const STATE: &str = "models/morphogen_growth_60_cells.ckpt";

/// models/morphogen_growth.pm (seed 1, JIT kernels, `--end 10.6`) restored to [`STATE`].
pub fn default_scene() -> Engine {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let model = root.join("models/morphogen_growth.pm");
    let (text, checked) = check_file(&model, &Options::default()).expect("the default scene reads");
    let mut ir = checked.ir.expect("the default scene checks");
    // The run that wrote the state ended at 10.6: its step is within that run's plan.
    apply_time(&mut ir.time, Some(10.6), None).expect("10.6 is a whole number of steps");
    let mut e = Engine::new(ir, 1, true).expect("the default scene sets up");
    checkpoint::read_state(&root.join(STATE), &mut e, &fnv1a64(text.as_bytes()))
        .expect("the saved 60-cell state restores");
    e
}
