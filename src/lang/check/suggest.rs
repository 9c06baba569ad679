//! The nearest valid values of the run's time flags, for the help of an error that refuses
//! one (`--frames 7` on 100,000 steps, `--end 1.00005` at dt = 1e-4), as the checker does for
//! `dx` and `every`.

use crate::text::{plural, short};

/// How far either side of the asked count the search for a divisor goes.
const SEARCH: u64 = 100_000;

/// The frame counts nearest to `frames` that divide `steps` into whole frames: the nearest
/// below and the nearest above (either may be missing).
pub fn frames_near(steps: u64, frames: u64) -> (Option<u64>, Option<u64>) {
    let divides = |f: u64| f >= 1 && f <= steps && steps.is_multiple_of(f);
    let below = (frames.saturating_sub(SEARCH)..frames.min(steps.saturating_add(1)))
        .rev()
        .find(|&f| divides(f));
    let above =
        (frames.saturating_add(1)..=frames.saturating_add(SEARCH).min(steps)).find(|&f| divides(f));
    (below, above)
}

/// The help for a `--frames` that does not divide the steps: the nearest counts that do.
pub fn frames_help(steps: u64, frames: u64) -> String {
    let options: Vec<String> = match frames_near(steps, frames) {
        (Some(a), Some(b)) => vec![a, b],
        (Some(a), None) | (None, Some(a)) => vec![a],
        (None, None) => vec![steps],
    }
    .into_iter()
    .map(|f| {
        format!(
            "`--frames {f}` (a frame every {})",
            plural(steps / f, "step")
        )
    })
    .collect();
    format!(
        "the frame count must divide the {}: use {}",
        plural(steps, "step"),
        options.join(" or ")
    )
}

/// The end times nearest to `end` that are a whole number of steps of `dt`: below (when it
/// is at least one step) and above.
pub fn ends_near(end: f64, dt: f64) -> (Option<f64>, f64) {
    let n = end / dt;
    let below = n.floor();
    let above = n.ceil().max(1.0);
    let below = (below >= 1.0 && below < above).then(|| below * dt);
    (below, above * dt)
}

/// The help for an `--end` that is not a whole number of steps: the nearest ends that are.
pub fn end_help(end: f64, dt: f64) -> String {
    let (below, above) = ends_near(end, dt);
    let options: Vec<String> = below
        .into_iter()
        .chain([above])
        .map(|e| format!("`--end {}`", short(e)))
        .collect();
    format!(
        "the end must be a whole number of time steps dt = {}: use {}",
        short(dt),
        options.join(" or ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frames_near_a_count_that_does_not_divide() {
        assert_eq!(frames_near(100_000, 7), (Some(5), Some(8)));
        assert_eq!(frames_near(100_000, 99), (Some(80), Some(100)));
        assert_eq!(frames_near(13, 5), (Some(1), Some(13)));
        assert_eq!(frames_near(10, 50), (Some(10), None));
        assert!(
            frames_help(100_000, 7)
                .contains("`--frames 5` (a frame every 20000 steps) or `--frames 8`")
        );
    }

    #[test]
    fn ends_near_an_end_between_steps() {
        let (below, above) = ends_near(1.00005, 1e-4);
        assert_eq!(short(below.unwrap()), "1");
        assert_eq!(short(above), "1.0001");
        assert_eq!(ends_near(1e-5, 1e-4), (None, 1e-4));
        assert!(end_help(1.00005, 1e-4).ends_with("use `--end 1` or `--end 1.0001`"));
    }
}
