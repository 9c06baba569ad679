//! How the simulation writes a value and a time for people: in failures, summaries and
//! snapshots.

/// A number as Rust prints it, or in exponent form where that would be a long run of digits.
pub fn readable(v: f64) -> String {
    if v.is_finite() && v != 0.0 && !(1e-6..1e12).contains(&v.abs()) {
        format!("{v:e}")
    } else {
        format!("{v}")
    }
}

/// A time for people: at most 12 decimals, without the trailing zeros that step * dt leaves.
pub fn tidy(t: f64) -> String {
    let s = format!("{t:.12}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s.is_empty() || s == "-" {
        "0".into()
    } else {
        s.to_string()
    }
}
