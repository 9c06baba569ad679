//! What a run shows per frame while it runs: one line (after the progress bar on a
//! terminal, alone per frame elsewhere).

/// The progress line of a frame: the time, the cells, and the steps per second since the
/// run (or its resumed part) began, once there are steps to count.
pub fn progress_line(t: f64, cells: usize, steps: u64, elapsed: std::time::Duration) -> String {
    let mut line = format!("t = {t:.4}  cells {cells}");
    let secs = elapsed.as_secs_f64();
    if steps > 0 && secs > 0.0 {
        line.push_str(&format!("  {:.0} steps/s", steps as f64 / secs));
    }
    line
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_progress_line_has_no_rate() {
        let d = std::time::Duration::from_millis(50);
        assert_eq!(progress_line(0.0, 1, 0, d), "t = 0.0000  cells 1");
        assert_eq!(
            progress_line(0.1, 3, 1000, std::time::Duration::from_secs(2)),
            "t = 0.1000  cells 3  500 steps/s"
        );
    }
}
