//! The grid as geometry only, and the mark of a node outside every cell.

use super::error::CouplingError;

/// The parent of a node that lies in no cell.
pub const NO_PARENT: u32 = u32::MAX;

/// A uniform grid as geometry only: `nx` x `ny` nodes, node (i, j) at
/// (x0 + i dx, y0 + j dy), stored at index j * nx + i (x fastest).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridGeometry {
    pub nx: usize,
    pub ny: usize,
    pub x0: f64,
    pub y0: f64,
    pub dx: f64,
    pub dy: f64,
}

impl GridGeometry {
    /// A checked grid: at least 2 x 2 nodes (gradients need two nodes per axis), finite origin,
    /// positive finite spacings, fewer than 2^32 nodes (node indices are kept as `u32`).
    pub fn new(
        nx: usize,
        ny: usize,
        x0: f64,
        y0: f64,
        dx: f64,
        dy: f64,
    ) -> Result<Self, CouplingError> {
        let g = GridGeometry {
            nx,
            ny,
            x0,
            y0,
            dx,
            dy,
        };
        g.validate()?;
        Ok(g)
    }

    pub fn validate(&self) -> Result<(), CouplingError> {
        if self.nx < 2 || self.ny < 2 {
            return Err(CouplingError::GridTooSmall {
                nx: self.nx,
                ny: self.ny,
            });
        }
        if self
            .nx
            .checked_mul(self.ny)
            .is_none_or(|n| n > u32::MAX as usize)
        {
            return Err(CouplingError::GridTooLarge {
                nx: self.nx,
                ny: self.ny,
            });
        }
        if !(self.x0.is_finite() && self.y0.is_finite()) {
            return Err(CouplingError::BadOrigin {
                x0: self.x0,
                y0: self.y0,
            });
        }
        if !(self.dx.is_finite() && self.dx > 0.0 && self.dy.is_finite() && self.dy > 0.0) {
            return Err(CouplingError::BadSpacing {
                dx: self.dx,
                dy: self.dy,
            });
        }
        Ok(())
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
    pub fn index(&self, i: usize, j: usize) -> usize {
        j * self.nx + i
    }
    /// x of column i. Every node position in this module is computed by this expression, so
    /// that the rasteriser and a brute-force even-odd test see the same numbers.
    #[inline]
    pub fn node_x(&self, i: usize) -> f64 {
        self.x0 + i as f64 * self.dx
    }
    #[inline]
    pub fn node_y(&self, j: usize) -> f64 {
        self.y0 + j as f64 * self.dy
    }
    /// The first column i (0..=nx) with node_x(i) >= x; nx if none.
    #[inline]
    pub fn first_col_at_or_after(&self, x: f64) -> usize {
        first_at_or_after(x, self.x0, self.dx, self.nx)
    }
    /// The first row j (0..=ny) with node_y(j) >= y; ny if none.
    #[inline]
    pub fn first_row_at_or_after(&self, y: f64) -> usize {
        first_at_or_after(y, self.y0, self.dy, self.ny)
    }
}

/// Smallest k in 0..=n with k == n or origin + k spacing >= v. The scaled offset only
/// guesses k; the guess is checked against the exact node coordinates (non-decreasing in k)
/// and corrected by one step, or by a binary search where rounding put it farther off, so
/// the answer agrees with comparing v to every node. (Plain `while` corrections get
/// vectorised by the compiler into a block search that costs ten times more here.)
#[inline]
fn first_at_or_after(v: f64, origin: f64, spacing: f64, n: usize) -> usize {
    // k <= n < 2^32 (checked grids): the u32 conversion is one instruction and exact.
    let at = |k: usize| origin + (k as u32) as f64 * spacing;
    let t = (v - origin) * (1.0 / spacing);
    let k = if t >= n as f64 {
        n
    } else if t > 0.0 {
        t as usize
    } else {
        0
    };
    // Smallest m in lo..=hi with at(m) >= v, given that hi is such an m (or hi == n).
    let search = |mut lo: usize, mut hi: usize| {
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if at(mid) >= v {
                hi = mid;
            } else {
                lo = mid + 1;
            }
        }
        lo
    };
    if k > 0 && at(k - 1) >= v {
        if k == 1 || at(k - 2) < v {
            return k - 1;
        }
        return search(0, k - 2);
    }
    if k < n && at(k) < v {
        if k + 1 == n || at(k + 1) >= v {
            return k + 1;
        }
        return search(k + 2, n);
    }
    k
}
