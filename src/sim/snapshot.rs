//! `polymorph snapshot`: a short run summarised in rounded, line-based text that a modeller
//! can keep next to the model and compare in review (per frame: cell counts per type, species
//! totals and extrema to 6 significant digits).

use super::engine::Engine;
use super::error::NumericalFailure;
use super::numbers::tidy;

/// `v` to 6 significant digits, printed in Rust's shortest form.
pub fn sig6(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return format!("{}", if v == 0.0 { 0.0 } else { v });
    }
    let r: f64 = format!("{v:.5e}").parse().expect("a number");
    super::output::number(r)
}

/// One frame's line.
pub fn frame_line(e: &Engine) -> String {
    let mut parts = vec![format!("t={}", tidy(e.time))];
    if e.plan.mechanics {
        let t = &e.tissue;
        parts.push(format!("cells={}", t.cell_count()));
        for (k, name) in e.ir.cell_types.iter().enumerate() {
            let n = t.cell_type.iter().filter(|&&c| c as usize == k).count();
            parts.push(format!("{name}={n}"));
        }
    }
    for (k, (s, f)) in e.ir.species.iter().zip(e.fields()).enumerate() {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &v in f {
            lo = lo.min(v);
            hi = hi.max(v);
        }
        parts.push(format!(
            "{}: total={} min={} max={}",
            s.name,
            sig6(e.amount(k)),
            sig6(lo),
            sig6(hi)
        ));
    }
    parts.join(" ")
}

/// Runs `e` to its end and returns the snapshot text.
pub fn snapshot(e: &mut Engine) -> Result<String, NumericalFailure> {
    snapshot_with(e, &[])
}

/// [`snapshot`] of a run made with the `--set` values `set`, which its header records (so
/// that a snapshot made with other values differs from the first line on).
pub fn snapshot_with(e: &mut Engine, set: &[(String, f64)]) -> Result<String, NumericalFailure> {
    let every = e.ir.time.every;
    let set: String = set
        .iter()
        .map(|(name, v)| format!(", set {name}={}", super::output::number(*v)))
        .collect();
    let mut out = format!(
        "# polymorph snapshot of model {}: seed {}, dt {}, end {}, {} frames{set}\n",
        e.ir.name,
        e.streams.seed,
        e.ir.time.dt,
        tidy(e.ir.time.end),
        e.ir.time.frames
    );
    out.push_str(&frame_line(e));
    out.push('\n');
    while e.step < e.total_steps() {
        e.advance()?;
        if e.step.is_multiple_of(every) {
            out.push_str(&frame_line(e));
            out.push('\n');
        }
    }
    Ok(out)
}
