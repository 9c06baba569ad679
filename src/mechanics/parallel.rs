//! How the mechanics splits its work between threads.

/// Cells per parallel task, at least: a small tissue's stages run on one thread, since waking
/// a second costs more than its share of the work (the default scene's 1 to 60 cells ran
/// slower at 2 threads than at 1).
pub const CELLS_PER_TASK: usize = 64;

/// Splits `a` at the ascending `bounds` (from 0 to `a.len()`) into `bounds.len() - 1` slices:
/// with a tissue's `offsets`, one slice per cell.
pub fn split_by<'a, T>(mut a: &'a mut [T], bounds: &[usize]) -> Vec<&'a mut [T]> {
    let mut out = Vec::with_capacity(bounds.len().saturating_sub(1));
    for w in bounds.windows(2) {
        let (head, tail) = a.split_at_mut(w[1] - w[0]);
        out.push(head);
        a = tail;
    }
    out
}
