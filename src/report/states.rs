//! The cell states' stability: the Jacobian's largest eigenvalue at the start and along a
//! pilot of one cell, and whether the chosen method is stable at `cell_dt`.

use crate::ir::model::{Choice, ModelIr};
use crate::text::{short, sig3};
use std::fmt::Write;

/// The states' method and step, their stiffness, and the verdict; whether it is stable.
pub(super) fn write_cell_dynamics(o: &mut String, ir: &ModelIr) -> bool {
    let Some(st) = crate::dynamics::stiffness::estimate(ir) else {
        return true;
    };
    let names: Vec<&str> = ir.states.iter().map(|s| s.name.as_str()).collect();
    let _ = writeln!(
        o,
        "states     {}: cell_method = {}, cell_dt = {}",
        names.join(", "),
        st.method.word(),
        short(st.cell_dt)
    );
    let _ = writeln!(
        o,
        "  stiffness  largest |lambda| of the Jacobian {} at the start, {} along one cell to t = {}",
        sig3(st.start),
        sig3(st.pilot),
        short(st.pilot_end)
    );
    let ok = st.stable();
    let verdict = match (st.max_cell_dt, st.limiting) {
        (None, _) if st.method.unconditionally_stable() => {
            "ok (L-stable: no limit on cell_dt)".to_string()
        }
        (None, _) => "ok (no decaying mode limits the step)".to_string(),
        (Some(h), Some((re, im))) if ok => format!(
            "ok: stable up to cell_dt = {} (the mode {} sets it)",
            sig3(h),
            mode(re, im)
        ),
        (Some(h), Some((re, im))) => format!(
            "UNSTABLE: the mode {} grows at cell_dt = {}; use cell_dt <= {} or `cell_method = rosenbrock` (stiff systems)",
            mode(re, im),
            short(st.cell_dt),
            sig3(h)
        ),
        (Some(_), None) => unreachable!("a limit has its mode"),
    };
    let _ = writeln!(o, "  verdict    {verdict}");
    ok
}

fn mode(re: f64, im: f64) -> String {
    if im == 0.0 {
        format!("lambda = {}", sig3(re))
    } else {
        format!(
            "lambda = {} {} {}i",
            sig3(re),
            if im < 0.0 { "-" } else { "+" },
            sig3(im.abs())
        )
    }
}
